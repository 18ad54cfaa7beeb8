// SPDX-License-Identifier: MIT
// See level_store.h.
#include "daemon/level_store.h"

#include <cerrno>
#include <cmath>
#include <cstdio>

#include <sys/stat.h>

#include "common/regular_file.h"
#include "daemon/calibration_store.h"
#include "protocol/replies.h"

namespace acceld::daemon {
namespace {

using json = nlohmann::json;

json vec_json(const Eigen::Vector3d& v)
{
    return { v.x(), v.y(), v.z() };
}

json angles_json(const calib::TiltAngles& a)
{
    return { { "pitch_deg", a.pitch_deg }, { "roll_deg", a.roll_deg }, { "pitch_se_deg", a.pitch_se_deg },
        { "roll_se_deg", a.roll_se_deg } };
}

// nlohmann's typed access throws on a wrong type; the parser below turns that into the file's error.
Eigen::Vector3d vec_of(const json& j, const std::string& field)
{
    if (!j.is_array() || j.size() != 3)
        throw std::invalid_argument(field + ": expected an array of 3 numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
        if (!j[static_cast<size_t>(i)].is_number())
            throw std::invalid_argument(field + ": expected an array of 3 numbers");
        v[i] = j[static_cast<size_t>(i)].get<double>();
    }
    if (!v.allFinite())
        throw std::invalid_argument(field + ": not finite");
    return v;
}

void only_keys(const json& j, const std::string& prefix, std::initializer_list<const char*> keys)
{
    if (!j.is_object())
        throw std::invalid_argument(prefix + ": expected an object");
    for (const auto& [k, v] : j.items()) {
        (void)v;
        bool known = false;
        for (const char* key : keys)
            known = known || k == key;
        if (!known)
            throw std::invalid_argument(prefix + k + ": unknown field");
    }
    for (const char* key : keys) {
        if (!j.contains(key))
            throw std::invalid_argument(prefix + key + ": missing");
    }
}

} // namespace

std::string calibration_words(const calib::CoefficientsFile* calibration)
{
    return calibration ? calibration->method + ", " + calibration->created : "uncalibrated";
}

std::string level_json_text(const LevelRecord& r, const calib::TiltReference* solved)
{
    json j;
    j["format"] = kLevelFormat;
    j["version"] = kLevelVersion;
    j["method"] = calib::zero_method_name(r.method);
    j["created"] = r.created;
    j["made_under"] = r.made_under;
    j["sensor"] = { { "bus", r.sensor.bus }, { "address", r.sensor.address }, { "devid", r.sensor.devid },
        { "range_g", r.sensor.range_g }, { "full_resolution", r.sensor.full_resolution },
        { "lsb_per_g", r.sensor.lsb_per_g } };
    json captures = json::array();
    for (const auto& c : r.captures)
        captures.push_back(
            { { "mean_counts", vec_json(c.mean_counts) }, { "se_counts", vec_json(c.se_counts) },
                { "samples", c.samples }, { "duration_s", c.duration_s } });
    j["captures"] = captures;
    // For people reading the file; the daemon recomputes it from the captures.
    if (solved) {
        json s = { { "offset", angles_json(solved->offset) } };
        if (solved->surface)
            s["surface"] = angles_json(*solved->surface);
        j["as_saved"] = s;
    }
    return j.dump(2) + "\n";
}

Result<LevelRecord> parse_level(std::string_view text, std::string_view source)
{
    const std::string where(source);
    if (text.size() > kMaxLevelBytes)
        return Error(EFBIG, where + ": larger than 64 KiB, not a level reference");
    try {
        const json j = json::parse(text);
        if (!j.is_object())
            throw std::invalid_argument("(top level): expected an object");
        for (const auto& [k, v] : j.items()) {
            (void)v;
            if (k != "format" && k != "version" && k != "method" && k != "created" && k != "made_under"
                && k != "sensor" && k != "captures" && k != "as_saved")
                throw std::invalid_argument(k + ": unknown field");
        }
        for (const char* k :
            { "format", "version", "method", "created", "made_under", "sensor", "captures" }) {
            if (!j.contains(k))
                throw std::invalid_argument(std::string(k) + ": missing");
        }
        if (j["format"].get<std::string>() != kLevelFormat)
            throw std::invalid_argument("format: not \"" + std::string(kLevelFormat) + "\"");
        if (j["version"].get<int>() != kLevelVersion)
            throw std::invalid_argument(
                "version: not supported (this build reads version " + std::to_string(kLevelVersion) + ")");
        LevelRecord r;
        const auto method = calib::parse_zero_method(j["method"].get<std::string>());
        if (!method)
            throw std::invalid_argument("method: not relative, level_surface or reversal");
        r.method = *method;
        r.created = j["created"].get<std::string>();
        r.made_under = j["made_under"].get<std::string>();
        const json& s = j["sensor"];
        only_keys(s, "sensor.", { "bus", "address", "devid", "range_g", "full_resolution", "lsb_per_g" });
        r.sensor.bus = s["bus"].get<std::string>();
        r.sensor.address = s["address"].get<int>();
        r.sensor.devid = s["devid"].get<int>();
        r.sensor.range_g = s["range_g"].get<int>();
        r.sensor.full_resolution = s["full_resolution"].get<bool>();
        r.sensor.lsb_per_g = s["lsb_per_g"].get<double>();
        if (!(r.sensor.lsb_per_g > 0) || !std::isfinite(r.sensor.lsb_per_g))
            throw std::invalid_argument("sensor.lsb_per_g: must be positive");
        if (!j["captures"].is_array())
            throw std::invalid_argument("captures: expected an array");
        for (const auto& c : j["captures"]) {
            only_keys(c, "captures[].", { "mean_counts", "se_counts", "samples", "duration_s" });
            calib::StillCapture cap;
            cap.mean_counts = vec_of(c["mean_counts"], "captures[].mean_counts");
            cap.se_counts = vec_of(c["se_counts"], "captures[].se_counts");
            cap.samples = c["samples"].get<size_t>();
            cap.duration_s = c["duration_s"].get<double>();
            if (cap.se_counts.minCoeff() < 0 || !std::isfinite(cap.duration_s))
                throw std::invalid_argument("captures[]: negative error or duration not finite");
            r.captures.push_back(cap);
        }
        const size_t wanted = r.method == calib::ZeroMethod::kReversal ? 2 : 1;
        if (r.captures.size() != wanted)
            throw std::invalid_argument("captures: " + std::to_string(r.captures.size()) + " for "
                + std::string(calib::zero_method_name(r.method)) + ", which takes " + std::to_string(wanted));
        return r;
    } catch (const json::exception& e) {
        std::string why = e.what();
        if (why.size() > 200)
            why = why.substr(0, 200) + "...";
        return Error(EINVAL, where + ": " + why);
    } catch (const std::invalid_argument& e) {
        return Error(EINVAL, where + ": " + e.what());
    }
}

LevelStore::LevelStore(std::string state_dir, const Eigen::Matrix3d& mount, calib::ReferenceOptions options)
    : state_dir_(std::move(state_dir))
    , path_(state_dir_ + "/level.json")
    , mount_(mount)
    , options_(options)
{
}

bool LevelStore::CalibrationKey::operator==(const CalibrationKey& o) const
{
    return calibrated == o.calibrated
        && (!calibrated || (coefficients.K == o.coefficients.K && coefficients.b == o.coefficients.b));
}

LevelStore::CalibrationKey LevelStore::key_of(const calib::CoefficientsFile* calibration)
{
    CalibrationKey k;
    k.calibrated = calibration != nullptr;
    if (calibration)
        k.coefficients = calibration->coefficients;
    return k;
}

std::string LevelStore::apply(const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration)
{
    applied_.reset();
    key_ = key_of(calibration);
    sensor_ = sensor;
    devid_seen_ = sensor.devid;
    if (!record_)
        return "no reference";
    if (const std::string why = identity_mismatch(record_->sensor, sensor); !why.empty())
        return "it was made on another sensor: " + why;
    auto solved = calib::solve_reference(record_->method, record_->captures,
        calibration ? &calibration->coefficients : nullptr, sensor.lsb_per_g, mount_, options_);
    if (!solved)
        return solved.error().message();
    applied_ = std::move(*solved);
    return "";
}

std::string LevelStore::load(const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration)
{
    if (const int removed = calib::remove_interrupted_saves(path_); removed > 0)
        report_ = "removed " + std::to_string(removed) + " temporary file(s) of an interrupted save; ";
    else
        report_.clear();
    auto text = read_regular_file(path_, kMaxLevelBytes);
    if (!text && text.error().code() == ENOENT) {
        record_.reset();
        apply(sensor, calibration);
        report_ += "no zero reference (" + path_ + "): angles are the device frame's";
        return report_;
    }
    if (!text && text.error().code() != EFBIG) {
        // Not read: nothing says the file is bad; what is in force stays.
        report_ += "cannot read " + path_ + ": " + text.error().message() + "; the file is left in place";
        return report_;
    }
    auto parsed = text ? parse_level(*text, path_) : Result<LevelRecord>(text.error());
    if (!parsed) {
        record_.reset();
        apply(sensor, calibration);
        auto aside = set_aside(path_);
        report_ += "corrupt zero reference: " + parsed.error().message() + "; "
            + (aside ? "kept as " + *aside : "could not move it aside (" + aside.error().message() + ")")
            + "; angles are the device frame's";
        return report_;
    }
    record_ = std::move(*parsed);
    const std::string why = apply(sensor, calibration);
    report_ += why.empty() ? "zero reference loaded from " + path_ + " ("
            + std::string(calib::zero_method_name(record_->method)) + ", " + record_->created + ")"
                           : "zero reference " + path_ + " not applied: " + why;
    return report_;
}

std::optional<std::string> LevelStore::follow(
    const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration)
{
    if (key_of(calibration) == key_ && sensor.devid == devid_seen_)
        return std::nullopt;
    const bool calibration_changed = !(key_of(calibration) == key_);
    if (!record_) {
        key_ = key_of(calibration);
        sensor_ = sensor;
        devid_seen_ = sensor.devid;
        return std::nullopt;
    }
    const std::optional<calib::TiltReference> before = applied_;
    const std::string why = apply(sensor, calibration);
    if (!why.empty()) {
        report_ = "zero reference withdrawn: " + why;
        return before ? std::optional<std::string>(report_) : std::nullopt;
    }
    if (!calibration_changed && before)
        return std::nullopt;
    char buf[240];
    std::snprintf(buf, sizeof buf,
        "zero reference recomputed from its captures under the calibration now in force (%s): offset "
        "pitch %.3f roll %.3f degrees",
        calibration_words(calibration).c_str(), applied_->offset.pitch_deg, applied_->offset.roll_deg);
    report_ = buf;
    if (before) {
        std::snprintf(
            buf, sizeof buf, " (was %.3f, %.3f)", before->offset.pitch_deg, before->offset.roll_deg);
        report_ += buf;
    }
    return report_;
}

std::optional<std::string> LevelStore::follow(const calib::CoefficientsFile* calibration)
{
    if (key_of(calibration) == key_)
        return std::nullopt;
    return follow(sensor_, calibration);
}

Status LevelStore::save_and_apply(const LevelRecord& record, const calib::TiltReference& solved)
{
    if (::mkdir(state_dir_.c_str(), 0755) != 0 && errno != EEXIST)
        return Error::from_errno(errno, "creating the state directory " + state_dir_);
    if (auto s = save_file(path_, level_json_text(record, &solved), SaveTarget::kRegularFileOnly); !s)
        return s.error().with_context("saving " + path_);
    record_ = record;
    applied_ = solved;
    sensor_ = record.sensor;
    report_ = "zero reference saved to " + path_ + " (" + std::string(calib::zero_method_name(record.method))
        + ", " + record.created + ")";
    return {};
}

Status LevelStore::clear()
{
    std::string warning;
    if (auto s = remove_file(path_, &warning); !s)
        return Error(s.error().code(), s.error().message() + " (the zero reference in force is unchanged)");
    record_.reset();
    applied_.reset();
    report_
        = "zero reference cleared: angles are the device frame's" + (warning.empty() ? "" : "; " + warning);
    return {};
}

json LevelStore::to_json(std::optional<bool> saved, std::optional<protocol::LevelSessionReport> session) const
{
    protocol::LevelReply reply;
    reply.saved = saved;
    reply.session = std::move(session);
    reply.applied = applied_.has_value();
    reply.path = path_;
    reply.report = report_;
    if (record_) {
        reply.method = std::string(calib::zero_method_name(record_->method));
        reply.created = record_->created;
        reply.made_under = record_->made_under;
    }
    reply.reference = applied_ ? &*applied_ : nullptr;
    return protocol::level_object(reply);
}

} // namespace acceld::daemon
