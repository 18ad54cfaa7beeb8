// SPDX-License-Identifier: MIT
// The choice of native rate, averaging factor and watermark for each output rate.
#include <cerrno>

#include <gtest/gtest.h>

#include "driver/rate_plan.h"

namespace acceld::driver {
namespace {

TEST(RatePlanTest, FortyHertzIsTwoHundredAveragedByFive)
{
    auto plan = plan_rate(40);
    ASSERT_TRUE(plan.ok());
    EXPECT_EQ(plan->rate_code, 0xB);
    EXPECT_DOUBLE_EQ(plan->native_hz, 200.0);
    EXPECT_DOUBLE_EQ(plan->averaging, 5.0);
    EXPECT_TRUE(plan->integer_ratio);
    EXPECT_EQ(plan->watermark, 5); // one output sample an interrupt
    EXPECT_DOUBLE_EQ(plan->service_hz, 40.0);
}

TEST(RatePlanTest, NativeRatesAreUsedAsTheyAre)
{
    for (const auto& [hz, code] :
        { std::pair { 50, 0x9 }, { 100, 0xA }, { 200, 0xB }, { 3200, 0xF }, { 25, 0x8 } }) {
        auto plan = plan_rate(hz);
        ASSERT_TRUE(plan.ok()) << hz;
        EXPECT_EQ(plan->rate_code, code) << hz;
        EXPECT_DOUBLE_EQ(plan->averaging, 1.0) << hz;
    }
}

TEST(RatePlanTest, NoIntegerMultipleFallsBackToTimeBinsAtTwiceTheRate)
{
    auto one = plan_rate(1);
    ASSERT_TRUE(one.ok());
    EXPECT_FALSE(one->integer_ratio);
    EXPECT_DOUBLE_EQ(one->native_hz, 3.125);
    EXPECT_DOUBLE_EQ(one->averaging, 3.125);
    auto thirty = plan_rate(30);
    ASSERT_TRUE(thirty.ok());
    EXPECT_DOUBLE_EQ(thirty->native_hz, 100.0);
    EXPECT_FALSE(thirty->integer_ratio);
    auto big = plan_rate(2000);
    ASSERT_TRUE(big.ok());
    EXPECT_DOUBLE_EQ(big->native_hz, 3200.0);
}

TEST(RatePlanTest, WatermarkHoldsWholeOutputSamplesAtMostAHundredTimesASecond)
{
    for (int hz = 1; hz <= 3200; hz = hz < 10 ? hz + 1 : hz * 2) {
        auto plan = plan_rate(hz);
        ASSERT_TRUE(plan.ok());
        EXPECT_GE(plan->watermark, 1);
        EXPECT_LE(plan->watermark, 16) << hz; // half the FIFO stays free for a late service
        EXPECT_GE(plan->native_hz, hz);
        if (plan->integer_ratio && plan->watermark < 16) {
            EXPECT_EQ(plan->watermark % static_cast<int>(plan->averaging), 0) << hz;
            EXPECT_LE(plan->service_hz, kMaxServiceHz) << hz;
        }
        if (hz <= kMaxServiceHz && plan->integer_ratio) {
            EXPECT_DOUBLE_EQ(plan->service_hz, hz) << hz; // one interrupt per output sample
        }
    }
    for (const auto& [hz, watermark] : { std::pair { 200, 2 }, { 800, 8 }, { 1600, 16 }, { 3200, 16 } }) {
        auto plan = plan_rate(hz);
        ASSERT_TRUE(plan.ok());
        EXPECT_EQ(plan->watermark, watermark) << hz;
    }
    auto thirty = plan_rate(30); // blocks of 3 and 4 device samples at 100 Hz
    ASSERT_TRUE(thirty.ok());
    EXPECT_EQ(thirty->watermark, 3);
}

// The FIFO's 32 entries less the watermark, at the native rate the plan picks.
TEST(RatePlanTest, FifoSlackIsTheRoomBeyondTheWatermark)
{
    auto slack_ms = [](int hz) { return plan_rate(hz).value().fifo_slack_s * 1e3; };
    EXPECT_DOUBLE_EQ(slack_ms(40), 135); // 200 Hz, watermark 5
    EXPECT_DOUBLE_EQ(slack_ms(100), 310); // 100 Hz, watermark 1
    EXPECT_DOUBLE_EQ(slack_ms(200), 150); // watermark 2
    EXPECT_DOUBLE_EQ(slack_ms(400), 70); // watermark 4
    EXPECT_DOUBLE_EQ(slack_ms(3200), 5); // watermark 16
}

TEST(RatePlanTest, RatesOutsideTheRangeAreRejected)
{
    for (int hz : { 0, -5, 3201 }) {
        auto plan = plan_rate(hz);
        ASSERT_FALSE(plan.ok());
        EXPECT_EQ(plan.error().code(), EINVAL);
        EXPECT_NE(plan.error().message().find("1..3200 Hz"), std::string::npos);
    }
}

} // namespace
} // namespace acceld::driver
