// SPDX-License-Identifier: MIT
// The calibration coefficient file: versioned JSON with the sensor it was made on, saved atomically and
// loaded strictly.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "calib/model.h"
#include "calib/physical_errors.h"
#include "calib/reading.h"
#include "common/regular_file.h"
#include "common/status.h"

namespace acceld::calib {

inline constexpr std::string_view kCoefficientsFormat = "acceld-calibration";
inline constexpr int kCoefficientsVersion = 1;
inline constexpr size_t kMaxCoefficientsBytes = 1u << 20;
inline constexpr double kMaxMatrixCondition = 100.0; // a usable K is a scale times a near-identity
// What an ADXL345 can need: its sensitivity is within 10 % of nominal, its zero-g offset within 0.25 g;
// raw counts may come offset by 32768 (unsigned logs), 128 g at 256 LSB/g. Past these a file is damaged.
inline constexpr double kMaxScaleFactor = 2.0; // K's mean scale within this factor of nominal
inline constexpr double kMaxBiasG = 256.0; // |b| in g at the nominal scale
// RMS of |g| - 1 a fit leaves: the raw part is off by about 0.1 g, a fit by a few mg; a residual of 1 g
// fits nothing, and a huge one made the health monitor's allowance infinite.
inline constexpr double kMaxResidualG = 1.0;
inline constexpr double kMinLsbPerG = 0.01;
inline constexpr double kMaxLsbPerG = 1e6;

struct CoefficientsFile {
    SensorIdentity sensor; // the sensor the coefficients belong to (calib/reading.h)
    std::string created; // ISO-8601 UTC, "2026-12-14T01:44:03Z"
    std::string method; // "auto", "pso", ...
    double residual_g = 0; // RMS of |g| - 1 over the static samples of the fit
    size_t samples = 0; // static samples used
    size_t poses = 0; // distinct still orientations
    std::string units = "counts"; // of h in g = K (h - b): "counts", "g" or "m/s^2"
    Coefficients coefficients;
    // The fit's standard errors in mg, ppm and mrad, written as "standard_errors_physical" when known
    // (optional: a file without them loads as before).
    std::vector<PhysicalError> standard_errors;
};

std::string iso8601_utc(int64_t unix_seconds);

// The file's text (pretty-printed JSON, newline-terminated).
std::string to_json_text(const CoefficientsFile& file);

// Strict: every field present with its type, no unknown field, finite numbers, K's condition number at
// most kMaxMatrixCondition, K's scale and b within what an ADXL345 can need, known units. Errors name the
// field: "matrix[1][2]: not a finite number".
Result<CoefficientsFile> parse_coefficients(std::string_view text, std::string_view source);

using acceld::SaveTarget;

// The file's text saved with acceld::save_file (common/regular_file.h): atomically when `path` is absent
// or a regular file (a crash leaves the old file or the new one), in place or refused when it is not.
Status save_coefficients(
    const std::string& path, const CoefficientsFile& file, SaveTarget target = SaveTarget::kAnyFile);

// Removes the temporary files (".<name>.acceld-save-" + six mkstemp characters, a name only saves use)
// that saves killed before their rename left beside `path`; returns how many. Call it only while no save
// to `path` runs.
int remove_interrupted_saves(const std::string& path);

// Refuses files larger than kMaxCoefficientsBytes (EFBIG) and anything but a regular file, opened without
// blocking (a FIFO gives EINVAL); a missing file gives ENOENT. Errors of parse_coefficients are EINVAL.
Result<CoefficientsFile> load_coefficients(const std::string& path);

} // namespace acceld::calib
