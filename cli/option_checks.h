// SPDX-License-Identifier: MIT
// Checks of accelctl's numeric options. CLI11's Range lets NaN through (every comparison with NaN is
// false) and calls a fraction given to a whole-number option "not in range"; these say what is wrong.
#pragma once

#include <CLI/CLI.hpp>

namespace acceld::cli {

// A finite number from lo to hi: "nan", "inf" and "1e999" are refused, naming the range.
CLI::Validator number_in(double lo, double hi);

// A whole number from lo to hi: "6.5" is not one, and is told so; "-1" is not one from 0 (strtoull would
// have made it 18446744073709551615).
CLI::Validator whole_number_in(long long lo, unsigned long long hi);

} // namespace acceld::cli
