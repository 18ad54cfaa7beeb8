// SPDX-License-Identifier: MIT
// See server.h. Samples are read from the ring once, by position, and formatted once per sample; each
// watcher gets a copy appended to its bounded output buffer or, when that is full, loses the whole
// message (counted and reported in its next SAMPLE). Writes never block; a slow client never delays
// the sampler (which only writes the ring) or the other clients.
#include "daemon/server.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <ctime>
#include <limits>
#include <optional>
#include <unordered_map>
#include <vector>

#include <fcntl.h>
#include <grp.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include "calib/reading.h"
#include "common/unique_fd.h"
#include "daemon/calibration_controller.h"
#include "daemon/health_watch.h"
#include "daemon/listener.h"
#include "daemon/log.h"
#include "protocol/protocol.h"
#include "protocol/replies.h"

namespace acceld::daemon {
namespace {

using json = nlohmann::json;
using protocol::append_sample_open;
using protocol::close_sample;
using protocol::error_line;
using protocol::ErrorCode;
using protocol::parse_request;
using protocol::Reading;
using protocol::Request;
using protocol::RequestError;
using protocol::to_line;
using protocol::version_object;
// How long a fan-out to the watchers runs before the sensor is checked between two of them: a fifth of
// the FIFO's room beyond the watermark at 3200 Hz (16 samples, 5 ms).
constexpr int64_t kFanoutSliceNs = 1'000'000;

int64_t realtime_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<int64_t>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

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

struct Client {
    UniqueFd fd;
    uint64_t id = 0;
    std::string in;
    bool discarding = false; // inside an over-long line: skip to its end
    std::string out;
    size_t out_off = 0;
    bool epollout = false;
    bool dead = false;
    bool watching = false;
    bool raw = false;
    bool native = false; // watching RAW device samples instead of SAMPLE
    double rate_hz = 0;
    int64_t next_due_ns = 0;
    uint64_t dropped_pending = 0;
    uint64_t dropped_total = 0;
    uint64_t sent_samples = 0;
    bool admin = false;
    // The peer shut its writing side (`socat -t`, `nc -N`): no more requests, but it still reads.
    bool read_closed = false;
    int64_t last_request_ns = 0; // when it connected or last sent a line (socket.idle_timeout_s)
    uid_t uid = static_cast<uid_t>(-1);
    pid_t pid = 0;

    size_t pending() const { return out.size() - out_off; }
};

} // namespace

struct Server::Impl final : CalibrationClients {
    const Config& config;
    SensorRuntime& sensor;
    CalibrationStore& store;

    UniqueFd epoll;
    std::unique_ptr<Listener> listener;
    UniqueFd signal_fd;
    UniqueFd status_timer;
    UniqueFd watchdog_timer;
    bool accepting = true; // the listening socket is in the epoll set (it rests when out of descriptors)
    uint64_t watchdog_usec = 0;
    std::optional<gid_t> admin_gid;

    std::unordered_map<int, std::unique_ptr<Client>> clients;
    uint64_t next_client_id = 1;
    int watchers = 0; // SAMPLE watchers
    int native_watchers = 0; // RAW watchers; the sensor's device tap is on while there are any

    uint64_t cursor = 0;
    std::optional<driver::Sample> last_sample;
    double lsb_per_g = 256;
    int64_t start_mono_ns = 0;
    std::string sample_line; // reused buffers: one formatting per sample
    std::string raw_line;
    uint64_t device_cursor = 0; // next position to read in the sensor's device ring
    std::string native_line;

    // Counters of the daemon itself (the sampler's are in its status).
    uint64_t clients_accepted = 0;
    uint64_t clients_idle_closed = 0;
    uint64_t messages_dropped = 0;
    uint64_t samples_missed = 0; // overwritten in the ring before the loop read them
    uint64_t samples_published = 0;
    uint64_t raw_missed = 0; // device samples overwritten in the device ring before the loop read them
    uint64_t raw_published = 0;
    uint64_t bad_requests = 0;
    uint64_t requests = 0;

    CalibrationController calibration; // the session, its fit and the hand-over to the store
    // Watches |g| - 1 in the still periods of normal use under the calibration in force; its buffer
    // is sized here, for twice the output rate, so that feeding it allocates nothing.
    HealthWatch health;
    std::string last_status_line;
    bool stopping = false;
    bool watchdog_owed = false; // the last watchdog tick found the daemon unhealthy

    Impl(const Config& c, SensorRuntime& s, CalibrationStore& st)
        : config(c)
        , sensor(s)
        , store(st)
        , calibration(c, s, st, *this)
        , health(c)
    {
    }

    ~Impl() override = default;

    // ----- socket -----------------------------------------------------------------------------

    Status open_socket()
    {
        auto l = Listener::open(config.socket);
        if (!l)
            return l.error();
        listener = std::move(*l);
        return {};
    }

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
        if (sd_watchdog_enabled(0, &watchdog_usec) > 0 && watchdog_usec > 0) {
            watchdog_timer = make_timer(static_cast<int64_t>(watchdog_usec) * 1000 / 2);
            log::info("watchdog: notifying every " + std::to_string(watchdog_usec / 2000)
                + " ms while samples flow");
        }
        if (!config.socket.admin_group.empty()) {
            if (group* g = ::getgrnam(config.socket.admin_group.c_str()))
                admin_gid = g->gr_gid;
            else
                log::warning("socket.admin_group: no group named \"" + config.socket.admin_group
                    + "\"; only root may calibrate");
        }
        for (int fd : { listener->fd(), signal_fd.get(), status_timer.get(), calibration.fd(), sensor.fd(),
                 watchdog_timer.get() }) {
            if (fd >= 0)
                add_fd(fd, EPOLLIN);
        }
        lsb_per_g = sensor.identity().lsb_per_g;
        start_mono_ns = monotonic_ns();
        cursor = sensor.ring().next_position();
        return {};
    }

    void add_fd(int fd, uint32_t events)
    {
        epoll_event ev {};
        ev.events = events;
        ev.data.fd = fd;
        ::epoll_ctl(epoll.get(), EPOLL_CTL_ADD, fd, &ev);
    }

    // ----- main loop --------------------------------------------------------------------------

    int run()
    {
        if (auto s = setup(); !s) {
            log::error(s.error().message());
            return 1;
        }
        update_status_line(true);
        sd_notify(0, "READY=1");
        epoll_event events[64];
        while (!stopping) {
            // Samples taken during the last fan-out (see publish) go out without waiting.
            const bool backlog = samples_waiting();
            int timeout = backlog ? 0 : sensor.timeout_ms();
            if (!accepting) {
                const int resume_ms
                    = static_cast<int>((listener->resume_at_ns() - monotonic_ns()) / 1'000'000) + 1;
                timeout = timeout < 0 ? std::max(resume_ms, 0) : std::min(timeout, std::max(resume_ms, 0));
            }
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
            if (samples_waiting())
                publish();
            for (int i = 0; i < n; ++i) {
                if (events[i].data.fd != sensor.fd())
                    dispatch(events[i]);
            }
            reap();
            if (!accepting && monotonic_ns() >= listener->resume_at_ns()) {
                add_fd(listener->fd(), EPOLLIN);
                accepting = true;
            }
        }
        sd_notify(0, "STOPPING=1");
        log::info("stopping");
        return 0;
    }

    void dispatch(const epoll_event& ev)
    {
        const int fd = ev.data.fd;
        if (fd == listener->fd())
            accept_clients();
        else if (fd == signal_fd.get())
            on_signal();
        else if (fd == status_timer.get()) {
            drain(fd);
            on_status_tick();
        } else if (fd == watchdog_timer.get()) {
            drain(fd);
            on_watchdog();
        } else if (fd == calibration.fd()) {
            calibration.on_fit_done();
        } else {
            auto it = clients.find(fd);
            if (it == clients.end())
                return;
            Client& c = *it->second;
            if (ev.events & (EPOLLIN | EPOLLHUP | EPOLLERR))
                on_readable(c, (ev.events & (EPOLLHUP | EPOLLERR)) != 0);
            if (!c.dead && (ev.events & EPOLLOUT))
                flush(c);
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
            } else {
                stopping = true;
            }
        }
    }

    // ----- clients ----------------------------------------------------------------------------

    void accept_clients()
    {
        const bool keep
            = listener->accept_round([this](UniqueFd fd) { admit(std::move(fd)); }, monotonic_ns());
        if (!keep && accepting) {
            ::epoll_ctl(epoll.get(), EPOLL_CTL_DEL, listener->fd(), nullptr);
            accepting = false;
        }
    }

    void admit(UniqueFd fd)
    {
        ucred cred {};
        socklen_t len = sizeof cred;
        const bool have_cred = ::getsockopt(fd.get(), SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0;
        const bool admin = have_cred && is_admin(fd.get(), cred);
        // The last admin_reserve slots are for root and the administrators.
        const int limit = admin ? config.socket.max_clients : config.socket.max_clients - admin_reserve();
        if (static_cast<int>(clients.size()) >= limit)
            purge_hung_up();
        if (static_cast<int>(clients.size()) >= limit) {
            listener->refuse(fd.get(),
                "too many clients (" + std::to_string(clients.size()) + " of "
                    + std::to_string(config.socket.max_clients)
                    + (admin ? "" : ", the rest kept for administrators") + "); try again later");
            return;
        }
        auto c = std::make_unique<Client>();
        c->id = next_client_id++;
        if (have_cred) {
            c->uid = cred.uid;
            c->pid = cred.pid;
        }
        c->admin = admin;
        c->last_request_ns = monotonic_ns();
        const int raw_fd = fd.get();
        c->fd = std::move(fd);
        add_fd(raw_fd, EPOLLIN);
        ++clients_accepted;
        Client& ref = *c;
        clients.emplace(raw_fd, std::move(c));
        send_control(ref, to_line(version_object()));
        flush(ref);
    }

    int admin_reserve() const
    {
        if (config.socket.admin_group.empty())
            return 0; // everyone administers
        return std::clamp(config.socket.admin_reserve, 0, std::max(config.socket.max_clients - 1, 0));
    }

    // At the limit, clients that already hung up (their EOF not yet taken from epoll) free their slots.
    void purge_hung_up()
    {
        for (auto& [fd, c] : clients) {
            char byte;
            if (c->dead)
                continue;
            // EOF, or ECONNRESET when it closed with our data unread.
            const ssize_t n = ::recv(fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT);
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))
                close_client(*c);
        }
        reap();
    }

    bool is_admin(int fd, const ucred& cred) const
    {
        if (config.socket.admin_group.empty())
            return true;
        if (cred.uid == 0 || cred.uid == ::geteuid())
            return true;
        if (!admin_gid)
            return false;
        if (cred.gid == *admin_gid)
            return true;
        gid_t groups[256];
        socklen_t len = sizeof groups;
        if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &len) == 0) {
            for (size_t i = 0; i < len / sizeof(gid_t); ++i) {
                if (groups[i] == *admin_gid)
                    return true;
            }
        }
        return false;
    }

    void close_client(Client& c)
    {
        if (c.dead)
            return;
        c.dead = true;
        stop_watch(c);
        ::epoll_ctl(epoll.get(), EPOLL_CTL_DEL, c.fd.get(), nullptr);
        calibration.client_gone(c.id);
    }

    void reap()
    {
        for (auto it = clients.begin(); it != clients.end();) {
            if (it->second->dead)
                it = clients.erase(it);
            else
                ++it;
        }
    }

    Client* client_by_id(uint64_t id)
    {
        for (auto& [fd, c] : clients) {
            if (c->id == id && !c->dead)
                return c.get();
        }
        return nullptr;
    }

    void on_readable(Client& c, bool hung_up)
    {
        char buf[16384];
        for (;;) {
            const ssize_t n = c.read_closed ? 0 : ::read(c.fd.get(), buf, sizeof buf);
            if (n == 0) {
                if (hung_up) { // both directions closed: nobody reads what we would send
                    close_client(c);
                    return;
                }
                // A half-closed client (`socat -t`, `nc -N`) ended its requests, not the replies: it
                // keeps its watch and its calibration until it closes or a write fails.
                end_requests(c);
                return;
            }
            if (n < 0) {
                if (errno == EAGAIN || errno == EWOULDBLOCK)
                    break;
                if (errno == EINTR)
                    continue;
                close_client(c);
                return;
            }
            take_input(c, std::string_view(buf, static_cast<size_t>(n)));
            if (c.dead)
                return;
        }
        flush(c);
    }

    void end_requests(Client& c)
    {
        if (!c.read_closed) {
            c.read_closed = true;
            set_epollout(c, c.epollout); // without EPOLLIN: the end of stream would be reported for ever
        }
        flush(c);
        close_if_done(c);
    }

    // A client that sends no more requests, watches nothing and owns no calibration has had its answers
    // once they are written.
    void close_if_done(Client& c)
    {
        if (c.read_closed && !c.dead && !c.watching && c.pending() == 0 && !calibration.owned_by(c.id))
            close_client(c);
    }

    void take_input(Client& c, std::string_view data)
    {
        while (!data.empty() && !c.dead) {
            const size_t nl = data.find('\n');
            const std::string_view part = data.substr(0, nl);
            if (c.discarding) {
                if (nl != std::string_view::npos)
                    c.discarding = false;
            } else {
                c.in.append(part);
                if (c.in.size() > config.socket.max_line_bytes) {
                    ++bad_requests;
                    send_control(c,
                        error_line(ErrorCode::kLineTooLong,
                            "request longer than " + std::to_string(config.socket.max_line_bytes)
                                + " bytes; ignored"));
                    c.in.clear();
                    c.discarding = nl == std::string_view::npos;
                } else if (nl != std::string_view::npos) {
                    std::string line = std::move(c.in);
                    c.in.clear();
                    c.last_request_ns = monotonic_ns();
                    handle_line(c, line);
                }
            }
            if (nl == std::string_view::npos)
                break;
            data.remove_prefix(nl + 1);
        }
    }

    // Control replies are never dropped; a client that sends requests but never reads the answers is
    // disconnected once its buffer is far over the limit.
    void send_control(Client& c, const std::string& line)
    {
        if (c.pending() > 4 * config.socket.client_queue_bytes) {
            log::notice("client " + std::to_string(c.id) + " does not read its replies; disconnecting it");
            close_client(c);
            return;
        }
        c.out += line;
    }

    void flush(Client& c)
    {
        while (c.pending() > 0) {
            const ssize_t n
                = ::send(c.fd.get(), c.out.data() + c.out_off, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
            if (n > 0) {
                c.out_off += static_cast<size_t>(n);
                continue;
            }
            if (n < 0 && errno == EINTR)
                continue;
            if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
                if (!c.epollout)
                    set_epollout(c, true);
                if (c.out_off > c.out.size() / 2) {
                    c.out.erase(0, c.out_off);
                    c.out_off = 0;
                }
                return;
            }
            close_client(c);
            return;
        }
        c.out.clear();
        c.out_off = 0;
        if (c.epollout)
            set_epollout(c, false);
        close_if_done(c);
    }

    void set_epollout(Client& c, bool on)
    {
        epoll_event ev {};
        ev.events = (c.read_closed ? 0u : static_cast<uint32_t>(EPOLLIN)) | (on ? EPOLLOUT : 0u);
        ev.data.fd = c.fd.get();
        ::epoll_ctl(epoll.get(), EPOLL_CTL_MOD, c.fd.get(), &ev);
        c.epollout = on;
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
        ++requests;
        auto parsed = parse_request(line);
        if (auto* e = std::get_if<RequestError>(&parsed)) {
            ++bad_requests;
            send_control(c, error_line(e->code, e->message));
            return;
        }
        const Request& r = std::get<Request>(parsed);
        switch (r.cmd) {
        case Request::Cmd::kRead:
            return do_read(c);
        case Request::Cmd::kWatch:
            return start_watch(c, r);
        case Request::Cmd::kUnwatch:
            stop_watch(c);
            send_control(c, to_line(protocol::unwatch_object()));
            return;
        case Request::Cmd::kStatus:
            return send_control(c, to_line(status_json()));
        case Request::Cmd::kVersion:
            return send_control(c, to_line(version_object()));
        case Request::Cmd::kCalibration:
            return send_control(c, to_line(store.to_json()));
        case Request::Cmd::kCalibrationReset:
            if (!c.admin)
                return deny(c, "calibration_reset");
            if (calibration.running())
                return send_control(c, error_line(ErrorCode::kBusy, "calibration already running"));
            if (auto s = store.reset(); !s) {
                log::error(s.error().message());
                return send_control(c, error_line(ErrorCode::kFailed, s.error().message()));
            }
            log::notice("calibration reset by client " + std::to_string(c.id));
            update_status_line(true);
            return send_control(c, to_line(store.to_json()));
        case Request::Cmd::kCalibrate:
            if (!c.admin)
                return deny(c, "calibrate");
            return start_calibration(c, r);
        case Request::Cmd::kCalibrateCancel:
            if (!c.admin)
                return deny(c, "calibrate_cancel");
            if (!calibration.cancel(c.id))
                return send_control(c, error_line(ErrorCode::kUnavailable, "no calibration running"));
            return;
        case Request::Cmd::kSimulateFault:
            if (!c.admin)
                return deny(c, "simulate_fault");
            if (auto s = sensor.inject_fault(r.fault, r.count, r.axis, r.offset_g); !s)
                return send_control(c, error_line(ErrorCode::kUnavailable, s.error().message()));
            return send_control(c,
                to_line(protocol::fault_object(r.fault, r.count,
                    r.fault == "drift" ? std::optional<protocol::DriftFault>({ r.axis, r.offset_g })
                                       : std::nullopt)));
        }
    }

    // A client watches one stream, SAMPLE or RAW; a new watch replaces the one it had. RAW runs at the
    // device's native rate, so only socket.max_native_watchers clients may have it at once.
    void start_watch(Client& c, const Request& r)
    {
        if (r.native && !(c.watching && c.native)) {
            const int limit = config.socket.max_native_watchers;
            if (limit == 0)
                return send_control(c,
                    error_line(ErrorCode::kUnavailable,
                        "native watches are disabled here (socket.max_native_watchers = 0)"));
            if (native_watchers >= limit)
                return send_control(c,
                    error_line(ErrorCode::kBusy,
                        "native watch refused: " + std::to_string(native_watchers) + " of "
                            + std::to_string(limit)
                            + " native watchers already streaming (socket.max_native_watchers); try again "
                              "later"));
        }
        stop_watch(c);
        c.watching = true;
        c.native = r.native;
        c.raw = r.raw;
        c.rate_hz = r.rate_hz;
        c.next_due_ns = 0;
        if (!c.native) {
            ++watchers;
            send_control(c, to_line(protocol::watch_object(r.rate_hz, r.raw)));
        } else {
            if (native_watchers++ == 0) {
                // The ring holds whatever a previous tap left: start after it.
                sensor.set_device_tap(true);
                device_cursor = sensor.device_ring().next_position();
            }
            send_control(c,
                to_line(protocol::watch_object(protocol::NativeWatch {
                    sensor.native_hz(), lsb_per_g, config.sensor.range_g, config.sensor.full_resolution })));
        }
        sensor.start_replay();
    }

    void stop_watch(Client& c)
    {
        if (!c.watching)
            return;
        if (!c.native)
            --watchers;
        else if (--native_watchers == 0)
            sensor.set_device_tap(false);
        c.watching = false;
        c.native = false;
    }

    void deny(Client& c, const char* what)
    {
        send_control(c,
            error_line(ErrorCode::kPermission,
                std::string(what) + " needs membership of the group \"" + config.socket.admin_group + "\""));
    }

    void do_read(Client& c)
    {
        if (!last_sample) {
            send_control(
                c, error_line(ErrorCode::kUnavailable, "no sample yet: the sensor is " + sensor.state()));
            return;
        }
        std::string line;
        append_sample_open(
            line, make_reading(*last_sample, true, realtime_ns() - monotonic_ns()), config.sensor.gravity);
        close_sample(line, 0);
        send_control(c, line);
    }

    // ----- samples ----------------------------------------------------------------------------

    Reading make_reading(const driver::Sample& s, bool calibrated, int64_t unix_offset_ns) const
    {
        Reading r;
        r.seq = s.seq;
        r.mono_s = static_cast<double>(s.mono_ns) / 1e9;
        r.unix_s = static_cast<double>(s.mono_ns + unix_offset_ns) / 1e9;
        r.raw = s.counts;
        r.averaged = s.averaged;
        r.flags = s.flags;
        const calib::CoefficientsFile* cal = calibrated ? store.active() : nullptr;
        const calib::CalibratedReading g = calib::read_counts(
            s.counts, cal ? &cal->coefficients : nullptr, lsb_per_g, config.sensor.mount);
        r.g = g.g;
        r.calibrated = g.calibrated;
        if (g.calibrated)
            r.health = calib::verdict_name(health.report().verdict);
        r.pitch_deg = g.tilt.pitch_deg;
        r.roll_deg = g.tilt.roll_deg;
        return r;
    }

    bool samples_waiting() const
    {
        return cursor < sensor.ring().next_position()
            || (native_watchers > 0 && device_cursor < sensor.device_ring().next_position());
    }

    void publish()
    {
        const auto& ring = sensor.ring();
        const uint64_t head = ring.next_position();
        const uint64_t oldest = ring.oldest_position();
        if (cursor < oldest) {
            samples_missed += oldest - cursor;
            cursor = oldest;
        }
        const int64_t unix_offset = realtime_ns() - monotonic_ns();
        bool any = false;
        for (; cursor < head; ++cursor) {
            driver::Sample s;
            if (ring.read(cursor, s) != RingBuffer<driver::Sample>::ReadResult::kOk) {
                ++samples_missed;
                continue;
            }
            handle_sample(s, unix_offset);
            any = true;
        }
        if (native_watchers > 0)
            any = publish_device_samples(unix_offset) || any;
        if (!any)
            return;
        // A fan-out that runs long (many watchers, a high rate, a send that stalls on a busy machine) does
        // not hold the FIFO back: once a slice has passed, an interrupt that came meanwhile is taken between
        // two clients, and its samples go out on the loop's next round.
        int64_t slice_start = monotonic_ns();
        for (auto& [fd, c] : clients) {
            if (!c->dead && c->pending() > 0 && !c->epollout)
                flush(*c);
            if (const int64_t now = monotonic_ns(); now - slice_start > kFanoutSliceNs) {
                slice_start = now;
                if (sensor.due())
                    sensor.service();
            }
        }
    }

    // The device tap's samples, each formatted once, to the native watchers. A sample lost before it
    // was read (the ring lapped the loop) or dropped for a slow client shows as a jump in seq.
    bool publish_device_samples(int64_t unix_offset)
    {
        const auto& ring = sensor.device_ring();
        const uint64_t head = ring.next_position();
        const uint64_t oldest = ring.oldest_position();
        if (device_cursor < oldest) {
            raw_missed += oldest - device_cursor;
            device_cursor = oldest;
        }
        bool any = false;
        for (; device_cursor < head; ++device_cursor) {
            driver::DeviceSample d;
            if (ring.read(device_cursor, d) != RingBuffer<driver::DeviceSample>::ReadResult::kOk) {
                ++raw_missed;
                continue;
            }
            protocol::RawReading r;
            r.seq = d.seq;
            r.mono_s = static_cast<double>(d.mono_ns) / 1e9;
            r.unix_s = static_cast<double>(d.mono_ns + unix_offset) / 1e9;
            r.raw = { d.counts[0], d.counts[1], d.counts[2] };
            r.rate_hz = sensor.native_hz();
            r.lsb_per_g = lsb_per_g;
            r.flags = d.flags;
            native_line.clear();
            protocol::append_raw_open(native_line, r);
            ++raw_published;
            any = true;
            for (auto& [fd, cp] : clients) {
                Client& c = *cp;
                if (c.watching && c.native && !c.dead)
                    queue_stream_line(c, native_line);
            }
        }
        return any;
    }

    void handle_sample(const driver::Sample& s, int64_t unix_offset)
    {
        last_sample = s;
        ++samples_published;
        calibration.on_sample(s);
        if (health.on_sample(s, store.active()))
            update_status_line(false);
        if (watchers == 0)
            return;
        sample_line.clear();
        raw_line.clear();
        const int64_t tolerance = static_cast<int64_t>(0.25e9 / std::max(1, config.sensor.rate_hz));
        for (auto& [fd, cp] : clients) {
            Client& c = *cp;
            if (!c.watching || c.dead || c.native)
                continue;
            if (c.rate_hz > 0) {
                if (s.mono_ns + tolerance < c.next_due_ns)
                    continue;
                const auto period = static_cast<int64_t>(1e9 / c.rate_hz);
                // Never faster than asked, even after a gap in the samples.
                c.next_due_ns = std::max(c.next_due_ns + period, s.mono_ns + period - tolerance);
            }
            std::string& line = c.raw ? raw_line : sample_line;
            if (line.empty())
                append_sample_open(line, make_reading(s, !c.raw, unix_offset), config.sensor.gravity);
            queue_stream_line(c, line);
        }
    }

    // Queues one streamed line (SAMPLE or RAW, still open) for a watcher, or drops it whole when the
    // watcher's queue is full; the count of drops rides on the next line that goes out.
    void queue_stream_line(Client& c, const std::string& line)
    {
        if (c.pending() + line.size() + 32 > config.socket.client_queue_bytes) {
            ++c.dropped_pending;
            ++c.dropped_total;
            ++messages_dropped;
            return;
        }
        c.out += line;
        close_sample(c.out, c.dropped_pending);
        c.dropped_pending = 0;
        ++c.sent_samples;
    }

    // ----- calibration (the controller's; the loop gives it clients and samples) ---------------

    void start_calibration(Client& c, const Request& r)
    {
        // Samples flow, or the sampler is still starting (a calibration asked for right after start).
        const int64_t now = monotonic_ns();
        const bool fresh = last_sample && now - last_sample->mono_ns <= 2 * kNsPerSecond;
        const bool starting = !last_sample && !sensor.absent() && now - start_mono_ns < 10 * kNsPerSecond;
        const auto outcome
            = calibration.start(c.id, r, fresh || starting, last_sample ? last_sample->mono_ns : now);
        if (outcome == CalibrationController::StartOutcome::kBadRequest)
            ++bad_requests;
    }

    void send(uint64_t client, const std::string& line) override
    {
        if (Client* c = client_by_id(client))
            send_control(*c, line);
    }

    void flush(uint64_t client) override
    {
        if (Client* c = client_by_id(client))
            flush(*c);
    }

    void calibration_changed() override { update_status_line(true); }

    // ----- status, sd_notify ------------------------------------------------------------------

    json status_json() const
    {
        protocol::StatusReport r;
        for (const auto& [fd, c] : clients) {
            r.clients_watching += c->watching ? 1 : 0;
            r.clients_native += c->watching && c->native ? 1 : 0;
        }
        r.max_native_watchers = config.socket.max_native_watchers;
        r.raw_published = raw_published;
        r.raw_missed_by_daemon = raw_missed;
        r.uptime_s = static_cast<double>(monotonic_ns() - start_mono_ns) / 1e9;
        r.simulated = sensor.simulated() || sensor.replaying();
        r.rate_hz = config.sensor.rate_hz;
        r.sensor = sensor.status_json();
        r.calibration = store.to_json();
        r.calibration["health"] = protocol::health_object(
            health.report(), static_cast<double>(realtime_ns() - monotonic_ns()) / 1e9);
        r.session = calibration.report();
        r.clients_connected = clients.size();
        r.max_clients = config.socket.max_clients;
        r.clients_accepted = clients_accepted;
        r.clients_refused = listener->refused();
        r.clients_idle_closed = clients_idle_closed;
        r.accept_failures = listener->failures();
        r.admin_group = config.socket.admin_group;
        r.admin_group_exists = admin_gid.has_value();
        r.admin_reserve = admin_reserve();
        r.idle_timeout_s = config.socket.idle_timeout_s;
        r.published = samples_published;
        r.missed_by_daemon = samples_missed;
        r.dropped_messages = messages_dropped;
        r.requests = requests;
        r.bad_requests = bad_requests;
        r.bus = config.sensor.bus;
        r.range_g = config.sensor.range_g;
        r.full_resolution = config.sensor.full_resolution;
        r.mount_matrix = config.sensor.mount_matrix;
        r.gravity = config.sensor.gravity;
        r.socket = config.socket.path;
        r.state_dir = config.state_dir;
        r.client_queue_bytes = config.socket.client_queue_bytes;
        return protocol::status_object(r);
    }

    // Slots held by clients that neither watch nor calibrate and have sent nothing for
    // socket.idle_timeout_s are given back.
    void close_idle_clients()
    {
        const int64_t limit = config.socket.idle_timeout_s > 0
            ? static_cast<int64_t>(config.socket.idle_timeout_s * 1e9)
            : std::numeric_limits<int64_t>::max();
        const int64_t now = monotonic_ns();
        for (auto& [fd, c] : clients) {
            if (c->read_closed)
                close_if_done(*c); // its calibration ended since
            if (c->dead || c->watching || calibration.owned_by(c->id) || now - c->last_request_ns < limit)
                continue;
            ++clients_idle_closed;
            send_control(*c,
                error_line(ErrorCode::kUnavailable,
                    "idle for " + std::to_string(static_cast<int>(config.socket.idle_timeout_s))
                        + " s without a watch; closing (socket.idle_timeout_s)"));
            flush(*c);
            close_client(*c);
        }
        reap();
    }

    bool samples_flowing() const
    {
        if (!last_sample)
            return false;
        const int64_t limit
            = std::max<int64_t>(2 * kNsPerSecond, 5 * kNsPerSecond / std::max(1, config.sensor.rate_hz));
        return monotonic_ns() - last_sample->mono_ns < limit;
    }

    void update_status_line(bool force)
    {
        std::string line = "sensor " + sensor.state();
        if (sensor.data_stuck())
            line += ", data stuck";
        else if (samples_flowing())
            line += " at " + std::to_string(config.sensor.rate_hz) + " Hz";
        line += store.active() ? ", calibrated" : ", uncalibrated";
        if (store.active() && health.report().verdict == calib::HealthVerdict::kDrifted)
            line += " (drifted: run accelctl calibrate)";
        line += ", " + std::to_string(clients.size()) + " client" + (clients.size() == 1 ? "" : "s");
        if (calibration.running())
            line += ", calibration running";
        if (!force && line == last_status_line)
            return;
        last_status_line = line;
        sd_notify(0, ("STATUS=" + line).c_str());
    }

    void on_status_tick()
    {
        // The sensor's DEVID is known once probed: a calibration from another part is withdrawn.
        if (!store.recheck(sensor.identity()))
            log::warning(store.load_report());
        close_idle_clients();
        if (calibration.capturing() && (sensor.absent() || (last_sample && !samples_flowing())))
            calibration.sensor_lost(sensor.absent() ? "the sensor is " + sensor.state() : "no samples");
        update_status_line(false);
        // A notification withheld for a passing fault (a re-init takes milliseconds) is paid here, so
        // that one unlucky tick does not leave the watchdog a whole period short.
        if (watchdog_owed && healthy()) {
            sd_notify(0, "WATCHDOG=1");
            watchdog_owed = false;
        }
    }

    // Only a daemon whose samples flow and carry measurements (or that knows the sensor is absent) is
    // healthy: a sampler in fault (wrong DEVID, a bus that times out), repeated identical samples or
    // samples that stopped for no known reason are faults a restart may cure.
    bool healthy() const
    {
        if (sensor.absent())
            return true;
        return sensor.state() != "fault" && samples_flowing() && !sensor.data_stuck();
    }

    void on_watchdog()
    {
        watchdog_owed = !healthy();
        if (!watchdog_owed)
            sd_notify(0, "WATCHDOG=1");
    }
};

Server::Server(const Config& config, SensorRuntime& sensor, CalibrationStore& store)
    : impl_(std::make_unique<Impl>(config, sensor, store))
{
}

Server::~Server() = default;

Status Server::open_socket()
{
    return impl_->open_socket();
}

int Server::run()
{
    return impl_->run();
}

} // namespace acceld::daemon
