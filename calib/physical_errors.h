// SPDX-License-Identifier: MIT
// Standard errors in the units a person judges them by: bias in mg, scale factors in ppm, cross terms in
// mrad (of axis misalignment), from the fit's own units (raw units for b, g per raw unit for K).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/status.h"

namespace acceld::calib {

enum class ErrorKind { kBias, kScale, kCross };
std::string_view error_kind_key(ErrorKind kind); // "bias_mg", "scale_ppm", "cross_mrad"

struct PhysicalError {
    ErrorKind kind = ErrorKind::kBias;
    std::string axes; // "x" for b_x and K_00, "xy" for K_01 ("yx" for the full gauge's K_10)
    double value = 0; // mg, ppm or mrad
};

// The parameter named `name` ("b_y", "K_12") as a kind and axes; false for any other name.
bool classify_parameter(std::string_view name, ErrorKind& kind, std::string& axes);

// One entry per parameter flagged in `fitted` (empty: all) whose name classifies, in the order given.
// `raw_per_g` is the data's raw units per g (CalibrationResult::raw_per_g): 1 g of bias is raw_per_g raw
// units, and 1 / raw_per_g of K is 100 % of scale (or 1 rad of coupling).
std::vector<PhysicalError> physical_errors(const std::vector<const char*>& names,
    const std::vector<double>& standard_errors, const std::vector<bool>& fitted, double raw_per_g);

// {"bias_mg": {"x": 0.018, ...}, "scale_ppm": {...}, "cross_mrad": {"xy": 0.1, ...}}; kinds with no entry
// are left out.
nlohmann::json physical_errors_json(const std::vector<PhysicalError>& errors);
// Strictly that form: known kinds, axes of one or two of x, y, z, finite non-negative numbers. Errors
// (EINVAL) name the field under `prefix`.
Result<std::vector<PhysicalError>> parse_physical_errors(const nlohmann::json& j, const std::string& prefix);

// "bias x 0.018 y 0.009 z 0.009 mg, scale x 20 y 8.6 z 8.9 ppm, cross xy 0.1 xz 0.43 yz 0.09 mrad"
// (three significant digits); empty for no entry.
std::string describe_physical_errors(const std::vector<PhysicalError>& errors);

// The line `accelctl` prints for an object that carries standard errors (a fit's JSON, a CALIBRATION
// object or its "fit"): "standard errors: bias ... mg, ...", the held or undetermined parameters after
// it, newline-terminated; raw values by name from an object without "standard_errors_physical" (an
// older daemon); empty when it has neither.
std::string describe_standard_errors(const nlohmann::json& object);

} // namespace acceld::calib
