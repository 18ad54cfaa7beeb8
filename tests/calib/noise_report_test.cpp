// SPDX-License-Identifier: MIT
// The forms of a noise analysis: the table beside the datasheet, JSON, Kalibr's imu.yaml, the SVG.
#include <cerrno>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calib/noise_report.h"

namespace acceld::calib {
namespace {

NoiseAnalysis analysed(double density, double seconds)
{
    Recording rec;
    rec.source = "still.csv";
    rec.units = Units::kG;
    std::mt19937_64 rng(4);
    std::normal_distribution<double> n01(0.0, 1.0);
    const double sigma = density * std::sqrt(100.0);
    for (size_t i = 0; i < static_cast<size_t>(seconds * 100); ++i) {
        rec.t.push_back(static_cast<double>(i) / 100.0);
        rec.h.push_back(Vec3(0, 0, 1) + sigma * Vec3(n01(rng), n01(rng), n01(rng)));
    }
    auto a = analyse_noise(rec, {});
    EXPECT_TRUE(a.ok()) << a.error().message();
    return a.ok() ? a.value() : NoiseAnalysis {};
}

TEST(DatasheetNoise, IsTheDatasheetsRmsAt100HzScaledWithTheBandwidth)
{
    const DatasheetNoise d100 = datasheet_noise(100, 2, true);
    EXPECT_NEAR(d100.sample_rms.x(), 0.75 * 0.0039, 1e-12);
    EXPECT_NEAR(d100.sample_rms.z(), 1.1 * 0.0039, 1e-12);
    EXPECT_NEAR(d100.density.x(), 0.75 * 0.0039 / 10, 1e-12);
    const DatasheetNoise d400 = datasheet_noise(400, 2, true);
    EXPECT_NEAR(d400.sample_rms.x(), 2 * d100.sample_rms.x(), 1e-12);
    EXPECT_DOUBLE_EQ(d400.density.x(), d100.density.x());
    // 10-bit at +-16 g: 31.2 mg counts, whose rounding dominates.
    const DatasheetNoise coarse = datasheet_noise(100, 16, false);
    EXPECT_NEAR(coarse.lsb_g, 0.0312, 1e-12);
    EXPECT_GT(coarse.sample_rms.x(), 0.0312 / std::sqrt(12.0));
}

TEST(NoiseReport, JsonCarriesTheFiguresAndTheCurvePerAxis)
{
    const NoiseAnalysis a = analysed(3e-4, 120);
    const auto j = noise_json(a, datasheet_noise(100, 2, true));
    for (const char* axis : { "x", "y", "z" }) {
        const auto& ax = j["axes"][axis];
        ASSERT_TRUE(ax["noise_density"].is_number()) << axis;
        EXPECT_NEAR(ax["noise_density"].get<double>() / 3e-4, 1.0, 0.1);
        EXPECT_TRUE(ax["bias_instability"].is_number());
        EXPECT_TRUE(ax["random_walk"].is_number());
        EXPECT_TRUE(ax["random_walk_bound"].get<bool>());
        ASSERT_TRUE(ax["allan"].is_array());
        EXPECT_EQ(ax["allan"].size(), a.axes[0].curve.size());
        EXPECT_NEAR(ax["allan"][0][0].get<double>(), 0.01, 1e-9);
        EXPECT_EQ(ax["figures"]["noise_density"]["tau_s"].size(), 2u);
    }
    EXPECT_NEAR(j["rate_hz"].get<double>(), 100.0, 1e-6);
    EXPECT_EQ(j["datasheet"]["noise_density"].size(), 3u);
}

TEST(NoiseReport, KalibrYamlIsInSiUnits)
{
    const NoiseAnalysis a = analysed(3e-4, 120);
    const auto yaml = kalibr_imu_yaml(a);
    ASSERT_TRUE(yaml.ok()) << yaml.error().message();
    const std::string& y = *yaml;
    double density = 0;
    for (const auto& ax : a.axes)
        density = std::max(density, *ax.noise_density.value);
    const auto at = y.find("accelerometer_noise_density: ");
    ASSERT_NE(at, std::string::npos) << y;
    const double value = std::stod(y.substr(at + 29));
    EXPECT_NEAR(value, density * 9.80665, 1e-9);
    EXPECT_NE(y.find("accelerometer_random_walk: "), std::string::npos);
    EXPECT_NE(y.find("update_rate: 100"), std::string::npos);
    EXPECT_NE(y.find("upper bound"), std::string::npos); // two minutes show no random walk
}

// A zero in Kalibr's file says the accelerometer is perfect: with no density on any axis's curve the
// file is refused in words, not written with zero noise.
TEST(NoiseReport, KalibrYamlIsNeverWrittenWithZeroNoise)
{
    NoiseAnalysis a = analysed(3e-4, 120);
    for (auto& ax : a.axes)
        ax.noise_density.value.reset();
    auto y = kalibr_imu_yaml(a);
    ASSERT_FALSE(y.ok());
    EXPECT_EQ(y.error().code(), EDOM);
    EXPECT_NE(y.error().message().find("no axis shows white noise"), std::string::npos)
        << y.error().message();
    // One axis with a density is enough: the largest is given.
    a.axes[1].noise_density.value = 2e-4;
    ASSERT_TRUE(kalibr_imu_yaml(a).ok());
}

TEST(NoiseReport, TableAndPlot)
{
    const NoiseAnalysis a = analysed(3e-4, 60);
    const std::string t = noise_table(a, datasheet_noise(100, 2, true));
    EXPECT_NE(t.find("still.csv: 6000 samples"), std::string::npos) << t;
    EXPECT_NE(t.find("datasheet (ADXL345 at 100 Hz, +-2 g, full resolution): density "), std::string::npos)
        << t;
    const std::string svg = render_allan_svg("noise <of> still.csv", a);
    EXPECT_EQ(svg.rfind("<svg", 0), 0u);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_NE(svg.find("noise &lt;of&gt; still.csv"), std::string::npos);
    EXPECT_EQ(svg.find("<script"), std::string::npos);
    size_t curves = 0;
    for (size_t p = svg.find("<polyline"); p != std::string::npos; p = svg.find("<polyline", p + 1))
        ++curves;
    EXPECT_EQ(curves, 3u);
}

} // namespace
} // namespace acceld::calib
