// SPDX-License-Identifier: MIT
// Plain SVG text with no scripts or external references, so any browser shows it offline.
#include "calib/svg_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace acceld::calib {
namespace {

constexpr std::array<const char*, 6> kColours
    = { "#777777", "#d62728", "#1f77b4", "#9467bd", "#2ca02c", "#ff7f0e" };

std::string num(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

double stddev(const std::vector<double>& v)
{
    if (v.empty())
        return 0;
    double m = 0;
    for (double x : v)
        m += x;
    m /= static_cast<double>(v.size());
    double s = 0;
    for (double x : v)
        s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
}

} // namespace

std::string svg_escape(const std::string& s)
{
    std::string out;
    for (char c : s) {
        switch (c) {
        case '<':
            out += "&lt;";
            break;
        case '>':
            out += "&gt;";
            break;
        case '&':
            out += "&amp;";
            break;
        case '"':
            out += "&quot;";
            break;
        default:
            out += c;
        }
    }
    return out;
}

std::vector<double> magnitudes(const FitPoints& points, const Coefficients& c)
{
    std::vector<double> out(points.size());
    for (size_t i = 0; i < points.size(); ++i)
        out[i] = c.apply(points.point(i)).norm();
    return out;
}

ReportSeries report_series(const PreparedData& data, const CalibrationResult& result)
{
    ReportSeries s;
    s.label = std::string(method_name(result.method));
    s.magnitudes = magnitudes(data.static_samples, result.coefficients);
    for (const IntervalResidual& r : result.intervals) {
        s.pose_residuals.push_back(r.residual);
        s.pose_directions.push_back(r.direction);
    }
    return s;
}

ReportSeries raw_series(const PreparedData& data)
{
    Coefficients nominal;
    nominal.K = Mat3::Identity() / data.nominal_per_g;
    nominal.b = data.raw_offset;
    return { "raw", magnitudes(data.static_samples, nominal), {}, {} };
}

std::vector<double> histogram(const std::vector<double>& values, double lo, double hi, int bins)
{
    std::vector<double> h(static_cast<size_t>(std::max(bins, 1)), 0.0);
    if (!(hi > lo))
        return h;
    for (double m : values) {
        const double b = std::floor((m - lo) / (hi - lo) * bins);
        if (b >= 0 && b < bins)
            h[static_cast<size_t>(b)] += 1.0;
    }
    for (double& v : h)
        v /= static_cast<double>(std::max<size_t>(1, values.size()));
    return h;
}

namespace {

double quantile(std::vector<double> v, double q)
{
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

} // namespace

std::pair<double, double> zoom_range(const std::vector<double>& values)
{
    double half = 0.0005;
    if (!values.empty())
        half = std::max(
            { half, std::abs(quantile(values, 0.005) - 1), std::abs(quantile(values, 0.995) - 1) });
    return { 1 - 1.05 * half, 1 + 1.05 * half };
}

std::pair<double, double> shared_range(const std::vector<ReportSeries>& series)
{
    std::vector<double> all;
    for (const auto& s : series)
        all.insert(all.end(), s.magnitudes.begin(), s.magnitudes.end());
    double lo = 0.99, hi = 1.01;
    if (!all.empty()) {
        lo = std::min(lo, quantile(all, 0.005));
        hi = std::max(hi, quantile(all, 0.995));
    }
    return { lo, hi };
}

namespace {

// A step curve of `hist` in the box (x, y_bottom, w, h), scaled so that `peak` reaches 95 % of h.
std::string step_curve(const std::vector<double>& hist, double x, double y_bottom, double w, double h,
    double peak, const char* colour)
{
    std::string pts;
    const auto bins = static_cast<double>(hist.size());
    for (size_t b = 0; b < hist.size(); ++b) {
        const double x0 = x + w * static_cast<double>(b) / bins,
                     x1 = x + w * static_cast<double>(b + 1) / bins;
        const double y = y_bottom - h * 0.95 * hist[b] / peak;
        pts += num(x0) + "," + num(y) + " " + num(x1) + "," + num(y) + " ";
    }
    return "<polyline fill=\"none\" stroke-width=\"1.5\" stroke=\"" + std::string(colour) + "\" points=\""
        + pts + "\"/>\n";
}

std::string frame(double x, double y, double w, double h)
{
    return "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) + "\" height=\"" + num(h)
        + "\" fill=\"none\" stroke=\"black\"/>\n";
}

std::string text(double x, double y, const std::string& s, const char* anchor = "start")
{
    return "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" text-anchor=\"" + anchor + "\">" + svg_escape(s)
        + "</text>\n";
}

std::string g_label(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4f g", v);
    return buf;
}

} // namespace

std::string render_svg_report(const std::string& title, const std::vector<ReportSeries>& series)
{
    constexpr double W = 960, left = 70, right = 220, top = 50, panel = 260, gap = 80, strip = 70;
    constexpr int bins = 80;
    const double plot_w = W - left - right;
    std::vector<size_t> calibrated; // the series with poses: drawn zoomed and on the sphere
    for (size_t s = 0; s < series.size(); ++s)
        if (!series[s].pose_residuals.empty())
            calibrated.push_back(s);
    const double top_zoom = top + panel + gap;
    const double zoom_h = std::max(1.0, static_cast<double>(calibrated.size())) * (strip + 20);
    const double top_res = top_zoom + zoom_h + gap;
    const double top_sphere = top_res + panel + gap;
    constexpr double sphere_r = 120;
    const double H = top_sphere + 2 * sphere_r + 60;

    std::string svg
        = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\""
        + num(W) + "\" height=\"" + num(H) + "\" viewBox=\"0 0 " + num(W) + " " + num(H)
        + "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
          "fill=\"white\"/>\n";
    svg += "<text x=\"" + num(left) + "\" y=\"24\" font-size=\"16\">" + svg_escape(title) + "</text>\n";

    // 1. Every series on the raw data's scale: how far calibration moves |g|.
    const auto [lo, hi] = shared_range(series);
    std::vector<std::vector<double>> hist;
    double peak = 0;
    for (const auto& s : series) {
        hist.push_back(histogram(s.magnitudes, lo, hi, bins));
        peak = std::max(peak, *std::max_element(hist.back().begin(), hist.back().end()));
    }
    if (!(peak > 0))
        peak = 1;
    const double y0 = top + panel;
    svg += text(
        left, top - 8, "Distribution of |g| over the static samples (fraction per bin), on the raw scale");
    svg += frame(left, top, plot_w, panel);
    for (int t = 0; t <= 4; ++t)
        svg += text(left + plot_w * t / 4, y0 + 16, g_label(lo + (hi - lo) * t / 4), "middle");
    for (size_t s = 0; s < series.size(); ++s) {
        const char* colour = kColours[s % kColours.size()];
        svg += step_curve(hist[s], left, y0, plot_w, panel, peak, colour);
        const double ly = top + 16 + 18 * static_cast<double>(s);
        svg += "<rect x=\"" + num(W - right + 15) + "\" y=\"" + num(ly - 10)
            + "\" width=\"12\" height=\"12\" fill=\"" + colour + "\"/>\n<text x=\"" + num(W - right + 32)
            + "\" y=\"" + num(ly) + "\">" + svg_escape(series[s].label) + ": std "
            + num(1000 * stddev(series[s].magnitudes)) + " mg</text>\n";
    }

    // 2. Each calibrated series on its own range around 1 g: on the raw scale a good fit is one bin.
    svg += text(left, top_zoom - 8, "Each calibrated |g| on its own range around 1 g (fraction per bin)");
    for (size_t k = 0; k < calibrated.size(); ++k) {
        const ReportSeries& s = series[calibrated[k]];
        const double y = top_zoom + static_cast<double>(k) * (strip + 20);
        const auto [zlo, zhi] = zoom_range(s.magnitudes);
        const std::vector<double> h = histogram(s.magnitudes, zlo, zhi, bins);
        const double p = std::max(*std::max_element(h.begin(), h.end()), 1e-12);
        svg += "<g class=\"zoom\">\n" + frame(left, y, plot_w, strip);
        svg += step_curve(h, left, y + strip, plot_w, strip, p, kColours[calibrated[k] % kColours.size()]);
        svg += text(left - 6, y + strip / 2 + 4, s.label, "end");
        svg += text(left, y + strip + 14, g_label(zlo), "start")
            + text(left + plot_w / 2, y + strip + 14, "1 g", "middle")
            + text(left + plot_w, y + strip + 14, g_label(zhi), "end") + "</g>\n";
    }

    // 3. Residual of each pose, in mg.
    double extent = 1e-3;
    size_t poses = 0;
    for (const auto& s : series) {
        poses = std::max(poses, s.pose_residuals.size());
        for (double r : s.pose_residuals)
            extent = std::max(extent, std::abs(r));
    }
    svg += text(left, top_res - 8, "Residual mean |g| - 1 of each still pose (mg)");
    svg += frame(left, top_res, plot_w, panel);
    const double mid = top_res + panel / 2;
    svg += "<line x1=\"" + num(left) + "\" y1=\"" + num(mid) + "\" x2=\"" + num(left + plot_w) + "\" y2=\""
        + num(mid) + "\" stroke=\"#bbbbbb\"/>\n";
    svg += text(left - 6, top_res + 12, "+" + num(1000 * extent), "end")
        + text(left - 6, top_res + panel, "-" + num(1000 * extent), "end");
    for (size_t s = 0; s < series.size(); ++s) {
        const char* colour = kColours[s % kColours.size()];
        for (size_t i = 0; i < series[s].pose_residuals.size(); ++i) {
            const double x = left
                + plot_w * (static_cast<double>(i) + 0.5) / static_cast<double>(std::max<size_t>(poses, 1));
            const double y = mid - (panel / 2 - 6) * series[s].pose_residuals[i] / extent;
            svg += "<circle class=\"residual\" cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"3\" fill=\""
                + colour + "\"/>\n";
        }
    }
    svg += text(left + plot_w / 2, top_res + panel + 18, "still interval, in recording order", "middle");

    // 4. The poses on the unit sphere (the first calibrated series' directions), orthographic: the upper
    // hemisphere (+Z towards the viewer, X right, Y up) and the lower one seen from below (X mirrored),
    // filled dots in front, rings behind on the other disc's rim.
    svg += text(left, top_sphere - 8,
        "Still poses on the unit sphere (direction of gravity in the sensor frame): which orientations were "
        "covered");
    const double cy = top_sphere + sphere_r + 10;
    const std::array<double, 2> cx = { left + sphere_r + 20, left + 3 * sphere_r + 100 };
    const std::array<const char*, 2> caption = { "upper hemisphere, seen from +Z (X right, Y up)",
        "lower hemisphere, seen from -Z (X left, Y up)" };
    for (size_t d = 0; d < 2; ++d) {
        svg += "<circle class=\"sphere\" cx=\"" + num(cx[d]) + "\" cy=\"" + num(cy) + "\" r=\""
            + num(sphere_r) + "\" fill=\"#f4f4f4\" stroke=\"black\"/>\n";
        svg += "<line x1=\"" + num(cx[d] - sphere_r) + "\" y1=\"" + num(cy) + "\" x2=\""
            + num(cx[d] + sphere_r) + "\" y2=\"" + num(cy) + "\" stroke=\"#cccccc\"/>\n<line x1=\""
            + num(cx[d]) + "\" y1=\"" + num(cy - sphere_r) + "\" x2=\"" + num(cx[d]) + "\" y2=\""
            + num(cy + sphere_r) + "\" stroke=\"#cccccc\"/>\n";
        // Circle of 45 degrees from the pole: the edges of a box lie on it or the equator.
        svg += "<circle cx=\"" + num(cx[d]) + "\" cy=\"" + num(cy) + "\" r=\""
            + num(sphere_r * std::sqrt(0.5)) + "\" fill=\"none\" stroke=\"#dddddd\"/>\n";
        svg += text(cx[d], cy + sphere_r + 20, caption[d], "middle");
        svg += text(cx[d] + (d == 0 ? 1 : -1) * (sphere_r + 4), cy + 4, "X", d == 0 ? "start" : "end")
            + text(cx[d], cy - sphere_r - 4, "Y", "middle");
    }
    if (!calibrated.empty()) {
        const ReportSeries& s = series[calibrated.front()];
        const char* colour = kColours[calibrated.front() % kColours.size()];
        for (const Vec3& u : s.pose_directions) {
            const size_t d = u.z() >= 0 ? 0 : 1;
            const double x = cx[d] + (d == 0 ? 1 : -1) * sphere_r * u.x();
            const double y = cy - sphere_r * u.y();
            svg += "<circle class=\"pose\" cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"5\" fill=\""
                + colour + "\" stroke=\"black\"/>\n";
        }
        svg += text(cx[1] + sphere_r + 30, cy,
            std::to_string(s.pose_directions.size()) + " still poses (" + s.label + ")");
    }
    svg += "</svg>\n";
    return svg;
}

} // namespace acceld::calib
