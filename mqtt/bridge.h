// SPDX-License-Identifier: MIT
// acceld-mqtt's event loop: one thread, one poll() over acceld's socket, the broker's socket and the
// signals. It keeps both connections up (each with its own backoff), turns the sample stream into tilt
// messages at the configured rate, holds them in a bounded queue while the broker is away or slow, and
// republishes the retained topics (availability, status, discovery) on every connection.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "mqtt/acceld_link.h"
#include "mqtt/alarm_payload.h"
#include "mqtt/backoff.h"
#include "mqtt/bridge_config.h"
#include "mqtt/mqtt_client.h"
#include "mqtt/payloads.h"
#include "mqtt/publish_queue.h"

namespace acceld::mqtt {

// sd-daemon priorities, as the log lines carry them.
enum class Priority { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

struct BridgeCounters {
    uint64_t samples = 0; // SAMPLEs read from acceld
    uint64_t bad_samples = 0; // SAMPLEs without g, seq or time
    uint64_t daemon_dropped = 0; // SAMPLEs acceld dropped for this client ("dropped")
    uint64_t tilt_messages = 0; // tilt messages made
    uint64_t published = 0; // tilt messages handed to the broker connection
    uint64_t dropped_queue = 0; // tilt messages dropped from the full queue (oldest first)
    uint64_t lost_in_flight = 0; // QoS 0 tilt messages the connection lost when it broke
    uint64_t broker_connects = 0;
    uint64_t broker_disconnects = 0;
    uint64_t acceld_connects = 0;
    uint64_t acceld_disconnects = 0;
    uint64_t alarms = 0; // ALARM objects read from acceld
    uint64_t bad_alarms = 0; // ALARMs (or WATCH limit lists) of the wrong shape, skipped
};

class Bridge {
public:
    struct Hooks {
        std::function<void(Priority, const std::string&)> log;
        std::function<void(const std::string&)> notify; // sd_notify state strings
    };

    Bridge(BridgeConfig config, Hooks hooks);
    ~Bridge();

    // Runs until SIGTERM or SIGINT arrives on signal_fd (a signalfd), or a fault that retrying does not
    // mend (refused credentials, a certificate that does not verify). Returns the exit status.
    int run(int signal_fd);

    const BridgeCounters& counters() const { return counters_; }

private:
    enum class BrokerState { kWaiting, kConnecting, kConnected };

    void start_broker_connect(double now);
    void broker_lost(const std::string& why, double now);
    void on_connack(int code);
    void connect_acceld(double now);
    void acceld_lost(const std::string& why, double now);
    void handle_object(const nlohmann::json& j, double now);
    void check_readings(double now);
    void handle_sample(const nlohmann::json& j, double now);
    void handle_status(const nlohmann::json& j);
    void enqueue_tilt(nlohmann::json payload);
    void drain();
    void publish_retained(const std::string& topic, const std::string& payload);
    void publish_availability(bool force);
    void publish_alarm();
    void publish_status();
    nlohmann::json status_payload() const;
    bool fatal_loop_error(int rc);
    std::string loop_error(int rc) const;
    void shutdown();
    void log(Priority p, const std::string& m) const;
    void notify(const std::string& s) const;

    BridgeConfig config_;
    Hooks hooks_;
    Topics topics_;
    std::unique_ptr<MqttClient> mqtt_;
    AcceldLink link_;
    PublishQueue queue_;
    Backoff broker_backoff_;
    Backoff acceld_backoff_;
    TiltAccumulator accumulator_;
    AlarmBoard alarms_;
    std::string alarm_sent_; // the <prefix>/alarm payload the broker holds ("" after a new connection)
    RateGate gate_;
    BridgeCounters counters_;

    BrokerState broker_ = BrokerState::kWaiting;
    double next_broker_attempt_ = 0;
    double broker_attempt_started_ = 0;
    double next_acceld_attempt_ = 0;
    bool acceld_up_ = false;
    bool readings_flowing_ = false; // samples arrived within the last few seconds
    double last_sample_at_ = 0;
    double connected_at_ = 0;
    int quick_losses_ = 0; // broker connections lost in a row before outliving the longest delay
    int outstanding_ = 0; // handed to libmosquitto, not yet written (QoS 0) or acknowledged (QoS 1)
    int exit_code_ = -1;

    std::string availability_sent_;
    bool status_dirty_ = true;
    bool status_pending_ = false;
    double next_status_ = 0;
    std::string sensor_state_ = "unknown";
    double daemon_rate_hz_ = 0;
    bool simulated_ = false;
    bool calibrated_ = false;
    nlohmann::json calibration_ = nlohmann::json::object();
    double started_ = 0;
    bool broker_ever_connected_ = false;
    bool said_broker_down_ = false;
    bool said_acceld_down_ = false;
};

} // namespace acceld::mqtt
