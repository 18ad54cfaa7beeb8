// SPDX-License-Identifier: MIT
// The SVG report: self-contained, one curve and legend entry per series, one marker per pose residual,
// the poses on the sphere, and calibrated distributions on a scale where their shape shows.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "calib/least_squares.h"
#include "calib/svg_report.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

size_t count(const std::string& s, const std::string& what)
{
    size_t n = 0;
    for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1))
        ++n;
    return n;
}

TEST(SvgReport, DrawsTheHistogramOfEachSeriesAndEachPoseResidual)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(12), 0.75, 21);
    auto data = prepare(rec, {});
    ASSERT_TRUE(data.ok()) << data.error().message();
    auto result = fit(data.value(), {});
    ASSERT_TRUE(result.ok()) << result.error().message();
    const std::vector<ReportSeries> series
        = { raw_series(data.value()), report_series(data.value(), result.value()) };
    EXPECT_EQ(series[1].magnitudes.size(), data->static_samples.size());
    EXPECT_EQ(series[1].pose_residuals.size(), 12u);
    const std::string svg = render_svg_report("test <report>", series);
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    // Both on the raw scale, and the calibrated one again on its own range.
    EXPECT_EQ(count(svg, "<polyline"), 3u);
    EXPECT_EQ(count(svg, "class=\"zoom\""), 1u);
    EXPECT_EQ(count(svg, "class=\"residual\""), 12u);
    // The poses on the sphere: two hemispheres, one dot per still pose.
    EXPECT_EQ(count(svg, "class=\"sphere\""), 2u);
    EXPECT_EQ(count(svg, "class=\"pose\""), 12u);
    EXPECT_NE(svg.find("test &lt;report&gt;"), std::string::npos);
    EXPECT_NE(svg.find("auto: std"), std::string::npos);
    EXPECT_EQ(svg.find("<script"), std::string::npos);
    EXPECT_EQ(svg.find("href"), std::string::npos);
}

// The dots sit where the poses point: +z face up in the centre of the upper disc, -z in the centre of
// the lower one.
TEST(SvgReport, PosesOnTheSphereAreOnTheirHemispheres)
{
    ReportSeries s;
    s.label = "auto";
    s.magnitudes = { 0.999, 1.0, 1.001 };
    s.pose_residuals = { 0, 0, 0 };
    s.pose_directions = { Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(1, 0, 0) };
    const std::string svg = render_svg_report("t", { s });
    std::vector<std::string> dots;
    for (size_t p = svg.find("class=\"pose\""); p != std::string::npos; p = svg.find("class=\"pose\"", p + 1))
        dots.push_back(svg.substr(p, svg.find("/>", p) - p));
    ASSERT_EQ(dots.size(), 3u);
    const auto cx = [](const std::string& d) { return std::stod(d.substr(d.find("cx=\"") + 4)); };
    EXPECT_LT(cx(dots[0]), cx(dots[1])) << "upper hemisphere drawn left of the lower";
    EXPECT_GT(cx(dots[2]), cx(dots[0])) << "+x to the right of the upper disc's centre";
}

// On imu_tk's Xsens recording every calibrated |g| falls into a few of the raw scale's 80 bins; on its own
// range its distribution spans many, so its shape shows.
TEST(SvgReport, CalibratedDistributionsOfTheXsensFileShowTheirShape)
{
    auto rec = load_recording(std::string(ACCELD_TEST_DATA_DIR) + "/xsens_acc.mat");
    ASSERT_TRUE(rec.ok()) << rec.error().message();
    auto data = prepare(rec.value(), {});
    ASSERT_TRUE(data.ok()) << data.error().message();
    std::vector<ReportSeries> series = { raw_series(data.value()) };
    // The 9-parameter optimum of the interval means (what every fitting method reaches on this file, to
    // 1e-6 g; the whole auto fit is left to the acceptance test, it is slow under the sanitizers).
    const PolishResult lm
        = polish_levenberg_marquardt(data->means, Gauge::kSymmetric, data->estimate.coefficients, 100);
    ASSERT_TRUE(lm.converged);
    CalibrationResult r;
    r.method = Method::kAutomatic;
    r.coefficients = lm.coefficients;
    for (const StaticInterval& iv : data->analysis.intervals) {
        IntervalResidual res;
        res.residual = r.coefficients.apply(iv.mean).norm() - 1;
        res.direction = r.coefficients.apply(iv.mean).normalized();
        r.intervals.push_back(res);
    }
    series.push_back(report_series(data.value(), r));
    const auto [lo, hi] = shared_range(series);
    const auto occupied = [](const std::vector<double>& h) {
        return std::count_if(h.begin(), h.end(), [](double v) { return v > 0; });
    };
    for (size_t s = 1; s < series.size(); ++s) {
        const auto raw_scale = occupied(histogram(series[s].magnitudes, lo, hi, 80));
        const auto [zlo, zhi] = zoom_range(series[s].magnitudes);
        const auto own = occupied(histogram(series[s].magnitudes, zlo, zhi, 80));
        EXPECT_LE(raw_scale, 8) << series[s].label;
        EXPECT_GT(own, 20) << series[s].label;
        std::printf("%s on the Xsens file: %ld bins of 80 on the raw scale, %ld on its own (%.5f..%.5f g)\n",
            series[s].label.c_str(), static_cast<long>(raw_scale), static_cast<long>(own), zlo, zhi);
    }
    const std::string svg = render_svg_report("xsens", series);
    EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n') > 0, true);
    size_t zooms = 0;
    for (size_t p = svg.find("class=\"zoom\""); p != std::string::npos; p = svg.find("class=\"zoom\"", p + 1))
        ++zooms;
    EXPECT_EQ(zooms, 1u);
}

} // namespace
} // namespace acceld::calib
