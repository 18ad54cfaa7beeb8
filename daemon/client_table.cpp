// SPDX-License-Identifier: MIT
// See client_table.h.
#include "daemon/client_table.h"

#include <algorithm>
#include <cerrno>
#include <limits>

#include <grp.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/clock.h"
#include "daemon/log.h"
#include "protocol/protocol.h"

namespace acceld::daemon {

using protocol::error_line;
using protocol::ErrorCode;

ClientTable::ClientTable(const SocketConfig& config, const UniqueFd& epoll, ClientEvents& events)
    : config_(config)
    , epoll_(epoll)
    , events_(events)
{
}

ClientTable::~ClientTable() = default;

Status ClientTable::open_socket()
{
    auto l = Listener::open(config_);
    if (!l)
        return l.error();
    listener_ = std::move(*l);
    return {};
}

void ClientTable::resolve_admin_group()
{
    if (config_.admin_group.empty())
        return;
    if (group* g = ::getgrnam(config_.admin_group.c_str()))
        admin_gid_ = g->gr_gid;
    else
        log::warning(
            "socket.admin_group: no group named \"" + config_.admin_group + "\"; only root may calibrate");
}

// ----- admission ------------------------------------------------------------------------------

void ClientTable::accept_clients(int64_t now_ns)
{
    const bool keep
        = listener_->accept_round([this, now_ns](UniqueFd fd) { admit(std::move(fd), now_ns); }, now_ns);
    if (!keep && accepting_) {
        ::epoll_ctl(epoll_.get(), EPOLL_CTL_DEL, listener_->fd(), nullptr);
        accepting_ = false;
    }
}

int ClientTable::resume_timeout_ms(int64_t now_ns) const
{
    if (accepting_)
        return -1;
    return std::max(static_cast<int>((listener_->resume_at_ns() - now_ns) / 1'000'000) + 1, 0);
}

void ClientTable::resume_if_due(int64_t now_ns)
{
    if (accepting_ || now_ns < listener_->resume_at_ns())
        return;
    epoll_event ev {};
    ev.events = EPOLLIN;
    ev.data.fd = listener_->fd();
    ::epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, listener_->fd(), &ev);
    accepting_ = true;
}

void ClientTable::admit(UniqueFd fd, int64_t now_ns)
{
    ucred cred {};
    socklen_t len = sizeof cred;
    const bool have_cred = ::getsockopt(fd.get(), SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0;
    const bool admin = have_cred && is_admin(fd.get(), cred.uid, cred.gid);
    // The last admin_reserve slots are for root and the administrators.
    const int limit = admin ? config_.max_clients : config_.max_clients - admin_reserve();
    if (static_cast<int>(clients_.size()) >= limit)
        purge_hung_up();
    if (static_cast<int>(clients_.size()) >= limit) {
        listener_->refuse(fd.get(),
            "too many clients (" + std::to_string(clients_.size()) + " of "
                + std::to_string(config_.max_clients) + (admin ? "" : ", the rest kept for administrators")
                + "); try again later");
        return;
    }
    auto c = std::make_unique<Client>();
    c->id = next_id_++;
    if (have_cred) {
        c->uid = cred.uid;
        c->pid = cred.pid;
    }
    c->admin = admin;
    c->last_request_ns = now_ns;
    const int raw_fd = fd.get();
    c->fd = std::move(fd);
    epoll_event ev {};
    ev.events = EPOLLIN;
    ev.data.fd = raw_fd;
    ::epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, raw_fd, &ev);
    ++accepted_;
    Client& ref = *c;
    clients_.emplace(raw_fd, std::move(c));
    send_control(ref, protocol::to_line(protocol::version_object()));
    flush(ref);
}

int ClientTable::admin_reserve() const
{
    if (config_.admin_group.empty())
        return 0; // everyone administers
    return std::clamp(config_.admin_reserve, 0, std::max(config_.max_clients - 1, 0));
}

// At the limit, clients that already hung up (their EOF not yet taken from epoll) free their slots.
void ClientTable::purge_hung_up()
{
    for (auto& [fd, c] : clients_) {
        char byte;
        if (c->dead)
            continue;
        // EOF, or ECONNRESET when it closed with our data unread.
        const ssize_t n = ::recv(fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT);
        if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))
            close(*c);
    }
    reap();
}

bool ClientTable::is_admin(int fd, uid_t uid, gid_t gid) const
{
    if (config_.admin_group.empty())
        return true;
    if (uid == 0 || uid == ::geteuid())
        return true;
    if (!admin_gid_)
        return false;
    if (gid == *admin_gid_)
        return true;
    gid_t groups[256];
    socklen_t len = sizeof groups;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &len) == 0) {
        for (size_t i = 0; i < len / sizeof(gid_t); ++i) {
            if (groups[i] == *admin_gid_)
                return true;
        }
    }
    return false;
}

void ClientTable::close(Client& c)
{
    if (c.dead)
        return;
    c.dead = true;
    ::epoll_ctl(epoll_.get(), EPOLL_CTL_DEL, c.fd.get(), nullptr);
    events_.on_closing(c);
}

void ClientTable::reap()
{
    for (auto it = clients_.begin(); it != clients_.end();) {
        if (it->second->dead)
            it = clients_.erase(it);
        else
            ++it;
    }
}

Client* ClientTable::by_id(uint64_t id)
{
    for (auto& [fd, c] : clients_) {
        if (c->id == id && !c->dead)
            return c.get();
    }
    return nullptr;
}

// Slots held by clients that neither watch nor calibrate and have sent nothing for
// socket.idle_timeout_s are given back.
void ClientTable::close_idle(int64_t now_ns)
{
    const int64_t limit = config_.idle_timeout_s > 0 ? static_cast<int64_t>(config_.idle_timeout_s * 1e9)
                                                     : std::numeric_limits<int64_t>::max();
    for (auto& [fd, c] : clients_) {
        if (c->read_closed)
            close_if_done(*c); // its calibration ended since
        if (c->dead || events_.keeps_open(*c) || now_ns - c->last_request_ns < limit)
            continue;
        ++idle_closed_;
        send_control(*c,
            error_line(ErrorCode::kUnavailable,
                "idle for " + std::to_string(static_cast<int>(config_.idle_timeout_s))
                    + " s without a watch; closing (socket.idle_timeout_s)"));
        flush(*c);
        close(*c);
    }
    reap();
}

// ----- reading --------------------------------------------------------------------------------

bool ClientTable::on_event(int fd, uint32_t events)
{
    auto it = clients_.find(fd);
    if (it == clients_.end())
        return false;
    Client& c = *it->second;
    if (events & (EPOLLIN | EPOLLHUP | EPOLLERR))
        on_readable(c, (events & (EPOLLHUP | EPOLLERR)) != 0);
    if (!c.dead && (events & EPOLLOUT))
        flush(c);
    return true;
}

void ClientTable::on_readable(Client& c, bool hung_up)
{
    char buf[16384];
    for (;;) {
        const ssize_t n = c.read_closed ? 0 : ::read(c.fd.get(), buf, sizeof buf);
        if (n == 0) {
            if (hung_up) { // both directions closed: nobody reads what we would send
                close(c);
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
            close(c);
            return;
        }
        take_input(c, std::string_view(buf, static_cast<size_t>(n)));
        if (c.dead)
            return;
    }
    flush(c);
}

void ClientTable::end_requests(Client& c)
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
void ClientTable::close_if_done(Client& c)
{
    if (c.read_closed && !c.dead && c.pending() == 0 && !events_.keeps_open(c))
        close(c);
}

void ClientTable::take_input(Client& c, std::string_view data)
{
    while (!data.empty() && !c.dead) {
        const size_t nl = data.find('\n');
        const std::string_view part = data.substr(0, nl);
        if (c.discarding) {
            if (nl != std::string_view::npos)
                c.discarding = false;
        } else {
            c.in.append(part);
            if (c.in.size() > config_.max_line_bytes) {
                ++lines_too_long_;
                send_control(c,
                    error_line(ErrorCode::kLineTooLong,
                        "request longer than " + std::to_string(config_.max_line_bytes) + " bytes; ignored"));
                c.in.clear();
                c.discarding = nl == std::string_view::npos;
            } else if (nl != std::string_view::npos) {
                std::string line = std::move(c.in);
                c.in.clear();
                c.last_request_ns = MonotonicClock().now_ns();
                events_.on_request(c, line);
            }
        }
        if (nl == std::string_view::npos)
            break;
        data.remove_prefix(nl + 1);
    }
}

// ----- writing --------------------------------------------------------------------------------

// Control replies are never dropped; a client that sends requests but never reads the answers is
// disconnected once its buffer is far over the limit.
void ClientTable::send_control(Client& c, const std::string& line)
{
    if (c.pending() > 4 * config_.client_queue_bytes) {
        log::notice("client " + std::to_string(c.id) + " does not read its replies; disconnecting it");
        close(c);
        return;
    }
    c.out += line;
}

void ClientTable::flush(Client& c)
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
        close(c);
        return;
    }
    c.out.clear();
    c.out_off = 0;
    if (c.epollout)
        set_epollout(c, false);
    close_if_done(c);
}

void ClientTable::set_epollout(Client& c, bool on)
{
    epoll_event ev {};
    ev.events = (c.read_closed ? 0u : static_cast<uint32_t>(EPOLLIN)) | (on ? EPOLLOUT : 0u);
    ev.data.fd = c.fd.get();
    ::epoll_ctl(epoll_.get(), EPOLL_CTL_MOD, c.fd.get(), &ev);
    c.epollout = on;
}

} // namespace acceld::daemon
