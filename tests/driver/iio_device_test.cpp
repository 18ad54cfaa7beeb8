// SPDX-License-Identifier: MIT
// The IIO device layer on a fake sysfs tree: finding a device by name, id or path and where it sits on
// its bus; the hint the i2c-dev backend gives when a kernel driver owns the part; the attribute and
// scan-element formats of Documentation/ABI/testing/sysfs-bus-iio; the sampling frequency chosen.
#include <gtest/gtest.h>

#include "driver/iio_device.h"
#include "driver/iio_sampler.h"
#include "tests/driver/fake_iio.h"

namespace acceld::driver {
namespace {

using testing::FakeIio;

TEST(IioDevice, FoundByNameIdOrPathWithItsBusAddressAndDriver)
{
    FakeIio fake;
    const std::string dir = fake.add_device(0, "adxl345", "1-0053", "adxl345_i2c", "i2c-1");
    fake.add_device(3, "mma8452", "1-001d", "mma8452", "i2c-1");

    auto by_name = find_iio_device("adxl345", fake.iio_root());
    ASSERT_TRUE(by_name.ok()) << by_name.error().message();
    EXPECT_EQ(by_name->id, "iio:device0");
    EXPECT_EQ(by_name->name, "adxl345");
    EXPECT_EQ(by_name->bus, "i2c-1");
    EXPECT_EQ(by_name->address, 0x53);
    EXPECT_EQ(by_name->driver, "adxl345_i2c");

    auto by_id = find_iio_device("iio:device3", fake.iio_root());
    ASSERT_TRUE(by_id.ok()) << by_id.error().message();
    EXPECT_EQ(by_id->name, "mma8452");
    EXPECT_EQ(by_id->address, 0x1d);

    auto by_path = find_iio_device(fake.iio_root() + "/iio:device0", fake.iio_root());
    ASSERT_TRUE(by_path.ok()) << by_path.error().message();
    EXPECT_EQ(by_path->name, "adxl345");

    const auto all = list_iio_accelerometers(fake.iio_root());
    ASSERT_EQ(all.size(), 2u);
    EXPECT_EQ(all[0].id, "iio:device0");
    EXPECT_EQ(all[1].id, "iio:device3");
}

// A client the firmware named (ACPI's "i2c-ADS0345:00") carries no address in sysfs: the adapter is
// known, the address is not.
TEST(IioDevice, AFirmwareNamedClientHasItsAdapterButNoAddress)
{
    FakeIio fake;
    fake.add_device(0, "adxl345", "i2c-ADS0345:00", "adxl345_i2c", "i2c-0");
    auto d = find_iio_device("adxl345", fake.iio_root());
    ASSERT_TRUE(d.ok()) << d.error().message();
    EXPECT_EQ(d->bus, "i2c-0");
    EXPECT_EQ(d->address, -1);
}

TEST(IioDevice, NotFoundNamesWhatIsThereAndTwinsMustBeNamedByIdOrPath)
{
    FakeIio fake;
    fake.add_device(0, "mma8452", "1-001c", "mma8452");
    auto missing = find_iio_device("adxl345", fake.iio_root());
    ASSERT_FALSE(missing.ok());
    EXPECT_EQ(missing.error().code(), ENOENT);
    EXPECT_NE(missing.error().message().find("accelerometers found: mma8452 (iio:device0, i2c-1 0x1c)"),
        std::string::npos)
        << missing.error().message();
    EXPECT_FALSE(find_iio_device("iio:device9", fake.iio_root()).ok());

    fake.add_device(1, "mma8452", "1-001d", "mma8452");
    auto twins = find_iio_device("mma8452", fake.iio_root());
    ASSERT_FALSE(twins.ok());
    EXPECT_NE(twins.error().message().find("2 IIO devices are named \"mma8452\""), std::string::npos)
        << twins.error().message();
    EXPECT_NE(twins.error().message().find("iio:deviceN"), std::string::npos);
}

TEST(IioDevice, TheEbusyHintGivesTheTwoLinesThatReadThePartThroughItsDriver)
{
    FakeIio fake;
    fake.add_device(0, "adxl345", "1-0053", "adxl345_i2c", "i2c-1");
    const std::string hint = kernel_driver_hint("/dev/i2c-1", 0x53, fake.i2c_root());
    EXPECT_NE(hint.find("the kernel's adxl345_i2c driver owns this address"), std::string::npos) << hint;
    EXPECT_NE(hint.find("backend = \"iio\""), std::string::npos) << hint;
    EXPECT_NE(hint.find("iio_device = \"adxl345\""), std::string::npos) << hint;
    // Nothing bound there, or not an adapter path: nothing to say.
    EXPECT_EQ(kernel_driver_hint("/dev/i2c-1", 0x1d, fake.i2c_root()), "");
    EXPECT_EQ(kernel_driver_hint("sim", 0x53, fake.i2c_root()), "");
}

// The firmware's client ("i2c-ADS0345:00") has no address in its name: the one such client with an IIO
// device on the adapter is named.
TEST(IioDevice, TheEbusyHintFindsAFirmwareNamedClient)
{
    FakeIio fake;
    fake.add_device(0, "adxl345", "i2c-ADS0345:00", "adxl345_i2c", "i2c-0");
    const std::string hint = kernel_driver_hint("/dev/i2c-0", 0x53, fake.i2c_root());
    EXPECT_NE(hint.find("adxl345_i2c"), std::string::npos) << hint;
    EXPECT_NE(hint.find("iio_device = \"adxl345\""), std::string::npos) << hint;
    EXPECT_EQ(kernel_driver_hint("/dev/i2c-3", 0x53, fake.i2c_root()), "");
}

TEST(IioDevice, AttributeFormats)
{
    EXPECT_DOUBLE_EQ(*parse_number("0.038300\n"), 0.0383);
    EXPECT_DOUBLE_EQ(*parse_number("-12"), -12);
    EXPECT_FALSE(parse_number("12 Hz").ok());
    EXPECT_FALSE(parse_number("").ok());
    auto list = parse_number_list("800.000000 400.000000 1.560000\n");
    ASSERT_TRUE(list.ok());
    EXPECT_EQ(*list, (std::vector<double> { 1.56, 400, 800 }));
    EXPECT_FALSE(parse_number_list("[0.1 0.1 100]").ok()); // a range, not a list

    auto mma = parse_channel_type("be:s12/16>>4");
    ASSERT_TRUE(mma.ok());
    EXPECT_TRUE(mma->big_endian);
    EXPECT_TRUE(mma->is_signed);
    EXPECT_EQ(mma->realbits, 12);
    EXPECT_EQ(mma->storagebits, 16);
    EXPECT_EQ(mma->shift, 4);
    auto ts = parse_channel_type("le:s64/64>>0");
    ASSERT_TRUE(ts.ok());
    EXPECT_FALSE(ts->big_endian);
    EXPECT_EQ(ts->bytes(), 8);
    auto repeated = parse_channel_type("le:u10/16X2>>0");
    ASSERT_TRUE(repeated.ok());
    EXPECT_FALSE(repeated->is_signed);
    EXPECT_EQ(repeated->repeat, 2);
    EXPECT_EQ(repeated->bytes(), 4);
    for (const char* bad :
        { "xe:s12/16>>4", "le:s12/12>>4", "le:s12/16", "le:s12/24>>0", "le:s12/16>>4junk" })
        EXPECT_FALSE(parse_channel_type(bad).ok()) << bad;
}

// iio_compute_scan_bytes: each element aligned to its own size, by index, the timestamp last, the scan
// padded to the largest element.
TEST(IioDevice, ScanLayoutAlignsElementsAsTheKernelDoes)
{
    const IioChannelType s16 = *parse_channel_type("be:s12/16>>4");
    const IioChannelType s32 = *parse_channel_type("le:s20/32>>0");
    const IioChannelType ts = *parse_channel_type("le:s64/64>>0");
    auto mma = scan_layout({ { 3, ts }, { 1, s16 }, { 0, s16 }, { 2, s16 } }, { 0, 1, 2 }, 3);
    ASSERT_TRUE(mma.ok()) << mma.error().message();
    EXPECT_EQ(mma->axes[0].offset, 0u);
    EXPECT_EQ(mma->axes[1].offset, 2u);
    EXPECT_EQ(mma->axes[2].offset, 4u);
    ASSERT_TRUE(mma->timestamp.has_value());
    EXPECT_EQ(mma->timestamp->offset, 8u);
    EXPECT_EQ(mma->bytes, 16u);

    auto wide = scan_layout({ { 0, s32 }, { 1, s32 }, { 2, s32 } }, { 0, 1, 2 }, -1);
    ASSERT_TRUE(wide.ok());
    EXPECT_EQ(wide->axes[2].offset, 8u);
    EXPECT_FALSE(wide->timestamp.has_value());
    EXPECT_EQ(wide->bytes, 12u);

    // Axes in another order than x, y, z, and a missing axis.
    auto swapped = scan_layout({ { 0, s16 }, { 1, s16 }, { 2, s16 } }, { 2, 0, 1 }, -1);
    ASSERT_TRUE(swapped.ok());
    EXPECT_EQ(swapped->axes[0].offset, 4u);
    EXPECT_FALSE(scan_layout({ { 0, s16 }, { 1, s16 } }, { 0, 1, 2 }, -1).ok());
}

TEST(IioDevice, DecodesSignedLeftJustifiedAndLittleEndianElements)
{
    const auto scan = testing::be12_scan(-5, 2047, -2048, 123456789);
    auto layout = scan_layout(
        { { 0, *parse_channel_type("be:s12/16>>4") }, { 1, *parse_channel_type("be:s12/16>>4") },
            { 2, *parse_channel_type("be:s12/16>>4") }, { 3, *parse_channel_type("le:s64/64>>0") } },
        { 0, 1, 2 }, 3);
    ASSERT_TRUE(layout.ok());
    EXPECT_EQ(decode_element(scan, layout->axes[0]), -5);
    EXPECT_EQ(decode_element(scan, layout->axes[1]), 2047);
    EXPECT_EQ(decode_element(scan, layout->axes[2]), -2048);
    EXPECT_EQ(decode_element(scan, *layout->timestamp), 123456789);
    const uint8_t le13[2] = { 0x00, 0x10 }; // 0x1000: the sign bit of a 13-bit value
    const IioScanLayout::Element e { 0, *parse_channel_type("le:s13/16>>0") };
    EXPECT_EQ(decode_element(le13, e), -4096);
}

// The ADXL345 sampler's rule on the driver's own list: N x rate_hz (smallest N) where listed, else the
// smallest rate of at least twice rate_hz, else the fastest.
TEST(IioRatePlan, TheSamplingFrequencyComesFromTheDriversList)
{
    const std::vector<double> adxl345 = { 0.09765625, 0.1953125, 0.390625, 0.78125, 1.5625, 3.125, 6.25, 12.5,
        25, 50, 100, 200, 400, 800, 1600, 3200 };
    const std::vector<double> mma8452 = { 1.56, 6.25, 12.5, 50, 100, 200, 400, 800 };
    EXPECT_EQ(choose_sampling_frequency(40, adxl345), 200);
    EXPECT_EQ(choose_sampling_frequency(40, mma8452), 200);
    EXPECT_EQ(choose_sampling_frequency(25, mma8452), 50);
    EXPECT_EQ(choose_sampling_frequency(3, mma8452), 6.25);
    EXPECT_EQ(choose_sampling_frequency(1000, mma8452), 800);
    EXPECT_EQ(choose_sampling_frequency(40, {}), 0);
}

TEST(IioRatePlan, SysfsPollsAWholeMultipleAndBufferedAveragesTheScans)
{
    const RatePlan poll = plan_iio_rate(40, 200, IioMode::kSysfs);
    EXPECT_EQ(poll.native_hz, 200);
    EXPECT_EQ(poll.averaging, 5);
    EXPECT_TRUE(poll.integer_ratio);
    EXPECT_EQ(plan_iio_rate(40, 100, IioMode::kSysfs).averaging, 2); // 2.5 polls: 2, at 80 Hz
    EXPECT_EQ(plan_iio_rate(40, 100, IioMode::kSysfs).native_hz, 80);
    EXPECT_EQ(plan_iio_rate(40, 3200, IioMode::kSysfs).averaging, 8); // at most 8, as the ADXL345 sampler
    EXPECT_EQ(plan_iio_rate(40, 0, IioMode::kSysfs).averaging, 1); // the device's rate unknown
    EXPECT_EQ(plan_iio_rate(40, 25, IioMode::kSysfs).native_hz, 40); // slower device: no averaging

    const RatePlan buffered = plan_iio_rate(40, 200, IioMode::kBuffer, 200);
    EXPECT_EQ(buffered.averaging, 5);
    EXPECT_EQ(buffered.watermark, 5);
    EXPECT_DOUBLE_EQ(buffered.fifo_slack_s, (200 - 5) / 200.0);
    const RatePlan binned = plan_iio_rate(40, 100, IioMode::kBuffer, 100);
    EXPECT_DOUBLE_EQ(binned.averaging, 2.5);
    EXPECT_FALSE(binned.integer_ratio);
    EXPECT_EQ(binned.watermark, 2);
    EXPECT_EQ(
        plan_iio_rate(250, 800, IioMode::kBuffer, 800).watermark, 9); // 3 per output, 3 outputs a wake-up
}

} // namespace
} // namespace acceld::driver
