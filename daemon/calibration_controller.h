// SPDX-License-Identifier: MIT
// The calibration lifecycle of the daemon: one session at a time, owned by the client that asked for
// it. An explicit state (below) says what runs; each event (a request, a sample, the fit's end, the
// owner leaving) is one switch over it. The controller owns the session (the pose sequencing), the fit
// thread and its wake-up descriptor, and the hand-over of the result to the store; the event loop
// owns the clients and delivers what the controller says through CalibrationClients.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "calib/calibrator.h"
#include "common/unique_fd.h"
#include "daemon/calibration_session.h"
#include "daemon/calibration_store.h"
#include "daemon/config.h"
#include "daemon/sensor_runtime.h"
#include "driver/sample.h"
#include "protocol/protocol.h"
#include "protocol/replies.h"

namespace acceld::daemon {

enum class CalibrationState {
    kIdle, // no session
    kCapturing, // the session takes samples and asks for poses
    kFitting, // the fit runs on its thread; samples are not taken
    kCancelled, // cancelled while fitting: the fit's result is discarded when it arrives
    kApplying, // the fit's result is being saved and applied (within one event)
};
std::string_view calibration_state_name(CalibrationState state);

// What the controller needs from the event loop: the clients, by id (a client that has gone away
// ignores what is sent to it), and a word when the calibration in force changed.
class CalibrationClients {
public:
    virtual ~CalibrationClients() = default;
    virtual void send(uint64_t client, const std::string& line) = 0;
    virtual void flush(uint64_t client) = 0;
    virtual void calibration_changed() = 0;
};

class CalibrationController {
public:
    // fd() is valid once the constructor returns, or open() failed: check with valid().
    CalibrationController(
        const Config& config, SensorRuntime& sensor, CalibrationStore& store, CalibrationClients& clients);
    ~CalibrationController(); // joins a running fit
    CalibrationController(const CalibrationController&) = delete;
    CalibrationController& operator=(const CalibrationController&) = delete;

    bool valid() const { return fit_event_.valid(); }
    // Readable when the fit has finished: then call on_fit_done().
    int fd() const { return fit_event_.get(); }

    CalibrationState state() const { return state_; }
    // A session exists: capturing, fitting, or cancelled while fitting (while its result is applied
    // the session has ended).
    bool running() const
    {
        return state_ == CalibrationState::kCapturing || state_ == CalibrationState::kFitting
            || state_ == CalibrationState::kCancelled;
    }
    // The session takes samples.
    bool capturing() const { return state_ == CalibrationState::kCapturing; }

    enum class StartOutcome { kStarted, kRefused, kBadRequest };
    // `calibrate` from `client`. `samples_ready`: samples flow or the sampler is still starting;
    // `now_ns`: the session's start time (the last sample's, else the clock's).
    StartOutcome start(uint64_t client, const protocol::Request& r, bool samples_ready, int64_t now_ns);
    // `calibrate_cancel` from `client`; false when nothing runs (the caller answers).
    bool cancel(uint64_t client);
    // The owner's connection closed.
    void client_gone(uint64_t client);
    // `client` started the session that runs.
    bool owned_by(uint64_t client) const { return running() && owner_ == client; }
    // The sensor went absent or its samples stopped while capturing: the session discards what the
    // outage spoiled and tells the person, once; it asks again when samples come back.
    void sensor_lost(const std::string& why);

    void on_sample(const driver::Sample& s);
    void on_fit_done();

    protocol::SessionReport report() const;

private:
    std::string progress_line(
        const std::string& state, const std::string& message, int poses_done = -1) const;
    void move_simulated_device();
    void start_fit();
    void apply(const calib::CalibrationResult& fit, size_t poses);
    void discard_session();

    const Config& config_;
    SensorRuntime& sensor_;
    CalibrationStore& store_;
    CalibrationClients& clients_;
    double lsb_per_g_;

    CalibrationState state_ = CalibrationState::kIdle;
    std::unique_ptr<CalibrationSession> session_;
    uint64_t owner_ = 0;
    bool dry_run_ = false;
    std::string method_;
    int generation_moved_ = -1;

    UniqueFd fit_event_;
    std::thread fit_thread_;
    std::mutex fit_mutex_;
    std::optional<Result<calib::CalibrationResult>> fit_result_; // guarded by fit_mutex_
};

} // namespace acceld::daemon
