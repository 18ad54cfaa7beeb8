// SPDX-License-Identifier: MIT
// Calibration health in service: watches the still periods of normal use and says when |g| - 1 under
// the calibration in force has moved beyond what the calibration's own fit and the sensor's noise
// explain. Pure: fed calibrated samples and their times, no clock or device of its own.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

#include "calib/model.h"
#include "calib/recording.h"
#include "calib/static_detector.h"

namespace acceld::calib {

enum class HealthVerdict { kUnknown, kOk, kDrifted };
std::string_view verdict_name(HealthVerdict verdict);

struct HealthOptions {
    // Still periods are found by the calibration's static detector on chunks of this length.
    double chunk_s = 10;
    // Sizes the chunk buffer once, up front: samples beyond chunk_s * max_rate_hz close a chunk early.
    double max_rate_hz = 3200;
    // One decision per window_s of still time (non-overlapping windows); none before the first.
    double window_s = 30;
    // False-alarm probability of one decision, two-sided, when the calibration holds.
    double alpha = 1e-4;
    // A drifted verdict goes back to ok when a window's residual is within this fraction of the threshold.
    double recover_fraction = 0.5;
    // The systematic error allowed per pose is what the calibration's fit residual leaves once the noise
    // of its samples is taken out, and at least this much (what a good fit leaves on other poses).
    double systematic_floor_g = 0.002;
    // A still interval whose spread on an axis exceeds this is a steady hand, not a resting device.
    double max_still_std_g = 0.01;
    // Still directions at least this far apart count as different orientations.
    double orientation_separation_deg = 20;
    // A chunk in which more of the samples than this are saturated says nothing about the calibration
    // (its still samples sit at the end of the range, or beside it): the verdict becomes unknown and the
    // window starts afresh after it. The calibration's own limit (CalibrationOptions).
    double max_saturated_fraction = 0.05;
    StaticDetectionOptions detection;
};

struct HealthReport {
    HealthVerdict verdict = HealthVerdict::kUnknown;
    std::optional<double> residual_g; // mean |g| - 1 over the latest window of still time
    double expected_g = 0; // its standard deviation if the calibration holds
    double threshold_g = 0; // |residual_g| beyond this is drifted: z(alpha) x expected_g
    double still_s = 0; // still time seen since the calibration came into force
    int orientations = 0; // distinct still orientations among them
    double since_s = 0; // sample time of the latest verdict change (or of the start)
    size_t decisions = 0; // windows decided
    bool saturated = false; // the latest chunk was saturated: the verdict is unknown until a window after it
};

struct HealthChange {
    HealthVerdict from = HealthVerdict::kUnknown;
    HealthVerdict to = HealthVerdict::kUnknown;
    HealthReport report;
};

// The normal quantile z with P(|Z| > z) = alpha.
double two_sided_z(double alpha);

class CalibrationHealth {
public:
    explicit CalibrationHealth(HealthOptions options = {});

    // A calibration came into force at t_s (sample time): starts afresh. `fit_residual_g` is the RMS of
    // |g| - 1 its fit left (the coefficient file's residual_g).
    void start(double fit_residual_g, double t_s);
    // No calibration in force: the verdict stays unknown and samples are ignored.
    void stop();
    bool running() const { return running_; }

    // One calibrated sample (g) at t_s (seconds, increasing); `saturated` when the sensor flagged it
    // (then only counted: its value says nothing). Returns the change when this sample completed a window
    // or a saturated chunk that changed the verdict. Allocates nothing except when a chunk is analysed.
    std::optional<HealthChange> add(double t_s, const Vec3& g, bool saturated = false);

    HealthReport report() const { return report_; }
    const HealthOptions& options() const { return options_; }

private:
    std::optional<HealthChange> analyse_chunk();
    void clear_chunk();
    void clear_window();
    void add_orientation(const Vec3& direction);

    HealthOptions options_;
    size_t capacity_ = 0;
    double z_ = 0;
    bool running_ = false;
    double fit_residual_g_ = 0;
    double systematic_g_ = 0; // the per-pose error the calibration may have
    Recording chunk_; // its samples that were not saturated
    size_t chunk_samples_ = 0; // every sample of the chunk, saturated or not
    size_t chunk_saturated_ = 0;
    double chunk_first_s_ = 0, chunk_last_s_ = 0;
    // The open window: still samples since the last decision.
    double window_still_s_ = 0;
    double window_sum_ = 0; // of |g| - 1
    size_t window_n_ = 0;
    double window_noise_ss_ = 0; // sum of squared deviations of |g| within its intervals
    size_t window_noise_dof_ = 0;
    std::array<Vec3, 26> orientations_ {};
    HealthReport report_;
};

} // namespace acceld::calib
