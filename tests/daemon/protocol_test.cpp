// SPDX-License-Identifier: MIT
// Request parsing, the SAMPLE formatting and the ALARM object.
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "protocol/protocol.h"
#include "protocol/replies.h"

namespace acceld::protocol {
namespace {

Request ok(std::string_view line)
{
    auto r = parse_request(line);
    EXPECT_TRUE(std::holds_alternative<Request>(r)) << line;
    return std::holds_alternative<Request>(r) ? std::get<Request>(r) : Request {};
}

RequestError bad(std::string_view line)
{
    auto r = parse_request(line);
    EXPECT_TRUE(std::holds_alternative<RequestError>(r)) << line;
    return std::holds_alternative<RequestError>(r) ? std::get<RequestError>(r) : RequestError {};
}

TEST(Protocol, ParsesEveryCommand)
{
    EXPECT_EQ(ok(R"({"cmd":"read"})").cmd, Request::Cmd::kRead);
    EXPECT_EQ(ok(R"({"cmd":"status"})").cmd, Request::Cmd::kStatus);
    EXPECT_EQ(ok(R"({"cmd":"unwatch"})").cmd, Request::Cmd::kUnwatch);
    EXPECT_EQ(ok(R"({"cmd":"calibration"})").cmd, Request::Cmd::kCalibration);
    EXPECT_EQ(ok(R"({"cmd":"calibration_reset"})").cmd, Request::Cmd::kCalibrationReset);
    EXPECT_EQ(ok(R"({"cmd":"calibrate_cancel"})").cmd, Request::Cmd::kCalibrateCancel);
    const Request w = ok(R"({"cmd":"watch","rate_hz":10,"raw":true})");
    EXPECT_EQ(w.cmd, Request::Cmd::kWatch);
    EXPECT_DOUBLE_EQ(w.rate_hz, 10);
    EXPECT_TRUE(w.raw);
    const Request c = ok(R"({"cmd":"calibrate","method":"pso","free":true,"duration":30,"dry_run":true})");
    EXPECT_EQ(c.cmd, Request::Cmd::kCalibrate);
    EXPECT_EQ(c.method, "pso");
    EXPECT_TRUE(c.free);
    EXPECT_DOUBLE_EQ(c.duration_s, 30);
    EXPECT_TRUE(c.dry_run);
    EXPECT_EQ(ok(R"({"cmd":"calibrate","poses":18})").poses, 18);
}

TEST(Protocol, RejectsBadRequestsWithACode)
{
    EXPECT_EQ(bad("not json").code, ErrorCode::kBadRequest);
    EXPECT_EQ(bad("[1,2]").code, ErrorCode::kBadRequest);
    EXPECT_EQ(bad(R"({"command":"read"})").message, "missing \"cmd\"");
    EXPECT_EQ(bad(R"({"cmd":5})").message, "\"cmd\" must be a string");
    const RequestError unknown = bad(R"({"cmd":"launch"})");
    EXPECT_EQ(unknown.code, ErrorCode::kUnknownCommand);
    EXPECT_NE(unknown.message.find("unknown command \"launch\""), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"watch","rate_hz":"fast"})").message.find("\"rate_hz\" must be a number"),
        std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"watch","rate_hz":-1})").message.find("between"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"watch","raw":1})").message.find("true or false"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"read","extra":1})").message.find("unknown field \"extra\""), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"calibrate","duration":10})").message.find("free mode only"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"calibrate","poses":7.5})").message.find("whole number"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"calibrate","method":""})").message.find("non-empty"), std::string::npos);
    // Numbers beyond a double make nlohmann throw out_of_range, not parse_error (found by fuzzing).
    EXPECT_EQ(bad("1e951").code, ErrorCode::kBadRequest);
    EXPECT_EQ(bad(R"({"cmd":"watch","rate_hz":1e400})").code, ErrorCode::kBadRequest);
    // 1e9 / 1e-10 overflowed the period and streamed at the full rate.
    EXPECT_NE(bad(R"({"cmd":"watch","rate_hz":1e-10})").message.find("0 (the full rate) or between"),
        std::string::npos);
    EXPECT_DOUBLE_EQ(ok(R"({"cmd":"watch","rate_hz":0.001})").rate_hz, 0.001);
    EXPECT_DOUBLE_EQ(ok(R"({"cmd":"watch","rate_hz":0})").rate_hz, 0);
}

TEST(Protocol, SampleLineNeverHasAnEmptyNumber)
{
    // A huge but finite value (K = 1e45) gave "g":[,,], which is not JSON.
    Reading r;
    r.raw = { 1e300, -1e45, 3 };
    r.g = Eigen::Vector3d(1e45, -1e300, std::numeric_limits<double>::infinity());
    r.pitch_deg = std::numeric_limits<double>::quiet_NaN();
    std::string line;
    append_sample_open(line, r, 9.80665);
    close_sample(line, 0);
    EXPECT_EQ(line.find(",,"), std::string::npos) << line;
    EXPECT_EQ(line.find("[,"), std::string::npos) << line;
    const auto j = nlohmann::json::parse(line);
    EXPECT_DOUBLE_EQ(j["g"][0].get<double>(), 1e45);
    EXPECT_DOUBLE_EQ(j["raw"][0].get<double>(), 1e300);
    EXPECT_TRUE(j["g"][2].is_null());
    EXPECT_TRUE(j["pitch"].is_null());
}

TEST(Protocol, SampleLineIsJsonWithTheDroppedCount)
{
    Reading r;
    r.seq = 42;
    r.mono_s = 12.5;
    r.unix_s = 1700000000.25;
    r.raw = { 1.5, -2, 256 };
    r.g = Eigen::Vector3d(0.01, -0.02, 1.0);
    r.pitch_deg = -0.5;
    r.roll_deg = -1.1;
    r.calibrated = true;
    r.averaged = 5;
    std::string line;
    append_sample_open(line, r, 9.80665);
    std::string with_drop = line;
    close_sample(line, 0);
    close_sample(with_drop, 3);
    ASSERT_EQ(line.back(), '\n');
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["class"], "SAMPLE");
    EXPECT_EQ(j["seq"], 42);
    EXPECT_DOUBLE_EQ(j["mono"].get<double>(), 12.5);
    EXPECT_DOUBLE_EQ(j["raw"][0].get<double>(), 1.5);
    EXPECT_DOUBLE_EQ(j["g"][2].get<double>(), 1.0);
    EXPECT_NEAR(j["ms2"][2].get<double>(), 9.80665, 1e-4);
    EXPECT_EQ(j["calibrated"], true);
    EXPECT_FALSE(j.contains("dropped"));
    EXPECT_EQ(nlohmann::json::parse(with_drop)["dropped"], 3);
}

TEST(Protocol, NativeWatchParsesAndRefusesWhatItCannotMean)
{
    const Request w = ok(R"({"cmd":"watch","native":true})");
    EXPECT_EQ(w.cmd, Request::Cmd::kWatch);
    EXPECT_TRUE(w.native);
    EXPECT_FALSE(w.raw);
    EXPECT_DOUBLE_EQ(w.rate_hz, 0);
    EXPECT_FALSE(ok(R"({"cmd":"watch","native":false,"rate_hz":10})").native);
    EXPECT_FALSE(ok(R"({"cmd":"watch"})").native);

    const RequestError not_bool = bad(R"({"cmd":"watch","native":"yes"})");
    EXPECT_EQ(not_bool.code, ErrorCode::kBadRequest);
    EXPECT_EQ(not_bool.message, "\"native\" must be true or false");
    EXPECT_EQ(bad(R"({"cmd":"watch","native":1})").code, ErrorCode::kBadRequest);
    // Device samples are neither decimated nor calibrated: saying so is a mistake worth naming.
    const RequestError decimated = bad(R"({"cmd":"watch","native":true,"rate_hz":10})");
    EXPECT_EQ(decimated.code, ErrorCode::kBadRequest);
    EXPECT_NE(decimated.message.find("neither \"rate_hz\" nor \"raw\""), std::string::npos);
    EXPECT_EQ(bad(R"({"cmd":"watch","native":true,"raw":true})").code, ErrorCode::kBadRequest);
    // Only watch takes it.
    EXPECT_NE(
        bad(R"({"cmd":"read","native":true})").message.find("unknown field \"native\""), std::string::npos);

    Request native;
    native.cmd = Request::Cmd::kWatch;
    native.native = true;
    EXPECT_EQ(request_object(native).dump(), R"({"cmd":"watch","native":true})");
    EXPECT_TRUE(ok(request_object(native).dump()).native);
}

TEST(Protocol, AlarmWatchParsesAndRefusesAWatchOfNothing)
{
    const Request both = ok(R"({"cmd":"watch","alarms":true,"rate_hz":2})");
    EXPECT_TRUE(both.alarms);
    EXPECT_TRUE(both.samples);
    EXPECT_DOUBLE_EQ(both.rate_hz, 2);
    const Request alone = ok(R"({"cmd":"watch","alarms":true,"samples":false})");
    EXPECT_TRUE(alone.alarms);
    EXPECT_FALSE(alone.samples);
    EXPECT_TRUE(ok(R"({"cmd":"watch","alarms":true,"native":true})").native);
    EXPECT_FALSE(ok(R"({"cmd":"watch"})").alarms);

    EXPECT_EQ(bad(R"({"cmd":"watch","alarms":"yes"})").message, "\"alarms\" must be true or false");
    EXPECT_NE(
        bad(R"({"cmd":"watch","samples":false})").message.find("leaves nothing to watch"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"watch","alarms":true,"samples":false,"rate_hz":1})").message.find("turns off"),
        std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"watch","alarms":true,"samples":false,"raw":true})").message.find("turns off"),
        std::string::npos);
    EXPECT_EQ(bad(R"({"cmd":"watch","native":true,"samples":true})").code, ErrorCode::kBadRequest);
    EXPECT_NE(
        bad(R"({"cmd":"status","alarms":true})").message.find("unknown field \"alarms\""), std::string::npos);

    Request r;
    r.cmd = Request::Cmd::kWatch;
    r.alarms = true;
    r.samples = false;
    EXPECT_EQ(request_object(r).dump(), R"({"alarms":true,"cmd":"watch","samples":false})");
    const Request back = ok(request_object(r).dump());
    EXPECT_TRUE(back.alarms);
    EXPECT_FALSE(back.samples);
    r.samples = true;
    r.rate_hz = 4;
    EXPECT_EQ(request_object(r).dump(), R"({"alarms":true,"cmd":"watch","rate_hz":4.0,"raw":false})");
}

TEST(Protocol, AlarmObjectSaysWhichLimitItsStateAndTheDecidingSample)
{
    AlarmReport a;
    a.limit = { calib::TiltAngle::kPitch, calib::LimitBound::kMax, 5.0 };
    a.state = calib::AlarmState::kRaised;
    a.change = true;
    a.seq = 4321;
    a.mono_s = 2955.9256726;
    a.unix_s = 1797215143.8103031;
    a.value_deg = 5.12345;
    const nlohmann::json j = alarm_object(a);
    EXPECT_EQ(j.dump(),
        R"({"angle":"pitch","change":true,"class":"ALARM","limit":"pitch_max","mono":2955.925673,"seq":4321,)"
        R"("state":"raised","threshold":5.0,"time":1797215143.810303,"value":5.123})");
    // Unknown (no sample yet): no sample to name.
    AlarmReport unknown;
    unknown.limit = { calib::TiltAngle::kInclination, calib::LimitBound::kMax, 10.0 };
    const nlohmann::json u = alarm_object(unknown);
    EXPECT_EQ(u["state"], "unknown");
    EXPECT_EQ(u["limit"], "inclination_max");
    EXPECT_EQ(u["change"], false);
    EXPECT_FALSE(u.contains("value"));
    EXPECT_FALSE(u.contains("time"));
    // The WATCH of alarms alone names the limits whose states follow.
    EXPECT_EQ(alarm_watch_object({ "pitch_max" }).dump(),
        R"({"alarms":["pitch_max"],"class":"WATCH","enable":true,"samples":false})");
    nlohmann::json w = watch_object(0, false);
    add_watch_alarms(w, {});
    EXPECT_TRUE(w["alarms"].is_array());
    EXPECT_TRUE(w["alarms"].empty());
}

TEST(Protocol, RawLineCarriesTheDeviceSampleInCounts)
{
    RawReading r;
    r.seq = 1234567;
    r.mono_s = 2955.92567261;
    r.unix_s = 1797215143.810303;
    r.raw = { 21, -35, 263 };
    r.rate_hz = 6.25;
    r.lsb_per_g = 256;
    std::string line;
    append_raw_open(line, r);
    std::string with_drop = line;
    close_sample(line, 0);
    close_sample(with_drop, 7);
    ASSERT_EQ(line.back(), '\n');
    EXPECT_EQ(line,
        R"({"class":"RAW","seq":1234567,"time":1797215143.810303,"mono":2955.925673,"raw":[21,-35,263],)"
        R"("rate_hz":6.25,"lsb_per_g":256})"
        "\n");
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j["raw"][0].is_number_integer());
    EXPECT_FALSE(j.contains("dropped"));
    EXPECT_FALSE(j.contains("gap"));
    EXPECT_EQ(nlohmann::json::parse(with_drop)["dropped"], 7);

    r.flags = 3; // saturated, after a gap
    r.rate_hz = 3200;
    r.mono_s = std::numeric_limits<double>::quiet_NaN();
    line.clear();
    append_raw_open(line, r);
    close_sample(line, 0);
    const auto k = nlohmann::json::parse(line);
    EXPECT_EQ(k["saturated"], true);
    EXPECT_EQ(k["gap"], true);
    EXPECT_EQ(k["rate_hz"], 3200);
    EXPECT_TRUE(k["mono"].is_null());
}

TEST(Protocol, LevelRequestsAndSteadyReads)
{
    EXPECT_EQ(ok(R"({"cmd":"level"})").cmd, Request::Cmd::kLevel);
    EXPECT_EQ(ok(R"({"cmd":"level_clear"})").cmd, Request::Cmd::kLevelClear);
    EXPECT_EQ(ok(R"({"cmd":"level_cancel"})").cmd, Request::Cmd::kLevelCancel);
    const Request z = ok(R"({"cmd":"level_zero"})");
    EXPECT_EQ(z.cmd, Request::Cmd::kLevelZero);
    EXPECT_EQ(z.method, "relative");
    EXPECT_EQ(ok(R"({"cmd":"level_zero","method":"reversal"})").method, "reversal");
    EXPECT_EQ(ok(R"({"cmd":"level_zero","method":"level_surface"})").method, "level_surface");
    EXPECT_NE(bad(R"({"cmd":"level_zero","method":"magic"})").message.find("reversal"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"level_zero","method":3})").message.find("method"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"level","method":"reversal"})").message.find("unknown field"), std::string::npos);
    EXPECT_DOUBLE_EQ(ok(R"({"cmd":"read","average_s":2.5})").average_s, 2.5);
    EXPECT_DOUBLE_EQ(ok(R"({"cmd":"read"})").average_s, 0);
    EXPECT_NE(bad(R"({"cmd":"read","average_s":0})").message.find("between"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"read","average_s":4000})").message.find("between"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"read","average_s":"long"})").message.find("number"), std::string::npos);
    EXPECT_NE(bad(R"({"cmd":"read","rate_hz":2})").message.find("unknown field"), std::string::npos);

    Request steady;
    steady.cmd = Request::Cmd::kRead;
    steady.average_s = 10;
    EXPECT_DOUBLE_EQ(ok(request_object(steady).dump()).average_s, 10);
    Request zero;
    zero.cmd = Request::Cmd::kLevelZero;
    zero.method = "reversal";
    EXPECT_EQ(ok(request_object(zero).dump()).method, "reversal");
    for (auto cmd : { Request::Cmd::kLevel, Request::Cmd::kLevelClear, Request::Cmd::kLevelCancel }) {
        Request r;
        r.cmd = cmd;
        EXPECT_EQ(ok(request_object(r).dump()).cmd, cmd) << cmd_name(cmd);
    }
}

// With a zero reference, SAMPLE says so and carries the device frame's angles too; without one it says
// so and carries nothing more.
TEST(Protocol, SampleSaysWhetherAReferenceApplies)
{
    Reading r;
    r.g = Eigen::Vector3d(0, 0, 1);
    std::string plain;
    append_sample_open(plain, r, 9.80665);
    close_sample(plain, 0);
    const auto p = nlohmann::json::parse(plain);
    EXPECT_EQ(p["reference"], false);
    EXPECT_FALSE(p.contains("frame_pitch"));
    r.reference = true;
    r.pitch_deg = 0.8;
    r.frame_pitch_deg = 2.8;
    r.frame_roll_deg = -1.2;
    r.frame_inclination_deg = 3.05;
    std::string line;
    append_sample_open(line, r, 9.80665);
    close_sample(line, 0);
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["reference"], true);
    EXPECT_DOUBLE_EQ(j["pitch"].get<double>(), 0.8);
    EXPECT_DOUBLE_EQ(j["frame_pitch"].get<double>(), 2.8);
    EXPECT_DOUBLE_EQ(j["frame_roll"].get<double>(), -1.2);
    EXPECT_DOUBLE_EQ(j["frame_inclination"].get<double>(), 3.05);
}

TEST(Protocol, ErrorLineCarriesTheCode)
{
    const auto j = nlohmann::json::parse(error_line(ErrorCode::kBusy, "calibration already running"));
    EXPECT_EQ(j["class"], "ERROR");
    EXPECT_EQ(j["code"], "busy");
    EXPECT_EQ(j["message"], "calibration already running");
}

// The client's writer gives back what the daemon's parser reads, and writes only the fields that differ
// from their defaults (accelctl's requests on the wire, as they always were).
TEST(Protocol, RequestObjectRoundTrips)
{
    Request watch;
    watch.cmd = Request::Cmd::kWatch;
    watch.rate_hz = 5;
    watch.raw = true;
    EXPECT_EQ(request_object(watch).dump(), R"({"cmd":"watch","rate_hz":5.0,"raw":true})");
    const Request w = ok(request_object(watch).dump());
    EXPECT_EQ(w.cmd, Request::Cmd::kWatch);
    EXPECT_DOUBLE_EQ(w.rate_hz, 5);
    EXPECT_TRUE(w.raw);

    Request cal;
    cal.cmd = Request::Cmd::kCalibrate;
    EXPECT_EQ(request_object(cal).dump(), R"({"cmd":"calibrate","dry_run":false})");
    cal.method = "pso12";
    cal.free = true;
    cal.duration_s = 20;
    cal.dry_run = true;
    const Request c = ok(request_object(cal).dump());
    EXPECT_EQ(c.method, "pso12");
    EXPECT_TRUE(c.free);
    EXPECT_DOUBLE_EQ(c.duration_s, 20);
    EXPECT_TRUE(c.dry_run);
    cal.free = false; // a duration without free mode is not written (the parser would refuse it)
    cal.poses = 12;
    const Request g = ok(request_object(cal).dump());
    EXPECT_FALSE(g.free);
    EXPECT_DOUBLE_EQ(g.duration_s, 0);
    EXPECT_EQ(g.poses, 12);

    Request fault;
    fault.cmd = Request::Cmd::kSimulateFault;
    fault.fault = "nack";
    fault.count = 3;
    const Request f = ok(request_object(fault).dump());
    EXPECT_EQ(f.fault, "nack");
    EXPECT_EQ(f.count, 3);

    for (auto cmd :
        { Request::Cmd::kRead, Request::Cmd::kUnwatch, Request::Cmd::kStatus, Request::Cmd::kVersion,
            Request::Cmd::kCalibration, Request::Cmd::kCalibrationReset, Request::Cmd::kCalibrateCancel }) {
        Request r;
        r.cmd = cmd;
        EXPECT_EQ(request_object(r).size(), 1u) << cmd_name(cmd);
        EXPECT_EQ(ok(request_object(r).dump()).cmd, cmd) << cmd_name(cmd);
    }
}

} // namespace
} // namespace acceld::protocol
