// SPDX-License-Identifier: MIT
// The zero reference end to end, on the simulator with a known truth: the real acceld (--simulate) with
// its true calibration, a board mounted 2.0 degrees pitch and -1.5 roll off on a surface tilted 0.8 and
// 0.3 degrees; `accelctl level zero --reversal` turns the simulated device itself; the surface tilt and,
// after a restart on a surface tilted otherwise, that known tilt are read back through the reference;
// steady readings, the relative zero, clear, and what a calibration reset does to the reference.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

std::string placement_config(double surface_pitch, double surface_roll, double yaw = 0)
{
    char buf[400];
    std::snprintf(buf, sizeof buf,
        "[simulation]\nmove_s = 1.0\nmount_pitch_deg = 2.0\nmount_roll_deg = -1.5\nsurface_pitch_deg = %g\n"
        "surface_roll_deg = %g\nyaw_deg = %g\n",
        surface_pitch, surface_roll, yaw);
    return buf;
}

std::vector<json> objects_of(const std::string& out)
{
    std::vector<json> objects;
    std::istringstream lines(out);
    for (std::string line; std::getline(lines, line);)
        objects.push_back(json::parse(line));
    return objects;
}

std::string temp_dir()
{
    char tmpl[] = "/tmp/acceld-level-e2e-XXXXXX";
    return ::mkdtemp(tmpl);
}

// A steady reading through accelctl; its STEADY object.
json steady(const TestDaemon& d, double seconds, int* rc = nullptr)
{
    std::string out;
    const int code = run_program(
        { ACCELCTL_BINARY, "--socket", d.socket(), "--json", "read", "--average", std::to_string(seconds) },
        &out, static_cast<int>(seconds * 1000) + 30000);
    if (rc)
        *rc = code;
    return out.empty() ? json() : json::parse(out);
}

TEST(LevelEndToEnd, ReversalRecoversTheSurfaceTiltAndThenAKnownRotation)
{
    const std::string dir = temp_dir();
    ASSERT_NO_FATAL_FAILURE(write_true_calibration(dir + "/state"));
    TestDaemon d(dir, { "--simulate" }, placement_config(0.8, 0.3));
    ASSERT_TRUE(d.wait_ready()) << d.log();
    // Before: the board's own frame, the mounting offset and the surface together.
    TestClient c(d.socket());
    c.send({ { "cmd", "level" } });
    auto none = c.next_of("LEVEL");
    ASSERT_TRUE(none);
    EXPECT_EQ((*none)["reference"], false);

    std::string out;
    const int rc = run_program(
        { ACCELCTL_BINARY, "--socket", d.socket(), "--json", "level", "zero", "--reversal" }, &out, 120000);
    ASSERT_EQ(rc, 0) << out << d.log();
    const auto objects = objects_of(out);
    ASSERT_FALSE(objects.empty());
    const json& level = objects.back();
    ASSERT_EQ(level["class"], "LEVEL") << level;
    EXPECT_EQ(level["saved"], true);
    EXPECT_EQ(level["reference"], true);
    EXPECT_EQ(level["method"], "reversal");
    bool asked_to_turn = false;
    for (const auto& o : objects)
        asked_to_turn = asked_to_turn || o.value("instruction", "").find("half a turn") != std::string::npos;
    EXPECT_TRUE(asked_to_turn);
    const double sp = level["surface"]["pitch"].get<double>(), sr = level["surface"]["roll"].get<double>();
    const double mp = level["offset"]["pitch"].get<double>(), mr = level["offset"]["roll"].get<double>();
    std::printf(
        "reversal: surface pitch %.4f (error %+.4f, se %.4f) roll %.4f (error %+.4f, se %.4f); mounting "
        "pitch %.4f (error %+.4f) roll %.4f (error %+.4f)\n",
        sp, sp - 0.8, level["surface"]["pitch_se"].get<double>(), sr, sr - 0.3,
        level["surface"]["roll_se"].get<double>(), mp, mp - 2.0, mr, mr + 1.5);
    EXPECT_NEAR(sp, 0.8, 0.02);
    EXPECT_NEAR(sr, 0.3, 0.02);
    EXPECT_NEAR(mp, 2.0, 0.02);
    EXPECT_NEAR(mr, -1.5, 0.02);
    EXPECT_TRUE(std::filesystem::exists(d.state_dir() + "/level.json"));

    // Every SAMPLE says a reference applies and keeps the frame's angles: the device stands at the
    // second placement, where the surface reads the opposite tilt.
    c.send({ { "cmd", "read" } });
    auto s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["reference"], true);
    EXPECT_NEAR((*s)["pitch"].get<double>(), -0.8, 0.5);
    EXPECT_NEAR((*s)["frame_pitch"].get<double>(), 2.0 - 0.8, 0.5);
    c.send({ { "cmd", "status" } });
    auto st = c.next_of("STATUS");
    ASSERT_TRUE(st);
    EXPECT_EQ((*st)["level"]["reference"], true);
    EXPECT_EQ((*st)["level"]["session"]["running"], false);
    EXPECT_EQ(d.stop(), 0);

    // A known rotation: the same board on the surface tilted 1.5 and -0.7 (a restart, which also loads
    // the reference from its file).
    TestDaemon again(dir, { "--simulate" }, placement_config(1.5, -0.7));
    ASSERT_TRUE(again.wait_ready()) << again.log();
    int steady_rc = -1;
    const json r = steady(again, 10, &steady_rc);
    ASSERT_EQ(r.value("class", ""), "STEADY") << r << again.log();
    EXPECT_EQ(steady_rc, 0) << r;
    EXPECT_EQ(r["reference"], true);
    EXPECT_EQ(r["calibrated"], true);
    EXPECT_EQ(r["still"], true);
    const double kp = r["pitch"].get<double>(), kr = r["roll"].get<double>();
    std::printf(
        "known rotation (1.5, -0.7): read pitch %.4f (error %+.4f) roll %.4f (error %+.4f), se %.4f %.4f\n",
        kp, kp - 1.5, kr, kr + 0.7, r["pitch_se"].get<double>(), r["roll_se"].get<double>());
    EXPECT_NEAR(kp, 1.5, 0.02);
    EXPECT_NEAR(kr, -0.7, 0.02);
    EXPECT_NEAR(r["frame_pitch"].get<double>(), 3.5, 0.1) << "the frame still reads offset and surface";
    // The stated error of a 10 s reading at the datasheet's noise, 400 samples of about 0.11 degrees.
    EXPECT_GT(r["pitch_se"].get<double>(), 0.0025);
    EXPECT_LT(r["pitch_se"].get<double>(), 0.012);
    EXPECT_EQ(r["samples"], 400);
    EXPECT_EQ(again.stop(), 0);
}

TEST(LevelEndToEnd, RelativeZeroClearAndACalibrationResetRecomputesTheReference)
{
    const std::string dir = temp_dir();
    ASSERT_NO_FATAL_FAILURE(write_true_calibration(dir + "/state"));
    TestDaemon d(dir, { "--simulate" }, placement_config(0.8, 0.3) + "[level]\ncapture_s = 2\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::string out;
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "level", "zero" }, &out, 60000), 0)
        << out << d.log();
    EXPECT_NE(out.find("zero reference: relative"), std::string::npos) << out;
    // The orientation it was made in reads zero.
    const json r = steady(d, 2);
    ASSERT_EQ(r.value("class", ""), "STEADY") << r;
    EXPECT_NEAR(r["pitch"].get<double>(), 0, 0.05);
    EXPECT_NEAR(r["roll"].get<double>(), 0, 0.05);
    EXPECT_NEAR(r["inclination"].get<double>(), 0, 0.06);

    // A calibration reset: the reference is recomputed from its raw captures under the nominal scale, so
    // that the same orientation still reads zero; the reply and the log say so.
    TestClient c(d.socket());
    c.send({ { "cmd", "calibration_reset" } });
    auto cal = c.next_of("CALIBRATION");
    ASSERT_TRUE(cal);
    EXPECT_EQ((*cal)["calibrated"], false);
    EXPECT_NE((*cal).value("level", "").find("recomputed"), std::string::npos) << *cal;
    const json after = steady(d, 2);
    ASSERT_EQ(after.value("class", ""), "STEADY") << after;
    EXPECT_EQ(after["calibrated"], false);
    EXPECT_EQ(after["reference"], true);
    EXPECT_NEAR(after["pitch"].get<double>(), 0, 0.05);
    EXPECT_NEAR(after["roll"].get<double>(), 0, 0.05);
    EXPECT_NE(d.log().find("recomputed from its captures"), std::string::npos);

    // Clear: the file goes and the frame's angles are back.
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "level", "clear" }, &out), 0) << out;
    EXPECT_FALSE(std::filesystem::exists(d.state_dir() + "/level.json"));
    c.send({ { "cmd", "read" } });
    auto s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["reference"], false);
    EXPECT_FALSE(s->contains("frame_pitch"));
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "level" }, &out), 0);
    EXPECT_NE(out.find("no zero reference"), std::string::npos) << out;

    // Two sessions at once, and a calibration during one, are refused.
    TestClient a(d.socket());
    a.send({ { "cmd", "level_zero" }, { "method", "reversal" } });
    ASSERT_TRUE(a.next_of("PROGRESS"));
    TestClient b(d.socket());
    b.send({ { "cmd", "level_zero" } });
    auto busy = b.next_of("ERROR");
    ASSERT_TRUE(busy);
    EXPECT_EQ((*busy)["code"], "busy");
    b.send({ { "cmd", "calibrate" } });
    busy = b.next_of("ERROR");
    ASSERT_TRUE(busy);
    EXPECT_EQ((*busy)["code"], "busy");
    // A steady read on a connection that already has one waiting is refused too.
    b.send({ { "cmd", "read" }, { "average_s", 1 } });
    b.send({ { "cmd", "read" }, { "average_s", 1 } });
    auto twice = b.next_of("ERROR");
    ASSERT_TRUE(twice);
    EXPECT_EQ((*twice)["code"], "busy");
    EXPECT_TRUE(b.next_of("STEADY", 5000));
}

} // namespace
} // namespace acceld::test
