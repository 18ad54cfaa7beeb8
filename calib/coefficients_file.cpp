// SPDX-License-Identifier: MIT
// JSON encoding of the coefficients; nlohmann's exceptions are caught here and become Errors.
#include "calib/coefficients_file.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <set>

#include <Eigen/Dense>
#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <sys/stat.h>
#include <unistd.h>

#include "calib/calibrator.h"
#include "common/regular_file.h"

namespace acceld::calib {
namespace {

// "YYYY-MM-DDTHH:MM:SS", optional ".fraction", then "Z" or "+HH:MM"/"-HH:MM", and nothing after.
// strptime alone is too lenient: it accepts one-digit fields and ignores what follows.
bool is_iso8601_time(std::string_view s)
{
    auto digits = [&](size_t at, size_t n) {
        if (at + n > s.size())
            return false;
        for (size_t i = at; i < at + n; ++i)
            if (s[i] < '0' || s[i] > '9')
                return false;
        return true;
    };
    auto is = [&](size_t at, char c) { return at < s.size() && s[at] == c; };
    if (!(digits(0, 4) && is(4, '-') && digits(5, 2) && is(7, '-') && digits(8, 2) && is(10, 'T')
            && digits(11, 2) && is(13, ':') && digits(14, 2) && is(16, ':') && digits(17, 2)))
        return false;
    std::tm tm {};
    const std::string head(s.substr(0, 19));
    const char* end = strptime(head.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
    if (end == nullptr || *end != '\0')
        return false;
    size_t at = 19;
    if (is(at, '.')) {
        ++at;
        const size_t first = at;
        while (digits(at, 1))
            ++at;
        if (at == first)
            return false;
    }
    if (is(at, 'Z'))
        return at + 1 == s.size();
    if (is(at, '+') || is(at, '-'))
        return digits(at + 1, 2) && is(at + 3, ':') && digits(at + 4, 2) && at + 6 == s.size();
    return false;
}

using nlohmann::json;

Error bad(std::string_view source, const std::string& field, const std::string& what)
{
    return Error(EINVAL, std::string(source) + ": " + field + ": " + what);
}

// A finite number at j[key], or an error naming `field`.
Result<double> number_at(const json& j, std::string_view source, const std::string& field)
{
    if (j.is_null())
        return bad(source, field, "not a finite number");
    if (!j.is_number())
        return bad(source, field, std::string("expected a number, found ") + j.type_name());
    const double v = j.get<double>();
    if (!std::isfinite(v))
        return bad(source, field, "not a finite number");
    return v;
}

Result<const json*> member(
    const json& obj, std::string_view source, const std::string& prefix, const char* key)
{
    const auto it = obj.find(key);
    if (it == obj.end())
        return bad(source, prefix + key, "missing");
    return &*it;
}

Status check_keys(
    const json& obj, std::string_view source, const std::string& prefix, const std::set<std::string>& known)
{
    for (const auto& [key, value] : obj.items()) {
        (void)value;
        if (!known.count(key))
            return bad(source, prefix + key, "unknown field");
    }
    return {};
}

} // namespace

std::string iso8601_utc(int64_t unix_seconds)
{
    const auto t = static_cast<time_t>(unix_seconds);
    std::tm tm {};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string to_json_text(const CoefficientsFile& f)
{
    json j;
    j["format"] = kCoefficientsFormat;
    j["version"] = kCoefficientsVersion;
    j["sensor"] = { { "bus", f.sensor.bus }, { "address", f.sensor.address }, { "devid", f.sensor.devid },
        { "range_g", f.sensor.range_g }, { "full_resolution", f.sensor.full_resolution },
        { "lsb_per_g", f.sensor.lsb_per_g } };
    if (!f.sensor.iio_name.empty()) {
        j["sensor"]["iio_name"] = f.sensor.iio_name;
        j["sensor"]["iio_scale"] = f.sensor.iio_scale;
    }
    j["created"] = f.created;
    j["method"] = f.method;
    j["residual_g"] = f.residual_g;
    j["samples"] = f.samples;
    j["poses"] = f.poses;
    j["units"] = f.units;
    json matrix = json::array();
    for (int r = 0; r < 3; ++r)
        matrix.push_back({ f.coefficients.K(r, 0), f.coefficients.K(r, 1), f.coefficients.K(r, 2) });
    j["matrix"] = matrix;
    j["bias"] = { f.coefficients.b.x(), f.coefficients.b.y(), f.coefficients.b.z() };
    if (!f.standard_errors.empty())
        j["standard_errors_physical"] = physical_errors_json(f.standard_errors);
    return j.dump(2) + "\n";
}

Result<CoefficientsFile> parse_coefficients(std::string_view text, std::string_view source)
{
    if (text.size() > kMaxCoefficientsBytes)
        return Error(EFBIG, std::string(source) + ": larger than 1 MiB, not a coefficient file");
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        // nlohmann quotes the token it stopped at, which may be megabytes long.
        std::string why = e.what();
        if (why.size() > 200)
            why = why.substr(0, 200) + "...";
        return Error(EINVAL, std::string(source) + ": not valid JSON (" + why + ")");
    }
    if (!j.is_object())
        return bad(source, "(top level)", "expected an object");
    if (auto s = check_keys(j, source, "",
            { "format", "version", "sensor", "created", "method", "residual_g", "samples", "poses", "units",
                "matrix", "bias", "standard_errors_physical" });
        !s)
        return s.error();

    CoefficientsFile f;
    auto string_field
        = [&](const json& obj, const std::string& prefix, const char* key) -> Result<std::string> {
        auto m = member(obj, source, prefix, key);
        if (!m)
            return m.error();
        if (!(*m)->is_string())
            return bad(source, prefix + key, std::string("expected a string, found ") + (*m)->type_name());
        return (*m)->get<std::string>();
    };
    auto int_field = [&](const json& obj, const std::string& prefix, const char* key, int64_t lo,
                         int64_t hi) -> Result<int64_t> {
        auto m = member(obj, source, prefix, key);
        if (!m)
            return m.error();
        if (!(*m)->is_number_integer())
            return bad(source, prefix + key, std::string("expected an integer, found ") + (*m)->type_name());
        const auto v = (*m)->get<int64_t>();
        if (v < lo || v > hi)
            return bad(source, prefix + key,
                std::to_string(v) + " out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        return v;
    };

    auto format = string_field(j, "", "format");
    if (!format)
        return format.error();
    if (*format != kCoefficientsFormat)
        return bad(source, "format",
            quoted_excerpt(*format) + " is not \"" + std::string(kCoefficientsFormat) + "\"");
    auto version = int_field(j, "", "version", 0, 1'000'000);
    if (!version)
        return version.error();
    if (*version != kCoefficientsVersion)
        return bad(source, "version",
            std::to_string(*version) + " is not supported (this build reads version "
                + std::to_string(kCoefficientsVersion) + ")");

    auto sensor = member(j, source, "", "sensor");
    if (!sensor)
        return sensor.error();
    const json& s = **sensor;
    if (!s.is_object())
        return bad(source, "sensor", std::string("expected an object, found ") + s.type_name());
    if (auto k = check_keys(s, source, "sensor.",
            { "bus", "address", "devid", "range_g", "full_resolution", "lsb_per_g", "iio_name",
                "iio_scale" });
        !k)
        return k.error();
    // A device read through a kernel driver: its IIO name and scale, both or neither; address, DEVID and
    // range may then be unknown (-1, -1, 0).
    const bool iio = s.contains("iio_name") || s.contains("iio_scale");
    auto short_string = [&](const char* key, std::string& out) -> Status {
        auto v = string_field(s, "sensor.", key);
        if (!v)
            return v.error();
        if (v->empty() || v->size() > 64)
            return bad(source, std::string("sensor.") + key, "must be 1 to 64 characters");
        out = *v;
        return {};
    };
    if (iio) {
        if (auto k = short_string("iio_name", f.sensor.iio_name); !k)
            return k.error();
        if (auto k = short_string("iio_scale", f.sensor.iio_scale); !k)
            return k.error();
    }
    auto bus = string_field(s, "sensor.", "bus");
    if (!bus)
        return bus.error();
    f.sensor.bus = *bus;
    auto address = int_field(s, "sensor.", "address", iio ? -1 : 0, 127);
    if (!address)
        return address.error();
    f.sensor.address = static_cast<int>(*address);
    auto devid = int_field(s, "sensor.", "devid", iio ? -1 : 0, 255);
    if (!devid)
        return devid.error();
    f.sensor.devid = static_cast<int>(*devid);
    auto range = int_field(s, "sensor.", "range_g", iio ? 0 : 2, iio ? 1000 : 16);
    if (!range)
        return range.error();
    if (!iio && *range != 2 && *range != 4 && *range != 8 && *range != 16)
        return bad(source, "sensor.range_g", std::to_string(*range) + " is not one of 2, 4, 8, 16");
    f.sensor.range_g = static_cast<int>(*range);
    auto fr = member(s, source, "sensor.", "full_resolution");
    if (!fr)
        return fr.error();
    if (!(*fr)->is_boolean())
        return bad(source, "sensor.full_resolution",
            std::string("expected true or false, found ") + (*fr)->type_name());
    f.sensor.full_resolution = (*fr)->get<bool>();
    auto lsb = member(s, source, "sensor.", "lsb_per_g");
    if (!lsb)
        return lsb.error();
    auto lsb_v = number_at(**lsb, source, "sensor.lsb_per_g");
    if (!lsb_v)
        return lsb_v.error();
    if (!(*lsb_v > 0))
        return bad(source, "sensor.lsb_per_g", "must be positive");
    if (!(*lsb_v >= kMinLsbPerG && *lsb_v <= kMaxLsbPerG))
        return bad(source, "sensor.lsb_per_g",
            std::to_string(*lsb_v) + " out of range [" + std::to_string(kMinLsbPerG) + ", "
                + std::to_string(kMaxLsbPerG) + "]");
    f.sensor.lsb_per_g = *lsb_v;

    auto created = string_field(j, "", "created");
    if (!created)
        return created.error();
    if (!is_iso8601_time(*created))
        return bad(
            source, "created", quoted_excerpt(*created) + " is not an ISO-8601 time (2026-12-14T01:44:03Z)");
    f.created = *created;
    auto method = string_field(j, "", "method");
    if (!method)
        return method.error();
    if (!parse_method(*method))
        return bad(
            source, "method", quoted_excerpt(*method) + " is not a method (auto, pso, pso12, six-position)");
    f.method = *method;
    auto residual = member(j, source, "", "residual_g");
    if (!residual)
        return residual.error();
    auto residual_v = number_at(**residual, source, "residual_g");
    if (!residual_v)
        return residual_v.error();
    if (*residual_v < 0)
        return bad(source, "residual_g", "negative");
    if (*residual_v > kMaxResidualG) {
        char why[160];
        std::snprintf(why, sizeof why, "%g g is not what a fit leaves (at most %g g): recalibrate",
            *residual_v, kMaxResidualG);
        return bad(source, "residual_g", why);
    }
    f.residual_g = *residual_v;
    auto samples = int_field(j, "", "samples", 0, int64_t { 1 } << 48);
    if (!samples)
        return samples.error();
    f.samples = static_cast<size_t>(*samples);
    auto poses = int_field(j, "", "poses", 0, 1'000'000);
    if (!poses)
        return poses.error();
    f.poses = static_cast<size_t>(*poses);
    auto units = string_field(j, "", "units");
    if (!units)
        return units.error();
    if (*units != "counts" && *units != "g" && *units != "m/s^2")
        return bad(source, "units", quoted_excerpt(*units) + " is not one of counts, g, m/s^2");
    f.units = *units;

    auto matrix = member(j, source, "", "matrix");
    if (!matrix)
        return matrix.error();
    if (!(*matrix)->is_array() || (*matrix)->size() != 3)
        return bad(source, "matrix", "expected 3 rows of 3 numbers");
    for (size_t r = 0; r < 3; ++r) {
        const json& row = (**matrix)[r];
        const std::string rname = "matrix[" + std::to_string(r) + "]";
        if (!row.is_array() || row.size() != 3)
            return bad(source, rname, "expected a row of 3 numbers");
        for (size_t c = 0; c < 3; ++c) {
            auto v = number_at(row[c], source, rname + "[" + std::to_string(c) + "]");
            if (!v)
                return v.error();
            f.coefficients.K(static_cast<int>(r), static_cast<int>(c)) = *v;
        }
    }
    auto bias = member(j, source, "", "bias");
    if (!bias)
        return bias.error();
    if (!(*bias)->is_array() || (*bias)->size() != 3)
        return bad(source, "bias", "expected 3 numbers");
    for (size_t i = 0; i < 3; ++i) {
        auto v = number_at((**bias)[i], source, "bias[" + std::to_string(i) + "]");
        if (!v)
            return v.error();
        f.coefficients.b(static_cast<int>(i)) = *v;
    }
    if (const auto se = j.find("standard_errors_physical"); se != j.end()) {
        auto errors = parse_physical_errors(*se, "standard_errors_physical");
        if (!errors)
            return Error(EINVAL, std::string(source) + ": " + errors.error().message());
        f.standard_errors = std::move(errors.value());
    }
    const auto sv = f.coefficients.K.jacobiSvd().singularValues();
    const double cond = sv(2) > 0 ? sv(0) / sv(2) : std::numeric_limits<double>::infinity();
    if (!(cond <= kMaxMatrixCondition))
        return bad(source, "matrix",
            "singular or ill-conditioned (condition number " + std::to_string(cond) + ", at most "
                + std::to_string(static_cast<int>(kMaxMatrixCondition)) + "): recalibrate");
    // Finite is not enough: K = 1e45 is well conditioned and turns every reading into an overflow. An
    // ADXL345's sensitivity is within 10 % of nominal, so K's mean scale, in g per unit of h, is within
    // a factor of kMaxScaleFactor of 1/lsb_per_g (counts), 1 (g) or 1/9.80665 (m/s^2).
    const double nominal
        = f.units == "counts" ? 1.0 / f.sensor.lsb_per_g : (f.units == "g" ? 1.0 : 1.0 / 9.80665);
    const double scale = sv.mean();
    if (!(scale >= nominal / kMaxScaleFactor && scale <= nominal * kMaxScaleFactor))
        return bad(source, "matrix",
            "scale " + std::to_string(scale) + " g per unit is not within a factor of "
                + std::to_string(static_cast<int>(kMaxScaleFactor)) + " of the nominal "
                + std::to_string(nominal) + " for units " + f.units + ": recalibrate");
    for (int i = 0; i < 3; ++i) {
        if (!(std::abs(f.coefficients.b(i)) * nominal <= kMaxBiasG))
            return bad(source, "bias[" + std::to_string(i) + "]",
                std::to_string(f.coefficients.b(i)) + " is more than "
                    + std::to_string(static_cast<int>(kMaxBiasG)) + " g away from zero: recalibrate");
    }
    return f;
}

Status save_coefficients(const std::string& path, const CoefficientsFile& file, SaveTarget target)
{
    return save_file(path, to_json_text(file), target);
}

int remove_interrupted_saves(const std::string& path)
{
    const std::filesystem::path file(path);
    const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : ".";
    const std::string prefix = std::filesystem::path(save_temporary_prefix(path)).filename().string();
    std::error_code ec;
    int removed = 0;
    for (auto it = std::filesystem::directory_iterator(dir, ec);
         !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const bool temporary = name.size() == prefix.size() + 6 && name.compare(0, prefix.size(), prefix) == 0
            && std::all_of(name.begin() + static_cast<std::ptrdiff_t>(prefix.size()), name.end(),
                [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; });
        std::error_code rm;
        if (temporary && it->is_regular_file(rm) && std::filesystem::remove(it->path(), rm))
            ++removed;
    }
    return removed;
}

Result<CoefficientsFile> load_coefficients(const std::string& path)
{
    auto text = read_regular_file(path, kMaxCoefficientsBytes);
    if (!text)
        return text.error();
    return parse_coefficients(*text, path);
}

} // namespace acceld::calib
