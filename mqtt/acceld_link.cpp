// SPDX-License-Identifier: MIT
// See acceld_link.h.
#include "mqtt/acceld_link.h"

#include <cerrno>
#include <cstring>

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace acceld::mqtt {

Status AcceldLink::connect(const std::string& path)
{
    close();
    sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    if (path.size() >= sizeof addr.sun_path)
        return Error(ENAMETOOLONG, "socket path " + path + " is too long");
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0));
    if (!fd.valid())
        return Error::from_errno(errno, "socket");
    if (::connect(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
        return Error::from_errno(errno, "connecting to acceld at " + path);
    fd_ = std::move(fd);
    return {};
}

void AcceldLink::close()
{
    fd_ = UniqueFd();
    buffer_.clear();
}

Status AcceldLink::send(const nlohmann::json& request)
{
    const std::string line = request.dump() + "\n";
    const ssize_t n = ::send(fd_.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0)
        return Error::from_errno(errno, "sending to acceld");
    if (static_cast<size_t>(n) != line.size())
        return Error(EAGAIN, "sending to acceld: the socket is full");
    return {};
}

Status AcceldLink::read_available(std::vector<nlohmann::json>& out)
{
    for (;;) {
        char buf[65536];
        const ssize_t n = ::read(fd_.get(), buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            if (errno == EAGAIN || errno == EWOULDBLOCK)
                break;
            return Error::from_errno(errno, "reading from acceld");
        }
        if (n == 0)
            return Error(ECONNRESET, "acceld closed the connection");
        buffer_.append(buf, static_cast<size_t>(n));
        if (static_cast<size_t>(n) < sizeof buf)
            break;
    }
    size_t start = 0;
    for (size_t nl; (nl = buffer_.find('\n', start)) != std::string::npos; start = nl + 1) {
        nlohmann::json j = nlohmann::json::parse(buffer_.begin() + static_cast<std::ptrdiff_t>(start),
            buffer_.begin() + static_cast<std::ptrdiff_t>(nl), nullptr, false);
        if (j.is_discarded() || !j.is_object()) {
            buffer_.clear();
            return Error(EPROTO, "acceld sent a line that is not a JSON object");
        }
        out.push_back(std::move(j));
    }
    buffer_.erase(0, start);
    if (buffer_.size() > kMaxLine) {
        buffer_.clear();
        return Error(EPROTO, "acceld sent a line longer than 1 MiB");
    }
    return {};
}

} // namespace acceld::mqtt
