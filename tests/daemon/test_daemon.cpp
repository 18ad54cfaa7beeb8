// SPDX-License-Identifier: MIT
// See test_daemon.h.
#include "test_daemon.h"

#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "calib/coefficients_file.h"
#include "sim/physics.h"

extern char** environ;

namespace acceld::test {
namespace {

int64_t now_ms()
{
    return std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

int wait_pid(pid_t pid, int timeout_ms)
{
    const int64_t end = now_ms() + timeout_ms;
    for (;;) {
        int status = 0;
        const pid_t r = ::waitpid(pid, &status, WNOHANG);
        if (r == pid)
            return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        if (r < 0 || now_ms() > end)
            return -1;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

pid_t spawn(
    const std::vector<std::string>& argv, const std::string& stdout_path, const std::string& stderr_path)
{
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    std::vector<char*> args;
    for (const auto& a : argv)
        args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    if (posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ) != 0)
        pid = -1;
    posix_spawn_file_actions_destroy(&actions);
    return pid;
}

} // namespace

TestDaemon::TestDaemon(std::vector<std::string> args, const std::string& config_toml)
{
    char tmpl[] = "/tmp/acceld-test-XXXXXX";
    dir_ = ::mkdtemp(tmpl);
    start(std::move(args), config_toml);
}

TestDaemon::TestDaemon(const std::string& dir, std::vector<std::string> args, const std::string& config_toml)
    : dir_(dir)
    , own_dir_(false)
{
    start(std::move(args), config_toml);
}

void TestDaemon::start(std::vector<std::string> args, const std::string& config_toml)
{
    socket_ = dir_ + "/acceld.sock";
    {
        std::ofstream(dir_ + "/acceld.toml") << config_toml;
    }
    std::vector<std::string> argv = { ACCELD_BINARY, "--config", dir_ + "/acceld.toml", "--socket", socket_,
        "--state-dir", dir_ + "/state", "--log-level", "debug" };
    argv.insert(argv.end(), args.begin(), args.end());
    pid_ = spawn(argv, "/dev/null", dir_ + "/acceld.log");
}

TestDaemon::~TestDaemon()
{
    stop();
    if (own_dir_) {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
}

bool TestDaemon::wait_ready()
{
    const int64_t end = now_ms() + 10000;
    while (now_ms() < end) {
        int status = 0;
        if (pid_ < 0 || ::waitpid(pid_, &status, WNOHANG) == pid_) {
            pid_ = -1;
            return false;
        }
        TestClient c(socket_, false);
        if (c.connected())
            return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
}

int TestDaemon::stop()
{
    if (pid_ <= 0)
        return -1;
    ::kill(pid_, SIGTERM);
    int rc = wait_pid(pid_, 10000);
    if (rc == -1) {
        ::kill(pid_, SIGKILL);
        rc = wait_pid(pid_, 5000);
    }
    pid_ = -1;
    return rc;
}

int TestDaemon::wait_exit(int timeout_ms)
{
    if (pid_ <= 0)
        return -1;
    const int rc = wait_pid(pid_, timeout_ms);
    if (rc != -1)
        pid_ = -1;
    return rc;
}

std::string TestDaemon::log() const
{
    std::ifstream in(dir_ + "/acceld.log");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TestClient::TestClient(const std::string& socket, bool read_banner)
{
    sockaddr_un addr {};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, socket.c_str(), sizeof addr.sun_path - 1);
    UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (::connect(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
        return;
    fd_ = std::move(fd);
    if (read_banner) {
        if (auto v = next(5000))
            version_ = *v;
    }
}

bool TestClient::send_line(const std::string& line)
{
    const std::string data = line + "\n";
    size_t off = 0;
    while (off < data.size()) {
        const ssize_t n = ::send(fd_.get(), data.data() + off, data.size() - off, MSG_NOSIGNAL);
        if (n <= 0)
            return false;
        off += static_cast<size_t>(n);
    }
    return true;
}

std::optional<nlohmann::json> TestClient::next(int timeout_ms)
{
    const int64_t end = now_ms() + timeout_ms;
    for (;;) {
        const size_t nl = buffer_.find('\n');
        if (nl != std::string::npos) {
            std::string line = buffer_.substr(0, nl);
            buffer_.erase(0, nl + 1);
            return nlohmann::json::parse(line, nullptr, false);
        }
        const int64_t left = end - now_ms();
        if (left <= 0)
            return std::nullopt;
        pollfd p { fd_.get(), POLLIN, 0 };
        if (::poll(&p, 1, static_cast<int>(left)) <= 0)
            return std::nullopt;
        char buf[65536];
        const ssize_t n = ::read(fd_.get(), buf, sizeof buf);
        if (n <= 0)
            return std::nullopt;
        buffer_.append(buf, static_cast<size_t>(n));
    }
}

std::optional<nlohmann::json> TestClient::next_of(const std::string& cls, int timeout_ms)
{
    const int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
        auto j = next(static_cast<int>(std::max<int64_t>(1, end - now_ms())));
        if (!j)
            return std::nullopt;
        if (j->is_object() && j->value("class", "") == cls)
            return j;
    }
    return std::nullopt;
}

bool TestClient::closed_by_peer(int timeout_ms)
{
    const int64_t end = now_ms() + timeout_ms;
    while (now_ms() < end) {
        pollfd p { fd_.get(), POLLIN, 0 };
        if (::poll(&p, 1, 50) > 0) {
            char buf[4096];
            const ssize_t n = ::read(fd_.get(), buf, sizeof buf);
            if (n == 0)
                return true;
            if (n < 0)
                return errno == ECONNRESET;
        }
    }
    return false;
}

void write_true_calibration(const std::string& state_dir, uint64_t seed)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(seed);
    calib::CoefficientsFile f;
    f.sensor.bus = "simulated";
    f.created = "2026-01-01T00:00:00Z";
    f.method = "auto";
    f.residual_g = 0.004; // what a fit of the simulated part leaves, mostly its noise
    f.samples = 1000;
    f.poses = 12;
    f.coefficients.K = model.true_K();
    f.coefficients.b = model.true_b();
    std::filesystem::create_directories(state_dir);
    ASSERT_TRUE(calib::save_coefficients(state_dir + "/calibration.json", f).ok());
}

int run_program(const std::vector<std::string>& argv, std::string* out, int timeout_ms, std::string* err)
{
    char out_path[] = "/tmp/acceld-run-XXXXXX";
    char err_path[] = "/tmp/acceld-run-err-XXXXXX";
    ::close(::mkstemp(out_path));
    if (err)
        ::close(::mkstemp(err_path));
    const pid_t pid = spawn(argv, out_path, err ? err_path : "/dev/null");
    int rc = pid > 0 ? wait_pid(pid, timeout_ms) : -1;
    if (rc == -1 && pid > 0) {
        ::kill(pid, SIGKILL);
        wait_pid(pid, 2000);
    }
    auto take = [](const char* path, std::string* into) {
        if (into) {
            std::ifstream in(path);
            std::stringstream ss;
            ss << in.rdbuf();
            *into = ss.str();
        }
        ::unlink(path);
    };
    take(out_path, out);
    if (err)
        take(err_path, err);
    return rc;
}

} // namespace acceld::test
