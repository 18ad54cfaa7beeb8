// SPDX-License-Identifier: MIT
// A zero-reference session: a state machine fed with samples that waits for the device to be still,
// captures a placement (raw counts, with the standard error of their means), and for the reversal asks
// for the half turn, waits to see the device moved and still again, and captures the second placement.
// A move during a capture spoils it and it is taken again. Pure: no I/O, no clock (sample times drive it).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/steady_reading.h"
#include "calib/tilt_reference.h"
#include "driver/sample.h"

namespace acceld::daemon {

struct LevelSessionOptions {
    calib::ZeroMethod method = calib::ZeroMethod::kRelative;
    double capture_s = 10;
    double still_window_s = 0.5;
    double still_threshold_g = 0.01; // per-axis standard deviation over the window
    double lsb_per_g = 256; // to turn the threshold into counts
};

struct LevelProgress {
    std::string state; // "waiting", "capturing", "captured", "turn", "rejected"
    int placement = 0; // placements captured so far
    int placements = 1; // wanted: 1, or 2 for the reversal
    double fraction = 0; // 0..1 of the whole session
    std::string instruction; // what to do next
    std::string message; // what just happened
};

class LevelSession {
public:
    explicit LevelSession(LevelSessionOptions options);

    LevelProgress start() const;
    // Feeds one sample; appends any progress worth telling. True when every placement is captured.
    bool feed(const driver::Sample& sample, std::vector<LevelProgress>& out);
    // The reference refused the second placement (not a half turn on the same spot): it is discarded and
    // asked for again, with `why`.
    void retake_second(const std::string& why, std::vector<LevelProgress>& out);
    // The sensor stopped (or its samples did): a capture in progress is discarded.
    void sensor_lost(const std::string& why, std::vector<LevelProgress>& out);
    // The simulated device is being turned until t_ns: samples until then are ignored, and count as the
    // move between the placements.
    void hold_off_until(int64_t t_ns);

    // The session asks for the half turn now (for the simulator); bumped on every new request.
    bool wants_turn() const { return state_ == State::kAwaitingTurn; }
    int request_generation() const { return request_generation_; }

    const std::vector<calib::StillCapture>& captures() const { return captures_; }
    const LevelSessionOptions& options() const { return options_; }
    bool complete() const { return state_ == State::kDone; }

    static constexpr int64_t kMinOutageNs = 500'000'000;

private:
    enum class State { kWaiting, kCapturing, kAwaitingTurn, kDone };

    int placements() const;
    std::string instruction() const;
    LevelProgress progress(std::string state, std::string message, double capture_fraction = 0) const;
    void back_to_waiting(const std::string& message, std::vector<LevelProgress>& out);
    calib::StillOptions capture_options() const;

    LevelSessionOptions options_;
    State state_ = State::kWaiting;
    calib::StillWindow window_;
    std::optional<calib::SteadyAccumulator> capture_;
    std::vector<calib::StillCapture> captures_;
    int64_t last_ns_ = -1;
    int64_t typical_period_ns_ = 0;
    int64_t hold_off_until_ns_ = 0;
    bool moved_ = false; // the device moved since the last capture (needed before the second)
    int last_quarter_ = 0;
    int request_generation_ = 0;
};

} // namespace acceld::daemon
