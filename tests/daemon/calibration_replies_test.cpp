// SPDX-License-Identifier: MIT
// PROGRESS and CALIBRATION as the wire carries them: the parameters' standard errors, states and condition.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calib/calibrator.h"
#include "calib/model.h"
#include "protocol/replies.h"

namespace acceld::protocol {
namespace {

TEST(CalibrationReplies, ProgressCarriesEachParametersStandardErrorOnceThereIsOne)
{
    Progress p;
    p.state = "captured";
    p.pose = 8;
    p.poses = 12;
    EXPECT_FALSE(progress_object(p).contains("standard_errors"));
    EXPECT_FALSE(progress_object(p).contains("error_targets"));

    p.pose = 9;
    p.parameter_names = calib::parameter_names(calib::Gauge::kSymmetric);
    for (size_t i = 0; i < 9; ++i) {
        p.standard_errors.push_back(0.01 * static_cast<double>(i + 1));
        p.error_targets.push_back(0.5);
    }
    const nlohmann::json j = progress_object(p);
    ASSERT_EQ(j["standard_errors"].size(), 9u);
    EXPECT_DOUBLE_EQ(j["standard_errors"]["b_x"].get<double>(), 0.01);
    EXPECT_DOUBLE_EQ(j["standard_errors"]["K_12"].get<double>(), 0.09);
    EXPECT_DOUBLE_EQ(j["error_targets"]["K_01"].get<double>(), 0.5);
    EXPECT_EQ(j["class"], "PROGRESS");
}

TEST(CalibrationReplies, TheFitCarriesStandardErrorsOfTheFittedParametersStatesAndCondition)
{
    calib::CalibrationResult fit;
    fit.method = calib::Method::kAutomatic;
    fit.faces_found = 6;
    fit.parameter_condition = 6.5;
    fit.parameter_names = calib::parameter_names(calib::Gauge::kSymmetric);
    for (size_t i = 0; i < 9; ++i) {
        const bool held = i >= 7;
        fit.standard_errors.push_back(held ? 0.0 : 0.001 * static_cast<double>(i + 1));
        fit.parameter_states.push_back(held ? calib::ParameterState::kHeld : calib::ParameterState::kFitted);
    }
    fit.held_reason = "K_02, K_12 held at zero";
    CalibrationReply reply;
    reply.calibrated = true;
    reply.dry_run = true;
    reply.fit = &fit;
    const nlohmann::json j = calibration_object(reply)["fit"];
    EXPECT_EQ(j["faces"], 6);
    EXPECT_DOUBLE_EQ(j["condition"].get<double>(), 6.5);
    ASSERT_EQ(j["standard_errors"].size(), 7u) << "held parameters have no standard error";
    EXPECT_DOUBLE_EQ(j["standard_errors"]["K_01"].get<double>(), 0.007);
    EXPECT_FALSE(j["standard_errors"].contains("K_02"));
    ASSERT_EQ(j["parameter_states"].size(), 9u);
    EXPECT_EQ(j["parameter_states"]["b_x"], "fitted");
    EXPECT_EQ(j["parameter_states"]["K_12"], "held");
    EXPECT_EQ(j["held_reason"], "K_02, K_12 held at zero");
}

} // namespace
} // namespace acceld::protocol
