// SPDX-License-Identifier: MIT
// See client_connection.h.
#include "protocol/client_connection.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace acceld::protocol {

std::string default_socket_path()
{
    const char* env = std::getenv("ACCELD_SOCKET");
    return env != nullptr && *env != '\0' ? env : "/run/acceld/acceld.sock";
}

Result<ClientConnection> ClientConnection::connect(const std::string& path)
{
    sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    if (path.size() >= sizeof addr.sun_path)
        return Error(ENAMETOOLONG, "socket path " + path + " is too long");
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (!fd.valid())
        return Error::from_errno(errno, "socket");
    if (::connect(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        const int e = errno;
        std::string hint;
        if (e == ENOENT || e == ECONNREFUSED)
            hint = " (is acceld running? see `systemctl status acceld`)";
        else if (e == EACCES)
            hint = " (join the socket's group to use it)";
        return Error(e, "connecting to " + path + ": " + std::strerror(e) + hint);
    }
    ClientConnection c(std::move(fd));
    auto banner = c.next(5000);
    if (!banner)
        return banner.error().with_context("waiting for the daemon's VERSION");
    if (banner->value("class", "") == "ERROR") {
        return Error(banner->value("code", "") == "too_many_clients" ? EAGAIN : EPROTO,
            "acceld: " + banner->value("message", std::string("refused the connection")));
    }
    c.version_ = *banner;
    return c;
}

Status ClientConnection::send(const nlohmann::json& request)
{
    std::string line = request.dump() + "\n";
    size_t off = 0;
    while (off < line.size()) {
        const ssize_t n = ::send(fd_.get(), line.data() + off, line.size() - off, MSG_NOSIGNAL);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return Error::from_errno(errno, "sending to acceld");
        }
        off += static_cast<size_t>(n);
    }
    return {};
}

Result<nlohmann::json> ClientConnection::next(int timeout_ms)
{
    for (;;) {
        const size_t nl = buffer_.find('\n');
        if (nl != std::string::npos) {
            last_line_ = buffer_.substr(0, nl);
            buffer_.erase(0, nl + 1);
            try {
                return nlohmann::json::parse(last_line_);
            } catch (const nlohmann::json::exception& e) { // parse_error or out_of_range
                return Error(EPROTO, std::string("acceld sent a line that is not JSON: ") + e.what());
            }
        }
        pollfd p { fd_.get(), POLLIN, 0 };
        const int r = ::poll(&p, 1, timeout_ms);
        if (r < 0)
            return Error::from_errno(errno, "waiting for acceld");
        if (r == 0)
            return Error(ETIMEDOUT, "acceld did not answer in time");
        char buf[65536];
        const ssize_t n = ::read(fd_.get(), buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR)
                return Error(EINTR, "interrupted");
            return Error::from_errno(errno, "reading from acceld");
        }
        if (n == 0)
            return Error(ECONNRESET, "acceld closed the connection");
        buffer_.append(buf, static_cast<size_t>(n));
    }
}

} // namespace acceld::protocol
