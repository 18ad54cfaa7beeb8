// SPDX-License-Identifier: MIT
// See level_controller.h.
#include "daemon/level_controller.h"

#include <ctime>

#include "calib/coefficients_file.h"
#include "daemon/log.h"
#include "protocol/replies.h"

namespace acceld::daemon {

LevelController::LevelController(const Config& config, SensorRuntime& sensor,
    const CalibrationStore& calibration, LevelStore& level, CalibrationClients& clients)
    : config_(config)
    , sensor_(sensor)
    , calibration_(calibration)
    , level_(level)
    , clients_(clients)
{
}

void LevelController::send_progress(const LevelProgress& p)
{
    protocol::Progress w;
    w.state = p.state;
    w.pose = p.placement;
    w.poses = p.placements;
    w.fraction = p.fraction;
    w.instruction = p.instruction;
    w.message = p.message;
    clients_.send(owner_, protocol::to_line(protocol::progress_object(w)));
}

void LevelController::start(uint64_t client, const protocol::Request& r, bool samples_ready)
{
    using protocol::ErrorCode;
    if (running()) {
        clients_.send(client, protocol::error_line(ErrorCode::kBusy, "a level session is already running"));
        return;
    }
    if (!samples_ready) {
        clients_.send(client,
            protocol::error_line(
                ErrorCode::kUnavailable, "cannot zero: no samples (the sensor is " + sensor_.state() + ")"));
        return;
    }
    LevelSessionOptions o;
    o.method = calib::parse_zero_method(r.method).value_or(calib::ZeroMethod::kRelative);
    o.capture_s = config_.level.capture_s;
    o.still_window_s = config_.calibration.still_window_s;
    o.still_threshold_g = config_.calibration.still_threshold_g;
    o.lsb_per_g = sensor_.identity().lsb_per_g;
    session_ = std::make_unique<LevelSession>(o);
    owner_ = client;
    generation_moved_ = session_->request_generation();
    log::notice("level session started by client " + std::to_string(client) + " ("
        + std::string(calib::zero_method_name(o.method)) + ")");
    send_progress(session_->start());
}

bool LevelController::cancel(uint64_t client)
{
    if (!running())
        return false;
    if (owner_ != client) {
        clients_.send(owner_,
            protocol::to_line(protocol::progress_object(
                { "cancelled", 0, 0, 0, "", "Level session cancelled by another client.", {}, {}, {} })));
        clients_.flush(owner_);
    }
    clients_.send(client,
        protocol::to_line(protocol::progress_object({ "cancelled", 0, 0, 0, "",
            "Level session cancelled; the zero reference in force is unchanged.", {}, {}, {} })));
    log::notice("level session cancelled by client " + std::to_string(client));
    session_.reset();
    return true;
}

void LevelController::client_gone(uint64_t client)
{
    if (!owned_by(client))
        return;
    log::notice("level session cancelled: its client went away");
    session_.reset();
}

void LevelController::sensor_lost(const std::string& why)
{
    if (!running())
        return;
    std::vector<LevelProgress> updates;
    session_->sensor_lost(why, updates);
    for (const auto& p : updates)
        send_progress(p);
}

// With the simulated sensor, the session turns the device when it asks for the half turn.
void LevelController::move_simulated_device()
{
    if (!session_ || !session_->wants_turn() || session_->request_generation() == generation_moved_)
        return;
    generation_moved_ = session_->request_generation();
    const double move_s = config_.simulation.move_s;
    if (sensor_.turn_simulated(180, move_s))
        session_->hold_off_until(MonotonicClock().now_ns() + static_cast<int64_t>((move_s + 0.05) * 1e9));
}

void LevelController::on_sample(const driver::Sample& s)
{
    if (!running())
        return;
    std::vector<LevelProgress> updates;
    const bool done = session_->feed(s, updates);
    for (const auto& p : updates)
        send_progress(p);
    if (!running()) // the owner was disconnected by a send
        return;
    if (done)
        finish();
    else
        move_simulated_device();
}

void LevelController::finish()
{
    const calib::CoefficientsFile* cal = calibration_.active();
    const calib::SensorIdentity id = sensor_.identity();
    const calib::ZeroMethod method = session_->options().method;
    auto solved = calib::solve_reference(method, session_->captures(), cal ? &cal->coefficients : nullptr,
        id.lsb_per_g, config_.sensor.mount, calib::ReferenceOptions { config_.level.max_surface_tilt_deg });
    if (!solved) {
        const std::string why = solved.error().message();
        if (method == calib::ZeroMethod::kReversal) {
            // The first placement stands; the second is asked for again.
            std::vector<LevelProgress> updates;
            session_->retake_second(why, updates);
            for (const auto& p : updates)
                send_progress(p);
            log::notice("level session: second placement refused: " + why);
            move_simulated_device();
            return;
        }
        log::warning("level session failed: " + why);
        clients_.send(owner_, protocol::error_line(protocol::ErrorCode::kFailed, "zero failed: " + why));
        clients_.flush(owner_);
        session_.reset();
        return;
    }
    LevelRecord record;
    record.method = method;
    record.created = calib::iso8601_utc(static_cast<int64_t>(std::time(nullptr)));
    record.sensor = id;
    record.captures = session_->captures();
    record.made_under = calibration_words(cal);
    const uint64_t owner = owner_;
    session_.reset();
    if (auto s = level_.save_and_apply(record, *solved); !s) {
        log::error(s.error().message());
        clients_.send(owner, protocol::error_line(protocol::ErrorCode::kFailed, s.error().message()));
        clients_.flush(owner);
        return;
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, "zero reference (%s) saved to %s: offset pitch %.3f roll %.3f degrees",
        std::string(calib::zero_method_name(method)).c_str(), level_.path().c_str(), solved->offset.pitch_deg,
        solved->offset.roll_deg);
    log::notice(buf);
    clients_.calibration_changed();
    clients_.send(owner,
        protocol::to_line(protocol::progress_object(
            { "done", static_cast<int>(record.captures.size()), static_cast<int>(record.captures.size()), 1.0,
                "", "Zero reference applied and saved.", {}, {}, {} })));
    clients_.send(owner, protocol::to_line(level_.to_json(true)));
    clients_.flush(owner);
}

protocol::LevelSessionReport LevelController::report() const
{
    protocol::LevelSessionReport r;
    r.running = running();
    if (session_) {
        r.method = std::string(calib::zero_method_name(session_->options().method));
        r.placements_captured = session_->captures().size();
    }
    return r;
}

} // namespace acceld::daemon
