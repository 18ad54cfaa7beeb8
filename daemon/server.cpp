// SPDX-License-Identifier: MIT
// See server.h. The loop itself and the requests; its rooms do the rest: the client table (admission,
// buffered reading and writing), the fan-out (samples to watchers), the service status (STATUS, sd_notify,
// the watchdog), the calibration controller.
#include "daemon/server.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <optional>

#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include "common/clock.h"
#include "common/unique_fd.h"
#include "daemon/calibration_controller.h"
#include "daemon/client_table.h"
#include "daemon/fanout.h"
#include "daemon/health_watch.h"
#include "daemon/level_controller.h"
#include "daemon/level_store.h"
#include "daemon/log.h"
#include "daemon/service_status.h"
#include "daemon/steady_reads.h"
#include "daemon/tilt_alarms.h"
#include "protocol/protocol.h"
#include "protocol/replies.h"

namespace acceld::daemon {
namespace {

using protocol::error_line;
using protocol::ErrorCode;
using protocol::parse_request;
using protocol::Request;
using protocol::RequestError;
using protocol::to_line;
using protocol::version_object;

int64_t monotonic_ns()
{
    return MonotonicClock().now_ns();
}

UniqueFd make_timer(int64_t period_ns)
{
    UniqueFd fd(::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
    if (!fd.valid())
        return fd;
    itimerspec spec {};
    spec.it_interval.tv_sec = period_ns / kNsPerSecond;
    spec.it_interval.tv_nsec = period_ns % kNsPerSecond;
    spec.it_value = spec.it_interval;
    ::timerfd_settime(fd.get(), 0, &spec, nullptr);
    return fd;
}

void drain(int fd)
{
    uint64_t v = 0;
    while (::read(fd, &v, sizeof v) > 0) { }
}

} // namespace

struct Server::Impl final : CalibrationClients, ClientEvents, SampleObserver {
    const Config& config;
    SensorRuntime& sensor;
    CalibrationStore& store;

    UniqueFd epoll;
    UniqueFd signal_fd;
    UniqueFd status_timer;
    UniqueFd watchdog_timer;
    RequestCounters requests;
    bool stopping = false;

    CalibrationController calibration; // the session, its fit and the hand-over to the store
    // Watches |g| - 1 in the still periods of normal use under the calibration in force.
    HealthWatch health;
    ClientTable clients;
    // The zero reference: its file (state_dir/level.json) and its sessions.
    LevelStore level;
    LevelController leveling;
    Fanout fanout;
    SteadyReads steady; // read with average_s
    TiltAlarms alarms;
    ServiceStatus status;

    Impl(const Config& c, SensorRuntime& s, CalibrationStore& st)
        : config(c)
        , sensor(s)
        , store(st)
        , calibration(c, s, st, *this)
        , health(c)
        , clients(c.socket, epoll, *this)
        , level(c.state_dir, c.sensor.mount, calib::ReferenceOptions { c.level.max_surface_tilt_deg })
        , leveling(c, s, st, level, *this)
        , fanout(c, s, st, level, health, clients, *this)
        , steady(c, fanout, level, *this)
        , alarms(c, st, fanout, clients)
        , status(c, s, st, health, calibration, clients, fanout, alarms, requests)
    {
    }

    ~Impl() override = default;

    // ----- setup ------------------------------------------------------------------------------

    Status setup()
    {
        epoll.reset(::epoll_create1(EPOLL_CLOEXEC));
        if (!epoll.valid())
            return Error::from_errno(errno, "epoll_create1");
        sigset_t mask;
        sigemptyset(&mask);
        sigaddset(&mask, SIGTERM);
        sigaddset(&mask, SIGINT);
        sigaddset(&mask, SIGHUP);
        signal_fd.reset(::signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC));
        if (!signal_fd.valid())
            return Error::from_errno(errno, "signalfd");
        status_timer = make_timer(kNsPerSecond);
        if (!status_timer.valid() || !calibration.valid())
            return Error::from_errno(errno, "timerfd/eventfd");
        if (const int64_t period = status.watchdog_period_ns(); period > 0)
            watchdog_timer = make_timer(period);
        clients.resolve_admin_group();
        for (int fd : { clients.listener_fd(), signal_fd.get(), status_timer.get(), calibration.fd(),
                 sensor.fd(), watchdog_timer.get() }) {
            if (fd >= 0) {
                epoll_event ev {};
                ev.events = EPOLLIN;
                ev.data.fd = fd;
                ::epoll_ctl(epoll.get(), EPOLL_CTL_ADD, fd, &ev);
            }
        }
        status.start(monotonic_ns());
        fanout.start();
        const std::string report = level.load(sensor.identity(), store.active());
        level.reference() ? log::info(report) : log::notice(report);
        return {};
    }

    // ----- main loop --------------------------------------------------------------------------

    int run()
    {
        if (auto s = setup(); !s) {
            log::error(s.error().message());
            return 1;
        }
        status.update_line(true);
        sd_notify(0, "READY=1");
        epoll_event events[64];
        while (!stopping) {
            // Samples taken during the last fan-out (see Fanout::publish) go out without waiting.
            int timeout = fanout.samples_waiting() ? 0 : sensor.timeout_ms();
            if (const int resume_ms = clients.resume_timeout_ms(monotonic_ns()); resume_ms >= 0)
                timeout = timeout < 0 ? resume_ms : std::min(timeout, resume_ms);
            const int n = ::epoll_wait(epoll.get(), events, 64, timeout);
            if (n < 0) {
                if (errno == EINTR)
                    continue;
                log::error(Error::from_errno(errno, "epoll_wait").message());
                return 1;
            }
            // The sensor first: its sample goes out before any client request is handled. Every other
            // timer is a descriptor, so a wait that timed out ended for the sensor's timed duty.
            const bool sensor_event = std::any_of(
                events, events + n, [&](const epoll_event& e) { return e.data.fd == sensor.fd(); });
            if (sensor_event || n == 0 || sensor.timeout_ms() == 0)
                sensor.service();
            if (fanout.samples_waiting())
                fanout.publish();
            for (int i = 0; i < n; ++i) {
                if (events[i].data.fd != sensor.fd())
                    dispatch(events[i]);
            }
            clients.reap();
            clients.resume_if_due(monotonic_ns());
        }
        sd_notify(0, "STOPPING=1");
        log::info("stopping");
        return 0;
    }

    void dispatch(const epoll_event& ev)
    {
        const int fd = ev.data.fd;
        if (fd == clients.listener_fd())
            clients.accept_clients(monotonic_ns());
        else if (fd == signal_fd.get())
            on_signal();
        else if (fd == status_timer.get()) {
            drain(fd);
            on_status_tick();
        } else if (fd == watchdog_timer.get()) {
            drain(fd);
            status.on_watchdog();
        } else if (fd == calibration.fd()) {
            calibration.on_fit_done();
        } else {
            clients.on_event(fd, ev.events);
        }
    }

    void on_signal()
    {
        signalfd_siginfo si {};
        while (::read(signal_fd.get(), &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
            if (si.ssi_signo == SIGHUP) {
                if (calibration.running()) {
                    log::notice("SIGHUP: calibration running, not reloading the calibration file");
                    continue;
                }
                log::notice("SIGHUP: " + store.load(sensor.identity()));
                if (!leveling.running())
                    log::notice("SIGHUP: " + level.load(sensor.identity(), store.active()));
            } else {
                stopping = true;
            }
        }
    }

    void on_status_tick()
    {
        // The sensor's DEVID is known once probed: a calibration from another part is withdrawn.
        if (!store.recheck(sensor.identity()))
            log::warning(store.load_report());
        follow_reference();
        steady.on_tick(monotonic_ns());
        clients.close_idle(monotonic_ns());
        if (calibration.capturing()
            && (sensor.absent() || (fanout.last_sample() && !status.samples_flowing())))
            calibration.sensor_lost(sensor.absent() ? "the sensor is " + sensor.state() : "no samples");
        if (leveling.running() && (sensor.absent() || (fanout.last_sample() && !status.samples_flowing())))
            leveling.sensor_lost(sensor.absent() ? "the sensor is " + sensor.state() : "no samples");
        status.update_line(false);
        status.pay_owed_watchdog();
    }

    // ----- the rooms' calls back --------------------------------------------------------------

    void on_request(Client& c, std::string_view line) override { handle_line(c, line); }

    void on_closing(Client& c) override
    {
        fanout.stop_watch(c);
        calibration.client_gone(c.id);
        leveling.client_gone(c.id);
        steady.client_gone(c.id);
    }

    bool keeps_open(const Client& c) const override
    {
        return c.watching || calibration.owned_by(c.id) || leveling.owned_by(c.id) || steady.pending(c.id);
    }

    // The zero reference follows the calibration in force: recomputed from its raw captures when the
    // calibration changes (a session, a reset, SIGHUP) or withdrawn when the sensor is not its own.
    void follow_reference(bool recheck_sensor = true)
    {
        auto changed
            = recheck_sensor ? level.follow(sensor.identity(), store.active()) : level.follow(store.active());
        if (changed)
            log::notice(*changed);
    }

    void on_sample(const driver::Sample& s) override
    {
        follow_reference(false);
        calibration.on_sample(s);
        leveling.on_sample(s);
        steady.on_sample(s);
        const bool health_changed = health.on_sample(s, store.active());
        if (alarms.on_sample(s) || health_changed)
            status.update_line(false);
    }

    void send(uint64_t client, const std::string& line) override
    {
        if (Client* c = clients.by_id(client))
            clients.send_control(*c, line);
    }

    void flush(uint64_t client) override
    {
        if (Client* c = clients.by_id(client))
            clients.flush(*c);
    }

    void calibration_changed() override
    {
        follow_reference();
        status.update_line(true);
    }

    // ----- requests ---------------------------------------------------------------------------

    void handle_line(Client& c, std::string_view line)
    {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
            line.remove_suffix(1);
        while (!line.empty() && (line.front() == ' ' || line.front() == '\t'))
            line.remove_prefix(1);
        if (line.empty())
            return;
        ++requests.requests;
        auto parsed = parse_request(line);
        if (auto* e = std::get_if<RequestError>(&parsed)) {
            ++requests.bad_requests;
            clients.send_control(c, error_line(e->code, e->message));
            return;
        }
        const Request& r = std::get<Request>(parsed);
        switch (r.cmd) {
        case Request::Cmd::kRead:
            return r.average_s > 0 ? start_steady_read(c, r.average_s) : do_read(c);
        case Request::Cmd::kWatch: {
            bool started = false;
            clients.send_control(c, fanout.start_watch(c, r, started));
            if (started && c.alarms)
                alarms.send_states(c);
            return;
        }
        case Request::Cmd::kUnwatch:
            fanout.stop_watch(c);
            return clients.send_control(c, to_line(protocol::unwatch_object()));
        case Request::Cmd::kStatus:
            return clients.send_control(
                c, to_line(status.status_json(level.to_json(std::nullopt, leveling.report()))));
        case Request::Cmd::kVersion:
            return clients.send_control(c, to_line(version_object()));
        case Request::Cmd::kCalibration:
            return clients.send_control(c, to_line(store.to_json()));
        case Request::Cmd::kCalibrationReset:
            if (!c.admin)
                return deny(c, "calibration_reset");
            if (calibration.running())
                return clients.send_control(c, error_line(ErrorCode::kBusy, "calibration already running"));
            if (auto s = store.reset(); !s) {
                log::error(s.error().message());
                return clients.send_control(c, error_line(ErrorCode::kFailed, s.error().message()));
            }
            log::notice("calibration reset by client " + std::to_string(c.id));
            follow_reference();
            status.update_line(true);
            return clients.send_control(c,
                to_line(protocol::with_level_report(store.to_json(), level.record() ? level.report() : "")));
        case Request::Cmd::kCalibrate:
            if (!c.admin)
                return deny(c, "calibrate");
            if (leveling.running())
                return clients.send_control(c, error_line(ErrorCode::kBusy, "a level session is running"));
            return start_calibration(c, r);
        case Request::Cmd::kLevel:
            return clients.send_control(c, to_line(level.to_json()));
        case Request::Cmd::kLevelZero:
            if (!c.admin)
                return deny(c, "level_zero");
            if (calibration.running())
                return clients.send_control(c, error_line(ErrorCode::kBusy, "a calibration is running"));
            return leveling.start(c.id, r, samples_ready());
        case Request::Cmd::kLevelCancel:
            if (!c.admin)
                return deny(c, "level_cancel");
            if (!leveling.cancel(c.id))
                return clients.send_control(
                    c, error_line(ErrorCode::kUnavailable, "no level session running"));
            return;
        case Request::Cmd::kLevelClear:
            if (!c.admin)
                return deny(c, "level_clear");
            if (leveling.running())
                return clients.send_control(c, error_line(ErrorCode::kBusy, "a level session is running"));
            if (auto s = level.clear(); !s) {
                log::error(s.error().message());
                return clients.send_control(c, error_line(ErrorCode::kFailed, s.error().message()));
            }
            log::notice("zero reference cleared by client " + std::to_string(c.id));
            status.update_line(true);
            return clients.send_control(c, to_line(level.to_json()));
        case Request::Cmd::kCalibrateCancel:
            if (!c.admin)
                return deny(c, "calibrate_cancel");
            if (!calibration.cancel(c.id))
                return clients.send_control(c, error_line(ErrorCode::kUnavailable, "no calibration running"));
            return;
        case Request::Cmd::kSimulateFault:
            if (!c.admin)
                return deny(c, "simulate_fault");
            if (auto s = sensor.inject_fault(r.fault, r.count, r.axis, r.offset_g); !s)
                return clients.send_control(c, error_line(ErrorCode::kUnavailable, s.error().message()));
            return clients.send_control(c,
                to_line(protocol::fault_object(r.fault, r.count,
                    r.fault == "drift" ? std::optional<protocol::DriftFault>({ r.axis, r.offset_g })
                                       : std::nullopt)));
        }
    }

    void deny(Client& c, const char* what)
    {
        clients.send_control(c,
            error_line(ErrorCode::kPermission,
                std::string(what) + " needs membership of the group \"" + config.socket.admin_group + "\""));
    }

    void do_read(Client& c)
    {
        const auto& last = fanout.last_sample();
        if (!last) {
            clients.send_control(
                c, error_line(ErrorCode::kUnavailable, "no sample yet: the sensor is " + sensor.state()));
            return;
        }
        std::string line;
        protocol::append_sample_open(
            line, fanout.reading(*last, true, unix_offset_ns()), config.sensor.gravity);
        protocol::close_sample(line, 0);
        clients.send_control(c, line);
    }

    // Samples flow, or the sampler is still starting (a session asked for right after start).
    bool samples_ready() const
    {
        const auto& last = fanout.last_sample();
        const int64_t now = monotonic_ns();
        const bool fresh = last && now - last->mono_ns <= 2 * kNsPerSecond;
        const bool starting = !last && !sensor.absent() && now - status.start_ns() < 10 * kNsPerSecond;
        return fresh || starting;
    }

    void start_steady_read(Client& c, double average_s)
    {
        if (!samples_ready())
            return clients.send_control(
                c, error_line(ErrorCode::kUnavailable, "no samples: the sensor is " + sensor.state()));
        if (const std::string refused = steady.start(c.id, average_s, monotonic_ns()); !refused.empty())
            clients.send_control(c, refused);
    }

    void start_calibration(Client& c, const Request& r)
    {
        const auto& last = fanout.last_sample();
        const int64_t now = monotonic_ns();
        const auto outcome = calibration.start(c.id, r, samples_ready(), last ? last->mono_ns : now);
        if (outcome == CalibrationController::StartOutcome::kBadRequest)
            ++requests.bad_requests;
    }
};

Server::Server(const Config& config, SensorRuntime& sensor, CalibrationStore& store)
    : impl_(std::make_unique<Impl>(config, sensor, store))
{
}

Server::~Server() = default;

Status Server::open_socket()
{
    return impl_->clients.open_socket();
}

int Server::run()
{
    return impl_->run();
}

} // namespace acceld::daemon
