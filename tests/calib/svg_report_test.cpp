// SPDX-License-Identifier: MIT
// The SVG report: self-contained, one curve and legend entry per series, one marker per pose residual.
#include <gtest/gtest.h>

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
    EXPECT_EQ(count(svg, "<polyline"), 2u);
    EXPECT_EQ(count(svg, "<circle"), 12u);
    EXPECT_NE(svg.find("test &lt;report&gt;"), std::string::npos);
    EXPECT_NE(svg.find("auto: std"), std::string::npos);
    EXPECT_EQ(svg.find("<script"), std::string::npos);
    EXPECT_EQ(svg.find("href"), std::string::npos);
}

} // namespace
} // namespace acceld::calib
