// SPDX-License-Identifier: MIT
// Fuzzes the calibration-file loader (calib/coefficients_file.h parse_coefficients) with file contents.
// Properties: nothing escapes as an exception, an accepted file holds finite coefficients with a
// well-conditioned K and known units, and writing it out again (to_json_text) reads back identical.
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/SVD>

#include "calib/coefficients_file.h"
#include "fuzz/fuzz_check.h"

namespace {

constexpr std::string_view kSource = "fuzz.json";

bool same(const acceld::calib::CoefficientsFile& a, const acceld::calib::CoefficientsFile& b)
{
    return a.sensor.bus == b.sensor.bus && a.sensor.address == b.sensor.address
        && a.sensor.devid == b.sensor.devid && a.sensor.range_g == b.sensor.range_g
        && a.sensor.full_resolution == b.sensor.full_resolution && a.sensor.lsb_per_g == b.sensor.lsb_per_g
        && a.created == b.created && a.method == b.method && a.residual_g == b.residual_g
        && a.samples == b.samples && a.poses == b.poses && a.units == b.units
        && a.coefficients.K == b.coefficients.K && a.coefficients.b == b.coefficients.b;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto parsed = acceld::calib::parse_coefficients(text, kSource);
    if (!parsed) {
        const std::string& message = parsed.error().message();
        FUZZ_CHECK(message.starts_with(kSource), message);
        FUZZ_CHECK(parsed.error().code() == EINVAL || parsed.error().code() == EFBIG, message);
        return 0;
    }
    const acceld::calib::CoefficientsFile& f = *parsed;
    FUZZ_CHECK(f.coefficients.K.allFinite() && f.coefficients.b.allFinite(), text);
    const auto sv = f.coefficients.K.jacobiSvd().singularValues();
    FUZZ_CHECK(sv(2) > 0 && sv(0) / sv(2) <= acceld::calib::kMaxMatrixCondition, text);
    FUZZ_CHECK(f.units == "counts" || f.units == "g" || f.units == "m/s^2", text);
    FUZZ_CHECK(
        f.sensor.range_g == 2 || f.sensor.range_g == 4 || f.sensor.range_g == 8 || f.sensor.range_g == 16,
        text);
    FUZZ_CHECK(f.sensor.lsb_per_g > 0 && f.residual_g >= 0, text);

    const std::string again = acceld::calib::to_json_text(f);
    const auto reparsed = acceld::calib::parse_coefficients(again, kSource);
    FUZZ_CHECK(reparsed.ok(), reparsed.ok() ? std::string_view(again) : reparsed.error().message());
    FUZZ_CHECK(same(f, *reparsed), again);
    return 0;
}
