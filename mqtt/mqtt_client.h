// SPDX-License-Identifier: MIT
// One connection to an MQTT broker through libmosquitto, driven by the caller's poll loop (no thread of
// libmosquitto's own): fd(), want_write() and loop_*() go into the caller's poll(); callbacks report
// CONNACK, disconnection, delivery and incoming messages.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "mqtt/bridge_config.h"

struct mosquitto;
struct mosquitto_message;

namespace acceld::mqtt {

struct Will {
    std::string topic;
    std::string payload;
    int qos = 1;
    bool retain = true;
};

class MqttClient {
public:
    struct Callbacks {
        std::function<void(int connack_code)> on_connect; // 0 = accepted
        std::function<void(int reason)> on_disconnect;
        std::function<void(int mid)> on_publish; // QoS 0: written; QoS 1: PUBACK received
        std::function<void(const std::string& topic, const std::string& payload, bool retained)> on_message;
        std::function<void(int level, const char* text)> on_log;
    };

    // Creates the client (clean session). The broker settings are applied here: user name and password
    // (read from its file), TLS (peer verified against ca_file or the system store), the will.
    static Result<std::unique_ptr<MqttClient>> create(
        const std::string& client_id, const BrokerSettings& broker, const Will* will, Callbacks callbacks);
    ~MqttClient();
    MqttClient(const MqttClient&) = delete;
    MqttClient& operator=(const MqttClient&) = delete;

    // Starts a connection (first time) or a reconnection; the outcome comes through on_connect, or as
    // an error from the loop calls. An immediate failure (refused, unreachable) is returned.
    Status connect();
    void disconnect();

    int fd() const; // -1 without a socket
    bool want_write() const;
    // libmosquitto result codes (MOSQ_ERR_*); anything but 0 means the connection is gone.
    int loop_read();
    int loop_write();
    int loop_misc();

    // MOSQ_ERR_* result; `mid` receives the message id for on_publish.
    int publish(const std::string& topic, const std::string& payload, int qos, bool retain, int* mid);
    int subscribe(const std::string& pattern, int qos);

    // The reason in words. A keep-alive timeout (which libmosquitto calls "Unknown error.") and a reset
    // found by check_socket() say what happened.
    static std::string describe(int mosq_err);
    static std::string describe_connack(int code);
    // A CONNACK refusal or a loop error that retrying does not mend: bad credentials, a rejected
    // client id, a certificate that does not verify.
    static bool is_permanent_connack(int code);
    // Whether a TLS failure (OpenSSL's text, as libmosquitto logs it) is one retrying does not mend: a
    // certificate that fails verification, ours or the broker's. A broker closing during the handshake
    // (at its max_connections, a load balancer without a backend, a plain listener) is not.
    static bool is_permanent_tls_failure(const std::string& openssl_error);
    // libmosquitto's error lines since connect() (OpenSSL's, for a TLS failure).
    const std::string& last_error() const { return last_error_; }

private:
    MqttClient() = default;
    static void connect_cb(struct mosquitto*, void* self, int rc);
    static void disconnect_cb(struct mosquitto*, void* self, int rc);
    static void publish_cb(struct mosquitto*, void* self, int mid);
    static void message_cb(struct mosquitto*, void* self, const struct mosquitto_message* m);
    static void log_cb(struct mosquitto*, void* self, int level, const char* text);
    int check_socket(int rc) const;

    struct mosquitto* mosq_ = nullptr;
    BrokerSettings broker_;
    Callbacks callbacks_;
    bool started_ = false;
    std::string last_error_;
};

} // namespace acceld::mqtt
