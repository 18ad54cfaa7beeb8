// SPDX-License-Identifier: MIT
// What the hardening tests share: a scratch directory, the real acceld started as a child process on
// the simulated sensor, a line-oriented client of its socket, /proc readings of the daemon, and a
// datagram socket standing in for systemd's NOTIFY_SOCKET. Every wait is bounded.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/types.h>

namespace acceld::hardening {

using json = nlohmann::json;

// A fresh directory (mode 0755 so that the test's second users can reach a socket inside it),
// removed with its contents at destruction.
class TempDir {
public:
    explicit TempDir(const std::string& tag);
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

void write_file(const std::string& path, const std::string& text);
std::string read_file(const std::string& path);
bool file_exists(const std::string& path);
std::vector<std::string> list_dir(const std::string& dir);

int64_t monotonic_ns();

struct DaemonOptions {
    std::string scenario = "level";
    std::string config_toml; // written to DIR/acceld.toml and passed with --config when not empty
    std::vector<std::pair<std::string, std::string>> env; // added to the daemon's environment
    std::string state_dir; // default: DIR/state
    std::string log_level = "info";
    uint64_t max_open_files = 0; // RLIMIT_NOFILE (soft and hard) of the daemon when not 0
};

// acceld --simulate with its socket, state and log in a scratch directory. Stopped (SIGTERM, then
// SIGKILL after a bound) at destruction.
class Daemon {
public:
    Daemon(const TempDir& dir, DaemonOptions options = {});
    ~Daemon();
    Daemon(const Daemon&) = delete;
    Daemon& operator=(const Daemon&) = delete;

    // Forks and execs; false (with the log in `error`) if the socket did not answer within the bound.
    bool start(std::string& error);
    // SIGTERM and wait; returns the exit status (or -1).
    int stop();
    bool running();

    pid_t pid() const { return pid_; }
    const std::string& socket_path() const { return socket_; }
    const std::string& state_dir() const { return state_dir_; }
    std::string log() const;

    // /proc readings of the daemon process.
    long rss_kib() const;
    int open_fds() const;
    double cpu_seconds() const; // exact, summed over its threads (common/process_cpu.h)

private:
    const TempDir& dir_;
    DaemonOptions options_;
    std::string socket_;
    std::string state_dir_;
    std::string log_path_;
    pid_t pid_ = -1;
};

// A daemon on `dir` with `config_toml` (empty: the built-in defaults), started: `error` stays empty when
// it serves, else says why not.
std::unique_ptr<Daemon> start_daemon(const TempDir& dir, const std::string& config_toml, std::string& error);

// A program run as a child (accelctl, say) with its standard output and error in files of `dir`,
// so that a test can act on the daemon while it runs. Killed (SIGKILL) at destruction if still running.
class Program {
public:
    Program(const TempDir& dir, std::vector<std::string> argv);
    ~Program();
    Program(const Program&) = delete;
    Program& operator=(const Program&) = delete;

    bool started() const { return pid_ > 0; }
    // Waits up to timeout_ms for it to exit: its exit status (128 + N for signal N), or nothing.
    std::optional<int> wait(int timeout_ms);
    bool running();
    void signal(int sig);
    std::string out() const;
    std::string err() const;

private:
    std::string out_path_;
    std::string err_path_;
    pid_t pid_ = -1;
    std::optional<int> status_;
};

// One connection to the daemon's socket. Reads are line by line with a timeout.
class Client {
public:
    Client() = default;
    ~Client();
    Client(Client&& other) noexcept;
    Client& operator=(Client&& other) noexcept;
    Client(const Client&) = delete;
    Client& operator=(const Client&) = delete;

    // Connects; errno-style code on failure (0 on success).
    int connect(const std::string& path);
    bool connected() const { return fd_ >= 0; }
    int fd() const { return fd_; }
    void close();
    void shutdown_write();

    bool send_raw(const std::string& bytes);
    bool send(const json& request) { return send_raw(request.dump() + "\n"); }

    // The next line (without its newline), or nothing on timeout or end of stream.
    std::optional<std::string> read_line(int timeout_ms);
    std::optional<json> read_json(int timeout_ms);
    // The next object whose "class" is not SAMPLE (replies interleave with a watch stream).
    std::optional<json> read_reply(int timeout_ms);
    // Sends and waits for the reply; `skip_samples` passes over a watch stream's SAMPLEs (false for
    // "read", whose reply is a SAMPLE).
    std::optional<json> request(const json& req, int timeout_ms = 5000, bool skip_samples = true);
    // Reads whatever is available without blocking; appends complete lines to `lines`.
    // Returns false on end of stream.
    bool drain_lines(std::vector<std::string>& lines);
    bool eof() const { return eof_; }

private:
    bool fill(int timeout_ms);
    int fd_ = -1;
    std::string buf_;
    bool eof_ = false;
};

// A datagram socket bound at `path`, as systemd's NOTIFY_SOCKET: collects sd_notify messages.
class NotifySocket {
public:
    explicit NotifySocket(const std::string& path);
    ~NotifySocket();
    NotifySocket(const NotifySocket&) = delete;
    NotifySocket& operator=(const NotifySocket&) = delete;
    bool valid() const { return fd_ >= 0; }
    const std::string& path() const { return path_; }

    struct Message {
        int64_t mono_ns;
        std::string text;
    };
    // Waits up to timeout_ms for the next datagram.
    std::optional<Message> receive(int timeout_ms);
    // Collects every datagram for `ms` milliseconds.
    std::vector<Message> collect(int ms);

private:
    std::string path_;
    int fd_ = -1;
};

// Counts messages containing `what`.
size_t count_containing(const std::vector<NotifySocket::Message>& messages, const std::string& what);

// Runs `body` in a child process with the given credentials (setgroups, setgid, setuid) and returns
// what it wrote to its pipe, or nothing if it failed or overran timeout_ms.
struct Credentials {
    uid_t uid;
    gid_t gid;
    std::vector<gid_t> groups;
};
std::optional<std::string> run_as(const Credentials& who, int timeout_ms,
    std::string (*body)(const std::string&), const std::string& argument);

} // namespace acceld::hardening
