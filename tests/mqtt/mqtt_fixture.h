// SPDX-License-Identifier: MIT
// What the broker tests share: Debian's mosquitto on 127.0.0.1 at a free port with its own
// configuration, acceld-mqtt as a child process, a subscriber (libmosquitto on its own thread) that
// records every message with its arrival time, and TLS material made with openssl. Every wait is bounded.
#pragma once

#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/types.h>

#include "mqtt/fleet_command.h"
#include "tests/hardening/daemon_harness.h"

struct mosquitto;
struct mosquitto_message;

namespace acceld::mqtt::test {

using hardening::TempDir;
using nlohmann::json;

int free_port();
double unix_now();
double mono_now();

// A child process with stdout and stderr in a log file.
class Process {
public:
    Process() = default;
    ~Process();
    Process(const Process&) = delete;
    Process& operator=(const Process&) = delete;
    bool start(const std::vector<std::string>& argv, const std::string& log_path);
    void signal(int sig);
    // The exit status (WEXITSTATUS, or 128 + signal) within timeout_ms, or nothing.
    std::optional<int> wait_exit(int timeout_ms);
    // SIGTERM, then SIGKILL after a bound.
    void stop();
    bool running();
    pid_t pid() const { return pid_; }
    std::string log() const { return hardening::read_file(log_path_); }

private:
    pid_t pid_ = -1;
    std::string log_path_;
};

struct BrokerOptions {
    bool password = false; // password_file with user "board", password "board-secret"
    bool tls = false; // TLS listener with the certificates of TlsMaterial
    bool require_certificate = false;
};

// Made once per test in `dir`: a CA, a server certificate for 127.0.0.1/localhost, a client certificate,
// and a second, unrelated CA (to test a refusal).
struct TlsMaterial {
    std::string ca, server_cert, server_key, client_cert, client_key, other_ca;
};
bool make_tls_material(const std::string& dir, TlsMaterial& out, std::string& error);

class Broker {
public:
    Broker(const TempDir& dir, BrokerOptions options = {}, const TlsMaterial* tls = nullptr);
    ~Broker();
    bool start(std::string& error); // waits until the port accepts
    void stop();
    int port() const { return port_; }
    pid_t pid() const { return process_.pid(); }
    std::string url() const;
    std::string log() const { return process_.log(); }
    std::string password_file() const; // the bridge's file with the right password

private:
    const TempDir& dir_;
    BrokerOptions options_;
    const TlsMaterial* tls_;
    int port_;
    Process process_;
};

struct Message {
    std::string topic;
    std::string payload;
    bool retained;
    double received; // Unix s
};

struct SubscriberAuth {
    const TlsMaterial* tls = nullptr; // TLS with the client certificate
    std::string username, password;
};

// Subscribes to `patterns` on 127.0.0.1:port and records what arrives.
class Subscriber {
public:
    Subscriber(int port, std::vector<std::string> patterns, const SubscriberAuth& auth = {});
    ~Subscriber();
    Subscriber(const Subscriber&) = delete;
    Subscriber& operator=(const Subscriber&) = delete;
    bool wait_connected(int timeout_ms);
    std::vector<Message> messages() const;
    std::vector<Message> on(const std::string& topic) const;
    // The latest payload on `topic`, waiting up to timeout_ms for one that `accept` takes.
    std::optional<Message> wait_for(const std::string& topic, int timeout_ms,
        const std::function<bool(const Message&)>& accept = nullptr) const;
    void clear();

private:
    static void on_connect(struct mosquitto*, void* self, int rc);
    static void on_message(struct mosquitto*, void* self, const struct mosquitto_message* m);
    struct mosquitto* mosq_ = nullptr;
    std::vector<std::string> patterns_;
    mutable std::mutex mutex_;
    mutable std::condition_variable cv_;
    bool connected_ = false;
    std::vector<Message> messages_;
};

// acceld --simulate (the hardening harness) and acceld-mqtt on it, in one directory.
class Board {
public:
    // `acceld_toml`: acceld's configuration file, when the case needs one.
    Board(const std::string& id, const std::string& broker_url, std::vector<std::string> extra_args,
        const std::string& acceld_toml = "");
    bool start(std::string& error);
    bool start_bridge(std::string& error);
    const std::string& id() const { return id_; }
    std::string prefix() const { return "acceld/" + id_; }
    hardening::Daemon& daemon() { return daemon_; }
    Process& bridge() { return bridge_; }
    const TempDir& dir() const { return dir_; }
    std::vector<std::string> bridge_argv() const;

private:
    std::string id_;
    std::string broker_url_;
    std::vector<std::string> extra_;
    TempDir dir_;
    hardening::Daemon daemon_;
    Process bridge_;
};

// `accelctl fleet`'s view, run in this process with its standard output (and, given `err`, its standard
// error) in a file.
std::string run_fleet_captured(const FleetOptions& o, int& rc, std::string* err = nullptr);

// Publishes one message (QoS 1, retained or not) on the broker at `port` and waits for its PUBACK.
bool publish(int port, const std::string& topic, const std::string& payload, bool retain);

} // namespace acceld::mqtt::test
