// SPDX-License-Identifier: MIT
// See physical_errors.h.
#include "calib/physical_errors.h"

#include <cerrno>
#include <cmath>
#include <cstdio>

namespace acceld::calib {
namespace {

using json = nlohmann::json;

constexpr ErrorKind kKinds[] = { ErrorKind::kBias, ErrorKind::kScale, ErrorKind::kCross };

std::string_view unit_of(ErrorKind kind)
{
    switch (kind) {
    case ErrorKind::kBias:
        return "mg";
    case ErrorKind::kScale:
        return "ppm";
    case ErrorKind::kCross:
        break;
    }
    return "mrad";
}

std::string_view word_of(ErrorKind kind)
{
    switch (kind) {
    case ErrorKind::kBias:
        return "bias";
    case ErrorKind::kScale:
        return "scale";
    case ErrorKind::kCross:
        break;
    }
    return "cross";
}

bool is_axis(char c)
{
    return c == 'x' || c == 'y' || c == 'z';
}

std::string three_digits(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
}

// "bias x, y" / "cross xy": a parameter by its readable name.
std::string readable_name(std::string_view name)
{
    ErrorKind kind {};
    std::string axes;
    if (!classify_parameter(name, kind, axes))
        return std::string(name);
    return std::string(word_of(kind)) + " " + axes;
}

} // namespace

std::string_view error_kind_key(ErrorKind kind)
{
    switch (kind) {
    case ErrorKind::kBias:
        return "bias_mg";
    case ErrorKind::kScale:
        return "scale_ppm";
    case ErrorKind::kCross:
        break;
    }
    return "cross_mrad";
}

bool classify_parameter(std::string_view name, ErrorKind& kind, std::string& axes)
{
    static constexpr char kAxis[] = { 'x', 'y', 'z' };
    if (name.size() == 3 && name[0] == 'b' && name[1] == '_' && is_axis(name[2])) {
        kind = ErrorKind::kBias;
        axes = std::string(1, name[2]);
        return true;
    }
    if (name.size() == 4 && name[0] == 'K' && name[1] == '_' && name[2] >= '0' && name[2] <= '2'
        && name[3] >= '0' && name[3] <= '2') {
        const int j = name[2] - '0', k = name[3] - '0';
        kind = j == k ? ErrorKind::kScale : ErrorKind::kCross;
        axes = j == k ? std::string(1, kAxis[j]) : std::string { kAxis[j], kAxis[k] };
        return true;
    }
    return false;
}

std::vector<PhysicalError> physical_errors(const std::vector<const char*>& names,
    const std::vector<double>& standard_errors, const std::vector<bool>& fitted, double raw_per_g)
{
    std::vector<PhysicalError> out;
    if (!(raw_per_g > 0) || !std::isfinite(raw_per_g))
        return out;
    for (size_t i = 0; i < names.size() && i < standard_errors.size(); ++i) {
        if (!fitted.empty() && (i >= fitted.size() || !fitted[i]))
            continue;
        PhysicalError e;
        if (!classify_parameter(names[i], e.kind, e.axes))
            continue;
        const double se = standard_errors[i];
        // b in raw units: / raw_per_g is g. K in g per raw unit: x raw_per_g is relative to the scale.
        e.value = e.kind == ErrorKind::kBias ? 1e3 * se / raw_per_g
            : e.kind == ErrorKind::kScale    ? 1e6 * se * raw_per_g
                                             : 1e3 * se * raw_per_g;
        out.push_back(e);
    }
    return out;
}

json physical_errors_json(const std::vector<PhysicalError>& errors)
{
    json out = json::object();
    for (const PhysicalError& e : errors)
        out[std::string(error_kind_key(e.kind))][e.axes] = e.value;
    return out;
}

Result<std::vector<PhysicalError>> parse_physical_errors(const json& j, const std::string& prefix)
{
    auto bad = [&](const std::string& where, const std::string& what) {
        return Error(EINVAL, prefix + where + ": " + what);
    };
    if (!j.is_object())
        return bad("", std::string("expected an object, found ") + j.type_name());
    std::vector<PhysicalError> out;
    for (const auto& [key, values] : j.items()) {
        const ErrorKind* kind = nullptr;
        for (const ErrorKind& k : kKinds)
            if (key == error_kind_key(k))
                kind = &k;
        if (!kind)
            return bad("." + key, "unknown field");
        if (!values.is_object())
            return bad("." + key, std::string("expected an object, found ") + values.type_name());
        const size_t letters = *kind == ErrorKind::kCross ? 2 : 1;
        for (const auto& [axes, value] : values.items()) {
            const std::string where = "." + key + "." + axes;
            bool ok = axes.size() == letters;
            for (char c : axes)
                ok = ok && is_axis(c);
            if (letters == 2 && ok && axes[0] == axes[1])
                ok = false;
            if (!ok)
                return bad(where, "unknown field");
            if (!value.is_number())
                return bad(where, std::string("expected a number, found ") + value.type_name());
            const double v = value.get<double>();
            if (!std::isfinite(v) || v < 0)
                return bad(where, "not a finite non-negative number");
            out.push_back({ *kind, axes, v });
        }
    }
    return out;
}

std::string describe_physical_errors(const std::vector<PhysicalError>& errors)
{
    std::string out;
    for (const ErrorKind kind : kKinds) {
        std::string part;
        for (const PhysicalError& e : errors)
            if (e.kind == kind)
                part += " " + e.axes + " " + three_digits(e.value);
        if (part.empty())
            continue;
        out += (out.empty() ? "" : ", ") + std::string(word_of(kind)) + part + " "
            + std::string(unit_of(kind));
    }
    return out;
}

std::string describe_standard_errors(const json& object)
{
    if (!object.is_object())
        return "";
    std::string line;
    const auto physical = object.find("standard_errors_physical");
    if (physical != object.end()) {
        const auto errors = parse_physical_errors(*physical, "standard_errors_physical");
        if (errors)
            line = describe_physical_errors(*errors);
    }
    const auto raw = object.find("standard_errors");
    if (line.empty() && raw != object.end() && raw->is_object()) {
        for (const auto& [name, value] : raw->items())
            if (value.is_number())
                line += (line.empty() ? "" : " ") + name + " " + three_digits(value.get<double>());
    }
    std::string held;
    const auto states = object.find("parameter_states");
    if (states != object.end() && states->is_object()) {
        for (const auto& [name, state] : states->items())
            if (state.is_string() && state.get<std::string>() != "fitted")
                held += (held.empty() ? "" : ", ") + readable_name(name) + " " + state.get<std::string>();
    }
    if (line.empty() && held.empty())
        return "";
    std::string out = "standard errors";
    const auto condition = object.find("condition");
    if (condition != object.end() && condition->is_number())
        out += " (condition " + three_digits(condition->get<double>()) + ")";
    out += ": " + (line.empty() ? std::string("none") : line);
    if (!held.empty())
        out += "; " + held;
    return out + "\n";
}

} // namespace acceld::calib
