// SPDX-License-Identifier: MIT
// See mqtt_fixture.h.
#include "tests/mqtt/mqtt_fixture.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <ctime>
#include <mutex>

#include <arpa/inet.h>
#include <fcntl.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace acceld::mqtt::test {
namespace {

int run(const std::vector<std::string>& argv, const std::string& log)
{
    Process p;
    if (!p.start(argv, log))
        return -1;
    auto rc = p.wait_exit(60000);
    return rc ? *rc : -1;
}

bool port_accepts(int port)
{
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a {};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
}

} // namespace

double unix_now()
{
    timespec ts {};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double mono_now()
{
    return static_cast<double>(hardening::monotonic_ns()) * 1e-9;
}

int free_port()
{
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a {};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
}

// ----- Process ------------------------------------------------------------------------------------

Process::~Process()
{
    stop();
}

bool Process::start(const std::vector<std::string>& argv, const std::string& log_path)
{
    log_path_ = log_path;
    const pid_t pid = ::fork();
    if (pid < 0)
        return false;
    if (pid == 0) {
        const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
        if (log_fd >= 0) {
            ::dup2(log_fd, STDOUT_FILENO);
            ::dup2(log_fd, STDERR_FILENO);
        }
        const int null_fd = ::open("/dev/null", O_RDONLY);
        if (null_fd >= 0)
            ::dup2(null_fd, STDIN_FILENO);
        for (int fd = 3; fd < 1024; ++fd)
            ::close(fd);
        ::unsetenv("NOTIFY_SOCKET");
        sigset_t none;
        sigemptyset(&none);
        sigprocmask(SIG_SETMASK, &none, nullptr);
        std::vector<char*> args;
        for (const auto& a : argv)
            args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        ::execv(args[0], args.data());
        ::_exit(127);
    }
    pid_ = pid;
    return true;
}

void Process::signal(int sig)
{
    if (pid_ > 0)
        ::kill(pid_, sig);
}

std::optional<int> Process::wait_exit(int timeout_ms)
{
    if (pid_ <= 0)
        return std::nullopt;
    const double end = mono_now() + timeout_ms / 1000.0;
    for (;;) {
        int status = 0;
        const pid_t r = ::waitpid(pid_, &status, WNOHANG);
        if (r == pid_) {
            pid_ = -1;
            return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        }
        if (r < 0 || mono_now() > end)
            return std::nullopt;
        ::usleep(5000);
    }
}

void Process::stop()
{
    if (pid_ <= 0)
        return;
    signal(SIGTERM);
    if (!wait_exit(5000)) {
        signal(SIGKILL);
        wait_exit(5000);
    }
}

bool Process::running()
{
    if (pid_ <= 0)
        return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
    }
    return true;
}

// ----- TLS material -------------------------------------------------------------------------------

bool make_tls_material(const std::string& dir, TlsMaterial& t, std::string& error)
{
    const std::string log = dir + "/openssl.log";
    const std::string o = OPENSSL_PATH;
    auto ca = [&](const std::string& name, const std::string& cn) {
        return run({ o, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", "/CN=" + cn,
                       "-keyout", dir + "/" + name + ".key", "-out", dir + "/" + name + ".crt" },
                   log)
            == 0;
    };
    auto leaf = [&](const std::string& name, const std::string& cn, const std::string& ext) {
        hardening::write_file(dir + "/" + name + ".ext", ext);
        return run({ o, "req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=" + cn, "-keyout",
                       dir + "/" + name + ".key", "-out", dir + "/" + name + ".csr" },
                   log)
            == 0
            && run({ o, "x509", "-req", "-in", dir + "/" + name + ".csr", "-CA", dir + "/ca.crt", "-CAkey",
                       dir + "/ca.key", "-CAcreateserial", "-days", "2", "-extfile",
                       dir + "/" + name + ".ext", "-out", dir + "/" + name + ".crt" },
                   log)
            == 0;
    };
    if (!ca("ca", "acceld test CA") || !ca("other-ca", "unrelated CA")
        || !leaf(
            "server", "localhost", "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth\n")
        || !leaf("client", "board", "extendedKeyUsage=clientAuth\n")) {
        error = "openssl failed: " + hardening::read_file(log);
        return false;
    }
    t.ca = dir + "/ca.crt";
    t.server_cert = dir + "/server.crt";
    t.server_key = dir + "/server.key";
    t.client_cert = dir + "/client.crt";
    t.client_key = dir + "/client.key";
    t.other_ca = dir + "/other-ca.crt";
    return true;
}

// ----- Broker -------------------------------------------------------------------------------------

Broker::Broker(const TempDir& dir, BrokerOptions options, const TlsMaterial* tls)
    : dir_(dir)
    , options_(options)
    , tls_(tls)
    , port_(free_port())
{
}

Broker::~Broker()
{
    stop();
}

std::string Broker::url() const
{
    return std::string(options_.tls ? "mqtts" : "mqtt") + "://127.0.0.1:" + std::to_string(port_);
}

std::string Broker::password_file() const
{
    return dir_.file("board.password");
}

bool Broker::start(std::string& error)
{
    // As the test's own user: run as root, mosquitto would switch to the user "mosquitto", who cannot
    // read the test's files.
    const passwd* me = ::getpwuid(::geteuid());
    std::string conf = "per_listener_settings false\npersistence false\nlog_dest stderr\nlog_type all\n"
                       "user "
        + std::string(me != nullptr ? me->pw_name : "root") + "\nlistener " + std::to_string(port_)
        + " 127.0.0.1\n";
    if (options_.password) {
        const std::string users = dir_.file("mosquitto.passwd");
        if (!hardening::file_exists(users)) {
            if (run({ MOSQUITTO_PASSWD_PATH, "-c", "-b", users, "board", "board-secret" },
                    dir_.file("passwd.log"))
                != 0) {
                error = "mosquitto_passwd failed: " + hardening::read_file(dir_.file("passwd.log"));
                return false;
            }
            hardening::write_file(password_file(), "board-secret\n");
            ::chmod(users.c_str(), 0600);
        }
        conf += "allow_anonymous false\npassword_file " + users + "\n";
    } else {
        conf += "allow_anonymous true\n";
    }
    if (options_.tls && tls_ != nullptr) {
        conf += "cafile " + tls_->ca + "\ncertfile " + tls_->server_cert + "\nkeyfile " + tls_->server_key
            + "\n";
        if (options_.require_certificate)
            conf += "require_certificate true\n";
    }
    hardening::write_file(dir_.file("mosquitto.conf"), conf);
    if (!process_.start({ MOSQUITTO_PATH, "-c", dir_.file("mosquitto.conf") }, dir_.file("mosquitto.log"))) {
        error = "cannot start mosquitto";
        return false;
    }
    const double end = mono_now() + 10;
    while (mono_now() < end) {
        if (port_accepts(port_))
            return true;
        if (!process_.running()) {
            error = "mosquitto exited: " + log();
            return false;
        }
        ::usleep(20000);
    }
    error = "mosquitto did not listen on " + std::to_string(port_) + ": " + log();
    return false;
}

void Broker::stop()
{
    process_.stop();
}

// ----- Subscriber ---------------------------------------------------------------------------------

Subscriber::Subscriber(int port, std::vector<std::string> patterns, const SubscriberAuth& auth)
    : patterns_(std::move(patterns))
{
    static std::once_flag once;
    std::call_once(once, [] { mosquitto_lib_init(); });
    mosq_ = mosquitto_new(nullptr, true, this);
    if (!auth.username.empty())
        mosquitto_username_pw_set(mosq_, auth.username.c_str(), auth.password.c_str());
    if (auth.tls != nullptr)
        mosquitto_tls_set(mosq_, auth.tls->ca.c_str(), nullptr, auth.tls->client_cert.c_str(),
            auth.tls->client_key.c_str(), nullptr);
    mosquitto_connect_callback_set(mosq_, on_connect);
    mosquitto_message_callback_set(mosq_, on_message);
    mosquitto_connect_async(mosq_, "127.0.0.1", port, 10);
    mosquitto_loop_start(mosq_);
}

Subscriber::~Subscriber()
{
    mosquitto_disconnect(mosq_);
    mosquitto_loop_stop(mosq_, true);
    mosquitto_destroy(mosq_);
}

void Subscriber::on_connect(struct mosquitto* m, void* self, int rc)
{
    auto* s = static_cast<Subscriber*>(self);
    if (rc != 0)
        return;
    for (const auto& p : s->patterns_)
        mosquitto_subscribe(m, nullptr, p.c_str(), 1);
    std::lock_guard lock(s->mutex_);
    s->connected_ = true;
    s->cv_.notify_all();
}

void Subscriber::on_message(struct mosquitto*, void* self, const struct mosquitto_message* m)
{
    auto* s = static_cast<Subscriber*>(self);
    Message msg { m->topic,
        std::string(static_cast<const char*>(m->payload), static_cast<size_t>(m->payloadlen)), m->retain,
        unix_now() };
    std::lock_guard lock(s->mutex_);
    s->messages_.push_back(std::move(msg));
    s->cv_.notify_all();
}

bool Subscriber::wait_connected(int timeout_ms)
{
    std::unique_lock lock(mutex_);
    const bool ok = cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [this] { return connected_; });
    lock.unlock();
    if (ok)
        ::usleep(200000); // the SUBACKs
    return ok;
}

std::vector<Message> Subscriber::messages() const
{
    std::lock_guard lock(mutex_);
    return messages_;
}

std::vector<Message> Subscriber::on(const std::string& topic) const
{
    std::vector<Message> out;
    std::lock_guard lock(mutex_);
    for (const auto& m : messages_) {
        if (m.topic == topic)
            out.push_back(m);
    }
    return out;
}

std::optional<Message> Subscriber::wait_for(
    const std::string& topic, int timeout_ms, const std::function<bool(const Message&)>& accept) const
{
    std::unique_lock lock(mutex_);
    std::optional<Message> found;
    cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
        for (auto it = messages_.rbegin(); it != messages_.rend(); ++it) {
            if (it->topic == topic && (!accept || accept(*it))) {
                found = *it;
                return true;
            }
        }
        return false;
    });
    return found;
}

void Subscriber::clear()
{
    std::lock_guard lock(mutex_);
    messages_.clear();
}

// ----- Board --------------------------------------------------------------------------------------

namespace {
hardening::DaemonOptions with_config(const std::string& toml)
{
    hardening::DaemonOptions o;
    o.config_toml = toml;
    return o;
}
} // namespace

Board::Board(const std::string& id, const std::string& broker_url, std::vector<std::string> extra_args,
    const std::string& acceld_toml)
    : id_(id)
    , broker_url_(broker_url)
    , extra_(std::move(extra_args))
    , dir_("mqtt-" + id)
    , daemon_(dir_, with_config(acceld_toml))
{
}

std::vector<std::string> Board::bridge_argv() const
{
    std::vector<std::string> argv = { ACCELD_MQTT_PATH, "--config", "/dev/null", "--socket",
        dir_.file("acceld.sock"), "--broker", broker_url_, "--client-id", id_ };
    if (std::find(extra_.begin(), extra_.end(), "--log-level") == extra_.end()) {
        argv.push_back("--log-level");
        argv.push_back("debug");
    }
    argv.insert(argv.end(), extra_.begin(), extra_.end());
    return argv;
}

bool Board::start(std::string& error)
{
    return daemon_.start(error) && start_bridge(error);
}

bool Board::start_bridge(std::string& error)
{
    if (!bridge_.start(bridge_argv(), dir_.file("bridge.log"))) {
        error = "cannot start acceld-mqtt";
        return false;
    }
    return true;
}

// ----- The fleet view, and one-off messages --------------------------------------------------------

std::string run_fleet_captured(const FleetOptions& o, int& rc, std::string* err)
{
    char out_path[] = "/tmp/acceld-fleet-out-XXXXXX";
    char err_path[] = "/tmp/acceld-fleet-err-XXXXXX";
    const int out_fd = ::mkstemp(out_path);
    const int err_fd = ::mkstemp(err_path);
    std::fflush(stdout);
    std::fflush(stderr);
    const int saved_out = ::dup(STDOUT_FILENO);
    const int saved_err = ::dup(STDERR_FILENO);
    ::dup2(out_fd, STDOUT_FILENO);
    if (err != nullptr)
        ::dup2(err_fd, STDERR_FILENO);
    rc = run_fleet(o);
    std::fflush(stdout);
    std::fflush(stderr);
    ::dup2(saved_out, STDOUT_FILENO);
    ::dup2(saved_err, STDERR_FILENO);
    ::close(saved_out);
    ::close(saved_err);
    ::close(out_fd);
    ::close(err_fd);
    std::string out = hardening::read_file(out_path);
    if (err != nullptr)
        *err = hardening::read_file(err_path);
    ::unlink(out_path);
    ::unlink(err_path);
    return out;
}

bool publish(int port, const std::string& topic, const std::string& payload, bool retain)
{
    static std::once_flag once;
    std::call_once(once, [] { mosquitto_lib_init(); });
    struct mosquitto* m = mosquitto_new(nullptr, true, nullptr);
    bool acked = false;
    mosquitto_user_data_set(m, &acked);
    mosquitto_publish_callback_set(
        m, [](struct mosquitto*, void* flag, int) { *static_cast<bool*>(flag) = true; });
    bool ok = mosquitto_connect(m, "127.0.0.1", port, 10) == MOSQ_ERR_SUCCESS
        && mosquitto_publish(
               m, nullptr, topic.c_str(), static_cast<int>(payload.size()), payload.data(), 1, retain)
            == MOSQ_ERR_SUCCESS;
    const double deadline = mono_now() + 5;
    while (ok && !acked && mono_now() < deadline)
        ok = mosquitto_loop(m, 100, 1) == MOSQ_ERR_SUCCESS;
    mosquitto_disconnect(m);
    mosquitto_destroy(m);
    return ok && acked;
}

} // namespace acceld::mqtt::test
