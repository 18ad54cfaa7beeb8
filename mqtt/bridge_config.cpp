// SPDX-License-Identifier: MIT
// Reads mqtt.toml with toml++; every problem is an Error naming the key and the line.
#include "mqtt/bridge_config.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>

#include "common/regular_file.h"
#include "mqtt/text.h"

namespace acceld::mqtt {

namespace {
constexpr size_t kMaxBridgeConfigBytes = 1u << 20;
constexpr size_t kMaxPasswordFileBytes = 64u << 10;
} // namespace
namespace {

std::string at(const std::string& origin, const toml::source_region& where)
{
    return where.begin.line != 0 ? origin + ":" + std::to_string(where.begin.line) : origin;
}

Status read_string(const toml::table& t, const char* key, std::string& out, const std::string& origin,
    std::set<std::string>& used, SettingOrigins& origins)
{
    used.insert(key);
    const toml::node* n = t.get(key);
    if (n == nullptr)
        return {};
    origins[key] = at(origin, n->source());
    if (auto v = n->value_exact<std::string>()) {
        out = *v;
        return {};
    }
    return Error(EINVAL, at(origin, n->source()) + ": " + key + ": expected a string");
}

Status read_number(const toml::table& t, const char* key, double& out, const std::string& origin,
    std::set<std::string>& used, SettingOrigins& origins)
{
    used.insert(key);
    const toml::node* n = t.get(key);
    if (n == nullptr)
        return {};
    origins[key] = at(origin, n->source());
    if (auto i = n->value_exact<int64_t>()) {
        out = static_cast<double>(*i);
        return {};
    }
    if (auto d = n->value_exact<double>()) {
        out = *d;
        return {};
    }
    return Error(EINVAL, at(origin, n->source()) + ": " + key + ": expected a number");
}

Status read_bool(const toml::table& t, const char* key, bool& out, const std::string& origin,
    std::set<std::string>& used, SettingOrigins& origins)
{
    used.insert(key);
    const toml::node* n = t.get(key);
    if (n == nullptr)
        return {};
    origins[key] = at(origin, n->source());
    if (auto b = n->value_exact<bool>()) {
        out = *b;
        return {};
    }
    return Error(EINVAL, at(origin, n->source()) + ": " + key + ": expected true or false");
}

bool readable(const std::string& path)
{
    return ::access(path.c_str(), R_OK) == 0;
}

// "FILE:LINE: " for a key that came from the settings file, so that an error found after loading
// points at its line too.
std::string where(const SettingOrigins* origin, const char* key)
{
    if (origin == nullptr)
        return {};
    const auto it = origin->find(key);
    return it == origin->end() ? std::string() : it->second + ": ";
}

std::string shortest(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

// The host limit of DNS (253), with room for an IPv6 literal's zone.
constexpr size_t kMaxHostBytes = 255;
constexpr size_t kMaxClientIdBytes = 128;

} // namespace

Result<BrokerAddress> parse_broker_url(const std::string& raw)
{
    BrokerAddress a;
    // Credentials in the URL: refused, and cut out of the message, which goes to the log.
    const size_t scheme_end = raw.find("://");
    const size_t at_sign = raw.find('@', scheme_end == std::string::npos ? 0 : scheme_end + 3);
    const size_t slash = raw.find('/', scheme_end == std::string::npos ? 0 : scheme_end + 3);
    if (scheme_end != std::string::npos && at_sign != std::string::npos && at_sign < slash)
        return Error(EINVAL,
            "broker " + quote(raw.substr(0, scheme_end + 3) + "...@" + raw.substr(at_sign + 1))
                + ": a user name or password does not go in the URL; use username and password_file");
    const std::string url = quote(raw);
    std::string rest;
    if (raw.size() > kMaxHostBytes + 20 || !valid_utf8(raw) || has_control(raw))
        return Error(EINVAL, "broker " + url + ": expected mqtt://HOST[:PORT] or mqtts://HOST[:PORT]");
    if (raw.rfind("mqtt://", 0) == 0) {
        rest = raw.substr(7);
        a.port = 1883;
    } else if (raw.rfind("mqtts://", 0) == 0) {
        rest = raw.substr(8);
        a.tls = true;
        a.port = 8883;
    } else {
        return Error(EINVAL, "broker " + url + ": expected mqtt://HOST[:PORT] or mqtts://HOST[:PORT]");
    }
    if (!rest.empty() && rest.back() == '/')
        rest.pop_back();
    std::string port;
    if (!rest.empty() && rest.front() == '[') {
        const size_t close = rest.find(']');
        if (close == std::string::npos)
            return Error(EINVAL, "broker " + url + ": unclosed [ in the host");
        a.host = rest.substr(1, close - 1);
        if (close + 1 < rest.size()) {
            if (rest[close + 1] != ':')
                return Error(EINVAL, "broker " + url + ": expected :PORT after the host");
            port = rest.substr(close + 2);
        }
    } else {
        const size_t colon = rest.find(':');
        a.host = rest.substr(0, colon);
        if (colon != std::string::npos)
            port = rest.substr(colon + 1);
    }
    if (a.host.empty() || a.host.find_first_of("/@?# ") != std::string::npos)
        return Error(EINVAL, "broker " + url + ": expected a host name or address");
    if (!port.empty() || raw.back() == ':') {
        if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
            return Error(EINVAL, "broker " + url + ": the port must be a number 1..65535");
        a.port = std::stoi(port);
        if (a.port < 1 || a.port > 65535)
            return Error(EINVAL, "broker " + url + ": the port must be a number 1..65535");
    }
    return a;
}

bool valid_topic_prefix(const std::string& prefix)
{
    if (prefix.empty() || prefix.front() == '/' || prefix.back() == '/' || prefix.front() == '$')
        return false;
    if (prefix.size() > kMaxPrefixBytes || !valid_utf8(prefix) || has_control(prefix))
        return false;
    return prefix.find_first_of(std::string("+#\0", 3)) == std::string::npos;
}

Status load_bridge_config(const std::string& path, bool required, BridgeConfig& c)
{
    // Like acceld's: a FIFO, a device or a directory in its place is refused, not waited on or read
    // for ever.
    // /dev/null is the usual "no settings file": the defaults and the flags alone.
    auto text = path == "/dev/null" ? Result<std::string>(std::string())
                                    : read_regular_file(path, kMaxBridgeConfigBytes);
    if (!text) {
        if (!required && text.error().code() == ENOENT)
            return {};
        return text.error();
    }
    toml::table root;
    try {
        root = toml::parse(*text, path);
    } catch (const toml::parse_error& e) {
        return Error(EINVAL, at(path, e.source()) + ": " + std::string(e.description()));
    }
    std::set<std::string> used;
    Status s;
    double keepalive = c.broker.keepalive_s;
    double qos = c.qos;
    double queue = c.queue_limit;
    for (Status st : {
             read_string(root, "socket", c.socket, path, used, c.origin),
             read_string(root, "broker", c.broker.url, path, used, c.origin),
             read_string(root, "client_id", c.client_id, path, used, c.origin),
             read_string(root, "prefix", c.prefix, path, used, c.origin),
             read_number(root, "rate_hz", c.rate_hz, path, used, c.origin),
             read_number(root, "qos", qos, path, used, c.origin),
             read_string(root, "ca_file", c.broker.tls.ca_file, path, used, c.origin),
             read_string(root, "cert_file", c.broker.tls.cert_file, path, used, c.origin),
             read_string(root, "key_file", c.broker.tls.key_file, path, used, c.origin),
             read_string(root, "username", c.broker.username, path, used, c.origin),
             read_string(root, "password_file", c.broker.password_file, path, used, c.origin),
             read_bool(root, "homeassistant", c.homeassistant, path, used, c.origin),
             read_string(root, "discovery_prefix", c.discovery_prefix, path, used, c.origin),
             read_number(root, "keepalive_s", keepalive, path, used, c.origin),
             read_number(root, "queue_limit", queue, path, used, c.origin),
             read_number(root, "status_interval_s", c.status_interval_s, path, used, c.origin),
             read_number(root, "reconnect_min_s", c.reconnect_min_s, path, used, c.origin),
             read_number(root, "reconnect_max_s", c.reconnect_max_s, path, used, c.origin),
             read_string(root, "log_level", c.log_level, path, used, c.origin),
         }) {
        if (!st)
            return st;
    }
    for (const auto& [k, v] : root) {
        if (!used.count(std::string(k.str())))
            return Error(EINVAL, at(path, k.source()) + ": " + std::string(k.str()) + ": unknown key");
    }
    // Ranges checked here too: an int cannot hold 1e10 for finish_bridge_config to refuse.
    for (auto [name, value, out, lo, hi] :
        { std::tuple { "keepalive_s", keepalive, &c.broker.keepalive_s, 5.0, 65535.0 },
            std::tuple { "qos", qos, &c.qos, 0.0, 1.0 },
            std::tuple { "queue_limit", queue, &c.queue_limit, 1.0, 1e6 } }) {
        if (value != std::floor(value))
            return Error(EINVAL, where(&c.origin, name) + name + ": expected an integer");
        if (value < lo || value > hi)
            return Error(EINVAL,
                where(&c.origin, name) + name + ": " + shortest(value) + " is outside "
                    + std::to_string(static_cast<int>(lo)) + ".." + std::to_string(static_cast<int>(hi)));
        *out = static_cast<int>(value);
    }
    return {};
}

Status finish_broker_settings(BrokerSettings& b, const SettingOrigins* o)
{
    auto address = parse_broker_url(b.url);
    if (!address)
        return Error(EINVAL, where(o, "broker") + address.error().message());
    b.address = *address;
    if (b.keepalive_s < 5 || b.keepalive_s > 65535)
        return Error(EINVAL,
            where(o, "keepalive_s") + "keepalive_s: " + std::to_string(b.keepalive_s)
                + " is outside 5..65535 s (libmosquitto refuses less than 5)");
    if (b.tls.cert_file.empty() != b.tls.key_file.empty())
        return Error(EINVAL, "cert_file and key_file: give both or neither");
    const bool any_tls = !b.tls.ca_file.empty() || !b.tls.cert_file.empty();
    if (any_tls && !b.address.tls)
        return Error(
            EINVAL, "ca_file/cert_file/key_file are set but the broker " + quote(b.url) + " is not mqtts://");
    for (auto [key, f] :
        { std::pair { "ca_file", &b.tls.ca_file }, std::pair { "cert_file", &b.tls.cert_file },
            std::pair { "key_file", &b.tls.key_file }, std::pair { "password_file", &b.password_file } }) {
        if (!f->empty() && !readable(*f))
            return Error::from_errno(errno, where(o, key) + key + ": cannot read " + quote(*f));
    }
    if (!b.password_file.empty() && b.username.empty())
        return Error(EINVAL, where(o, "password_file") + "password_file is set without a username");
    if (b.username.size() > 1024 || !valid_utf8(b.username) || has_control(b.username))
        return Error(EINVAL,
            where(o, "username") + "username " + quote(b.username)
                + ": UTF-8 without control characters, at most 1024 bytes");
    // Anyone on the board could read the password: say so (the bridge still starts; the file is the
    // owner's to fix).
    struct stat st { };
    if (!b.password_file.empty() && ::stat(b.password_file.c_str(), &st) == 0 && (st.st_mode & S_IROTH))
        b.warnings.push_back("password_file " + quote(b.password_file) + " is readable by every user (mode "
            + std::to_string((st.st_mode >> 6) & 7) + std::to_string((st.st_mode >> 3) & 7)
            + std::to_string(st.st_mode & 7) + "); chmod o-r it, and give it to the service's user");
    return {};
}

Status finish_bridge_config(BridgeConfig& c)
{
    const SettingOrigins* o = &c.origin;
    if (auto s = finish_broker_settings(c.broker, o); !s)
        return s;
    if (c.client_id.empty()) {
        char host[256] = {};
        if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0')
            return Error(EINVAL, "client_id: not set and the host name is unknown");
        c.client_id = host;
    }
    // UTF-8 without control characters: MQTT requires the one, and a tab reached libmosquitto as
    // "Bad file descriptor".
    if (c.client_id.size() > kMaxClientIdBytes || c.client_id.find_first_of("/+# ") != std::string::npos
        || !valid_utf8(c.client_id) || has_control(c.client_id))
        return Error(EINVAL,
            where(o, "client_id") + "client_id " + quote(c.client_id)
                + ": at most 128 bytes of UTF-8, without / + # spaces or control characters");
    if (c.prefix.empty())
        c.prefix = "acceld/" + c.client_id;
    if (!valid_topic_prefix(c.prefix))
        return Error(EINVAL,
            where(o, "prefix") + "prefix " + quote(c.prefix)
                + ": a topic of at most 256 bytes of UTF-8, without + # or control characters, not starting "
                  "with $ or /, not ending with /");
    if (!valid_topic_prefix(c.discovery_prefix))
        return Error(EINVAL,
            where(o, "discovery_prefix") + "discovery_prefix " + quote(c.discovery_prefix)
                + ": a topic of at most 256 bytes of UTF-8, without + # or control characters, not starting "
                  "with $ or /, not ending with /");
    if (!(c.rate_hz > 0 && c.rate_hz <= 3200))
        return Error(
            EINVAL, where(o, "rate_hz") + "rate_hz: " + std::to_string(c.rate_hz) + " is outside (0, 3200]");
    if (c.qos != 0 && c.qos != 1)
        return Error(EINVAL, where(o, "qos") + "qos: " + std::to_string(c.qos) + " must be 0 or 1");
    if (c.queue_limit < 1 || c.queue_limit > 1000000)
        return Error(EINVAL,
            where(o, "queue_limit") + "queue_limit: " + std::to_string(c.queue_limit)
                + " is outside 1..1000000");
    if (!(c.status_interval_s >= 1 && c.status_interval_s <= 86400))
        return Error(EINVAL,
            where(o, "status_interval_s") + "status_interval_s: " + std::to_string(c.status_interval_s)
                + " is outside 1..86400 s");
    if (!(c.reconnect_min_s >= 0.1 && c.reconnect_max_s >= c.reconnect_min_s && c.reconnect_max_s <= 3600))
        return Error(EINVAL,
            where(o, "reconnect_min_s")
                + "reconnect_min_s/reconnect_max_s: need 0.1 <= min <= max <= 3600 s");
    static const std::set<std::string> levels = { "error", "warning", "notice", "info", "debug" };
    if (!levels.count(c.log_level))
        return Error(EINVAL,
            where(o, "log_level") + "log_level " + quote(c.log_level)
                + ": one of error, warning, notice, info, debug");
    return {};
}

Result<std::string> read_password_file(const std::string& path)
{
    auto text = read_regular_file(path, kMaxPasswordFileBytes);
    if (!text)
        return text.error().with_context("the password file");
    std::string line = text->substr(0, text->find('\n'));
    if (!line.empty() && line.back() == '\r')
        line.pop_back();
    if (line.empty())
        return Error(EINVAL, "the password file " + path + " is empty");
    return line;
}

} // namespace acceld::mqtt
