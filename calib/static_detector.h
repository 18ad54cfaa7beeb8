// SPDX-License-Identifier: MIT
// Finds the intervals in which the device was held still: sliding-window variance against a threshold
// learnt from the data itself.
#pragma once

#include <optional>
#include <vector>

#include "calib/model.h"
#include "calib/recording.h"
#include "common/status.h"

namespace acceld::calib {

struct StaticDetectionOptions {
    double window_s = 1.0; // variance window when the recording has timestamps
    size_t window_samples = 0; // overrides window_s; used as 100 when there are no timestamps
    double min_interval_s = 1.0; // shortest still interval kept (timestamps)
    size_t min_interval_samples = 0; // overrides min_interval_s; two windows without timestamps
    // imu_tk's rule: the first `init_still_s` seconds are still, the threshold is `multiplier` x their
    // windowed variance. When 0, the threshold is `multiplier` x the 10 % quantile of the windowed variance.
    double init_still_s = 0;
    double multiplier = 4.0;
    double quantile = 0.10; // of the windowed variance, for the rule above
    // With few samples per window (low rates) the multiplier grows with the spread of a window's variance
    // (1.5 x its 99.99 % to 10 % quantile ratio), so that still windows are not lost to chance.
    // A still window's spread cannot exceed this many times the white-noise level learnt from sample to
    // sample differences; this is what rejects slow continuous motion.
    double max_noise_ratio = 3.0;
    // Raw values at or beyond which a sample is saturated; when unset, a pile-up at an axis' extreme value
    // is detected from the data.
    std::optional<double> saturation_low, saturation_high;
};

struct StaticInterval {
    size_t begin = 0, end = 0; // sample indices [begin, end)
    size_t count = 0; // samples used (saturated ones excluded)
    Vec3 mean = Vec3::Zero(); // raw
    Vec3 spread = Vec3::Zero(); // standard deviation per axis, raw
};

struct StaticAnalysis {
    std::vector<StaticInterval> intervals;
    size_t window = 0; // samples
    size_t min_length = 0; // samples
    double rate_hz = 0; // from the timestamps, 0 when there are none
    double threshold = 0; // on the windowed variance (sum over axes), raw units^2
    double noise_variance = 0; // white-noise variance per sample (sum over axes) from differences
    size_t saturated = 0; // samples at the range's ends, never used
    size_t still_samples = 0; // samples inside the intervals
    std::vector<bool> saturated_mask; // per sample
};

// Errors (EINVAL) for recordings too short for one window. Finding no interval is not an error here:
// the result simply has none, and the caller decides what to tell the user.
Result<StaticAnalysis> detect_static_intervals(
    const Recording& recording, const StaticDetectionOptions& options);

} // namespace acceld::calib
