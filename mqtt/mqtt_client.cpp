// SPDX-License-Identifier: MIT
// See mqtt_client.h.
#include "mqtt/mqtt_client.h"

#include <cerrno>
#include <cstring>
#include <mutex>

#include <mosquitto.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

namespace acceld::mqtt {
namespace {

void library_init()
{
    static std::once_flag once;
    std::call_once(once, [] { mosquitto_lib_init(); });
}

} // namespace

Result<std::unique_ptr<MqttClient>> MqttClient::create(
    const std::string& client_id, const BrokerSettings& broker, const Will* will, Callbacks callbacks)
{
    library_init();
    std::unique_ptr<MqttClient> c(new MqttClient());
    c->broker_ = broker;
    c->callbacks_ = std::move(callbacks);
    c->mosq_ = mosquitto_new(client_id.empty() ? nullptr : client_id.c_str(), true, c.get());
    if (c->mosq_ == nullptr)
        return Error::from_errno(errno, "creating the MQTT client");
    mosquitto_int_option(c->mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
    mosquitto_connect_callback_set(c->mosq_, connect_cb);
    mosquitto_disconnect_callback_set(c->mosq_, disconnect_cb);
    mosquitto_publish_callback_set(c->mosq_, publish_cb);
    mosquitto_message_callback_set(c->mosq_, message_cb);
    mosquitto_log_callback_set(c->mosq_, log_cb);
    if (!broker.username.empty()) {
        std::string password;
        if (!broker.password_file.empty()) {
            auto p = read_password_file(broker.password_file);
            if (!p)
                return p.error();
            password = *p;
        }
        const int rc = mosquitto_username_pw_set(
            c->mosq_, broker.username.c_str(), password.empty() ? nullptr : password.c_str());
        if (rc != MOSQ_ERR_SUCCESS)
            return Error(EINVAL, "setting the MQTT user name: " + describe(rc));
    }
    if (broker.address.tls) {
        const auto& t = broker.tls;
        // Without a CA file, the system's CA store (OpenSSL's default paths).
        const char* ca = t.ca_file.empty() ? nullptr : t.ca_file.c_str();
        const char* capath = t.ca_file.empty() ? "/etc/ssl/certs" : nullptr;
        int rc = mosquitto_tls_set(c->mosq_, ca, capath, t.cert_file.empty() ? nullptr : t.cert_file.c_str(),
            t.key_file.empty() ? nullptr : t.key_file.c_str(), nullptr);
        if (rc != MOSQ_ERR_SUCCESS)
            return Error(EINVAL, "TLS settings (ca_file, cert_file, key_file): " + describe(rc));
        rc = mosquitto_tls_opts_set(c->mosq_, 1 /* SSL_VERIFY_PEER */, nullptr, nullptr);
        if (rc != MOSQ_ERR_SUCCESS)
            return Error(EINVAL, "TLS options: " + describe(rc));
    }
    if (will != nullptr) {
        const int rc = mosquitto_will_set(c->mosq_, will->topic.c_str(),
            static_cast<int>(will->payload.size()), will->payload.data(), will->qos, will->retain);
        if (rc != MOSQ_ERR_SUCCESS)
            return Error(EINVAL, "setting the MQTT will: " + describe(rc));
    }
    return c;
}

MqttClient::~MqttClient()
{
    if (mosq_ != nullptr)
        mosquitto_destroy(mosq_);
}

Status MqttClient::connect()
{
    last_error_.clear();
    int rc;
    if (!started_) {
        rc = mosquitto_connect_async(
            mosq_, broker_.address.host.c_str(), broker_.address.port, broker_.keepalive_s);
        started_ = true; // the host is kept even when this first attempt fails
    } else {
        rc = mosquitto_reconnect_async(mosq_);
    }
    if (rc == MOSQ_ERR_SUCCESS)
        return {};
    const int e = rc == MOSQ_ERR_ERRNO ? errno : EIO;
    // A TLS failure says OpenSSL's reason ("unexpected eof while reading", "certificate verify failed").
    const std::string why = rc == MOSQ_ERR_ERRNO     ? std::strerror(e)
        : rc == MOSQ_ERR_TLS && !last_error_.empty() ? "TLS: " + last_error_
                                                     : describe(rc);
    return Error(e, "connecting to " + broker_.url + ": " + why);
}

void MqttClient::disconnect()
{
    mosquitto_disconnect(mosq_);
}

int MqttClient::fd() const
{
    return mosquitto_socket(mosq_);
}

bool MqttClient::want_write() const
{
    return mosquitto_want_write(mosq_);
}

int MqttClient::loop_read()
{
    if (const int rc = check_socket(MOSQ_ERR_SUCCESS); rc != MOSQ_ERR_SUCCESS)
        return rc;
    return check_socket(mosquitto_loop_read(mosq_, 16));
}

int MqttClient::loop_write()
{
    if (const int rc = check_socket(MOSQ_ERR_SUCCESS); rc != MOSQ_ERR_SUCCESS)
        return rc;
    return check_socket(mosquitto_loop_write(mosq_, 16));
}

// libmosquitto 2.0 takes SSL_ERROR_SYSCALL during the TLS handshake for "try again": a peer that
// resets the handshake (or refuses the connection) leaves a dead socket that polls ready for ever, and
// the loop spun a core until the keep-alive gave up. A TCP socket in the CLOSE state is a connection
// gone, whatever the library says; asked before the library reads, the socket still holds its error
// (ECONNREFUSED, ECONNRESET).
int MqttClient::check_socket(int rc) const
{
    if (rc != MOSQ_ERR_SUCCESS)
        return rc;
    const int fd = mosquitto_socket(mosq_);
    if (fd < 0)
        return rc;
    tcp_info ti {};
    socklen_t len = sizeof ti;
    if (::getsockopt(fd, IPPROTO_TCP, TCP_INFO, &ti, &len) != 0 || ti.tcpi_state != TCP_CLOSE)
        return rc;
    int err = 0;
    len = sizeof err;
    (void)::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    // The library read the error first: a connection that never measured a round trip was refused.
    errno = err != 0 ? err : ti.tcpi_rtt == 0 ? ECONNREFUSED : ECONNRESET;
    return MOSQ_ERR_ERRNO;
}

int MqttClient::loop_misc()
{
    return mosquitto_loop_misc(mosq_);
}

int MqttClient::publish(const std::string& topic, const std::string& payload, int qos, bool retain, int* mid)
{
    return mosquitto_publish(
        mosq_, mid, topic.c_str(), static_cast<int>(payload.size()), payload.data(), qos, retain);
}

int MqttClient::subscribe(const std::string& pattern, int qos)
{
    return mosquitto_subscribe(mosq_, nullptr, pattern.c_str(), qos);
}

std::string MqttClient::describe(int mosq_err)
{
    if (mosq_err == MOSQ_ERR_ERRNO)
        return std::strerror(errno);
    if (mosq_err == MOSQ_ERR_KEEPALIVE)
        return "no answer from the broker within the keep-alive";
    return mosquitto_strerror(mosq_err);
}

bool MqttClient::is_permanent_tls_failure(const std::string& e)
{
    // OpenSSL's reasons: "certificate verify failed" (ours checking theirs, host name included),
    // "sslv3 alert bad certificate", "tlsv13 alert certificate required", "tlsv1 alert unknown ca" (theirs
    // refusing ours).
    return e.find("certificate") != std::string::npos || e.find("unknown ca") != std::string::npos;
}

std::string MqttClient::describe_connack(int code)
{
    return mosquitto_connack_string(code);
}

bool MqttClient::is_permanent_connack(int code)
{
    // MQTT 3.1.1: 1 unacceptable protocol version, 2 identifier rejected, 4 bad user name or password,
    // 5 not authorised. 3 (server unavailable) is worth retrying.
    return code == 1 || code == 2 || code == 4 || code == 5;
}

void MqttClient::connect_cb(struct mosquitto*, void* self, int rc)
{
    auto* c = static_cast<MqttClient*>(self);
    if (c->callbacks_.on_connect)
        c->callbacks_.on_connect(rc);
}

void MqttClient::disconnect_cb(struct mosquitto*, void* self, int rc)
{
    auto* c = static_cast<MqttClient*>(self);
    if (c->callbacks_.on_disconnect)
        c->callbacks_.on_disconnect(rc);
}

void MqttClient::publish_cb(struct mosquitto*, void* self, int mid)
{
    auto* c = static_cast<MqttClient*>(self);
    if (c->callbacks_.on_publish)
        c->callbacks_.on_publish(mid);
}

void MqttClient::message_cb(struct mosquitto*, void* self, const struct mosquitto_message* m)
{
    auto* c = static_cast<MqttClient*>(self);
    if (c->callbacks_.on_message && m != nullptr && m->topic != nullptr) {
        c->callbacks_.on_message(m->topic,
            std::string(static_cast<const char*>(m->payload), static_cast<size_t>(m->payloadlen)), m->retain);
    }
}

void MqttClient::log_cb(struct mosquitto*, void* self, int level, const char* text)
{
    auto* c = static_cast<MqttClient*>(self);
    // All of an attempt's error lines: OpenSSL's reason may not be the last of them.
    if (level == MOSQ_LOG_ERR && text != nullptr && c->last_error_.size() < 1024
        && c->last_error_.find(text) == std::string::npos)
        c->last_error_ += (c->last_error_.empty() ? "" : "; ") + std::string(text);
    if (c->callbacks_.on_log && text != nullptr)
        c->callbacks_.on_log(level, text);
}

} // namespace acceld::mqtt
