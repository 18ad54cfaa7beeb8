// SPDX-License-Identifier: MIT
// See daemon_harness.h.
#include "tests/hardening/daemon_harness.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <dirent.h>
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/process_cpu.h"

#ifndef ACCELD_PATH
#error "ACCELD_PATH must name the acceld executable"
#endif

namespace acceld::hardening {
namespace {

sockaddr_un unix_address(const std::string& path)
{
    sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    return addr;
}

// Waits for the child to exit for up to timeout_ms; its status, or nothing.
std::optional<int> wait_for(pid_t pid, int timeout_ms)
{
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
        int status = 0;
        const pid_t r = ::waitpid(pid, &status, WNOHANG);
        if (r == pid)
            return status;
        if (r < 0)
            return -1;
        if (monotonic_ns() > deadline)
            return std::nullopt;
        ::usleep(5000);
    }
}

} // namespace

int64_t monotonic_ns()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

TempDir::TempDir(const std::string& tag)
{
    std::string pattern = "/tmp/acceld-" + tag + "-XXXXXX";
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data()) != nullptr) {
        path_ = buf.data();
        ::chmod(path_.c_str(), 0755);
    }
}

TempDir::~TempDir()
{
    if (!path_.empty()) {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
}

void write_file(const std::string& path, const std::string& text)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
}

std::string read_file(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

bool file_exists(const std::string& path)
{
    struct stat st { };
    return ::lstat(path.c_str(), &st) == 0;
}

std::vector<std::string> list_dir(const std::string& dir)
{
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::unique_ptr<Daemon> start_daemon(const TempDir& dir, const std::string& config_toml, std::string& error)
{
    DaemonOptions o;
    o.config_toml = config_toml;
    auto d = std::make_unique<Daemon>(dir, o);
    error.clear();
    if (!d->start(error) && error.empty())
        error = "acceld did not start";
    return d;
}

// ----- Program ----------------------------------------------------------------------------------

Program::Program(const TempDir& dir, std::vector<std::string> argv)
{
    static int serial = 0;
    const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(++serial);
    out_path_ = dir.file("program-" + tag + ".out");
    err_path_ = dir.file("program-" + tag + ".err");
    const pid_t pid = ::fork();
    if (pid < 0)
        return;
    if (pid == 0) {
        const int out = ::open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int in = ::open("/dev/null", O_RDONLY);
        if (out < 0 || err < 0 || in < 0)
            ::_exit(126);
        ::dup2(in, STDIN_FILENO);
        ::dup2(out, STDOUT_FILENO);
        ::dup2(err, STDERR_FILENO);
        for (int fd = 3; fd < 1024; ++fd)
            ::close(fd);
        std::vector<char*> args;
        for (auto& a : argv)
            args.push_back(a.data());
        args.push_back(nullptr);
        ::execv(args[0], args.data());
        ::_exit(127);
    }
    pid_ = pid;
}

Program::~Program()
{
    if (running()) {
        ::kill(pid_, SIGKILL);
        wait(5000);
    }
}

std::optional<int> Program::wait(int timeout_ms)
{
    if (!status_ && pid_ > 0) {
        if (auto st = wait_for(pid_, timeout_ms))
            status_ = WIFEXITED(*st) ? WEXITSTATUS(*st) : WIFSIGNALED(*st) ? 128 + WTERMSIG(*st) : -1;
    }
    return status_;
}

bool Program::running()
{
    return pid_ > 0 && !wait(0);
}

void Program::signal(int sig)
{
    if (running())
        ::kill(pid_, sig);
}

std::string Program::out() const
{
    return read_file(out_path_);
}

std::string Program::err() const
{
    return read_file(err_path_);
}

// ----- Daemon -----------------------------------------------------------------------------------

Daemon::Daemon(const TempDir& dir, DaemonOptions options)
    : dir_(dir)
    , options_(std::move(options))
    , socket_(dir.file("acceld.sock"))
    , state_dir_(options_.state_dir.empty() ? dir.file("state") : options_.state_dir)
    , log_path_(dir.file("acceld.log"))
{
}

Daemon::~Daemon()
{
    stop();
}

bool Daemon::start(std::string& error)
{
    ::mkdir(state_dir_.c_str(), 0755);
    // ACCELD_UNDER_TEST runs the suite against another build of the daemon (an installed one, say).
    const char* binary = std::getenv("ACCELD_UNDER_TEST");
    std::vector<std::string> args
        = { binary != nullptr && *binary != '\0' ? binary : ACCELD_PATH, "--simulate=" + options_.scenario,
              "--socket", socket_, "--state-dir", state_dir_, "--log-level", options_.log_level };
    if (!options_.config_toml.empty()) {
        const std::string config = dir_.file("acceld.toml");
        write_file(config, options_.config_toml);
        args.push_back("--config");
        args.push_back(config);
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
        error = std::string("fork: ") + std::strerror(errno);
        return false;
    }
    if (pid == 0) {
        const int log_fd = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (log_fd >= 0) {
            ::dup2(log_fd, STDERR_FILENO);
            ::dup2(log_fd, STDOUT_FILENO);
        }
        const int null_fd = ::open("/dev/null", O_RDONLY);
        if (null_fd >= 0)
            ::dup2(null_fd, STDIN_FILENO);
        // Only the three standard descriptors go to the daemon, so that its fd count is its own.
        for (int fd = 3; fd < 1024; ++fd)
            ::close(fd);
        ::unsetenv("NOTIFY_SOCKET");
        ::unsetenv("WATCHDOG_USEC");
        ::unsetenv("WATCHDOG_PID");
        ::unsetenv("LISTEN_FDS");
        ::unsetenv("LISTEN_PID");
        for (const auto& [k, v] : options_.env)
            ::setenv(k.c_str(), v.c_str(), 1);
        if (options_.max_open_files != 0) {
            const rlimit lim { options_.max_open_files, options_.max_open_files };
            if (::setrlimit(RLIMIT_NOFILE, &lim) != 0)
                ::_exit(126);
        }
        std::vector<char*> argv;
        for (auto& a : args)
            argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    pid_ = pid;
    // The socket answers once the daemon serves: bounded at 10 s.
    const int64_t deadline = monotonic_ns() + 10'000'000'000;
    while (monotonic_ns() < deadline) {
        if (auto st = wait_for(pid_, 0)) {
            pid_ = -1;
            error = "acceld exited (status " + std::to_string(*st) + "): " + log();
            return false;
        }
        Client probe;
        if (probe.connect(socket_) == 0) {
            if (auto v = probe.read_json(2000); v && v->value("class", "") == "VERSION")
                return true;
        }
        ::usleep(20000);
    }
    error = "acceld did not answer on " + socket_ + " within 10 s: " + log();
    return false;
}

int Daemon::stop()
{
    if (pid_ <= 0)
        return -1;
    ::kill(pid_, SIGTERM);
    auto st = wait_for(pid_, 5000);
    if (!st) {
        ::kill(pid_, SIGKILL);
        st = wait_for(pid_, 5000);
    }
    pid_ = -1;
    return st ? *st : -1;
}

bool Daemon::running()
{
    if (pid_ <= 0)
        return false;
    if (wait_for(pid_, 0)) {
        pid_ = -1;
        return false;
    }
    return true;
}

std::string Daemon::log() const
{
    return read_file(log_path_);
}

long Daemon::rss_kib() const
{
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("VmRSS:", 0) == 0)
            return std::strtol(line.c_str() + 6, nullptr, 10);
    }
    return -1;
}

int Daemon::open_fds() const
{
    int n = 0;
    std::error_code ec;
    for (auto it = std::filesystem::directory_iterator("/proc/" + std::to_string(pid_) + "/fd", ec);
         !ec && it != std::filesystem::directory_iterator(); it.increment(ec))
        ++n;
    return ec ? -1 : n;
}

double Daemon::cpu_seconds() const
{
    return process_cpu_seconds(pid_);
}

// ----- Client -----------------------------------------------------------------------------------

Client::~Client()
{
    close();
}

Client::Client(Client&& other) noexcept
    : fd_(std::exchange(other.fd_, -1))
    , buf_(std::move(other.buf_))
    , eof_(other.eof_)
{
}

Client& Client::operator=(Client&& other) noexcept
{
    if (this != &other) {
        close();
        fd_ = std::exchange(other.fd_, -1);
        buf_ = std::move(other.buf_);
        eof_ = other.eof_;
    }
    return *this;
}

int Client::connect(const std::string& path)
{
    close();
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0)
        return errno;
    const sockaddr_un addr = unix_address(path);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
        const int e = errno;
        close();
        return e;
    }
    eof_ = false;
    buf_.clear();
    return 0;
}

void Client::close()
{
    if (fd_ >= 0)
        ::close(fd_);
    fd_ = -1;
}

void Client::shutdown_write()
{
    if (fd_ >= 0)
        ::shutdown(fd_, SHUT_WR);
}

bool Client::send_raw(const std::string& bytes)
{
    size_t off = 0;
    while (off < bytes.size()) {
        pollfd p { fd_, POLLOUT, 0 };
        if (::poll(&p, 1, 5000) <= 0)
            return false;
        const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n < 0 && (errno == EAGAIN || errno == EINTR))
            continue;
        if (n <= 0)
            return false;
        off += static_cast<size_t>(n);
    }
    return true;
}

bool Client::fill(int timeout_ms)
{
    if (fd_ < 0 || eof_)
        return false;
    pollfd p { fd_, POLLIN, 0 };
    if (::poll(&p, 1, timeout_ms) <= 0)
        return false;
    char tmp[65536];
    const ssize_t n = ::recv(fd_, tmp, sizeof tmp, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        eof_ = true;
        return false;
    }
    if (n > 0)
        buf_.append(tmp, static_cast<size_t>(n));
    return true;
}

std::optional<std::string> Client::read_line(int timeout_ms)
{
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
        const size_t nl = buf_.find('\n');
        if (nl != std::string::npos) {
            std::string line = buf_.substr(0, nl);
            buf_.erase(0, nl + 1);
            return line;
        }
        const int64_t left = (deadline - monotonic_ns()) / 1'000'000;
        if (left <= 0 || eof_)
            return std::nullopt;
        fill(static_cast<int>(left));
    }
}

std::optional<json> Client::read_json(int timeout_ms)
{
    auto line = read_line(timeout_ms);
    if (!line)
        return std::nullopt;
    json j = json::parse(*line, nullptr, false);
    if (j.is_discarded())
        return json { { "class", "UNPARSABLE" }, { "line", *line } };
    return j;
}

std::optional<json> Client::read_reply(int timeout_ms)
{
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
        const int64_t left = (deadline - monotonic_ns()) / 1'000'000;
        if (left <= 0)
            return std::nullopt;
        auto j = read_json(static_cast<int>(left));
        if (!j)
            return std::nullopt;
        if (j->value("class", "") != "SAMPLE")
            return j;
    }
}

std::optional<json> Client::request(const json& req, int timeout_ms, bool skip_samples)
{
    if (!send(req))
        return std::nullopt;
    return skip_samples ? read_reply(timeout_ms) : read_json(timeout_ms);
}

bool Client::drain_lines(std::vector<std::string>& lines)
{
    while (fill(0)) { }
    size_t start = 0;
    for (;;) {
        const size_t nl = buf_.find('\n', start);
        if (nl == std::string::npos)
            break;
        lines.emplace_back(buf_, start, nl - start);
        start = nl + 1;
    }
    buf_.erase(0, start);
    return !eof_;
}

// ----- NotifySocket -----------------------------------------------------------------------------

NotifySocket::NotifySocket(const std::string& path)
    : path_(path)
{
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0)
        return;
    ::unlink(path.c_str());
    const sockaddr_un addr = unix_address(path);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
        ::close(fd_);
        fd_ = -1;
    }
}

NotifySocket::~NotifySocket()
{
    if (fd_ >= 0)
        ::close(fd_);
    ::unlink(path_.c_str());
}

std::optional<NotifySocket::Message> NotifySocket::receive(int timeout_ms)
{
    pollfd p { fd_, POLLIN, 0 };
    if (::poll(&p, 1, timeout_ms) <= 0)
        return std::nullopt;
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n < 0)
        return std::nullopt;
    return Message { monotonic_ns(), std::string(buf, static_cast<size_t>(n)) };
}

std::vector<NotifySocket::Message> NotifySocket::collect(int ms)
{
    std::vector<Message> out;
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(ms) * 1'000'000;
    for (;;) {
        const int64_t left = (deadline - monotonic_ns()) / 1'000'000;
        if (left <= 0)
            return out;
        if (auto m = receive(static_cast<int>(left)))
            out.push_back(std::move(*m));
    }
}

size_t count_containing(const std::vector<NotifySocket::Message>& messages, const std::string& what)
{
    size_t n = 0;
    for (const auto& m : messages)
        n += m.text.find(what) != std::string::npos ? 1 : 0;
    return n;
}

// ----- run_as -----------------------------------------------------------------------------------

std::optional<std::string> run_as(const Credentials& who, int timeout_ms,
    std::string (*body)(const std::string&), const std::string& argument)
{
    int pipe_fds[2];
    if (::pipe2(pipe_fds, O_CLOEXEC) != 0)
        return std::nullopt;
    const pid_t pid = ::fork();
    if (pid < 0)
        return std::nullopt;
    if (pid == 0) {
        ::close(pipe_fds[0]);
        std::string out;
        if (::setgroups(who.groups.size(), who.groups.data()) != 0 || ::setgid(who.gid) != 0
            || ::setuid(who.uid) != 0) {
            out = std::string("CREDENTIALS ") + std::strerror(errno);
        } else {
            out = body(argument);
        }
        const ssize_t n = ::write(pipe_fds[1], out.data(), out.size());
        ::_exit(n == static_cast<ssize_t>(out.size()) ? 0 : 1);
    }
    ::close(pipe_fds[1]);
    std::string out;
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(timeout_ms) * 1'000'000;
    bool done = false;
    while (!done) {
        const int64_t left = (deadline - monotonic_ns()) / 1'000'000;
        if (left <= 0)
            break;
        pollfd p { pipe_fds[0], POLLIN, 0 };
        if (::poll(&p, 1, static_cast<int>(left)) <= 0)
            break;
        char buf[4096];
        const ssize_t n = ::read(pipe_fds[0], buf, sizeof buf);
        if (n <= 0)
            done = true;
        else
            out.append(buf, static_cast<size_t>(n));
    }
    ::close(pipe_fds[0]);
    if (!done)
        ::kill(pid, SIGKILL);
    auto st = wait_for(pid, 5000);
    if (!done || !st || !WIFEXITED(*st) || WEXITSTATUS(*st) != 0)
        return std::nullopt;
    return out;
}

} // namespace acceld::hardening
