// SPDX-License-Identifier: MIT
// Steady readings: the mean of a still window of vectors (counts or g) with standard errors that allow
// for the correlation between successive samples (the device's filter, the daemon's block averaging, a
// slow wander), and whether the device stayed still. Pure: samples and their times in, figures out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calib/model.h"
#include "calib/reading.h"

namespace acceld::calib {

// The mean of a series and its standard error from the series' own scatter, with an effective sample
// size from its autocorrelation: n_eff = n / tau, tau = 1 + 2 sum_{t=1..M} rho(t) (the integrated
// autocorrelation time), the window M chosen by Sokal's automatic windowing (the smallest M with
// M >= c tau(M)).
struct SeriesStatistics {
    size_t n = 0;
    double mean = 0;
    double variance = 0; // of one sample (divided by n)
    double tau = 1; // integrated autocorrelation time, in samples
    size_t window = 0; // Sokal's M
    double effective_n = 0; // n / tau
    // Of the mean: sqrt(variance * tau / (n - tau)), which corrects the variance's own bias (the
    // mean taken from the same samples) for correlated series; 0 for fewer than 3 samples.
    double standard_error = 0;
};
inline constexpr double kSokalWindowFactor = 5;
SeriesStatistics series_statistics(std::span<const double> x, double window_factor = kSokalWindowFactor);

struct StillOptions {
    // The device counts as moving when a window of this length has a per-axis standard deviation above
    // threshold (in the units of the vectors added: g, or counts); the daemon's
    // calibration.still_window_s and still_threshold_g.
    double window_s = 0.5;
    double threshold = 0.01;
    // A creep is a move too: a device that creeps or was set down again moves its mean, not its
    // scatter. The change of a straight line fitted through the window counts as one when it passes
    // drift_floor (the vectors' units) and is significant at the false-alarm probability of this many
    // standard errors: its error from the residuals' scatter and autocorrelation time, the critical
    // value Student's t for the effective samples (a short window's error is itself uncertain). Fewer
    // than 12 effective samples are not judged.
    double drift_sigmas = 5;
    double drift_floor = 0;
    // Memory is bounded: past this many samples, pairs of blocks are merged (block means of 2, 4, ...
    // samples), which keeps the mean exact and the standard error honest (the block means' own
    // autocorrelation is windowed in turn).
    size_t max_blocks = 1024;
};

struct StillVerdict {
    bool still = true;
    double max_window_std = 0; // the largest per-axis standard deviation of a window (vector units)
    double drift = 0; // the fitted line's change over the window, its norm (vector units)
    double drift_se = 0; // the standard error of that change
    std::string why; // when not still: what moved, in words
};

// Accumulates one still window of 3-vectors: the mean, the standard error of any linear function of
// it, per-window scatter and the creep over the window.
class SteadyAccumulator {
public:
    explicit SteadyAccumulator(StillOptions options = {});

    void add(const Vec3& v, int64_t t_ns);

    size_t count() const { return n_; }
    // From the first sample's time to the last one's.
    double span_s() const;
    Vec3 mean() const;
    // The statistics of w . v over the samples (blocks), centred at the mean: the standard error of
    // w . mean(), allowing for autocorrelation.
    SeriesStatistics along(const Vec3& w) const;
    // along() of each axis.
    Vec3 axis_standard_errors() const;
    StillVerdict still() const;
    size_t block_size() const { return block_size_; }

private:
    void close_window();
    void merge_blocks();

    StillOptions options_;
    size_t n_ = 0;
    Vec3 sum_ = Vec3::Zero();
    int64_t first_ns_ = 0;
    int64_t last_ns_ = 0;
    // Block means (each of block_size_ samples) and the block filling now.
    std::vector<Vec3> blocks_;
    size_t block_size_ = 1;
    Vec3 partial_sum_ = Vec3::Zero();
    size_t partial_n_ = 0;
    // The stillness window filling now.
    int64_t window_start_ns_ = 0;
    Vec3 window_sum_ = Vec3::Zero();
    Vec3 window_sq_ = Vec3::Zero();
    size_t window_n_ = 0;
    double max_window_std_ = 0;
};

// The last window_s of vectors, sliding: whether they are still (every axis' standard deviation at most
// the threshold, over at least 80 % of the window), for a session waiting for the device to settle.
class StillWindow {
public:
    StillWindow(double window_s, double threshold);
    void add(const Vec3& v, int64_t t_ns);
    void clear();
    bool still() const;
    double max_std() const; // the largest per-axis standard deviation now
    size_t size() const { return samples_.size(); }

private:
    struct Entry {
        Vec3 v;
        int64_t t_ns;
    };
    double window_s_;
    double threshold_;
    std::vector<Entry> samples_; // a ring in time order from head_
    size_t head_ = 0;
};

// The tilt of a window of g vectors: the angles of the mean vector (so that noise does not bias the
// inclination, as a mean of per-sample inclinations would be), each with its standard error (the
// angle's linearisation at the mean, applied to every sample), and the verdict.
struct SteadyTilt {
    size_t samples = 0;
    double span_s = 0;
    Vec3 mean_g = Vec3::Zero();
    Tilt tilt;
    double pitch_se_deg = 0;
    double roll_se_deg = 0;
    double inclination_se_deg = 0;
    double pitch_tau = 1; // the integrated autocorrelation time of the pitch series, in samples
    double effective_samples = 0; // of the pitch series
    StillVerdict verdict;
};
SteadyTilt steady_tilt(const SteadyAccumulator& g_window);

// d(pitch, roll, inclination) / dg at g, degrees per g (rows: pitch, roll, inclination).
Mat3 tilt_jacobian(const Vec3& g);

} // namespace acceld::calib
