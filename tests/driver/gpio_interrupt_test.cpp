// SPDX-License-Identifier: MIT
// GpioInterrupt lookups fail clearly on a machine without the chip, and skip chips they cannot open;
// TimerPacer basics.
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <poll.h>

#include "driver/gpio_interrupt.h"
#include "driver/timer_pacer.h"

namespace acceld::driver {
namespace {

bool has_gpiochips()
{
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator("/dev", ec))
        if (entry.path().filename().string().rfind("gpiochip", 0) == 0)
            return true;
    return false;
}

TEST(GpioInterruptTest, MissingChipByNameSaysWhatExists)
{
    if (has_gpiochips())
        GTEST_SKIP() << "this machine has GPIO chips";
    auto irq = GpioInterrupt::open("gpiochip4", "GPIO17");
    ASSERT_FALSE(irq.ok());
    EXPECT_EQ(irq.error().code(), ENODEV);
    EXPECT_EQ(irq.error().message(),
        "GPIO chip \"gpiochip4\" not found by path, name or label; this machine has no GPIO chips (no "
        "/dev/gpiochip*)");
}

TEST(GpioInterruptTest, MissingChipByPathOrLabelFailsTheSameWay)
{
    if (has_gpiochips())
        GTEST_SKIP() << "this machine has GPIO chips";
    for (const char* spec : { "/dev/gpiochip4", "pinctrl-rp1", "0" }) {
        auto irq = GpioInterrupt::open(spec, "17");
        ASSERT_FALSE(irq.ok()) << spec;
        EXPECT_EQ(irq.error().code(), ENODEV);
        EXPECT_NE(irq.error().message().find(std::string("\"") + spec + "\" not found"), std::string::npos);
    }
}

TEST(GpioInterruptTest, ChipListingNamesTheAbsence)
{
    if (has_gpiochips())
        EXPECT_EQ(describe_gpio_chips().rfind("GPIO chips present: gpiochip", 0), 0u);
    else
        EXPECT_EQ(describe_gpio_chips(), "this machine has no GPIO chips (no /dev/gpiochip*)");
}

// A folder standing in for /dev: regular files named like chips, which libgpiod refuses to open
// (ENOTTY), as it would a chip that DevicePolicy= or the file mode keeps closed.
class FakeDevDir : public ::testing::Test {
protected:
    void SetUp() override
    {
        char pattern[] = "/tmp/acceld-gpio-test-XXXXXX";
        ASSERT_NE(::mkdtemp(pattern), nullptr);
        dir_ = pattern;
    }
    void TearDown() override
    {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
    void touch(const std::string& name) { std::ofstream(dir_ + "/" + name).put('\n'); }

    std::string dir_;
};

TEST_F(FakeDevDir, ChipPathsAreListedByNumber)
{
    for (const char* name : { "gpiochip10", "gpiochip2", "i2c-1", "gpiochip0", "gpiochip", "gpiochipx" })
        touch(name);
    EXPECT_EQ(gpio_chip_paths(dir_),
        (std::vector<std::string> { dir_ + "/gpiochip0", dir_ + "/gpiochip2", dir_ + "/gpiochip10" }));
    EXPECT_TRUE(gpio_chip_paths(dir_ + "/absent").empty());
}

TEST_F(FakeDevDir, ChipsThatCannotBeOpenedAreNamedInTheError)
{
    touch("gpiochip0");
    touch("gpiochip1");
    auto irq = GpioInterrupt::open("acceld-test-int", "0", "acceld", dir_);
    ASSERT_FALSE(irq.ok());
    EXPECT_EQ(irq.error().code(), ENODEV);
    const std::string closed = std::string(" (cannot open: ") + std::strerror(ENOTTY) + ")";
    EXPECT_EQ(irq.error().message(),
        "GPIO chip \"acceld-test-int\" not found by path, name or label; GPIO chips present: gpiochip0"
            + closed + ", gpiochip1" + closed);
}

TEST_F(FakeDevDir, ANamedChipThatCannotBeOpenedSaysWhy)
{
    touch("gpiochip3");
    for (const char* spec : { "gpiochip3", "3" }) {
        auto irq = GpioInterrupt::open(spec, "0", "acceld", dir_);
        ASSERT_FALSE(irq.ok()) << spec;
        EXPECT_EQ(irq.error().code(), ENOTTY) << spec;
        EXPECT_EQ(irq.error().message().rfind(std::string("GPIO chip \"") + spec + "\" (" + dir_
                          + "/gpiochip3) cannot be opened: " + std::strerror(ENOTTY),
                      0),
            0u)
            << irq.error().message();
    }
    auto by_path = GpioInterrupt::open(dir_ + "/gpiochip3", "0", "acceld", dir_);
    ASSERT_FALSE(by_path.ok());
    EXPECT_EQ(by_path.error().code(), ENOTTY);
}

TEST(GpioChipMatchTest, NameNumberThenLabelSkippingChipsThatDidNotOpen)
{
    const std::vector<GpioChipEntry> chips {
        { "/dev/gpiochip0", "gpiochip0", "", 0, EACCES },
        { "/dev/gpiochip1", "gpiochip1", "pinctrl-bcm2711", 58, 0 },
        { "/dev/gpiochip4", "gpiochip4", "pinctrl-rp1", 54, 0 },
    };
    EXPECT_EQ(match_gpio_chip("gpiochip0", chips), 0u); // by name even if closed: the error says why
    EXPECT_EQ(match_gpio_chip("4", chips), 2u);
    EXPECT_EQ(match_gpio_chip("pinctrl-bcm2711", chips), 1u);
    EXPECT_EQ(match_gpio_chip("pinctrl-rp1", chips), 2u);
    EXPECT_EQ(match_gpio_chip("", chips), std::nullopt); // a closed chip's unknown label matches nothing
    EXPECT_EQ(match_gpio_chip("7", chips), std::nullopt);
    EXPECT_EQ(describe_gpio_chips(chips),
        std::string("GPIO chips present: gpiochip0 (cannot open: ") + std::strerror(EACCES)
            + "), gpiochip1 [pinctrl-bcm2711] (58 lines), gpiochip4 [pinctrl-rp1] (54 lines)");
}

TEST(TimerPacerTest, RejectsNonPositiveRates)
{
    EXPECT_EQ(TimerPacer::create(0).error().code(), EINVAL);
    EXPECT_EQ(TimerPacer::create(-1).error().code(), EINVAL);
}

TEST(TimerPacerTest, NothingPendingBeforeTheFirstPeriod)
{
    auto pacer = TimerPacer::create(0.5); // first expiry two seconds away
    ASSERT_TRUE(pacer.ok());
    EXPECT_EQ((*pacer)->name(), "timer 0.5 Hz");
    EXPECT_GE((*pacer)->fd(), 0);
    auto event = (*pacer)->consume();
    ASSERT_TRUE(event.ok());
    EXPECT_FALSE(event->has_value());
    pollfd fd { (*pacer)->fd(), POLLIN, 0 };
    EXPECT_EQ(::poll(&fd, 1, 0), 0);
}

} // namespace
} // namespace acceld::driver
