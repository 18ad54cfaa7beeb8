// SPDX-License-Identifier: MIT
// Standard errors in mg, ppm and mrad: the conversion from the fit's units, the JSON form (strict), the
// line accelctl prints, and the coefficient file that keeps them.
#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/coefficients_file.h"
#include "calib/physical_errors.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

using json = nlohmann::json;

TEST(PhysicalErrors, BiasInMgScaleInPpmCrossInMrad)
{
    // 256 counts per g: 0.256 counts of bias is 1 mg; 1e-3 / 256 of K is 1000 ppm of scale or 1 mrad.
    const std::vector<const char*> names = parameter_names(Gauge::kSymmetric);
    const std::vector<double> se
        = { 0.256, 0.512, 0.0256, 1e-3 / 256, 2e-5 / 256, 1e-6 / 256, 1e-3 / 256, 5e-4 / 256, 2e-4 / 256 };
    const auto e = physical_errors(names, se, {}, 256.0);
    ASSERT_EQ(e.size(), 9u);
    EXPECT_EQ(e[0].kind, ErrorKind::kBias);
    EXPECT_EQ(e[0].axes, "x");
    EXPECT_NEAR(e[0].value, 1.0, 1e-12);
    EXPECT_NEAR(e[1].value, 2.0, 1e-12);
    EXPECT_NEAR(e[2].value, 0.1, 1e-12);
    EXPECT_EQ(e[3].kind, ErrorKind::kScale);
    EXPECT_NEAR(e[3].value, 1000.0, 1e-9);
    EXPECT_NEAR(e[4].value, 20.0, 1e-9);
    EXPECT_NEAR(e[5].value, 1.0, 1e-9);
    EXPECT_EQ(e[6].kind, ErrorKind::kCross);
    EXPECT_EQ(e[6].axes, "xy");
    EXPECT_NEAR(e[6].value, 1.0, 1e-12);
    EXPECT_EQ(e[7].axes, "xz");
    EXPECT_NEAR(e[7].value, 0.5, 1e-12);
    EXPECT_EQ(e[8].axes, "yz");
    // Held parameters have no entry; the full gauge names its six cross terms by row and column.
    std::vector<bool> fitted(9, true);
    fitted[6] = fitted[7] = fitted[8] = false;
    EXPECT_EQ(physical_errors(names, se, fitted, 256.0).size(), 6u);
    const auto full = physical_errors(parameter_names(Gauge::kFull), std::vector<double>(12, 1e-6), {}, 4096);
    ASSERT_EQ(full.size(), 12u);
    EXPECT_EQ(full[6].axes, "yx"); // K_10
    EXPECT_EQ(full[6].kind, ErrorKind::kCross);
    EXPECT_EQ(full[7].kind, ErrorKind::kScale); // K_11
}

TEST(PhysicalErrors, JsonRoundTripsAndIsReadStrictly)
{
    const std::vector<PhysicalError> e = { { ErrorKind::kBias, "x", 0.018 }, { ErrorKind::kScale, "z", 8.9 },
        { ErrorKind::kCross, "xy", 0.1 } };
    const json j = physical_errors_json(e);
    EXPECT_EQ(j.dump(), R"({"bias_mg":{"x":0.018},"cross_mrad":{"xy":0.1},"scale_ppm":{"z":8.9}})");
    const auto back = parse_physical_errors(j, "se");
    ASSERT_TRUE(back.ok()) << back.error().message();
    EXPECT_EQ(describe_physical_errors(*back), "bias x 0.018 mg, scale z 8.9 ppm, cross xy 0.1 mrad");
    for (const auto& [text, why] : { std::pair { R"({"bias_g":{"x":1}})", "se.bias_g: unknown field" },
             std::pair { R"({"bias_mg":{"w":1}})", "se.bias_mg.w: unknown field" },
             std::pair { R"({"cross_mrad":{"xx":1}})", "se.cross_mrad.xx: unknown field" },
             std::pair { R"({"scale_ppm":{"x":-1}})", "se.scale_ppm.x: not a finite non-negative number" },
             std::pair { R"({"scale_ppm":{"x":"1"}})", "se.scale_ppm.x: expected a number, found string" },
             std::pair { R"({"scale_ppm":[1]})", "se.scale_ppm: expected an object, found array" } }) {
        const auto r = parse_physical_errors(json::parse(text), "se");
        ASSERT_FALSE(r.ok()) << text;
        EXPECT_EQ(r.error().message(), why);
    }
}

TEST(PhysicalErrors, TheLinePrintedForAFitNamesWhatIsHeld)
{
    const json fit = json::parse(R"({"condition": 12.34,
        "standard_errors": {"b_x": 0.05, "K_00": 1e-7},
        "standard_errors_physical": {"bias_mg": {"x": 0.0195, "y": 0.2}, "scale_ppm": {"x": 25.6}},
        "parameter_states": {"b_x": "fitted", "K_00": "fitted", "K_01": "held", "K_12": "held"}})");
    EXPECT_EQ(describe_standard_errors(fit),
        "standard errors (condition 12.3): bias x 0.0195 y 0.2 mg, scale x 25.6 ppm; cross xy held, cross yz "
        "held\n");
    // An older daemon's object: the raw values by name.
    const json old = json::parse(R"({"standard_errors": {"b_x": 0.05, "K_00": 1e-7}})");
    EXPECT_EQ(describe_standard_errors(old), "standard errors: K_00 1e-07 b_x 0.05\n");
    EXPECT_EQ(describe_standard_errors(json::object()), "");
}

// What a real fit reports: auto on a simulated 14-pose recording in counts, then the coefficient file made
// from it keeps the errors and loads them back; a file without them loads as before.
TEST(PhysicalErrors, AFitsErrorsReachItsCoefficientFile)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(14), 1.0, 8);
    CalibrationOptions o;
    auto r = calibrate(rec, o);
    ASSERT_TRUE(r.ok()) << r.error().message();
    const auto e = physical_standard_errors(r.value());
    ASSERT_EQ(e.size(), 9u);
    // The raw standard errors through the recording's own scale (about 256 counts per g).
    EXPECT_NEAR(r->raw_per_g, 256.0, 15.0);
    for (size_t i = 0; i < 9; ++i) {
        const double se = r->standard_errors[i];
        const double expected = i < 3 ? 1e3 * se / r->raw_per_g
            : i < 6                   ? 1e6 * se * r->raw_per_g
                                      : 1e3 * se * r->raw_per_g;
        EXPECT_NEAR(e[i].value, expected, 1e-12 * expected) << i;
        EXPECT_GT(e[i].value, 0.0);
    }
    SensorIdentity sensor;
    sensor.lsb_per_g = 256;
    const CoefficientsFile f = to_coefficients_file(r.value(), sensor, 1'800'000'000);
    ASSERT_EQ(f.standard_errors.size(), 9u);
    const std::string text = to_json_text(f);
    EXPECT_NE(text.find("\"standard_errors_physical\""), std::string::npos);
    const auto back = parse_coefficients(text, "cal.json");
    ASSERT_TRUE(back.ok()) << back.error().message();
    ASSERT_EQ(back->standard_errors.size(), 9u);
    EXPECT_EQ(describe_physical_errors(back->standard_errors), describe_physical_errors(e));

    CoefficientsFile plain = f;
    plain.standard_errors.clear();
    const std::string old_text = to_json_text(plain);
    EXPECT_EQ(old_text.find("standard_errors"), std::string::npos);
    const auto old = parse_coefficients(old_text, "old.json");
    ASSERT_TRUE(old.ok()) << old.error().message();
    EXPECT_TRUE(old->standard_errors.empty());

    json bad = json::parse(text);
    bad["standard_errors_physical"]["bias_mg"]["x"] = -1;
    const auto refused = parse_coefficients(bad.dump(), "bad.json");
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.error().message(),
        "bad.json: standard_errors_physical.bias_mg.x: not a finite non-negative number");
}

} // namespace
} // namespace acceld::calib
