// SPDX-License-Identifier: MIT
// Text forms of a noise analysis. The SVG has no scripts or external references, as svg_report's.
#include "calib/noise_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "calib/svg_report.h"

namespace acceld::calib {
namespace {

constexpr double kStandardGravity = 9.80665;
constexpr std::array<const char*, 3> kAxisNames = { "x", "y", "z" };
constexpr std::array<const char*, 3> kColours = { "#d62728", "#2ca02c", "#1f77b4" };
// ADXL345 datasheet Rev E: noise at 100 Hz ODR, LSB rms, and the full-resolution scale.
constexpr std::array<double, 3> kDatasheetNoiseLsb = { 0.75, 0.75, 1.1 };
constexpr double kFullResolutionG = 0.0039;

[[gnu::format(printf, 1, 2)]] std::string format(const char* fmt, ...)
{
    char buf[64];
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, args);
    va_end(args);
    return buf;
}

// "300.1 ug/sqrt(Hz) +-1 %" or "-" when absent.
std::string figure_text(const NoiseFigure& f, const char* unit)
{
    if (!f.value)
        return "-";
    std::string s = (f.bound ? "< " : "") + format("%.1f", *f.value * 1e6) + " " + unit;
    s += " +-" + format("%.0f", 100 * f.error_fraction) + "%";
    return s;
}

std::string range_text(const NoiseFigure& f)
{
    if (!f.value)
        return "";
    return format("%.3g", f.tau_lo_s) + ".." + format("%.3g", f.tau_hi_s) + " s";
}

nlohmann::json figure_json(const NoiseFigure& f)
{
    nlohmann::json j;
    j["value"] = f.value ? nlohmann::json(*f.value) : nlohmann::json(nullptr);
    j["bound"] = f.bound;
    j["tau_s"] = nlohmann::json::array({ f.tau_lo_s, f.tau_hi_s });
    j["points"] = f.points;
    j["error"] = f.error_fraction;
    return j;
}

nlohmann::json optional_json(const std::optional<double>& v)
{
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

} // namespace

DatasheetNoise datasheet_noise(double rate_hz, int range_g, bool full_resolution)
{
    DatasheetNoise d;
    d.rate_hz = rate_hz > 0 ? rate_hz : 100.0;
    d.range_g = range_g;
    d.full_resolution = full_resolution;
    d.lsb_g = full_resolution ? kFullResolutionG : kFullResolutionG * std::max(1, range_g / 2);
    for (int k = 0; k < 3; ++k) {
        const double noise_100hz = kDatasheetNoiseLsb[static_cast<size_t>(k)] * kFullResolutionG;
        d.density(k) = noise_100hz / std::sqrt(100.0);
        const double rms = d.density(k) * std::sqrt(d.rate_hz);
        // Rounding to a coarser count adds its own white noise.
        const double rounding = d.lsb_g > kFullResolutionG ? d.lsb_g / std::sqrt(12.0) : 0.0;
        d.sample_rms(k) = std::hypot(rms, rounding);
    }
    return d;
}

std::string noise_table(const NoiseAnalysis& a, const DatasheetNoise& d)
{
    std::string out;
    out += a.source + ": " + std::to_string(a.samples) + " samples, " + format("%.1f", a.duration_s)
        + " s at " + format("%.2f", a.rate_hz) + " Hz (" + std::string(units_name(a.units)) + "), still "
        + format("%.1f", 100 * a.still_fraction) + " %\n";
    char line[256];
    std::snprintf(line, sizeof line, "%-4s %-28s %-30s %-28s %10s\n", "axis", "noise density (tau 1 s)",
        "bias instability", "random walk (tau 3 s)", "rms");
    out += line;
    for (size_t k = 0; k < 3; ++k) {
        const AxisNoise& x = a.axes[k];
        std::snprintf(line, sizeof line, "%-4s %-28s %-30s %-28s %7.3f mg\n", kAxisNames[k],
            figure_text(x.noise_density, "ug/sqrt(Hz)").c_str(),
            figure_text(x.bias_instability, "ug").c_str(), figure_text(x.random_walk, "ug/sqrt(s)").c_str(),
            x.sample_rms * 1e3);
        out += line;
        std::snprintf(line, sizeof line, "%-4s %-28s %-30s %-28s\n", "", range_text(x.noise_density).c_str(),
            (range_text(x.bias_instability) + format(", floor %.3g s", x.floor_tau_s)).c_str(),
            range_text(x.random_walk).c_str());
        out += line;
    }
    std::snprintf(line, sizeof line,
        "datasheet (ADXL345 at %.4g Hz, +-%d g, %s): density %.0f/%.0f/%.0f ug/sqrt(Hz), rms %.2f/%.2f/%.2f "
        "mg\n",
        d.rate_hz, d.range_g, d.full_resolution ? "full resolution" : "10-bit", d.density.x() * 1e6,
        d.density.y() * 1e6, d.density.z() * 1e6, d.sample_rms.x() * 1e3, d.sample_rms.y() * 1e3,
        d.sample_rms.z() * 1e3);
    out += line;
    out += "bias instability = Allan floor / 0.664; '<' marks an upper bound (the slope was not seen); +-: "
           "1-sigma\n";
    for (const auto& w : a.warnings)
        out += "warning: " + w + "\n";
    return out;
}

nlohmann::json noise_json(const NoiseAnalysis& a, const DatasheetNoise& d)
{
    nlohmann::json j;
    j["source"] = a.source;
    j["samples"] = a.samples;
    j["rate_hz"] = a.rate_hz;
    j["duration_s"] = a.duration_s;
    j["units"] = units_name(a.units);
    j["units_per_g"] = a.units_per_g;
    j["still_fraction"] = a.still_fraction;
    j["mean_g"] = nlohmann::json::array({ a.mean_g.x(), a.mean_g.y(), a.mean_g.z() });
    j["figure_units"] = { { "noise_density", "g/sqrt(Hz)" }, { "bias_instability", "g" },
        { "random_walk", "g/sqrt(s)" }, { "sample_rms", "g" }, { "allan", "[s, g]" } };
    nlohmann::json axes;
    for (size_t k = 0; k < 3; ++k) {
        const AxisNoise& x = a.axes[k];
        nlohmann::json ax;
        ax["noise_density"] = optional_json(x.noise_density.value);
        ax["bias_instability"] = optional_json(x.bias_instability.value);
        ax["bias_instability_bound"] = x.bias_instability.bound;
        ax["random_walk"] = optional_json(x.random_walk.value);
        ax["random_walk_bound"] = x.random_walk.bound;
        ax["floor_tau_s"] = x.floor_tau_s;
        ax["sample_rms"] = x.sample_rms;
        ax["figures"] = { { "noise_density", figure_json(x.noise_density) },
            { "bias_instability", figure_json(x.bias_instability) },
            { "random_walk", figure_json(x.random_walk) } };
        nlohmann::json curve = nlohmann::json::array();
        for (const auto& p : x.curve)
            curve.push_back({ p.tau_s, p.adev });
        ax["allan"] = curve;
        axes[kAxisNames[k]] = ax;
    }
    j["axes"] = axes;
    j["datasheet"] = { { "rate_hz", d.rate_hz }, { "range_g", d.range_g },
        { "full_resolution", d.full_resolution },
        { "noise_density", nlohmann::json::array({ d.density.x(), d.density.y(), d.density.z() }) },
        { "sample_rms", nlohmann::json::array({ d.sample_rms.x(), d.sample_rms.y(), d.sample_rms.z() }) } };
    j["warnings"] = a.warnings;
    return j;
}

Result<std::string> kalibr_imu_yaml(const NoiseAnalysis& a, const std::string& rostopic)
{
    double density = 0, walk = 0;
    bool walk_bound = false, have_density = false;
    for (const AxisNoise& x : a.axes) {
        if (x.noise_density.value) {
            density = std::max(density, *x.noise_density.value);
            have_density = true;
        }
        if (x.random_walk.value && *x.random_walk.value > walk) {
            walk = *x.random_walk.value;
            walk_bound = x.random_walk.bound;
        }
    }
    if (!have_density || !(density > 0))
        return Error(EDOM,
            a.source
                + ": no axis shows white noise on its Allan deviation (no -1/2 slope), so there is no "
                  "noise density to give: a zero would tell Kalibr the accelerometer is perfect; not "
                  "written");
    if (!(walk > 0))
        return Error(EDOM,
            a.source
                + ": no axis has a random walk or a bound on it: a zero would tell Kalibr the bias never "
                  "moves; not written");
    char buf[1024];
    std::snprintf(buf, sizeof buf,
        "# Kalibr IMU noise model from accelctl noise: %s, %.0f s at %.2f Hz.\n"
        "# The largest of the three axes; white noise read at tau = 1 s, random walk at tau = 3 s%s.\n"
        "rostopic: %s\n"
        "update_rate: %.6g # Hz\n"
        "accelerometer_noise_density: %.6e # m/s^2/sqrt(Hz)\n"
        "accelerometer_random_walk: %.6e # m/s^3/sqrt(Hz)\n"
        "# The ADXL345 has no gyroscope: put your gyroscope's figures here.\n"
        "# gyroscope_noise_density: 0.0 # rad/s/sqrt(Hz)\n"
        "# gyroscope_random_walk: 0.0 # rad/s^2/sqrt(Hz)\n",
        a.source.c_str(), a.duration_s, a.rate_hz,
        walk_bound ? " (an upper bound: the recording was too short to show it)" : "", rostopic.c_str(),
        a.rate_hz, density * kStandardGravity, walk * kStandardGravity);
    return std::string(buf);
}

std::string render_allan_svg(const std::string& title, const NoiseAnalysis& a)
{
    constexpr double kW = 760, kH = 540, kLeft = 80, kRight = 170, kTop = 50, kBottom = 60;
    double tmin = 1e300, tmax = 0, amin = 1e300, amax = 0;
    for (const AxisNoise& x : a.axes)
        for (const auto& p : x.curve) {
            tmin = std::min(tmin, p.tau_s);
            tmax = std::max(tmax, p.tau_s);
            if (p.adev > 0) {
                amin = std::min(amin, p.adev);
                amax = std::max(amax, p.adev);
            }
        }
    if (!(tmax > 0) || !(amax > 0)) {
        tmin = 0.01;
        tmax = 100;
        amin = 1e-5;
        amax = 1e-2;
    }
    const double x0 = std::floor(std::log10(tmin)), x1 = std::max(x0 + 1, std::ceil(std::log10(tmax)));
    const double y0 = std::floor(std::log10(amin)), y1 = std::max(y0 + 1, std::ceil(std::log10(amax)));
    const double pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
    auto px = [&](double tau) { return kLeft + (std::log10(tau) - x0) / (x1 - x0) * pw; };
    auto py = [&](double v) { return kTop + (y1 - std::log10(std::max(v, 1e-300))) / (y1 - y0) * ph; };
    auto n2 = [](double v) { return format("%.2f", v); };

    std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + n2(kW) + "\" height=\"" + n2(kH)
        + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
    s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    s += "<text x=\"" + n2(kLeft) + "\" y=\"24\" font-size=\"15\">" + svg_escape(title) + "</text>\n";
    s += "<clipPath id=\"plot\"><rect x=\"" + n2(kLeft) + "\" y=\"" + n2(kTop) + "\" width=\"" + n2(pw)
        + "\" height=\"" + n2(ph) + "\"/></clipPath>\n";
    // Decade grid and labels.
    for (double e = x0; e <= x1 + 1e-9; ++e) {
        const double x = px(std::pow(10.0, e));
        s += "<line x1=\"" + n2(x) + "\" y1=\"" + n2(kTop) + "\" x2=\"" + n2(x) + "\" y2=\"" + n2(kTop + ph)
            + "\" stroke=\"#dddddd\"/>\n";
        s += "<text x=\"" + n2(x) + "\" y=\"" + n2(kTop + ph + 18) + "\" text-anchor=\"middle\">"
            + format("%g", std::pow(10.0, e)) + "</text>\n";
    }
    for (double e = y0; e <= y1 + 1e-9; ++e) {
        const double y = py(std::pow(10.0, e));
        s += "<line x1=\"" + n2(kLeft) + "\" y1=\"" + n2(y) + "\" x2=\"" + n2(kLeft + pw) + "\" y2=\"" + n2(y)
            + "\" stroke=\"#dddddd\"/>\n";
        s += "<text x=\"" + n2(kLeft - 6) + "\" y=\"" + n2(y + 4) + "\" text-anchor=\"end\">"
            + format("1e%.0f", e) + "</text>\n";
    }
    s += "<rect x=\"" + n2(kLeft) + "\" y=\"" + n2(kTop) + "\" width=\"" + n2(pw) + "\" height=\"" + n2(ph)
        + "\" fill=\"none\" stroke=\"black\"/>\n";
    s += "<text x=\"" + n2(kLeft + pw / 2) + "\" y=\"" + n2(kH - 18)
        + "\" text-anchor=\"middle\">averaging time tau (s)</text>\n";
    s += "<text transform=\"translate(20," + n2(kTop + ph / 2)
        + ") rotate(-90)\" text-anchor=\"middle\">Allan deviation (g)</text>\n";

    auto line = [&](double ta, double va, double tb, double vb, const char* colour, const char* dash) {
        return "<line x1=\"" + n2(px(ta)) + "\" y1=\"" + n2(py(va)) + "\" x2=\"" + n2(px(tb)) + "\" y2=\""
            + n2(py(vb)) + "\" stroke=\"" + colour + "\" stroke-dasharray=\"" + dash
            + "\" stroke-width=\"1.2\" clip-path=\"url(#plot)\"/>\n";
    };
    const double t_lo = std::pow(10.0, x0), t_hi = std::pow(10.0, x1);
    for (size_t k = 0; k < 3; ++k) {
        const AxisNoise& x = a.axes[k];
        std::string points;
        for (const auto& p : x.curve)
            if (p.adev > 0)
                points += n2(px(p.tau_s)) + "," + n2(py(p.adev)) + " ";
        s += "<polyline points=\"" + points + "\" fill=\"none\" stroke=\"" + kColours[k]
            + "\" stroke-width=\"1.8\" clip-path=\"url(#plot)\"/>\n";
        if (x.noise_density.value) {
            const double n = *x.noise_density.value;
            s += line(t_lo, n / std::sqrt(t_lo), t_hi, n / std::sqrt(t_hi), kColours[k], "6,4");
        }
        if (x.random_walk.value && !x.random_walk.bound) {
            const double r = *x.random_walk.value;
            s += line(t_lo, r * std::sqrt(t_lo / 3), t_hi, r * std::sqrt(t_hi / 3), kColours[k], "2,3");
        }
        if (x.bias_instability.value) {
            const double f = *x.bias_instability.value * kBiasInstabilityFactor;
            s += line(
                x.bias_instability.tau_lo_s, f, x.bias_instability.tau_hi_s, f, kColours[k], "10,2,2,2");
        }
        // Legend.
        const double ly = kTop + 14 + 74 * static_cast<double>(k);
        const double lx = kLeft + pw + 14;
        s += "<line x1=\"" + n2(lx) + "\" y1=\"" + n2(ly) + "\" x2=\"" + n2(lx + 22) + "\" y2=\"" + n2(ly)
            + "\" stroke=\"" + kColours[k] + "\" stroke-width=\"2\"/>\n";
        s += "<text x=\"" + n2(lx + 28) + "\" y=\"" + n2(ly + 4) + "\">axis " + kAxisNames[k] + "</text>\n";
        auto legend_line = [&](int row, const std::string& text) {
            s += "<text x=\"" + n2(lx + 4) + "\" y=\"" + n2(ly + 4 + 15 * row) + "\" font-size=\"10\">"
                + svg_escape(text) + "</text>\n";
        };
        legend_line(1,
            "N " + (x.noise_density.value ? format("%.1f", *x.noise_density.value * 1e6) : std::string("-"))
                + " ug/rtHz");
        legend_line(2,
            "B "
                + (x.bias_instability.value ? format("%.1f", *x.bias_instability.value * 1e6)
                                            : std::string("-"))
                + " ug");
        legend_line(3,
            "K " + std::string(x.random_walk.bound ? "< " : "")
                + (x.random_walk.value ? format("%.2f", *x.random_walk.value * 1e6) : std::string("-"))
                + " ug/rts");
    }
    const double ky = kTop + 14 + 74 * 3;
    const double kx = kLeft + pw + 14;
    s += "<text x=\"" + n2(kx) + "\" y=\"" + n2(ky)
        + "\" font-size=\"10\">dashed: white noise (-1/2)</text>\n";
    s += "<text x=\"" + n2(kx) + "\" y=\"" + n2(ky + 14)
        + "\" font-size=\"10\">dotted: random walk (+1/2)</text>\n";
    s += "<text x=\"" + n2(kx) + "\" y=\"" + n2(ky + 28)
        + "\" font-size=\"10\">dash-dot: floor (0.664 B)</text>\n";
    s += "</svg>\n";
    return s;
}

} // namespace acceld::calib
