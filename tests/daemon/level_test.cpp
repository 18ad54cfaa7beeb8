// SPDX-License-Identifier: MIT
// The zero reference's daemon pieces without the daemon: the level session fed with samples of the
// simulator's placements (still, turned, moved), and the level store's file (saved atomically, loaded
// strictly, set aside when corrupt, refused for another sensor, recomputed under a new calibration).
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "calib/tilt_reference.h"
#include "daemon/level_session.h"
#include "daemon/level_store.h"
#include "sim/physics.h"

namespace acceld::daemon {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kPeriodNs = 25'000'000; // 40 Hz

class Feeder {
public:
    explicit Feeder(LevelSession& s)
        : session_(s)
    {
    }
    // Holds the placement still for `seconds` with seeded noise of `noise` counts; true when done.
    bool hold(const sim::Placement& p, double seconds, double noise = 0.5)
    {
        return run(
            seconds, [&](double) { return sim::placement_force(p); }, noise);
    }
    // Shakes the device as hands turning it do.
    bool shake(const sim::Placement& p, double seconds)
    {
        return run(
            seconds,
            [&](double t) -> Eigen::Vector3d {
                return sim::placement_force(p) + Eigen::Vector3d(0.05 * std::sin(40 * t), 0, 0);
            },
            0.5);
    }
    template <typename Force> bool run(double seconds, Force force, double noise)
    {
        const int n = static_cast<int>(seconds * 40);
        for (int i = 0; i < n; ++i) {
            driver::Sample s;
            s.seq = seq_++;
            s.mono_ns = t_ += kPeriodNs;
            const Eigen::Vector3d c = force(static_cast<double>(i) / 40) * 256.0;
            for (int k = 0; k < 3; ++k)
                s.counts[static_cast<size_t>(k)] = c[k] + noise * normal_(rng_);
            if (session_.feed(s, out))
                return true;
        }
        return false;
    }
    bool said(const std::string& state, const std::string& words = "") const
    {
        for (const auto& p : out)
            if (p.state == state && p.message.find(words) != std::string::npos)
                return true;
        return false;
    }
    std::vector<LevelProgress> out;
    int64_t t_ = 1'000'000'000;

private:
    LevelSession& session_;
    uint64_t seq_ = 0;
    std::mt19937_64 rng_ { 3 };
    std::normal_distribution<double> normal_;
};

LevelSessionOptions options(calib::ZeroMethod m)
{
    LevelSessionOptions o;
    o.method = m;
    o.capture_s = 2;
    return o;
}

const sim::Placement kA { 2.0, -1.5, 0.8, 0.3, 0 };
const sim::Placement kB { 2.0, -1.5, 0.8, 0.3, 180 };

TEST(LevelSession, RelativeZeroCapturesOneStillPlacement)
{
    LevelSession s(options(calib::ZeroMethod::kRelative));
    EXPECT_NE(s.start().instruction.find("becomes pitch = roll = 0"), std::string::npos);
    Feeder f(s);
    EXPECT_TRUE(f.hold(kA, 4));
    ASSERT_EQ(s.captures().size(), 1u);
    EXPECT_TRUE(f.said("capturing", "Still"));
    EXPECT_TRUE(f.said("captured"));
    const auto& c = s.captures()[0];
    EXPECT_NEAR(c.duration_s, 2.0, 0.05);
    EXPECT_TRUE(c.mean_counts.isApprox(sim::placement_force(kA) * 256, 1e-3));
    // The error of a 0.5-count noise over 80 samples.
    EXPECT_NEAR(c.se_counts.x(), 0.5 / std::sqrt(80.0), 0.03);
}

TEST(LevelSession, ReversalAsksForTheHalfTurnAndWaitsForAMove)
{
    LevelSession s(options(calib::ZeroMethod::kReversal));
    Feeder f(s);
    EXPECT_FALSE(f.hold(kA, 4));
    EXPECT_TRUE(s.wants_turn());
    EXPECT_TRUE(f.said("turn", "Placement 1 captured"));
    EXPECT_NE(f.out.back().instruction.find("half a turn"), std::string::npos);
    // Still without having moved: the same placement again is no reversal.
    EXPECT_FALSE(f.hold(kA, 5));
    EXPECT_EQ(s.captures().size(), 1u);
    // Turned (the hands shake it), then still.
    EXPECT_FALSE(f.shake(kB, 1));
    EXPECT_TRUE(f.hold(kB, 4));
    ASSERT_EQ(s.captures().size(), 2u);
    auto r = calib::solve_reference(
        calib::ZeroMethod::kReversal, s.captures(), nullptr, 256, Eigen::Matrix3d::Identity());
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r->surface->pitch_deg, 0.8, 0.02);
    EXPECT_NEAR(r->surface->roll_deg, 0.3, 0.02);
}

TEST(LevelSession, AMoveDuringACaptureSpoilsItAndItIsTakenAgain)
{
    LevelSession s(options(calib::ZeroMethod::kLevelSurface));
    Feeder f(s);
    EXPECT_FALSE(f.hold(kA, 1.2)); // capturing, not done
    EXPECT_FALSE(f.shake(kA, 0.5));
    EXPECT_TRUE(f.said("waiting", "moved during the capture"));
    EXPECT_TRUE(s.captures().empty());
    EXPECT_TRUE(f.hold(kA, 4));
    EXPECT_EQ(s.captures().size(), 1u);
}

TEST(LevelSession, ACreepDuringACaptureIsRefused)
{
    LevelSession s(options(calib::ZeroMethod::kRelative));
    Feeder f(s);
    // Half a degree of pitch over the 2 s capture: too slow for the window's scatter, not for the halves.
    bool done = f.run(
        2.6, [](double t) { return sim::pose_attitude(0.5 * t / 2, 0); }, 0.3);
    EXPECT_FALSE(done);
    EXPECT_TRUE(f.said("waiting", "shifted")) << (f.out.empty() ? "" : f.out.back().message);
}

TEST(LevelSession, RetakeSecondAsksForTheTurnAgainAndTheSimulatorsTurnCountsAsTheMove)
{
    LevelSession s(options(calib::ZeroMethod::kReversal));
    Feeder f(s);
    f.hold(kA, 4);
    const int generation = s.request_generation();
    s.hold_off_until(f.t_ + 1'000'000'000); // the simulator turns it for a second
    EXPECT_TRUE(f.hold(kB, 5));
    std::vector<LevelProgress> out;
    s.retake_second("the two placements are 92 degrees apart", out);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].state, "rejected");
    EXPECT_EQ(s.captures().size(), 1u);
    EXPECT_TRUE(s.wants_turn());
    EXPECT_GT(s.request_generation(), generation);
}

TEST(LevelSession, AGapInTheSamplesDiscardsTheCapture)
{
    LevelSession s(options(calib::ZeroMethod::kRelative));
    Feeder f(s);
    EXPECT_FALSE(f.hold(kA, 1.2));
    f.t_ += 2'000'000'000;
    EXPECT_FALSE(f.hold(kA, 0.2));
    EXPECT_TRUE(f.said("waiting", "sent nothing"));
    EXPECT_TRUE(f.hold(kA, 4));
}

// ----- the store --------------------------------------------------------------------------------

calib::SensorIdentity simulated()
{
    calib::SensorIdentity s;
    s.bus = "simulated";
    s.devid = 0xE5;
    return s;
}

calib::CoefficientsFile truth_file(const sim::ErrorModel& m)
{
    calib::CoefficientsFile f;
    f.sensor = simulated();
    f.created = "2026-01-01T00:00:00Z";
    f.method = "auto";
    f.coefficients.K = m.true_K();
    f.coefficients.b = m.true_b();
    return f;
}

class LevelStoreTest : public testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/acceld-level-test-XXXXXX";
        dir_ = ::mkdtemp(tmpl);
    }
    void TearDown() override { fs::remove_all(dir_); }

    LevelRecord reversal(const sim::ErrorModel& m) const
    {
        LevelRecord r;
        r.method = calib::ZeroMethod::kReversal;
        r.created = "2026-02-01T00:00:00Z";
        r.sensor = simulated();
        r.made_under = "auto, 2026-01-01T00:00:00Z";
        for (const auto& p : { kA, kB })
            r.captures.push_back(
                { m.apply(sim::placement_force(p)), Eigen::Vector3d::Constant(0.03), 400, 10 });
        return r;
    }

    std::string dir_;
};

TEST_F(LevelStoreTest, SavedAtomicallyLoadedAgainAndRecomputedFromItsCaptures)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(2);
    const calib::CoefficientsFile cal = truth_file(model);
    LevelStore store(dir_, Eigen::Matrix3d::Identity(), {});
    EXPECT_NE(store.load(simulated(), &cal).find("no zero reference"), std::string::npos);
    EXPECT_EQ(store.rotation(), nullptr);
    const LevelRecord rec = reversal(model);
    auto solved = calib::solve_reference(
        rec.method, rec.captures, &cal.coefficients, 256, Eigen::Matrix3d::Identity());
    ASSERT_TRUE(solved.ok());
    ASSERT_TRUE(store.save_and_apply(rec, *solved).ok());
    ASSERT_NE(store.rotation(), nullptr);
    EXPECT_TRUE(fs::exists(dir_ + "/level.json"));
    for (const auto& e : fs::directory_iterator(dir_))
        EXPECT_EQ(e.path().filename().string().find(".acceld-save-"), std::string::npos) << e.path();

    // Another start: the file loads, and the captures solve to the same reference.
    LevelStore again(dir_, Eigen::Matrix3d::Identity(), {});
    EXPECT_NE(again.load(simulated(), &cal).find("loaded"), std::string::npos) << again.report();
    ASSERT_TRUE(again.reference());
    EXPECT_NEAR(again.reference()->surface->pitch_deg, 0.8, 1e-9);
    EXPECT_TRUE(again.rotation()->isApprox(*store.rotation(), 1e-12));
    const nlohmann::json j = again.to_json();
    EXPECT_EQ(j["class"], "LEVEL");
    EXPECT_EQ(j["reference"], true);
    EXPECT_EQ(j["method"], "reversal");
    EXPECT_EQ(j["captures"].size(), 2u);
    EXPECT_NEAR(j["surface"]["roll"].get<double>(), 0.3, 1e-9);

    // A calibration reset: recomputed under the nominal scale, said so, and still applied.
    auto changed = again.follow(simulated(), nullptr);
    ASSERT_TRUE(changed);
    EXPECT_NE(changed->find("recomputed"), std::string::npos) << *changed;
    EXPECT_NE(changed->find("uncalibrated"), std::string::npos) << *changed;
    ASSERT_TRUE(again.reference());
    EXPECT_GT(std::abs(again.reference()->offset.pitch_deg - 2.0), 0.05);
    // Nothing changed: nothing to say.
    EXPECT_FALSE(again.follow(nullptr));
    // The calibration back: the truth again.
    ASSERT_TRUE(again.follow(&cal));
    EXPECT_NEAR(again.reference()->offset.pitch_deg, 2.0, 1e-9);

    // Cleared: the file goes, nothing applies.
    ASSERT_TRUE(again.clear().ok());
    EXPECT_FALSE(fs::exists(dir_ + "/level.json"));
    EXPECT_EQ(again.rotation(), nullptr);
    EXPECT_TRUE(again.clear().ok()) << "clearing twice is fine";
}

TEST_F(LevelStoreTest, AnotherSensorsReferenceIsNotApplied)
{
    const sim::ErrorModel model = sim::ErrorModel::ideal();
    const LevelRecord rec = reversal(model);
    auto solved = calib::solve_reference(rec.method, rec.captures, nullptr, 256, Eigen::Matrix3d::Identity());
    LevelStore store(dir_, Eigen::Matrix3d::Identity(), {});
    ASSERT_TRUE(store.save_and_apply(rec, *solved).ok());
    calib::SensorIdentity other = simulated();
    other.address = 0x1D;
    LevelStore again(dir_, Eigen::Matrix3d::Identity(), {});
    EXPECT_NE(again.load(other, nullptr).find("another sensor"), std::string::npos) << again.report();
    EXPECT_EQ(again.rotation(), nullptr);
    EXPECT_TRUE(fs::exists(dir_ + "/level.json")) << "not corrupt: kept";
    // A DEVID read later that is not the file's withdraws it.
    LevelStore third(dir_, Eigen::Matrix3d::Identity(), {});
    calib::SensorIdentity unknown = simulated();
    unknown.devid = -1;
    third.load(unknown, nullptr);
    ASSERT_NE(third.rotation(), nullptr);
    calib::SensorIdentity wrong = simulated();
    wrong.devid = 0x00;
    auto withdrawn = third.follow(wrong, nullptr);
    ASSERT_TRUE(withdrawn);
    EXPECT_NE(withdrawn->find("withdrawn"), std::string::npos);
    EXPECT_EQ(third.rotation(), nullptr);
}

TEST_F(LevelStoreTest, ACorruptFileIsSetAsideAndNothingApplies)
{
    for (const std::string& text :
        { std::string("{not json"), std::string("{\"format\":\"acceld-level\"}"), std::string("[1,2,3]") }) {
        std::ofstream(dir_ + "/level.json") << text;
        LevelStore store(dir_, Eigen::Matrix3d::Identity(), {});
        const std::string report = store.load(simulated(), nullptr);
        EXPECT_NE(report.find("corrupt"), std::string::npos) << report;
        EXPECT_EQ(store.rotation(), nullptr);
        EXPECT_FALSE(fs::exists(dir_ + "/level.json"));
    }
    int aside = 0;
    for (const auto& e : fs::directory_iterator(dir_))
        aside += e.path().filename().string().find("level.json.corrupt-") == 0 ? 1 : 0;
    EXPECT_EQ(aside, 3);
}

TEST(LevelFile, RoundTripsAndRefusesWhatIsNotOne)
{
    LevelRecord r;
    r.method = calib::ZeroMethod::kLevelSurface;
    r.created = "2026-02-01T00:00:00Z";
    r.sensor = simulated();
    r.made_under = "uncalibrated";
    r.captures.push_back({ Eigen::Vector3d(1, 2, 250), Eigen::Vector3d(0.01, 0.02, 0.03), 400, 10 });
    auto back = parse_level(level_json_text(r, nullptr), "t");
    ASSERT_TRUE(back.ok()) << back.error().message();
    EXPECT_EQ(back->method, calib::ZeroMethod::kLevelSurface);
    EXPECT_EQ(back->captures[0].mean_counts, r.captures[0].mean_counts);
    EXPECT_EQ(back->captures[0].samples, 400u);
    EXPECT_EQ(back->sensor.devid, 0xE5);
    // Two captures for a one-placement method; an unknown field; a string for a number.
    r.captures.push_back(r.captures[0]);
    EXPECT_FALSE(parse_level(level_json_text(r, nullptr), "t").ok());
    auto j = nlohmann::json::parse(level_json_text(back.value(), nullptr));
    j["extra"] = 1;
    EXPECT_NE(parse_level(j.dump(), "t").error().message().find("extra: unknown field"), std::string::npos);
    j.erase("extra");
    j["captures"][0]["samples"] = "many";
    EXPECT_FALSE(parse_level(j.dump(), "t").ok());
}

} // namespace
} // namespace acceld::daemon
