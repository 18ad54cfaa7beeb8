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
    for (const IntervalResidual& r : result.intervals)
        s.pose_residuals.push_back(r.residual);
    return s;
}

ReportSeries raw_series(const PreparedData& data)
{
    Coefficients nominal;
    nominal.K = Mat3::Identity() / data.nominal_per_g;
    nominal.b = data.raw_offset;
    return { "raw", magnitudes(data.static_samples, nominal), {} };
}

std::string render_svg_report(const std::string& title, const std::vector<ReportSeries>& series)
{
    constexpr double W = 960, H = 720, left = 70, right = 220, top = 50, panel = 260, gap = 80;
    const double plot_w = W - left - right;
    std::string svg
        = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\""
        + num(W) + "\" height=\"" + num(H) + "\" viewBox=\"0 0 " + num(W) + " " + num(H)
        + "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
          "fill=\"white\"/>\n";
    svg += "<text x=\"" + num(left) + "\" y=\"24\" font-size=\"16\">" + svg_escape(title) + "</text>\n";

    // Histogram range: the 0.5 % .. 99.5 % span of every series together, at least +-10 mg around 1 g.
    std::vector<double> all;
    for (const auto& s : series)
        all.insert(all.end(), s.magnitudes.begin(), s.magnitudes.end());
    double lo = 0.99, hi = 1.01;
    if (!all.empty()) {
        std::sort(all.begin(), all.end());
        lo = std::min(lo, all[static_cast<size_t>(0.005 * static_cast<double>(all.size() - 1))]);
        hi = std::max(hi, all[static_cast<size_t>(0.995 * static_cast<double>(all.size() - 1))]);
    }
    constexpr int bins = 80;
    std::vector<std::vector<double>> hist;
    double peak = 0;
    for (const auto& s : series) {
        std::vector<double> h(bins, 0.0);
        for (double m : s.magnitudes) {
            const int b = static_cast<int>((m - lo) / (hi - lo) * bins);
            if (b >= 0 && b < bins)
                h[static_cast<size_t>(b)] += 1.0;
        }
        for (double& v : h)
            v /= std::max<size_t>(1, s.magnitudes.size());
        peak = std::max(peak, *std::max_element(h.begin(), h.end()));
        hist.push_back(std::move(h));
    }
    if (!(peak > 0))
        peak = 1;
    const double y0 = top + panel;
    svg += "<text x=\"" + num(left) + "\" y=\"" + num(top - 8)
        + "\">Distribution of |g| over the static samples (fraction per bin)</text>\n";
    svg += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(plot_w) + "\" height=\""
        + num(panel) + "\" fill=\"none\" stroke=\"black\"/>\n";
    for (int t = 0; t <= 4; ++t) {
        const double v = lo + (hi - lo) * t / 4;
        const double x = left + plot_w * t / 4;
        svg += "<text x=\"" + num(x) + "\" y=\"" + num(y0 + 16) + "\" text-anchor=\"middle\">"
            + num(v).substr(0, 6) + " g</text>\n";
    }
    for (size_t s = 0; s < series.size(); ++s) {
        std::string pts;
        for (int b = 0; b < bins; ++b) {
            const double x0 = left + plot_w * b / bins, x1 = left + plot_w * (b + 1) / bins;
            const double y = y0 - panel * 0.95 * hist[s][static_cast<size_t>(b)] / peak;
            pts += num(x0) + "," + num(y) + " " + num(x1) + "," + num(y) + " ";
        }
        const char* colour = kColours[s % kColours.size()];
        svg += "<polyline fill=\"none\" stroke-width=\"1.5\" stroke=\"" + std::string(colour) + "\" points=\""
            + pts + "\"/>\n";
        const double ly = top + 16 + 18 * static_cast<double>(s);
        svg += "<rect x=\"" + num(W - right + 15) + "\" y=\"" + num(ly - 10)
            + "\" width=\"12\" height=\"12\" fill=\"" + colour + "\"/>\n<text x=\"" + num(W - right + 32)
            + "\" y=\"" + num(ly) + "\">" + svg_escape(series[s].label) + ": std "
            + num(1000 * stddev(series[s].magnitudes)) + " mg</text>\n";
    }

    // Residual of each pose, in mg.
    const double top2 = y0 + gap;
    double extent = 1e-3;
    size_t poses = 0;
    for (const auto& s : series) {
        poses = std::max(poses, s.pose_residuals.size());
        for (double r : s.pose_residuals)
            extent = std::max(extent, std::abs(r));
    }
    svg += "<text x=\"" + num(left) + "\" y=\"" + num(top2 - 8)
        + "\">Residual mean |g| - 1 of each still pose (mg)</text>\n";
    svg += "<rect x=\"" + num(left) + "\" y=\"" + num(top2) + "\" width=\"" + num(plot_w) + "\" height=\""
        + num(panel) + "\" fill=\"none\" stroke=\"black\"/>\n";
    const double mid = top2 + panel / 2;
    svg += "<line x1=\"" + num(left) + "\" y1=\"" + num(mid) + "\" x2=\"" + num(left + plot_w) + "\" y2=\""
        + num(mid) + "\" stroke=\"#bbbbbb\"/>\n";
    svg += "<text x=\"" + num(left - 6) + "\" y=\"" + num(top2 + 12) + "\" text-anchor=\"end\">+"
        + num(1000 * extent) + "</text>\n<text x=\"" + num(left - 6) + "\" y=\"" + num(top2 + panel)
        + "\" text-anchor=\"end\">-" + num(1000 * extent) + "</text>\n";
    for (size_t s = 0; s < series.size(); ++s) {
        const char* colour = kColours[s % kColours.size()];
        for (size_t i = 0; i < series[s].pose_residuals.size(); ++i) {
            const double x = left
                + plot_w * (static_cast<double>(i) + 0.5) / static_cast<double>(std::max<size_t>(poses, 1));
            const double y = mid - (panel / 2 - 6) * series[s].pose_residuals[i] / extent;
            svg += "<circle cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"3\" fill=\"" + colour + "\"/>\n";
        }
    }
    svg += "<text x=\"" + num(left + plot_w / 2) + "\" y=\"" + num(top2 + panel + 18)
        + "\" text-anchor=\"middle\">still interval, in recording order</text>\n</svg>\n";
    return svg;
}

} // namespace acceld::calib
