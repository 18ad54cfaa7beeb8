// SPDX-License-Identifier: MIT
// Admission and the client table of acceld's event loop: the listening socket, who is admitted (the
// limit, the slots reserved for administrators, peers that already hung up), each client's buffered
// reading (requests framed by newlines, over-long lines refused) and writing (a bounded queue, never a
// blocking send), idle connections given back. What a request means is the loop's business
// (ClientEvents); the table only frames, queues and closes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include <sys/types.h>

#include "common/status.h"
#include "common/unique_fd.h"
#include "daemon/config.h"
#include "daemon/listener.h"

namespace acceld::daemon {

// One connection. The table frames its input and owns its queue; the fan-out reads and sets the watch
// fields.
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
    bool samples = true; // false: a watch of alarms alone
    bool alarms = false; // ALARM objects too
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

// What the table needs from the event loop.
class ClientEvents {
public:
    virtual ~ClientEvents() = default;
    // One request line from `c`, its newline removed.
    virtual void on_request(Client& c, std::string_view line) = 0;
    // `c` is closing: end what it watches and what it owns.
    virtual void on_closing(Client& c) = 0;
    // `c` has a reason to stay connected once it sends no more requests (a watch, a calibration).
    virtual bool keeps_open(const Client& c) const = 0;
};

class ClientTable {
public:
    // `epoll` is the loop's (valid by the first accept); `events` outlives the table.
    ClientTable(const SocketConfig& config, const UniqueFd& epoll, ClientEvents& events);
    ~ClientTable();
    ClientTable(const ClientTable&) = delete;
    ClientTable& operator=(const ClientTable&) = delete;

    // Takes the socket systemd passed (sd_listen_fds) or binds config.socket.path.
    Status open_socket();
    int listener_fd() const { return listener_->fd(); }
    const Listener& listener() const { return *listener_; }
    // Looks up socket.admin_group (a missing group is logged once: then only root administers).
    void resolve_admin_group();

    // The listening socket is readable: admits up to a round of waiting connections.
    void accept_clients(int64_t now_ns);
    // How long the loop may sleep before a resting listening socket must be taken back (-1: not resting).
    int resume_timeout_ms(int64_t now_ns) const;
    void resume_if_due(int64_t now_ns);

    // An epoll event on a client's descriptor; false when `fd` is no client's.
    bool on_event(int fd, uint32_t events);

    // Queues a control reply (never dropped); a client that never reads its replies is closed.
    void send_control(Client& c, const std::string& line);
    // Sends what is queued without blocking; the rest waits for EPOLLOUT.
    void flush(Client& c);
    // Closes a client that sends no more requests and has nothing left to be given.
    void close_if_done(Client& c);
    void close(Client& c);
    // Erases the closed clients; no Client& may be held across it.
    void reap();
    // Closes clients that watch nothing, own nothing and sent nothing for socket.idle_timeout_s.
    void close_idle(int64_t now_ns);

    Client* by_id(uint64_t id);
    template <typename F> void for_each(F&& f)
    {
        for (auto& [fd, c] : clients_)
            f(*c);
    }
    template <typename F> void for_each(F&& f) const
    {
        for (const auto& [fd, c] : clients_)
            f(static_cast<const Client&>(*c));
    }
    size_t size() const { return clients_.size(); }

    int admin_reserve() const;
    bool admin_group_exists() const { return admin_gid_.has_value(); }
    uint64_t accepted() const { return accepted_; }
    uint64_t idle_closed() const { return idle_closed_; }
    uint64_t lines_too_long() const { return lines_too_long_; }

private:
    void admit(UniqueFd fd, int64_t now_ns);
    void purge_hung_up();
    bool is_admin(int fd, uid_t uid, gid_t gid) const;
    void on_readable(Client& c, bool hung_up);
    void end_requests(Client& c);
    void take_input(Client& c, std::string_view data);
    void set_epollout(Client& c, bool on);

    const SocketConfig& config_;
    const UniqueFd& epoll_;
    ClientEvents& events_;
    std::unique_ptr<Listener> listener_;
    bool accepting_ = true; // the listening socket is in the epoll set (it rests when out of descriptors)
    std::optional<gid_t> admin_gid_;

    std::unordered_map<int, std::unique_ptr<Client>> clients_;
    uint64_t next_id_ = 1;
    uint64_t accepted_ = 0;
    uint64_t idle_closed_ = 0;
    uint64_t lines_too_long_ = 0;
};

} // namespace acceld::daemon
