// SPDX-License-Identifier: MIT
// The calibration session: a state machine fed with samples from the ring that asks for one
// orientation at a time, waits for stillness, captures, rejects poses too close to earlier ones, and
// hands the captured poses to the fit. Pure: no I/O, no clock of its own (sample times drive it).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/calibrator.h"
#include "calib/model.h"
#include "calib/pose_design.h"
#include "calib/recording.h"
#include "driver/sample.h"

namespace acceld::daemon {

struct SessionOptions {
    int poses = 12; // guided mode: how many distinct poses to capture (adaptive: the most)
    // Adaptive (guided): the six faces, then the pose among those left that `criterion` ranks best
    // (calib/pose_design.h), until every standard error meets `targets` (not before `min_poses`) or `poses`
    // are captured.
    bool adaptive = false;
    calib::PoseCriterion criterion = calib::kDefaultPoseCriterion;
    int min_poses = 10; // the nine parameters determined, and one pose more to check the fit against
    calib::ErrorTargets targets;
    bool free = false; // free mode: whatever still poses come within `duration_s`
    double duration_s = 60;
    double capture_s = 2.5;
    double still_window_s = 0.5;
    double still_threshold_g = 0.01; // per-axis standard deviation over the window
    double min_separation_deg = 20;
    double pose_tolerance_deg = 30; // guided: how close to a requested orientation a pose must be
    double lsb_per_g = 256; // to turn the threshold into counts
};

// One orientation of the device: the direction its accelerometer reads (specific force, sensor
// frame) and what a person is told to do.
struct PoseTarget {
    Eigen::Vector3d direction;
    std::string instruction;
};

// The six faces first, then the 12 edges, then the 8 corners.
const std::vector<PoseTarget>& standard_pose_targets();

struct CapturedPose {
    Eigen::Vector3d mean_counts = Eigen::Vector3d::Zero();
    std::vector<double> t_s; // sample times (CLOCK_MONOTONIC seconds)
    std::vector<Eigen::Vector3d> counts;
    int target = -1; // index into standard_pose_targets(), or -1 (free mode)
};

struct SessionProgress {
    std::string state; // "waiting", "capturing", "captured", "rejected", "fitting"
    int pose = 0; // poses captured so far
    int poses = 0; // poses wanted (guided) or 0 (free)
    double fraction = 0; // 0..1 of the capture phase
    std::string instruction; // what to do next, in words
    std::string message; // what just happened, in words
    // Each parameter's current standard error and its target, in the fit's units (calib::parameter_names
    // of the symmetric gauge), once the poses captured determine all of them; empty before.
    std::vector<double> standard_errors;
    std::vector<double> error_targets;
};

class CalibrationSession {
public:
    explicit CalibrationSession(SessionOptions options);

    // The first instruction.
    SessionProgress start(int64_t now_ns);

    // Feeds one sample; appends any progress worth telling to `out`. Returns true when capture is
    // complete (then poses() holds the data for the fit).
    bool feed(const driver::Sample& sample, std::vector<SessionProgress>& out);

    // The sensor stopped answering (the server saw it go absent): a capture in progress is discarded
    // and the person told; the next sample says it is back and asks again. A gap in the samples of
    // more than kMinOutageNs (or four periods) does the same on its own.
    void sensor_lost(const std::string& why, std::vector<SessionProgress>& out);

    // Ignore stillness until `t_ns` (the simulated device is turning to the next pose).
    void hold_off_until(int64_t t_ns) { hold_off_until_ns_ = t_ns; }

    // The orientation asked for now (guided; in free mode the next standard one, for the simulator).
    std::optional<Eigen::Vector3d> requested_direction() const;
    // Bumped whenever the requested orientation changes.
    int request_generation() const { return request_generation_; }

    bool complete() const { return complete_; }
    // The captures' parameter standard errors (empty until every parameter is determined), the
    // estimate they are taken at, and the noise of one sample on |g| (g) they assume.
    const std::vector<double>& standard_errors() const { return standard_errors_; }
    const calib::Coefficients& estimate() const { return estimate_; }
    double sigma_g() const { return sigma_g_; }
    const std::vector<CapturedPose>& poses() const { return poses_; }
    const SessionOptions& options() const { return options_; }

    static constexpr int64_t kMinOutageNs = 500'000'000;

private:
    enum class State { kWaiting, kCapturing, kDone };

    void discard_for_outage(const std::string& what, bool still_gone, std::vector<SessionProgress>& out);

    int next_target() const;
    void update_design();
    std::string instruction() const;
    SessionProgress progress(std::string state, std::string message, double capture_fraction) const;
    bool window_still(double* max_std_counts) const;
    Eigen::Vector3d window_mean() const;

    SessionOptions options_;
    State state_ = State::kWaiting;
    std::deque<driver::Sample> window_;
    std::vector<CapturedPose> poses_;
    std::vector<bool> covered_;
    CapturedPose current_;
    int current_target_ = -1;
    int64_t start_ns_ = 0;
    int64_t capture_start_ns_ = 0;
    int64_t hold_off_until_ns_ = 0;
    bool rejected_until_moved_ = false;
    int request_generation_ = 0;
    int last_reported_percent_ = -1;
    bool complete_ = false;
    bool lost_ = false;
    int64_t typical_period_ns_ = 0;
    calib::Coefficients estimate_;
    std::vector<double> standard_errors_;
    double sigma_g_ = 0;
    int adaptive_next_ = -1;
};

// What a session's fit runs on: the captures one after another, in counts, on a timeline at the
// output rate.
calib::Recording session_recording(const std::vector<CapturedPose>& poses, int rate_hz);

// The engine's options for that fit. Detection windows fit the captures, and the device's own clip
// levels (full_scale_counts) mark saturated samples: the engine's guess from the data, a pile-up at an
// axis' extreme, takes averaged counts of a quantised device (sparse fractional values beside
// repeated whole ones) for a clip, and the excluded samples would cut a pose's still run apart.
calib::CalibrationOptions session_fit_options(calib::Method method, uint64_t seed, double capture_s,
    double lsb_per_g, int full_scale_counts, size_t poses);

// Angle between two directions, in degrees.
double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

} // namespace acceld::daemon
