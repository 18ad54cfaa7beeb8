// The calibration coefficient file: versioned JSON with the sensor it was made on, saved atomically and
// loaded strictly.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "calib/model.h"
#include "common/status.h"

namespace acceld::calib {

inline constexpr std::string_view kCoefficientsFormat = "acceld-calibration";
inline constexpr int kCoefficientsVersion = 1;
inline constexpr size_t kMaxCoefficientsBytes = 1u << 20;
inline constexpr double kMaxMatrixCondition = 100.0; // a usable K is a scale times a near-identity

// Which sensor the coefficients belong to, so that a file is never applied to another part or range.
struct SensorIdentity {
    std::string bus = "/dev/i2c-1";
    int address = 0x53;
    int devid = 0xE5;
    int range_g = 2;
    bool full_resolution = true;
    double lsb_per_g = 256;
};

struct CoefficientsFile {
    SensorIdentity sensor;
    std::string created; // ISO-8601 UTC, "2026-12-14T01:44:03Z"
    std::string method; // "auto", "pso", ...
    double residual_g = 0; // RMS of |g| - 1 over the static samples of the fit
    size_t samples = 0; // static samples used
    size_t poses = 0; // distinct still orientations
    std::string units = "counts"; // of h in g = K (h - b): "counts", "g" or "m/s^2"
    Coefficients coefficients;
};

std::string iso8601_utc(int64_t unix_seconds);

// The file's text (pretty-printed JSON, newline-terminated).
std::string to_json_text(const CoefficientsFile& file);

// Strict: every field present with its type, no unknown field, finite numbers, K's condition number at
// most kMaxMatrixCondition, known units. Errors name the field: "matrix[1][2]: not a finite number".
Result<CoefficientsFile> parse_coefficients(std::string_view text, std::string_view source);

// Writes a temporary file in the same directory, fsyncs it, renames it over `path` and fsyncs the
// directory: a crash leaves either the old file or the new one, never a mixture.
Status save_coefficients(const std::string& path, const CoefficientsFile& file);

// Removes the temporary files (`path` + "." + six mkstemp characters) that saves killed before their
// rename left beside `path`; returns how many. Call it only while no save to `path` runs.
int remove_interrupted_saves(const std::string& path);

// Refuses files larger than kMaxCoefficientsBytes; a missing file gives ENOENT.
Result<CoefficientsFile> load_coefficients(const std::string& path);

} // namespace acceld::calib
