// SPDX-License-Identifier: MIT
// The settings of acceld-mqtt: /etc/acceld/mqtt.toml, each also a command-line flag.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/status.h"

namespace acceld::mqtt {

// Exit statuses of acceld-mqtt. 78 (EX_CONFIG) is what the unit's RestartPreventExitStatus= names:
// a refused password or certificate does not get better by restarting.
inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 64;
inline constexpr int kExitConfig = 78;

struct BrokerAddress {
    std::string host = "localhost";
    int port = 1883;
    bool tls = false;
};

// mqtt://HOST[:PORT] (1883) or mqtts://HOST[:PORT] (8883); IPv6 hosts in brackets. A user name or
// password in the URL is refused, and never repeated in the message.
Result<BrokerAddress> parse_broker_url(const std::string& url);

struct TlsSettings {
    std::string ca_file; // empty with mqtts://: the system's CA store
    std::string cert_file; // client certificate (both or neither)
    std::string key_file;
};

// What a client of the broker needs (the bridge and `accelctl fleet` alike).
struct BrokerSettings {
    std::string url = "mqtt://localhost:1883";
    BrokerAddress address;
    TlsSettings tls;
    std::string username;
    std::string password_file; // the first line is the password; never the password itself in the config
    int keepalive_s = 30;
    std::vector<std::string> warnings; // found by finish_broker_settings, for the log (a readable password)
};

// Where each key read from the settings file was: key -> "FILE:LINE", for the errors found after
// loading. A command-line flag that overrides a key removes it.
using SettingOrigins = std::map<std::string, std::string>;

struct BridgeConfig {
    std::string socket = "/run/acceld/acceld.sock";
    BrokerSettings broker;
    std::string client_id; // default: the host name
    std::string prefix; // default: acceld/<client-id>
    double rate_hz = 1.0;
    int qos = 0;
    bool homeassistant = false;
    std::string discovery_prefix = "homeassistant";
    int queue_limit = 600; // tilt messages kept while the broker is away (10 min at 1 Hz)
    double status_interval_s = 60.0;
    double reconnect_min_s = 1.0;
    double reconnect_max_s = 30.0;
    std::string log_level = "info";
    SettingOrigins origin;
};

// Reads `path` over the defaults in `config`. A missing file is not an error when `required` is false.
Status load_bridge_config(const std::string& path, bool required, BridgeConfig& config);

// Fills the derived defaults (client id, prefix, broker address) and checks the whole; the error names
// the setting.
Status finish_bridge_config(BridgeConfig& config);
Status finish_broker_settings(BrokerSettings& broker, const SettingOrigins* origin = nullptr);

// The password from its file (first line, without the newline).
Result<std::string> read_password_file(const std::string& path);

// Topic prefixes: UTF-8 without control characters, at most kMaxPrefixBytes, no wildcards, no empty
// levels at the ends, and not starting with $ (the broker's own topics, $SYS and $share/..., which a
// client does not publish to).
inline constexpr size_t kMaxPrefixBytes = 256;
bool valid_topic_prefix(const std::string& prefix);

} // namespace acceld::mqtt
