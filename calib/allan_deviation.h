// SPDX-License-Identifier: MIT
// The overlapping Allan deviation of a still recording and the noise figures read from it (IEEE Std
// 1293's way for accelerometers): white-noise density, bias instability, bias random walk.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/recording.h"
#include "calib/static_detector.h"
#include "common/status.h"

namespace acceld::calib {

struct AllanPoint {
    double tau_s = 0; // averaging time
    double adev = 0; // overlapping Allan deviation, in the series' units
    size_t clusters = 0; // independent (non-overlapping) clusters of length tau in the series
    // 1-sigma relative uncertainty of adev, 1 / sqrt(2 (clusters - 1)): the non-overlapping estimator's,
    // an upper bound for the overlapping one.
    double error_fraction = 0;
};

// Overlapping Allan deviation of a uniformly sampled series at `points_per_decade` log-spaced cluster
// lengths m = 1 .. (n - 1) / 2 (each m once), from the cumulative sum: O(n) per tau. EINVAL for fewer
// than 3 samples or a rate that is not positive.
Result<std::vector<AllanPoint>> overlapping_allan_deviation(
    std::span<const double> values, double rate_hz, int points_per_decade = 10);

// A figure read from the curve. Absent when the curve never has the slope it is read from; `bound`
// then says whether `value` is an upper bound instead (the random walk of a recording too short to show it).
struct NoiseFigure {
    std::optional<double> value; // in the figure's units (see AxisNoise)
    bool bound = false; // value is an upper limit, not a measurement
    double tau_lo_s = 0, tau_hi_s = 0; // the averaging times the figure was read from
    size_t points = 0; // curve points in that range
    double error_fraction = 0; // 1-sigma relative uncertainty (the best-determined point in the range)
};

// Bias instability is the flat floor of the curve divided by 0.664 = sqrt(2 ln 2 / pi), the flicker
// noise convention of IEEE Std 952/1293: a floor of adev_min means B = adev_min / 0.664.
inline constexpr double kBiasInstabilityFactor = 0.664;

struct AxisNoise {
    std::vector<AllanPoint> curve; // in g
    NoiseFigure noise_density; // g / sqrt(Hz): the -1/2 slope line read at tau = 1 s
    NoiseFigure bias_instability; // g: the floor / 0.664
    double floor_tau_s = 0; // where the floor is
    NoiseFigure random_walk; // g / sqrt(s): the +1/2 slope line read at tau = 3 s
    double sample_rms = 0; // g, standard deviation of the samples (after the mean)
};

struct NoiseOptions {
    int points_per_decade = 10;
    // Units of a recording whose header does not say: when unknown they are guessed from the mean
    // magnitude (about 1: g, about 9.8: m/s^2, else counts at lsb_per_g).
    double lsb_per_g = 256; // full resolution, 3.9 mg/LSB
    double rate_hz = 0; // for recordings without timestamps; ignored when they have them
    // A recording that moved is refused: still samples (the calibration's static detector) must cover
    // this fraction of it, and its still intervals must agree in direction within max_turn_deg.
    double min_still_fraction = 0.99;
    double max_turn_deg = 2.0;
    StaticDetectionOptions detection;
};

struct NoiseAnalysis {
    std::string source;
    size_t samples = 0;
    double rate_hz = 0;
    double duration_s = 0;
    Units units = Units::kUnknown; // of the recording
    double units_per_g = 1; // raw units per g used to convert
    Vec3 mean_g = Vec3::Zero(); // mean specific force (the orientation it was recorded in)
    double still_fraction = 0;
    std::array<AxisNoise, 3> axes;
    std::vector<std::string> warnings;
};

// Reads the figures off one curve (in g).
AxisNoise read_noise_figures(std::vector<AllanPoint> curve, double sample_rms);

// The whole analysis of a still recording. Errors: EINVAL for a recording that moved (saying when), one
// without a rate, or too short (under 100 samples or 10 s).
Result<NoiseAnalysis> analyse_noise(const Recording& recording, const NoiseOptions& options);

} // namespace acceld::calib
