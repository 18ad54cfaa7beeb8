// SPDX-License-Identifier: MIT
// The forms of a noise analysis: a table beside the datasheet's figures, JSON, Kalibr's imu.yaml and a
// log-log Allan plot (SVG). Pure text; the caller writes it where it goes.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "calib/allan_deviation.h"

namespace acceld::calib {

// What the ADXL345 datasheet (Rev E) promises at a configuration: 0.75, 0.75, 1.1 LSB rms at 100 Hz
// ODR and 3.9 mg/LSB, the rms growing as sqrt(ODR / 100) with the bandwidth (ODR / 2), so the density
// is the same at every rate; 10-bit output at a range above 2 g adds its coarser rounding (LSB / sqrt 12).
struct DatasheetNoise {
    double rate_hz = 100;
    int range_g = 2;
    bool full_resolution = true;
    double lsb_g = 0.0039; // one count, g
    Vec3 density = Vec3::Zero(); // g / sqrt(Hz)
    Vec3 sample_rms = Vec3::Zero(); // g, per sample at rate_hz
};
DatasheetNoise datasheet_noise(double rate_hz, int range_g, bool full_resolution);

// The human table: one line per axis, then the datasheet's line.
std::string noise_table(const NoiseAnalysis& analysis, const DatasheetNoise& datasheet);

// axes.x|y|z.{noise_density, bias_instability, random_walk, sample_rms, allan: [[tau, adev], ...], ...}
nlohmann::json noise_json(const NoiseAnalysis& analysis, const DatasheetNoise& datasheet);

// Kalibr's imu.yaml: accelerometer_noise_density (m/s^2/sqrt(Hz)) and accelerometer_random_walk
// (m/s^3/sqrt(Hz)), the largest of the three axes, and update_rate. The ADXL345 has no gyroscope: its
// two fields are left for the user's gyroscope, commented. EDOM when no axis has a noise density (or a
// random walk) to give: a zero would tell Kalibr the accelerometer is perfect.
Result<std::string> kalibr_imu_yaml(const NoiseAnalysis& analysis, const std::string& rostopic = "/imu0");

// The log-log Allan deviation of the three axes with the lines the figures were read from.
std::string render_allan_svg(const std::string& title, const NoiseAnalysis& analysis);

} // namespace acceld::calib
