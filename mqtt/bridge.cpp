// SPDX-License-Identifier: MIT
// See bridge.h.
#include "mqtt/bridge.h"

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <functional>

#include <mosquitto.h>
#include <poll.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "mqtt/text.h"

#ifndef ACCELD_VERSION
#define ACCELD_VERSION "unknown"
#endif

namespace acceld::mqtt {
namespace {

// Messages in libmosquitto's hands at once; the rest wait in the bounded queue, so that a slow link
// never builds an unbounded backlog inside the library.
constexpr int kMaxInFlight = 16;

double mono_now()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double unix_now()
{
    timespec ts {};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

uint64_t seed_for(const std::string& id, uint64_t salt)
{
    return std::hash<std::string> {}(id) ^ (salt * 0x9E3779B97F4A7C15ULL) ^ static_cast<uint64_t>(::getpid());
}

std::string num(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

int ms_until(double t, double now)
{
    const double ms = (t - now) * 1000.0;
    return ms <= 0 ? 0 : static_cast<int>(std::min(ms + 1.0, 1000.0));
}

} // namespace

Bridge::Bridge(BridgeConfig config, Hooks hooks)
    : config_(std::move(config))
    , hooks_(std::move(hooks))
    , topics_(config_.prefix)
    , queue_(static_cast<size_t>(config_.queue_limit))
    , broker_backoff_(config_.reconnect_min_s, config_.reconnect_max_s, seed_for(config_.client_id, 1))
    , acceld_backoff_(
          config_.reconnect_min_s, std::min(config_.reconnect_max_s, 10.0), seed_for(config_.client_id, 2))
    , gate_(config_.rate_hz)
{
}

Bridge::~Bridge() = default;

void Bridge::log(Priority p, const std::string& m) const
{
    if (hooks_.log)
        hooks_.log(p, m);
}

void Bridge::notify(const std::string& s) const
{
    if (hooks_.notify)
        hooks_.notify(s);
}

int Bridge::run(int signal_fd)
{
    started_ = mono_now();
    const Will will { topics_.availability, kOffline, 1, true };
    MqttClient::Callbacks cb;
    cb.on_connect = [this](int code) { on_connack(code); };
    cb.on_disconnect = [](int) {}; // the loop calls report the loss, with its reason
    cb.on_publish = [this](int) {
        if (outstanding_ > 0)
            --outstanding_;
    };
    cb.on_log = [this](int level, const char* text) {
        if (level == MOSQ_LOG_ERR)
            log(Priority::kDebug, std::string("libmosquitto: ") + text);
    };
    auto client = MqttClient::create(config_.client_id, config_.broker, &will, std::move(cb));
    if (!client) {
        log(Priority::kError, client.error().message());
        return kExitConfig;
    }
    mqtt_ = std::move(*client);
    log(Priority::kInfo,
        "acceld-mqtt " ACCELD_VERSION ": " + quote(config_.socket) + " -> " + config_.broker.url + " as "
            + quote(config_.client_id) + ", topics " + config_.prefix
            + "/{tilt,availability,status,alarm} at " + num(config_.rate_hz) + " Hz, QoS "
            + std::to_string(config_.qos)
            + (config_.homeassistant ? ", Home Assistant discovery under " + config_.discovery_prefix : ""));
    for (const auto& w : config_.broker.warnings)
        log(Priority::kWarning, w);
    notify("READY=1\nSTATUS=connecting");

    double next_watchdog = 0;
    while (exit_code_ < 0) {
        double now = mono_now();
        if (!acceld_up_ && now >= next_acceld_attempt_)
            connect_acceld(now);
        if (broker_ == BrokerState::kWaiting && now >= next_broker_attempt_)
            start_broker_connect(now);
        if (exit_code_ >= 0)
            break;
        if (broker_ == BrokerState::kConnecting && now - broker_attempt_started_ > config_.broker.keepalive_s)
            broker_lost("no CONNACK within the keep-alive", now);
        check_readings(now);
        if (broker_ == BrokerState::kConnected) {
            drain();
            if (now >= next_status_ && !status_pending_) {
                // Fresh figures from acceld first; without it, what is known.
                if (acceld_up_ && link_.send({ { "cmd", "status" } }))
                    status_pending_ = true;
                else
                    status_dirty_ = true;
                next_status_ = now + config_.status_interval_s;
            }
            if (status_dirty_)
                publish_status();
        }
        if (now >= next_watchdog) {
            notify("WATCHDOG=1");
            next_watchdog = now + 1.0;
        }

        pollfd fds[3] = {};
        fds[0] = { signal_fd, POLLIN, 0 };
        fds[1] = { acceld_up_ ? link_.fd() : -1, POLLIN, 0 };
        const int mfd = broker_ != BrokerState::kWaiting ? mqtt_->fd() : -1;
        fds[2] = { mfd, static_cast<short>(POLLIN | (mfd >= 0 && mqtt_->want_write() ? POLLOUT : 0)), 0 };
        int timeout = 1000; // loop_misc (keep-alive pings) wants a call about every second
        if (!acceld_up_)
            timeout = std::min(timeout, ms_until(next_acceld_attempt_, now));
        if (broker_ == BrokerState::kWaiting)
            timeout = std::min(timeout, ms_until(next_broker_attempt_, now));
        if (broker_ == BrokerState::kConnected)
            timeout = std::min(timeout, ms_until(next_status_, now));
        if (::poll(fds, 3, timeout) < 0 && errno != EINTR) {
            log(Priority::kError, std::string("poll: ") + std::strerror(errno));
            return 1;
        }
        now = mono_now();
        if (fds[0].revents & POLLIN) {
            signalfd_siginfo si {};
            if (::read(signal_fd, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
                log(Priority::kInfo, std::string("stopping on ") + strsignal(static_cast<int>(si.ssi_signo)));
                shutdown();
                return kExitOk;
            }
        }
        if (acceld_up_ && (fds[1].revents & (POLLIN | POLLHUP | POLLERR))) {
            std::vector<nlohmann::json> objects;
            const Status s = link_.read_available(objects);
            for (const auto& j : objects)
                handle_object(j, now);
            if (!s)
                acceld_lost(s.error().message(), now);
        }
        if (broker_ != BrokerState::kWaiting && mfd >= 0) {
            int rc = MOSQ_ERR_SUCCESS;
            if (fds[2].revents & (POLLIN | POLLHUP | POLLERR))
                rc = mqtt_->loop_read();
            if (rc == MOSQ_ERR_SUCCESS && (fds[2].revents & POLLOUT))
                rc = mqtt_->loop_write();
            if (rc == MOSQ_ERR_SUCCESS && broker_ != BrokerState::kWaiting)
                rc = mqtt_->loop_misc();
            if (rc != MOSQ_ERR_SUCCESS && exit_code_ < 0 && broker_ != BrokerState::kWaiting
                && !fatal_loop_error(rc))
                broker_lost(loop_error(rc), now);
        }
    }
    return exit_code_;
}

bool Bridge::fatal_loop_error(int rc)
{
    if (rc != MOSQ_ERR_TLS || !MqttClient::is_permanent_tls_failure(mqtt_->last_error()))
        return false;
    log(Priority::kError,
        "TLS with " + config_.broker.url + " failed"
            + (mqtt_->last_error().empty() ? "" : ": " + mqtt_->last_error())
            + " (check ca_file, cert_file and key_file, and that the broker's certificate names "
            + config_.broker.address.host + "); not retrying");
    exit_code_ = kExitConfig;
    return true;
}

std::string Bridge::loop_error(int rc) const
{
    // A TLS failure says OpenSSL's reason ("unexpected eof while reading", "wrong version number").
    if (rc == MOSQ_ERR_TLS && !mqtt_->last_error().empty())
        return "TLS: " + mqtt_->last_error();
    return MqttClient::describe(rc);
}

void Bridge::start_broker_connect(double now)
{
    broker_attempt_started_ = now;
    const Status s = mqtt_->connect();
    if (s) {
        broker_ = BrokerState::kConnecting;
        return;
    }
    if (s.error().code() == EIO && fatal_loop_error(MOSQ_ERR_TLS))
        return;
    broker_ = BrokerState::kConnecting; // so that broker_lost schedules the next attempt
    broker_lost(s.error().message(), now);
}

void Bridge::broker_lost(const std::string& why, double now)
{
    const bool was_connected = broker_ == BrokerState::kConnected;
    broker_ = BrokerState::kWaiting;
    // The backoff starts again only after a connection that outlived the longest delay: a broker
    // that takes each connection away soon after accepting it (another client with our id) is not a
    // reason to come straight back.
    if (was_connected && now - connected_at_ > broker_backoff_.max()) {
        broker_backoff_.reset();
        quick_losses_ = 0;
    } else if (was_connected) {
        ++quick_losses_;
    }
    const double delay = broker_backoff_.next();
    next_broker_attempt_ = now + delay;
    if (was_connected) {
        ++counters_.broker_disconnects;
        if (config_.qos == 0)
            counters_.lost_in_flight += static_cast<uint64_t>(outstanding_);
        log(Priority::kWarning, "lost the broker " + config_.broker.url + ": " + why);
        notify("STATUS=broker lost, reconnecting");
        // MQTT 3.1.1 gives no reason when a broker drops a client for a newer one with the same id.
        if (quick_losses_ >= 2)
            log(Priority::kWarning,
                "the broker closed the connection " + std::to_string(quick_losses_)
                    + " times in a row soon after accepting it: client id in use? Another client may be "
                      "connecting as "
                    + quote(config_.client_id)
                    + " (two boards with the same host name?); give each board its own client_id");
    }
    outstanding_ = 0;
    availability_sent_.clear();
    alarm_sent_.clear();
    log(was_connected ? Priority::kInfo : Priority::kDebug,
        "broker " + config_.broker.url + ": " + why + "; next attempt in " + num(delay) + " s");
    if (!broker_ever_connected_ && !was_connected && counters_.broker_connects == 0) {
        // Once, so that a broker down at start is one line, not one per attempt.
        if (!said_broker_down_)
            log(Priority::kWarning,
                "broker " + config_.broker.url + " not reachable (" + why + "); retrying");
        said_broker_down_ = true;
    }
}

void Bridge::on_connack(int code)
{
    if (code != 0) {
        if (MqttClient::is_permanent_connack(code)) {
            log(Priority::kError,
                "broker " + config_.broker.url
                    + " refused the connection: " + MqttClient::describe_connack(code)
                    + (code == 4 || code == 5 ? " (check username and password_file, and the broker's ACL)"
                                              : "")
                    + "; not retrying");
            exit_code_ = kExitConfig;
            return;
        }
        broker_lost("refused: " + MqttClient::describe_connack(code), mono_now());
        return;
    }
    broker_ = BrokerState::kConnected;
    broker_ever_connected_ = true;
    connected_at_ = mono_now();
    ++counters_.broker_connects;
    outstanding_ = 0;
    log(Priority::kNotice, "connected to " + config_.broker.url);
    notify("STATUS=publishing to " + config_.broker.url);
    // The retained topics, again: the broker may have lost them (restarted without persistence).
    publish_availability(true);
    if (config_.homeassistant) {
        for (const auto& d : discovery_configs(
                 { config_.client_id, config_.prefix, config_.discovery_prefix, ACCELD_VERSION }))
            publish_retained(d.topic, json_text(d.payload));
    }
    publish_alarm();
    status_dirty_ = true;
}

void Bridge::connect_acceld(double now)
{
    const Status s = link_.connect(config_.socket);
    if (!s) {
        const double delay = acceld_backoff_.next();
        next_acceld_attempt_ = now + delay;
        log(Priority::kDebug, s.error().message() + "; next attempt in " + num(delay) + " s");
        if (counters_.acceld_connects == 0 && counters_.acceld_disconnects == 0) {
            if (!said_acceld_down_)
                log(Priority::kWarning, s.error().message() + " (is acceld running?); retrying");
            said_acceld_down_ = true;
        }
        return;
    }
    // Every sample: the tilt messages carry the mean of what came since the previous one. And the tilt
    // alarms: their states follow the WATCH, then each change.
    if (auto w = link_.send({ { "cmd", "watch" }, { "rate_hz", 0 }, { "alarms", true } }); !w) {
        acceld_lost(w.error().message(), now);
        return;
    }
    (void)link_.send({ { "cmd", "status" } });
    status_pending_ = true;
    acceld_up_ = true;
    acceld_backoff_.reset();
    ++counters_.acceld_connects;
    accumulator_ = TiltAccumulator();
    gate_.reset();
    log(Priority::kNotice, "connected to acceld at " + config_.socket);
}

void Bridge::acceld_lost(const std::string& why, double now)
{
    link_.close();
    acceld_up_ = false;
    readings_flowing_ = false;
    status_pending_ = false;
    ++counters_.acceld_disconnects;
    sensor_state_ = "unknown";
    alarms_.clear(); // the states come again with the next WATCH; until then the retained one stands
    const double delay = acceld_backoff_.next();
    next_acceld_attempt_ = now + delay;
    log(Priority::kWarning, "lost acceld: " + why + "; reconnecting in " + num(delay) + " s");
    publish_availability(false);
    status_dirty_ = true;
}

void Bridge::handle_object(const nlohmann::json& j, double now)
{
    const std::string cls = j.value("class", "");
    if (cls == "SAMPLE") {
        handle_sample(j, now);
    } else if (cls == "STATUS") {
        handle_status(j);
    } else if (cls == "WATCH") {
        if (auto a = j.find("alarms"); a != j.end() && !alarms_.set_limits(*a))
            ++counters_.bad_alarms;
        publish_alarm();
    } else if (cls == "ALARM") {
        ++counters_.alarms;
        if (!alarms_.add(j))
            ++counters_.bad_alarms;
        publish_alarm();
    } else if (cls == "VERSION") {
        if (j.value("proto_major", 0) != 1)
            acceld_lost(
                "acceld speaks protocol " + std::to_string(j.value("proto_major", 0)) + ", not 1", now);
    } else if (cls == "ERROR") {
        log(Priority::kWarning,
            "acceld: " + j.value("code", std::string("?")) + ": " + j.value("message", std::string()));
        if (j.value("code", "") == "too_many_clients")
            acceld_lost("too many clients", now);
    }
}

void Bridge::check_readings(double now)
{
    // acceld's watch stream stops when the sensor is gone or acceld is stalled; the board is then not
    // online, and the status says why as soon as acceld answers.
    const double limit = std::max(3.0, daemon_rate_hz_ > 0 ? 3.0 / daemon_rate_hz_ : 0.0);
    if (!acceld_up_ || !readings_flowing_ || now - last_sample_at_ <= limit)
        return;
    readings_flowing_ = false;
    log(Priority::kWarning, "no readings from acceld for " + num(now - last_sample_at_) + " s");
    if (!status_pending_ && link_.send({ { "cmd", "status" } }))
        status_pending_ = true;
    publish_availability(false);
    status_dirty_ = true;
}

void Bridge::handle_sample(const nlohmann::json& j, double now)
{
    ++counters_.samples;
    last_sample_at_ = now;
    if (!readings_flowing_) {
        readings_flowing_ = true;
        if (counters_.samples > 1)
            log(Priority::kInfo, "readings from acceld flow again");
        if (!status_pending_ && link_.send({ { "cmd", "status" } }))
            status_pending_ = true;
        publish_availability(false);
        status_dirty_ = true;
    }
    if (auto d = j.find("dropped"); d != j.end() && d->is_number_unsigned())
        counters_.daemon_dropped += d->get<uint64_t>();
    if (!accumulator_.add(j)) {
        ++counters_.bad_samples;
        return;
    }
    const bool cal = j.value("calibrated", false);
    if (cal != calibrated_) {
        calibrated_ = cal;
        status_dirty_ = true;
    }
    // A burst of old samples (the bridge was stopped or starved, acceld kept them) is not replayed as a
    // backlog: it joins the block until the samples are current again, so one message carries its mean.
    // acceld's "mono" is this host's CLOCK_MONOTONIC.
    const double mono = accumulator_.newest_mono();
    const bool stale = now - mono > std::max(2.0 / config_.rate_hz, 1.0);
    if (!stale && gate_.due(mono)) {
        gate_.sent(mono);
        enqueue_tilt(accumulator_.take());
    }
}

void Bridge::handle_status(const nlohmann::json& j)
{
    const auto& sensor
        = j.contains("sensor") && j["sensor"].is_object() ? j["sensor"] : nlohmann::json::object();
    const std::string state = sensor.value("state", "unknown");
    if (state != sensor_state_) {
        if (sensor_state_ != "unknown")
            log(Priority::kInfo, "sensor " + sensor_state_ + " -> " + state);
        sensor_state_ = state;
    }
    daemon_rate_hz_ = j.value("rate_hz", 0.0);
    simulated_ = j.value("simulated", false);
    if (daemon_rate_hz_ > 0 && config_.rate_hz > daemon_rate_hz_ && status_pending_
        && counters_.tilt_messages == 0)
        log(Priority::kNotice,
            "rate_hz " + num(config_.rate_hz) + " is above acceld's " + num(daemon_rate_hz_)
                + " Hz: every sample is published");
    calibration_ = nlohmann::json::object();
    if (auto c = j.find("calibration"); c != j.end() && c->is_object()) {
        for (const char* k : { "calibrated", "method", "created", "residual_g" }) {
            if (c->contains(k))
                calibration_[k] = (*c)[k];
        }
    }
    status_pending_ = false;
    status_dirty_ = true;
}

void Bridge::enqueue_tilt(nlohmann::json payload)
{
    ++counters_.tilt_messages;
    const uint64_t before = queue_.dropped();
    queue_.push({ topics_.tilt, json_text(payload), config_.qos, false });
    if (queue_.dropped() != before) {
        counters_.dropped_queue = queue_.dropped();
        if (broker_ == BrokerState::kConnected)
            status_dirty_ = true; // a slow link: say so, once per status
    }
    if (broker_ == BrokerState::kConnected)
        drain();
}

void Bridge::drain()
{
    while (broker_ == BrokerState::kConnected && !queue_.empty() && outstanding_ < kMaxInFlight
        && !mqtt_->want_write()) {
        const auto& m = queue_.front();
        int mid = 0;
        const int rc = mqtt_->publish(m.topic, m.payload, m.qos, m.retain, &mid);
        if (rc != MOSQ_ERR_SUCCESS)
            return; // the loop reports the broken connection
        ++outstanding_;
        ++counters_.published;
        queue_.pop();
    }
}

void Bridge::publish_retained(const std::string& topic, const std::string& payload)
{
    if (broker_ != BrokerState::kConnected)
        return;
    // QoS 1 whatever the tilt QoS: a lost retained message would stay wrong until the next change.
    const int rc = mqtt_->publish(topic, payload, 1, true, nullptr);
    if (rc != MOSQ_ERR_SUCCESS)
        log(Priority::kDebug, "publishing " + topic + ": " + MqttClient::describe(rc));
}

void Bridge::publish_availability(bool force)
{
    // Online while the board's readings flow: the bridge is connected, and so is acceld, and its
    // samples arrive.
    const std::string a = acceld_up_ && readings_flowing_ ? kOnline : kOffline;
    if (broker_ != BrokerState::kConnected || (!force && a == availability_sent_))
        return;
    publish_retained(topics_.availability, a);
    availability_sent_ = a;
}

void Bridge::publish_alarm()
{
    // Only what acceld said: before its first WATCH (or after it went away) the retained state stands.
    if (broker_ != BrokerState::kConnected || !alarms_.known())
        return;
    const std::string payload = json_text(alarms_.payload());
    if (payload == alarm_sent_)
        return;
    publish_retained(topics_.alarm, payload);
    alarm_sent_ = payload;
}

void Bridge::publish_status()
{
    if (broker_ != BrokerState::kConnected)
        return;
    publish_availability(false);
    publish_retained(topics_.status, json_text(status_payload()));
    status_dirty_ = false;
}

nlohmann::json Bridge::status_payload() const
{
    return {
        { "client_id", config_.client_id },
        { "version", ACCELD_VERSION },
        { "time", std::round(unix_now() * 1000.0) / 1000.0 },
        { "uptime", std::round((mono_now() - started_) * 10.0) / 10.0 },
        { "acceld", acceld_up_ ? "connected" : "disconnected" },
        { "readings", readings_flowing_ ? "flowing" : "stopped" },
        { "sensor",
            { { "state", sensor_state_ }, { "rate_hz", daemon_rate_hz_ }, { "simulated", simulated_ } } },
        { "publish",
            { { "rate_hz", config_.rate_hz }, { "qos", config_.qos }, { "tilt", "mean" },
                { "queue_limit", config_.queue_limit } } },
        { "calibration", calibration_ },
        { "counters",
            { { "samples", counters_.samples }, { "bad_samples", counters_.bad_samples },
                { "daemon_dropped", counters_.daemon_dropped }, { "tilt_messages", counters_.tilt_messages },
                { "published", counters_.published }, { "queued", queue_.size() },
                { "dropped_queue", counters_.dropped_queue }, { "lost_in_flight", counters_.lost_in_flight },
                { "broker_connects", counters_.broker_connects },
                { "broker_disconnects", counters_.broker_disconnects },
                { "acceld_connects", counters_.acceld_connects },
                { "acceld_disconnects", counters_.acceld_disconnects }, { "alarms", counters_.alarms },
                { "bad_alarms", counters_.bad_alarms } } },
    };
}

void Bridge::shutdown()
{
    notify("STOPPING=1");
    if (broker_ != BrokerState::kConnected)
        return;
    // A clean disconnect does not send the will: say offline ourselves, and wait (bounded) for it. The
    // retained status says the bridge let go of acceld, not the last "connected".
    acceld_up_ = false;
    readings_flowing_ = false;
    outstanding_ = 0;
    int mid = 0;
    if (mqtt_->publish(topics_.status, json_text(status_payload()), 1, true, &mid) == MOSQ_ERR_SUCCESS)
        ++outstanding_;
    if (mqtt_->publish(topics_.availability, kOffline, 1, true, &mid) == MOSQ_ERR_SUCCESS) {
        ++outstanding_;
        const double end = mono_now() + 2.0;
        while (outstanding_ > 0 && mono_now() < end) {
            pollfd p { mqtt_->fd(), static_cast<short>(POLLIN | (mqtt_->want_write() ? POLLOUT : 0)), 0 };
            if (p.fd < 0 || ::poll(&p, 1, 100) < 0)
                break;
            int rc = MOSQ_ERR_SUCCESS;
            if (p.revents & (POLLIN | POLLHUP | POLLERR))
                rc = mqtt_->loop_read();
            if (rc == MOSQ_ERR_SUCCESS && (p.revents & POLLOUT))
                rc = mqtt_->loop_write();
            if (rc != MOSQ_ERR_SUCCESS)
                break;
        }
    }
    mqtt_->disconnect();
}

} // namespace acceld::mqtt
