// SPDX-License-Identifier: MIT
// See calibration_controller.h.
#include "daemon/calibration_controller.h"

#include <cerrno>
#include <ctime>

#include <sys/eventfd.h>
#include <unistd.h>

#include "daemon/log.h"
#include "driver/adxl345.h"

namespace acceld::daemon {
namespace {

int64_t realtime_s()
{
    timespec ts {};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<int64_t>(ts.tv_sec);
}

protocol::Progress to_wire(const SessionProgress& p)
{
    protocol::Progress w { p.state, p.pose, p.poses, p.fraction, p.instruction, p.message, {}, {}, {} };
    if (!p.standard_errors.empty()) {
        w.parameter_names = calib::parameter_names(calib::Gauge::kSymmetric);
        w.standard_errors = p.standard_errors;
        w.error_targets = p.error_targets;
    }
    return w;
}

} // namespace

std::string_view calibration_state_name(CalibrationState state)
{
    switch (state) {
    case CalibrationState::kIdle:
        return "idle";
    case CalibrationState::kCapturing:
        return "capturing";
    case CalibrationState::kFitting:
        return "fitting";
    case CalibrationState::kCancelled:
        return "cancelled";
    case CalibrationState::kApplying:
        return "applying";
    }
    return "idle";
}

CalibrationController::CalibrationController(
    const Config& config, SensorRuntime& sensor, CalibrationStore& store, CalibrationClients& clients)
    : config_(config)
    , sensor_(sensor)
    , store_(store)
    , clients_(clients)
    , lsb_per_g_(sensor.identity().lsb_per_g)
    , fit_event_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC))
{
}

CalibrationController::~CalibrationController()
{
    if (fit_thread_.joinable())
        fit_thread_.join();
}

std::string CalibrationController::progress_line(
    const std::string& state, const std::string& message, int poses_done) const
{
    protocol::Progress p;
    p.state = state;
    p.message = message;
    if (poses_done >= 0) {
        p.pose = poses_done;
        p.poses = poses_done;
    } else if (session_) {
        p.pose = static_cast<int>(session_->poses().size());
        p.poses = session_->options().free ? 0 : session_->options().poses;
    }
    p.fraction = state == "done" || state == "fitting" ? 1.0 : 0.0;
    return protocol::to_line(protocol::progress_object(p));
}

CalibrationController::StartOutcome CalibrationController::start(
    uint64_t client, const protocol::Request& r, bool samples_ready, int64_t now_ns)
{
    using protocol::ErrorCode;
    switch (state_) {
    case CalibrationState::kIdle:
        break;
    case CalibrationState::kCapturing:
    case CalibrationState::kFitting:
    case CalibrationState::kCancelled:
    case CalibrationState::kApplying:
        clients_.send(client, protocol::error_line(ErrorCode::kBusy, "calibration already running"));
        return StartOutcome::kRefused;
    }
    const auto& cc = config_.calibration;
    const std::string method = r.method.empty() ? cc.method : r.method;
    const auto parsed = calib::parse_method(method);
    if (!parsed) {
        clients_.send(client,
            protocol::error_line(ErrorCode::kBadRequest,
                "unknown method \"" + r.method + "\" (auto, pso, pso12, six-position)"));
        return StartOutcome::kBadRequest;
    }
    // A guided session captures at most this many poses: fewer than the method fits from would end in a
    // refusal after the person's work (or, before, in a fit `accelctl fit` refuses, applied).
    const int most = r.poses > 0 ? r.poses : cc.poses;
    const size_t fewest = calib::minimum_poses(*parsed);
    if (!r.free && static_cast<size_t>(most) < fewest) {
        clients_.send(client,
            protocol::error_line(ErrorCode::kBadRequest,
                "method " + method + " fits from " + std::to_string(fewest) + " poses at the least; "
                    + (r.poses > 0 ? std::to_string(r.poses) + " asked for"
                                   : "calibration.poses is " + std::to_string(cc.poses))
                    + ": ask for " + std::to_string(fewest) + " or more, or use auto, which fits from "
                    + std::to_string(calib::minimum_poses(calib::Method::kAutomatic))));
        return StartOutcome::kBadRequest;
    }
    if (!samples_ready) {
        clients_.send(client,
            protocol::error_line(ErrorCode::kUnavailable,
                "cannot calibrate: no samples (the sensor is " + sensor_.state() + ")"));
        return StartOutcome::kRefused;
    }
    SessionOptions o;
    // Asked for a number of poses: exactly that many. Else adaptive, the configured number the most.
    o.poses = r.poses > 0 ? r.poses : cc.poses;
    o.adaptive = r.poses <= 0;
    o.free = r.free;
    o.duration_s = r.duration_s > 0 ? r.duration_s : cc.free_duration_s;
    o.capture_s = cc.capture_s;
    o.still_window_s = cc.still_window_s;
    o.still_threshold_g = cc.still_threshold_g;
    o.min_separation_deg = cc.min_separation_deg;
    o.pose_tolerance_deg = cc.pose_tolerance_deg;
    o.lsb_per_g = lsb_per_g_;
    session_ = std::make_unique<CalibrationSession>(o);
    state_ = CalibrationState::kCapturing;
    owner_ = client;
    dry_run_ = r.dry_run;
    method_ = method;
    generation_moved_ = -1;
    log::notice("calibration started by client " + std::to_string(client) + " ("
        + (o.free ? "free" : "guided") + ", method " + method_ + (r.dry_run ? ", dry run" : "") + ")");
    clients_.send(client, protocol::to_line(protocol::progress_object(to_wire(session_->start(now_ns)))));
    move_simulated_device();
    return StartOutcome::kStarted;
}

bool CalibrationController::cancel(uint64_t client)
{
    switch (state_) {
    case CalibrationState::kIdle:
    case CalibrationState::kCancelled:
    case CalibrationState::kApplying:
        return false;
    case CalibrationState::kCapturing:
    case CalibrationState::kFitting:
        break;
    }
    if (owner_ != client) {
        clients_.send(owner_, progress_line("cancelled", "Calibration cancelled by another client."));
        clients_.flush(owner_);
    }
    clients_.send(
        client, progress_line("cancelled", "Calibration cancelled; the calibration in force is unchanged."));
    log::notice("calibration cancelled by client " + std::to_string(client));
    discard_session();
    return true;
}

void CalibrationController::client_gone(uint64_t client)
{
    if (!running() || owner_ != client)
        return;
    log::notice("calibration cancelled: its client went away");
    discard_session();
}

// Capturing: the session is dropped now. Fitting: the fit cannot be stopped, so its result is dropped
// when it arrives.
void CalibrationController::discard_session()
{
    switch (state_) {
    case CalibrationState::kFitting:
    case CalibrationState::kCancelled:
        state_ = CalibrationState::kCancelled;
        return;
    case CalibrationState::kIdle:
    case CalibrationState::kCapturing:
    case CalibrationState::kApplying:
        session_.reset();
        state_ = CalibrationState::kIdle;
        return;
    }
}

// With the simulated sensor, the session turns the device to each pose it asks for.
void CalibrationController::move_simulated_device()
{
    if (!session_ || !sensor_.simulated() || session_->request_generation() == generation_moved_)
        return;
    generation_moved_ = session_->request_generation();
    const auto dir = session_->requested_direction();
    if (!dir)
        return;
    const double move_s = config_.simulation.move_s;
    sensor_.move_to(*dir, move_s);
    session_->hold_off_until(MonotonicClock().now_ns() + static_cast<int64_t>((move_s + 0.05) * 1e9));
}

void CalibrationController::on_sample(const driver::Sample& s)
{
    if (state_ != CalibrationState::kCapturing)
        return;
    std::vector<SessionProgress> updates;
    const bool done = session_->feed(s, updates);
    for (const auto& p : updates)
        clients_.send(owner_, protocol::to_line(protocol::progress_object(to_wire(p))));
    if (state_ != CalibrationState::kCapturing) // the owner was disconnected by a send
        return;
    if (done)
        start_fit();
    else
        move_simulated_device();
}

void CalibrationController::sensor_lost(const std::string& why)
{
    if (state_ != CalibrationState::kCapturing)
        return;
    std::vector<SessionProgress> updates;
    session_->sensor_lost(why, updates);
    for (const auto& p : updates)
        clients_.send(owner_, protocol::to_line(protocol::progress_object(to_wire(p))));
    if (!updates.empty())
        clients_.flush(owner_);
}

void CalibrationController::start_fit()
{
    state_ = CalibrationState::kFitting;
    clients_.send(owner_, progress_line("fitting", "Fitting the calibration (" + method_ + ")."));
    // The worker gets a copy of everything it needs; the loop goes on serving.
    calib::Recording rec = session_recording(session_->poses(), config_.sensor.rate_hz);
    const calib::SensorIdentity id = sensor_.identity();
    const calib::CalibrationOptions opts
        = session_fit_options(*calib::parse_method(method_), config_.calibration.seed,
            config_.calibration.capture_s, lsb_per_g_, id.full_scale_counts, session_->poses().size());
    fit_thread_ = std::thread([this, rec = std::move(rec), opts]() {
        auto result = calib::calibrate(rec, opts);
        {
            std::lock_guard lock(fit_mutex_);
            fit_result_.emplace(std::move(result));
        }
        const uint64_t one = 1;
        const ssize_t n = ::write(fit_event_.get(), &one, sizeof one);
        (void)n;
    });
}

void CalibrationController::on_fit_done()
{
    uint64_t v = 0;
    while (::read(fit_event_.get(), &v, sizeof v) > 0) { }
    if (fit_thread_.joinable())
        fit_thread_.join();
    std::optional<Result<calib::CalibrationResult>> result;
    {
        std::lock_guard lock(fit_mutex_);
        result = std::move(fit_result_);
        fit_result_.reset();
    }
    if (!result)
        return;
    const size_t poses = session_ ? session_->poses().size() : 0;
    const CalibrationState finished = state_;
    session_.reset();
    state_ = CalibrationState::kIdle;
    switch (finished) {
    case CalibrationState::kFitting:
        break;
    case CalibrationState::kCancelled:
    case CalibrationState::kIdle:
    case CalibrationState::kCapturing:
    case CalibrationState::kApplying:
        return;
    }
    if (!result->ok()) {
        const std::string why = "calibration failed: " + result->error().message();
        log::warning(why);
        clients_.send(owner_, progress_line("failed", why));
        clients_.send(owner_, protocol::error_line(protocol::ErrorCode::kFailed, why));
        clients_.flush(owner_);
        return;
    }
    state_ = CalibrationState::kApplying;
    apply(result->value(), poses);
    state_ = CalibrationState::kIdle;
}

void CalibrationController::apply(const calib::CalibrationResult& fit, size_t poses)
{
    const calib::CoefficientsFile file
        = calib::to_coefficients_file(fit, sensor_.identity(), realtime_s(), poses);
    std::string saved;
    if (!dry_run_) {
        if (auto s = store_.save_and_apply(file); !s) {
            log::error(s.error().message());
            clients_.send(owner_, protocol::error_line(protocol::ErrorCode::kFailed, s.error().message()));
            clients_.flush(owner_);
            return;
        }
        saved = store_.path();
        log::notice("calibration applied and saved to " + saved + " (std |g| "
            + std::to_string(fit.mag_std_before) + " -> " + std::to_string(fit.mag_std_after) + " g)");
        clients_.calibration_changed();
    } else {
        log::notice("calibration dry run finished (not applied)");
    }
    clients_.send(owner_,
        progress_line("done", dry_run_ ? "Dry run: computed, not applied." : "Calibration applied and saved.",
            static_cast<int>(poses)));
    protocol::CalibrationReply reply;
    reply.calibrated = store_.active() != nullptr;
    reply.path = saved;
    reply.file = &file;
    reply.dry_run = dry_run_;
    reply.fit = &fit;
    clients_.send(owner_, protocol::to_line(protocol::calibration_object(reply)));
    clients_.flush(owner_);
}

protocol::SessionReport CalibrationController::report() const
{
    protocol::SessionReport r;
    r.running = running();
    if (session_) {
        // Cancelled while fitting still reads "fitting": the fit runs until it ends.
        r.state = state_ == CalibrationState::kCapturing ? "capturing" : "fitting";
        r.poses_captured = session_->poses().size();
        r.poses = session_->options().poses;
        r.free = session_->options().free;
        r.dry_run = dry_run_;
        r.method = method_;
    }
    return r;
}

} // namespace acceld::daemon
