// SPDX-License-Identifier: MIT
// See listener.h.
#include "daemon/listener.h"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include "daemon/log.h"
#include "protocol/protocol.h"

namespace acceld::daemon {
namespace {

UniqueFd open_spare()
{
    return UniqueFd(::open("/dev/null", O_RDONLY | O_CLOEXEC));
}

Status make_parent_dir(const std::string& path)
{
    const size_t slash = path.rfind('/');
    if (slash == std::string::npos || slash == 0)
        return {};
    const std::string dir = path.substr(0, slash);
    struct stat st { };
    if (::stat(dir.c_str(), &st) == 0)
        return S_ISDIR(st.st_mode) ? Status() : Status(Error(ENOTDIR, dir + " is not a directory"));
    if (auto s = make_parent_dir(dir); !s)
        return s;
    if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
        return Error::from_errno(errno, "creating " + dir);
    return {};
}

} // namespace

Listener::Listener(UniqueFd fd, std::string bound_path)
    : fd_(std::move(fd))
    , bound_path_(std::move(bound_path))
    , spare_(open_spare())
{
}

Listener::~Listener()
{
    if (!bound_path_.empty())
        ::unlink(bound_path_.c_str());
}

Result<std::unique_ptr<Listener>> Listener::open(const SocketConfig& config)
{
    const int n = sd_listen_fds(1);
    if (n < 0)
        return Error::from_errno(-n, "sd_listen_fds");
    if (n > 1)
        return Error(EINVAL, "systemd passed " + std::to_string(n) + " sockets; acceld takes one");
    if (n == 1) {
        const int fd = SD_LISTEN_FDS_START;
        if (sd_is_socket_unix(fd, SOCK_STREAM, 1, nullptr, 0) <= 0)
            return Error(EINVAL, "the socket systemd passed is not a listening AF_UNIX stream socket");
        const int flags = ::fcntl(fd, F_GETFL);
        ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
        ::fcntl(fd, F_SETFD, FD_CLOEXEC);
        log::info("serving on the socket passed by systemd");
        return std::unique_ptr<Listener>(new Listener(UniqueFd(fd), ""));
    }
    const std::string& path = config.path;
    if (auto s = make_parent_dir(path); !s)
        return s.error().with_context("socket " + path);
    sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    if (path.size() >= sizeof addr.sun_path)
        return Error(ENAMETOOLONG, "socket path " + path + " is too long");
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (!fd.valid())
        return Error::from_errno(errno, "socket");
    struct stat st { };
    if (::lstat(path.c_str(), &st) == 0) {
        if (!S_ISSOCK(st.st_mode))
            return Error(EEXIST, path + " exists and is not a socket; not removing it");
        // Remove a stale socket only when nothing answers on it.
        UniqueFd probe(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
        if (::connect(probe.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0)
            return Error(EADDRINUSE, "another acceld is already serving on " + path);
        if (::unlink(path.c_str()) != 0)
            return Error::from_errno(errno, "removing the stale socket " + path);
        log::notice("removed a stale socket at " + path);
    }
    if (::bind(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
        return Error::from_errno(errno, "binding " + path);
    std::string bound = path;
    // Failing past here, the socket file this process created goes with it.
    struct Unlink {
        std::string* path;
        ~Unlink()
        {
            if (path != nullptr && !path->empty())
                ::unlink(path->c_str());
        }
    } unlink_on_failure { &bound };
    if (::chmod(path.c_str(), config.mode) != 0)
        return Error::from_errno(errno, "chmod " + path);
    if (!config.group.empty()) {
        group* g = ::getgrnam(config.group.c_str());
        if (g == nullptr)
            return Error(ENOENT, "socket.group: no group named \"" + config.group + "\"");
        if (::chown(path.c_str(), static_cast<uid_t>(-1), g->gr_gid) != 0)
            return Error::from_errno(errno, "chgrp " + config.group + " " + path);
    }
    if (::listen(fd.get(), 128) != 0)
        return Error::from_errno(errno, "listen on " + path);
    log::info("serving on " + path);
    unlink_on_failure.path = nullptr;
    return std::unique_ptr<Listener>(new Listener(std::move(fd), std::move(bound)));
}

bool Listener::accept_round(const std::function<void(UniqueFd)>& admit, int64_t now_ns)
{
    for (int round = 0; round < kAcceptsPerRound; ++round) {
        UniqueFd fd(::accept4(fd_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
        if (!fd.valid()) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNABORTED)
                return true;
            const int e = errno;
            if ((e == EMFILE || e == ENFILE) && refuse_with_spare(now_ns))
                continue;
            failed(e, now_ns);
            return resume_ns_ <= now_ns;
        }
        admit(std::move(fd));
    }
    return true;
}

void Listener::refuse(int fd, const std::string& why)
{
    ++refused_;
    const std::string line = protocol::error_line(protocol::ErrorCode::kTooManyClients, why);
    const ssize_t n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    (void)n;
}

// Out of descriptors: the spare makes room to accept the client waiting, tell it and close it, so that
// it is not left hanging; then the spare is taken back.
bool Listener::refuse_with_spare(int64_t now_ns)
{
    if (!spare_.valid())
        spare_ = open_spare();
    if (!spare_.valid())
        return false;
    spare_.reset();
    UniqueFd fd(::accept4(fd_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    const bool accepted = fd.valid();
    if (accepted)
        refuse(fd.get(), "the daemon is out of file descriptors; try again later");
    fd.reset();
    spare_ = open_spare();
    failed(EMFILE, now_ns);
    return accepted && spare_.valid();
}

// An accept that failed for want of a resource: the socket rests a moment (it would stay readable and
// spin the loop), and the failure is logged once per period with a count.
void Listener::failed(int error, int64_t now_ns)
{
    ++failures_;
    if (error == EMFILE || error == ENFILE || error == ENOBUFS || error == ENOMEM)
        resume_ns_ = now_ns + kAcceptBackoffNs;
    if (logged_ns_ < 0 || now_ns - logged_ns_ >= kAcceptLogPeriodNs) {
        std::string line = Error::from_errno(error, "accept").message();
        if (unlogged_ > 0)
            line += " (and " + std::to_string(unlogged_) + " more since the last report)";
        log::warning(line + "; clients are refused until descriptors are free");
        logged_ns_ = now_ns;
        unlogged_ = 0;
    } else {
        ++unlogged_;
    }
}

} // namespace acceld::daemon
