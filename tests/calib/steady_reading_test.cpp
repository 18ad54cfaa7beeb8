// SPDX-License-Identifier: MIT
// Steady readings: the standard error of a window's mean against the scatter of many repeated windows,
// for white noise, for correlated (filtered) noise, and at the ADXL345 datasheet's noise through the
// daemon's block averaging; the still verdict for a bump and a creep. Seeded, so deterministic.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "calib/steady_reading.h"
#include "sim/physics.h"

namespace acceld::calib {
namespace {

struct Scatter {
    double stated = 0; // the root mean square of the standard errors stated
    double actual = 0; // the standard deviation of the means
};

// Repeats `make` (a series of n values) and compares the stated standard errors with the scatter.
template <typename Make> Scatter repeat_series(int repeats, Make make)
{
    double sum = 0, sum2 = 0, se2 = 0;
    for (int k = 0; k < repeats; ++k) {
        const std::vector<double> x = make(k);
        const SeriesStatistics s = series_statistics(x);
        sum += s.mean;
        sum2 += s.mean * s.mean;
        se2 += s.standard_error * s.standard_error;
    }
    const double m = sum / repeats;
    return { std::sqrt(se2 / repeats), std::sqrt((sum2 / repeats - m * m) * repeats / (repeats - 1)) };
}

std::vector<double> white(size_t n, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0, 1);
    std::vector<double> x(n);
    for (double& v : x)
        v = normal(rng);
    return x;
}

// A first-order low-pass, as a filter whose bandwidth is below half the output rate makes: the
// integrated autocorrelation time is (1 + a) / (1 - a) samples (9 at a = 0.8).
std::vector<double> low_passed(size_t n, uint64_t seed, double a)
{
    std::vector<double> x = white(n + 200, seed);
    double y = 0;
    std::vector<double> out;
    for (size_t i = 0; i < x.size(); ++i) {
        y = a * y + (1 - a) * x[i];
        if (i >= 200) // settled
            out.push_back(y);
    }
    return out;
}

TEST(SeriesStatistics, WhiteNoiseStandardErrorMatchesTheScatterOfMeans)
{
    for (size_t n : { 80, 400 }) {
        const Scatter s
            = repeat_series(2000, [&](int k) { return white(n, 1000 + static_cast<uint64_t>(k)); });
        EXPECT_NEAR(s.stated / s.actual, 1.0, 0.1) << n << " samples";
    }
    const SeriesStatistics one = series_statistics(white(4000, 7));
    EXPECT_NEAR(one.tau, 1.0, 0.3);
    EXPECT_NEAR(one.standard_error, 1 / std::sqrt(4000.0), 0.15 / std::sqrt(4000.0));
}

// Correlated samples: the naive s / sqrt(n) is three times too small; the windowed estimate holds.
TEST(SeriesStatistics, CorrelatedNoiseStandardErrorAllowsForTheCorrelation)
{
    for (size_t n : { 200, 1000 }) {
        double naive2 = 0;
        const Scatter s = repeat_series(1500, [&](int k) {
            auto x = low_passed(n, 5000 + static_cast<uint64_t>(k), 0.8);
            const SeriesStatistics st = series_statistics(x);
            naive2 += st.variance / static_cast<double>(n - 1);
            return x;
        });
        EXPECT_NEAR(s.stated / s.actual, 1.0, 0.25) << n << " samples";
        EXPECT_LT(std::sqrt(naive2 / 1500) / s.actual, 0.5) << "the naive error is far too small";
    }
    const SeriesStatistics long_one = series_statistics(low_passed(20000, 3, 0.8));
    EXPECT_NEAR(long_one.tau, 9.0, 2.0);
}

TEST(SeriesStatistics, ShortAndConstantSeries)
{
    EXPECT_EQ(series_statistics(std::vector<double> {}).n, 0u);
    const std::vector<double> flat(50, 3.5);
    const SeriesStatistics f = series_statistics(flat);
    EXPECT_DOUBLE_EQ(f.mean, 3.5);
    EXPECT_EQ(f.standard_error, 0);
    const std::vector<double> two { 1, 3 };
    EXPECT_DOUBLE_EQ(series_statistics(two).mean, 2);
}

// The daemon's samples at the defaults: device samples at 200 Hz with the datasheet's noise, averaged
// in blocks of five to 40 Hz, in g. `filter` > 0 low-passes the output as well.
std::vector<Vec3> daemon_samples(
    double seconds, uint64_t seed, double pitch_deg, double roll_deg, double filter = 0)
{
    const sim::StillMotion motion(sim::pose_attitude(pitch_deg, roll_deg));
    const sim::ErrorModel model = sim::ErrorModel::ideal(256).with_noise();
    const auto rec = sim::record(motion, model, 200, seconds + 1, seed, 2);
    std::vector<Vec3> out;
    Vec3 y = Vec3::Zero();
    for (size_t i = 0; i + 5 <= rec.size(); i += 5) {
        Vec3 sum = Vec3::Zero();
        for (size_t j = i; j < i + 5; ++j)
            sum += rec[j].counts;
        const Vec3 g = sum / 5 / 256;
        y = out.empty() && y.isZero() ? g : Vec3(filter * y + (1 - filter) * g);
        out.push_back(y);
    }
    // The first second lets the filter settle.
    out.erase(out.begin(), out.begin() + 40);
    out.resize(static_cast<size_t>(std::lround(seconds * 40)));
    return out;
}

struct TiltScatter {
    Scatter pitch;
    Scatter roll;
};

TiltScatter repeat_steady(int repeats, double seconds, double filter)
{
    std::vector<double> p, r;
    double p_se2 = 0, r_se2 = 0;
    for (int k = 0; k < repeats; ++k) {
        SteadyAccumulator acc;
        int64_t t = 0;
        for (const auto& g : daemon_samples(seconds, 100 + static_cast<uint64_t>(k), 0.8, 0.3, filter)) {
            acc.add(g, t);
            t += 25'000'000;
        }
        const SteadyTilt st = steady_tilt(acc);
        p.push_back(st.tilt.pitch_deg);
        r.push_back(st.tilt.roll_deg);
        p_se2 += st.pitch_se_deg * st.pitch_se_deg;
        r_se2 += st.roll_se_deg * st.roll_se_deg;
    }
    const auto sd = [](const std::vector<double>& v) {
        double m = 0, m2 = 0;
        for (double x : v) {
            m += x;
            m2 += x * x;
        }
        m /= static_cast<double>(v.size());
        return std::sqrt((m2 / static_cast<double>(v.size()) - m * m) * static_cast<double>(v.size())
            / static_cast<double>(v.size() - 1));
    };
    return { { std::sqrt(p_se2 / repeats), sd(p) }, { std::sqrt(r_se2 / repeats), sd(r) } };
}

// The acceptance figure: at the datasheet's noise, a 2 s and a 10 s average's stated standard error
// within 25 % of the scatter of repeated averages (printed for docs/LEVEL.md).
TEST(SteadyTilt, DatasheetNoiseTwoAndTenSecondAveragesStateTheirScatter)
{
    for (double seconds : { 2.0, 10.0 }) {
        const TiltScatter s = repeat_steady(400, seconds, 0);
        std::printf("steady %4.1f s: pitch se %.5f deg, scatter %.5f (ratio %.3f); roll se %.5f, scatter "
                    "%.5f (ratio %.3f)\n",
            seconds, s.pitch.stated, s.pitch.actual, s.pitch.stated / s.pitch.actual, s.roll.stated,
            s.roll.actual, s.roll.stated / s.roll.actual);
        EXPECT_NEAR(s.pitch.stated / s.pitch.actual, 1.0, 0.25) << seconds << " s";
        EXPECT_NEAR(s.roll.stated / s.roll.actual, 1.0, 0.25) << seconds << " s";
    }
}

// The same with a low-pass after the averaging (successive samples correlated, tau about 4).
TEST(SteadyTilt, FilteredSamplesStateTheirScatterToo)
{
    for (double seconds : { 2.0, 10.0 }) {
        const TiltScatter s = repeat_steady(300, seconds, 0.6);
        std::printf("filtered %4.1f s: pitch ratio %.3f, roll ratio %.3f\n", seconds,
            s.pitch.stated / s.pitch.actual, s.roll.stated / s.roll.actual);
        EXPECT_NEAR(s.pitch.stated / s.pitch.actual, 1.0, 0.25) << seconds << " s";
        EXPECT_NEAR(s.roll.stated / s.roll.actual, 1.0, 0.25) << seconds << " s";
    }
}

TEST(SteadyTilt, TheMeanIsThatOfTheVectorAndStraightUpHasNoInclinationBias)
{
    SteadyAccumulator acc;
    int64_t t = 0;
    for (const auto& g : daemon_samples(10, 9, 0, 0)) {
        acc.add(g, t);
        t += 25'000'000;
    }
    const SteadyTilt st = steady_tilt(acc);
    EXPECT_EQ(st.samples, 400u);
    EXPECT_NEAR(st.span_s, 9.975, 1e-9);
    EXPECT_TRUE(st.verdict.still) << st.verdict.why;
    // Per-sample inclinations average about 0.13 degrees here (their noise has no sign); the vector's
    // is within a few standard errors of 0.
    EXPECT_LT(st.tilt.inclination_deg, 4 * st.inclination_se_deg + 1e-9);
    EXPECT_GT(st.inclination_se_deg, 0);
}

TEST(SteadyTilt, ABumpOrACreepIsNotStill)
{
    // The daemon's options: a drift must pass a twentieth of the still threshold too, so that the
    // part's own slow wander over a short window is not a move.
    const StillOptions daemon_options { 0.5, 0.01, 5, 0.01 / 20, 1024 };
    // A knock: 0.05 g for 0.1 s in the middle of a 4 s window.
    {
        SteadyAccumulator acc(daemon_options);
        int64_t t = 0;
        int i = 0;
        for (auto g : daemon_samples(4, 11, 1, 1)) {
            if (i >= 80 && i < 84)
                g.x() += 0.05;
            acc.add(g, t);
            t += 25'000'000;
            ++i;
        }
        const StillVerdict v = acc.still();
        EXPECT_FALSE(v.still);
        EXPECT_NE(v.why.find("standard deviation"), std::string::npos) << v.why;
    }
    // A creep of 0.2 degrees in pitch over 10 s: no window's scatter shows it, the halves' means do.
    {
        SteadyAccumulator acc(daemon_options);
        int64_t t = 0;
        const auto samples = daemon_samples(10, 12, 0.5, 0);
        for (size_t i = 0; i < samples.size(); ++i) {
            const double creep = 0.2 * static_cast<double>(i) / static_cast<double>(samples.size());
            acc.add(samples[i] + sim::pose_attitude(0.5 + creep, 0) - sim::pose_attitude(0.5, 0), t);
            t += 25'000'000;
        }
        const StillVerdict v = acc.still();
        EXPECT_FALSE(v.still);
        EXPECT_NE(v.why.find("shifted"), std::string::npos) << v.why;
    }
    // Set down again a little off in a short window: a step of 0.5 degrees in pitch halfway through 2 s,
    // below the still threshold in every 0.5 s window, is a move.
    {
        SteadyAccumulator acc(daemon_options);
        int64_t t = 0;
        const auto samples = daemon_samples(2, 13, 0.5, 0);
        for (size_t i = 0; i < samples.size(); ++i) {
            const double step = i < samples.size() / 2 ? 0.0 : 0.5;
            acc.add(samples[i] + sim::pose_attitude(0.5 + step, 0) - sim::pose_attitude(0.5, 0), t);
            t += 25'000'000;
        }
        const StillVerdict v = acc.still();
        EXPECT_FALSE(v.still) << v.drift << " " << v.drift_se;
        EXPECT_NE(v.why.find("shifted"), std::string::npos) << v.why;
    }
    // Noise alone: still, in all of 200 windows.
    int moved = 0;
    for (int k = 0; k < 200; ++k) {
        SteadyAccumulator acc(daemon_options);
        int64_t t = 0;
        for (const auto& g : daemon_samples(2, 300 + static_cast<uint64_t>(k), 0.5, 0.5)) {
            acc.add(g, t);
            t += 25'000'000;
        }
        const StillVerdict v = acc.still();
        if (!v.still)
            std::printf("noise window %d: %s\n", k, v.why.c_str());
        moved += v.still ? 0 : 1;
    }
    EXPECT_EQ(moved, 0);
}

// Past max_blocks the samples are kept as block means: the mean stays exact, the error honest.
TEST(SteadyAccumulator, MergedBlocksKeepTheMeanExactAndTheErrorHonest)
{
    StillOptions o;
    o.max_blocks = 64;
    double sum2 = 0, se2 = 0;
    const int repeats = 500;
    for (int k = 0; k < repeats; ++k) {
        SteadyAccumulator acc(o);
        const auto x = low_passed(5000, 9000 + static_cast<uint64_t>(k), 0.5);
        double exact = 0;
        for (size_t i = 0; i < x.size(); ++i) {
            acc.add(Vec3(x[i], 0, 0), static_cast<int64_t>(i) * 1'000'000);
            exact += x[i];
        }
        ASSERT_LE(acc.block_size() * 64, 2 * x.size());
        EXPECT_NEAR(acc.mean().x(), exact / static_cast<double>(x.size()), 1e-12);
        const double m = acc.mean().x();
        sum2 += m * m; // the true mean is 0
        const double se = acc.along(Vec3::UnitX()).standard_error;
        se2 += se * se;
    }
    EXPECT_NEAR(std::sqrt(se2 / sum2), 1.0, 0.25);
}

} // namespace
} // namespace acceld::calib
