// SPDX-License-Identifier: MIT
// Allan deviation and the noise figures, on recordings whose noise is known: white noise plus a bias
// random walk generated here (seeded), and the simulator's datasheet noise.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calib/allan_deviation.h"
#include "sim/physics.h"

namespace acceld::calib {
namespace {

// A still recording in g: gravity along `up`, white noise of density `density` (g/sqrt(Hz)) and a
// bias random walk of `walk` (g/sqrt(s)) on every axis.
Recording noisy_still(double rate_hz, double seconds, double density, double walk, uint64_t seed,
    const Vec3& up = Vec3::UnitZ())
{
    Recording rec;
    rec.source = "generated";
    rec.units = Units::kG;
    const auto n = static_cast<size_t>(rate_hz * seconds);
    rec.t.reserve(n);
    rec.h.reserve(n);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    const double sigma = density * std::sqrt(rate_hz); // per sample
    const double step = walk / std::sqrt(rate_hz); // per sample of the walk
    Vec3 bias = Vec3::Zero();
    for (size_t i = 0; i < n; ++i) {
        rec.t.push_back(static_cast<double>(i) / rate_hz);
        rec.h.push_back(up + bias + sigma * Vec3(n01(rng), n01(rng), n01(rng)));
        bias += step * Vec3(n01(rng), n01(rng), n01(rng));
    }
    return rec;
}

TEST(AllanDeviation, WhiteNoiseFallsAsOneOverRootTau)
{
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::vector<double> x(100000);
    for (double& v : x)
        v = 2.0 * n01(rng);
    auto c = overlapping_allan_deviation(x, 100.0, 10);
    ASSERT_TRUE(c.ok()) << c.error().message();
    ASSERT_GT(c->size(), 30u);
    EXPECT_DOUBLE_EQ(c->front().tau_s, 0.01);
    for (const auto& p : *c) {
        if (p.clusters < 50)
            break;
        // adev(tau) = sigma / sqrt(tau * rate) for white noise.
        const double expected = 2.0 / std::sqrt(p.tau_s * 100.0);
        EXPECT_NEAR(p.adev / expected, 1.0, 4 * p.error_fraction) << "tau " << p.tau_s;
    }
    // Log-spaced, each cluster length once, up to half the series.
    for (size_t i = 1; i < c->size(); ++i)
        EXPECT_GT((*c)[i].tau_s, (*c)[i - 1].tau_s);
    EXPECT_LE(c->back().tau_s, 500.0);
}

TEST(AllanDeviation, RefusesTooFewSamplesAndNoRate)
{
    const std::vector<double> two { 1.0, 2.0 };
    EXPECT_FALSE(overlapping_allan_deviation(two, 100.0).ok());
    const std::vector<double> some(10, 1.0);
    EXPECT_FALSE(overlapping_allan_deviation(some, 0.0).ok());
}

// The acceptance figures: 60 minutes at 100 Hz, density within 10 %, random walk within 35 %.
TEST(NoiseFigures, RecoversDensityAndRandomWalkFromAnHourAt100Hz)
{
    const double density = 3e-4; // g/sqrt(Hz): 3 mg rms per sample at 100 Hz, as an ADXL345
    const double walk = 1e-4; // g/sqrt(s)
    const auto rec = noisy_still(100.0, 3600.0, density, walk, 17);
    ASSERT_EQ(rec.size(), 360000u);
    auto a = analyse_noise(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_NEAR(a->rate_hz, 100.0, 1e-6);
    EXPECT_EQ(a->units, Units::kG);
    for (size_t k = 0; k < 3; ++k) {
        const AxisNoise& ax = a->axes[k];
        ASSERT_TRUE(ax.noise_density.value) << "axis " << k;
        EXPECT_NEAR(*ax.noise_density.value / density, 1.0, 0.10) << "axis " << k;
        EXPECT_LE(ax.noise_density.tau_lo_s, 0.02);
        EXPECT_GT(ax.noise_density.points, 5u);
        ASSERT_TRUE(ax.random_walk.value) << "axis " << k;
        EXPECT_FALSE(ax.random_walk.bound);
        EXPECT_FALSE(ax.bias_instability.bound);
        EXPECT_NEAR(*ax.random_walk.value / walk, 1.0, 0.35) << "axis " << k;
        EXPECT_GE(ax.random_walk.tau_lo_s, ax.floor_tau_s);
        EXPECT_GT(ax.random_walk.error_fraction, 0.0);
        // White and random walk only: the floor sits where the two lines cross, sqrt(3) N / K.
        EXPECT_NEAR(ax.floor_tau_s, std::sqrt(3.0) * density / walk, 3.0);
        ASSERT_TRUE(ax.bias_instability.value);
        EXPECT_GT(*ax.bias_instability.value, 0.0);
    }
}

TEST(NoiseFigures, WithoutAWalkTheRandomWalkIsABound)
{
    const auto rec = noisy_still(100.0, 600.0, 3e-4, 0.0, 3);
    auto a = analyse_noise(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    const AxisNoise& z = a->axes[2];
    ASSERT_TRUE(z.noise_density.value);
    EXPECT_NEAR(*z.noise_density.value / 3e-4, 1.0, 0.05);
    ASSERT_TRUE(z.random_walk.value);
    EXPECT_TRUE(z.random_walk.bound);
    // No floor either: the curve falls to the end, so the bias instability is a bound too.
    EXPECT_TRUE(z.bias_instability.bound);
    // The bound is the white noise at the longest reliable tau, well above zero and honest.
    EXPECT_GT(*z.random_walk.value, 0.0);
}

TEST(NoiseFigures, ReadsTheSimulatorsDatasheetNoiseInCounts)
{
    sim::ErrorModel model = sim::ErrorModel::ideal(256.0).with_noise(true);
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 600.0, 11, 2);
    Recording rec;
    rec.source = "simulated";
    for (const auto& s : samples) {
        rec.t.push_back(s.t_s);
        rec.h.push_back(s.counts);
    }
    auto a = analyse_noise(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_EQ(a->units, Units::kCounts);
    EXPECT_DOUBLE_EQ(a->units_per_g, 256.0);
    // 0.75, 0.75, 1.1 LSB at 100 Hz: sigma / sqrt(rate) per axis, plus the rounding's 1/sqrt(12) LSB.
    const Vec3 lsb = sim::ErrorModel::datasheet_noise_lsb();
    for (int k = 0; k < 3; ++k) {
        const double sigma = std::sqrt(lsb(k) * lsb(k) + 1.0 / 12.0) / 256.0;
        ASSERT_TRUE(a->axes[static_cast<size_t>(k)].noise_density.value);
        EXPECT_NEAR(*a->axes[static_cast<size_t>(k)].noise_density.value / (sigma / 10.0), 1.0, 0.1);
        EXPECT_NEAR(a->axes[static_cast<size_t>(k)].sample_rms / sigma, 1.0, 0.05);
    }
}

TEST(NoiseFigures, RefusesARecordingThatMoved)
{
    auto rec = noisy_still(100.0, 120.0, 3e-4, 0.0, 9);
    // Turned by 30 degrees about x between 60 and 62 s, then held.
    for (size_t i = 6000; i < rec.size(); ++i) {
        const double u = std::min(1.0, static_cast<double>(i - 6000) / 200.0);
        const double a = u * 30.0 * 3.14159265358979 / 180.0;
        const Vec3 up(0, std::sin(a), std::cos(a));
        rec.h[i] += up - Vec3::UnitZ();
    }
    auto a = analyse_noise(rec, {});
    ASSERT_FALSE(a.ok());
    EXPECT_NE(a.error().message().find("moved"), std::string::npos) << a.error().message();
}

TEST(NoiseFigures, TheRateOfMicrosecondTimestampsAt3200HzIsExact)
{
    // The daemon's "mono" has six decimals: at 3200 Hz the intervals read 312 or 313 us. Ten seconds
    // and one sample, as accelctl noise --duration 10 stops, are ten seconds.
    auto rec = noisy_still(3200.0, 10.0, 3e-4, 0.0, 1);
    rec.t.push_back(10.0);
    rec.h.push_back(rec.h.back());
    for (double& t : rec.t)
        t = std::round(t * 1e6) / 1e6;
    auto a = analyse_noise(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_NEAR(a->rate_hz, 3200.0, 0.01);
    EXPECT_TRUE(a->warnings.empty()) << a->warnings.front();
    // Samples lost on the way leave a hole, not a shorter recording.
    rec.t.erase(rec.t.begin() + 16000, rec.t.begin() + 16100);
    rec.h.erase(rec.h.begin() + 16000, rec.h.begin() + 16100);
    auto holed = analyse_noise(rec, {});
    ASSERT_TRUE(holed.ok()) << holed.error().message();
    EXPECT_NEAR(holed->duration_s, 10.0, 0.001);
    EXPECT_NEAR(holed->rate_hz, 3200.0, 0.01);
    ASSERT_EQ(holed->warnings.size(), 1u);
    EXPECT_NE(holed->warnings[0].find("1 gaps"), std::string::npos) << holed->warnings[0];
}

// A recording whose samples all read the same (noise below one count: "quantised flat") has no noise
// to measure, and says so; an axis alone that reads the same gets no figures and a warning naming it.
TEST(NoiseFigures, AFlatRecordingHasNoNoiseToMeasureAndAFlatAxisNoFigures)
{
    Recording flat;
    flat.source = "flat.csv";
    flat.units = Units::kCounts;
    for (int i = 0; i < 3000; ++i) {
        flat.t.push_back(i / 100.0);
        flat.h.push_back(Vec3(0, 0, 256));
    }
    auto none = analyse_noise(flat, {});
    ASSERT_FALSE(none.ok());
    EXPECT_NE(none.error().message().find("no noise to measure"), std::string::npos)
        << none.error().message();
    EXPECT_NE(none.error().message().find("quantised flat"), std::string::npos);

    Recording one = noisy_still(100, 60, 300e-6, 0, 5);
    for (Vec3& h : one.h)
        h.x() = 0; // x below one step
    auto a = analyse_noise(one, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_FALSE(a->axes[0].noise_density.value);
    EXPECT_FALSE(a->axes[0].bias_instability.value);
    EXPECT_FALSE(a->axes[0].random_walk.value);
    EXPECT_TRUE(a->axes[0].curve.empty());
    ASSERT_TRUE(a->axes[2].noise_density.value);
    bool named = false;
    for (const auto& w : a->warnings)
        named = named || w.rfind("x: every sample reads the same", 0) == 0;
    EXPECT_TRUE(named);
}

TEST(NoiseFigures, RefusesAShortRecordingAndOneWithoutARate)
{
    auto rec = noisy_still(100.0, 5.0, 3e-4, 0.0, 1);
    EXPECT_FALSE(analyse_noise(rec, {}).ok());
    // Ten seconds at a 1 Hz output's 3.125 Hz device rate: the refusal says how long to record.
    auto slow = analyse_noise(noisy_still(3.125, 10.0, 3e-4, 0.0, 1), {});
    ASSERT_FALSE(slow.ok());
    const std::string why = slow.error().message();
    EXPECT_NE(why.find("fewer than the 100"), std::string::npos) << why;
    EXPECT_NE(why.find("record at least 32 s at its 3.125 Hz"), std::string::npos) << why;
    rec = noisy_still(100.0, 30.0, 3e-4, 0.0, 1);
    rec.t.clear();
    EXPECT_FALSE(analyse_noise(rec, {}).ok());
    NoiseOptions o;
    o.rate_hz = 100;
    auto a = analyse_noise(rec, o);
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_DOUBLE_EQ(a->rate_hz, 100.0);
}

} // namespace
} // namespace acceld::calib
