// SPDX-License-Identifier: MIT
// The calibration engine: static detection, the checks that refuse unusable data, and the methods
// (six-position, pso, pso12, auto) behind one call.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/coefficients_file.h"
#include "calib/model.h"
#include "calib/physical_errors.h"
#include "calib/pso.h"
#include "calib/recording.h"
#include "calib/static_detector.h"
#include "common/clock.h"
#include "common/status.h"

namespace acceld::calib {

enum class Method { kSixPosition, kPso, kPso12, kAutomatic };
std::string_view method_name(Method method); // "six-position", "pso", "pso12", "auto"
std::optional<Method> parse_method(std::string_view name);

// What the optimisers fit on. Both give the same optimum up to noise; means are far faster.
enum class FitData { kIntervalMeans, kStaticSamples };

// Error code of a refusal: the data cannot support a fit (sysexits' EX_DATAERR, 65, at the command line).
inline constexpr int kRefused = EDOM;

struct CalibrationOptions {
    Method method = Method::kAutomatic;
    uint64_t seed = 1;
    StaticDetectionOptions detection;
    PsoOptions pso;
    FitData pso_fit_data = FitData::kIntervalMeans;
    double face_tolerance_deg = 15.0; // how far an interval may lie from a face axis and count as that face
    double distinct_pose_deg = 10.0; // poses closer than this count as one
    size_t min_poses = 9; // the 9-parameter fit (pso, pso12; auto fits all nine from here up)
    // auto from this many distinct poses: bias and scale are fitted, the cross terms the poses cannot
    // determine are held (six magnitudes determine at most six parameters).
    size_t min_poses_auto = 6;
    // What held cross terms are held at: six-position's (square placement assumed) when the six faces are
    // among the poses, else zero.
    bool hold_cross_terms_at_six_position = true;
    size_t recommended_poses = 12;
    double max_pose_condition = 100.0; // condition number of the poses' direction covariance
    double max_saturated_fraction = 0.05;
    double max_parameter_condition = 1e4; // of the column-scaled J^T J at the optimum: refused above
    double warn_parameter_condition = 100; // warned above
    std::optional<size_t> level_interval; // index of an interval known to be level (+z up), for auto
    // For the "before" magnitude only (never for the fit): raw offset and counts per g.
    std::optional<Vec3> raw_offset;
    std::optional<double> nominal_per_g;
    const Clock* clock = nullptr; // for the reported run time; MonotonicClock when null
};

struct IntervalResidual {
    size_t begin = 0, end = 0, count = 0;
    Vec3 mean_raw = Vec3::Zero();
    Vec3 direction = Vec3::Zero(); // calibrated unit vector
    double mean_magnitude = 0; // mean |g|, g
    double residual = 0; // mean |g| - 1, g
    double std_magnitude = 0; // std of |g| within the interval, g
};

enum class ParameterState { kFitted, kHeld, kUndetermined };
std::string_view parameter_state_name(ParameterState state); // "fitted", "held", "undetermined"

struct CalibrationResult {
    Method method = Method::kAutomatic;
    Coefficients coefficients;
    double fitness = 0; // O(p) over every static sample, g^2
    double rms = 0; // RMS of |g| - 1 over every static sample, g (= sqrt(fitness))
    double mag_std_before = 0; // std of |h| over the static samples with the nominal scale, g
    double mag_std_after = 0; // std of |g| over the static samples, g
    double mag_mean_after = 0;
    std::vector<IntervalResidual> intervals;
    std::vector<const char*> parameter_names;
    std::vector<double> standard_errors; // per parameter, from sigma^2 (J^T J)^+ at the optimum; 0 if held
    std::vector<ParameterState> parameter_states; // per parameter
    std::string held_reason; // why parameters were held, and at what; empty when none was
    int jacobian_rank = 0;
    double parameter_condition = 0; // of the column-scaled J^T J (non-null part)
    int parameters = 0;
    int iterations = 0; // PSO iterations (+ LM iterations for auto)
    long evaluations = 0;
    double elapsed_s = 0;
    uint64_t seed = 0;
    std::vector<std::string> warnings;
    size_t samples = 0; // in the recording
    size_t static_samples = 0; // used
    size_t saturated = 0; // excluded
    size_t poses = 0; // distinct still orientations
    int faces_found = 0; // of the six
    bool rotation_aligned = false; // K rotated onto the box frame (faces or level pose)
    Units units = Units::kUnknown; // the recording's, given or inferred
    double raw_per_g = 0; // raw units per g (1 / mean scale of K)
    double detection_threshold = 0;
    size_t detection_window = 0;
};

// Detection and the checks shared by every method; reused when several methods run on the same data.
struct PreparedData {
    std::string source;
    size_t samples = 0;
    StaticAnalysis analysis;
    FitPoints means; // interval means, weight = sample count
    FitPoints static_samples; // every sample used, weight 1
    InitialEstimate estimate;
    std::vector<Vec3> directions; // per interval, from the initial estimate
    // Interval of each face (the paper's order, kSixFaceDirections): from the recording's known poses
    // when it has them (`faces_known`), else the interval whose direction lies closest to the face axis.
    std::array<std::optional<size_t>, 6> faces {};
    bool faces_known = false;
    size_t poses = 0;
    Units units = Units::kUnknown;
    Vec3 raw_offset = Vec3::Zero();
    double nominal_per_g = 1;
    std::vector<std::string> warnings;
};

// The fewest distinct poses `method` fits from: what fit() refuses below, and what a guided session is
// held to before it starts. pso and pso12: options.min_poses (nine, their nine parameters); auto:
// options.min_poses_auto (six, holding the cross terms the poses cannot determine); six-position: the
// six faces.
size_t minimum_poses(Method method, const CalibrationOptions& options = {});

// Refusals carry kRefused and a message that says what to do.
Result<PreparedData> prepare(const Recording& recording, const CalibrationOptions& options);
Result<CalibrationResult> fit(const PreparedData& data, const CalibrationOptions& options);
Result<CalibrationResult> calibrate(const Recording& recording, const CalibrationOptions& options);

// Statistics of |K (h - b)| over points (weights ignored): mean and std.
struct MagnitudeStats {
    double mean = 0, std = 0, rms_error = 0;
};
MagnitudeStats magnitude_stats(const FitPoints& points, const Coefficients& c);

// The fit's standard errors of its fitted parameters in mg, ppm and mrad (calib/physical_errors.h).
std::vector<PhysicalError> physical_standard_errors(const CalibrationResult& fit);

// The coefficient file for a fit of counts made on `sensor` (a DEVID the daemon never read is written as
// the ADXL345's), created at `created_unix_s`. The daemon's calibration controller and `accelctl fit
// --output` both write their files through this. `poses_if_unknown` stands in for a fit that found no
// distinct poses (a session knows how many it captured).
CoefficientsFile to_coefficients_file(const CalibrationResult& fit, const SensorIdentity& sensor,
    int64_t created_unix_s, size_t poses_if_unknown = 0);

} // namespace acceld::calib
