// SPDX-License-Identifier: MIT
// ADXL345 register-level operations; see adxl345.h.
#include "driver/adxl345.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>

namespace acceld::driver {

using adxl345::Register;
namespace reg = adxl345;

namespace {

std::string hex2(unsigned value)
{
    char text[8];
    std::snprintf(text, sizeof text, "0x%02X", value & 0xFFu);
    return text;
}

const char* register_name(Register r)
{
    switch (r) {
    case Register::BW_RATE:
        return "BW_RATE";
    case Register::POWER_CTL:
        return "POWER_CTL";
    case Register::INT_ENABLE:
        return "INT_ENABLE";
    case Register::INT_MAP:
        return "INT_MAP";
    case Register::DATA_FORMAT:
        return "DATA_FORMAT";
    case Register::FIFO_CTL:
        return "FIFO_CTL";
    default:
        return "register";
    }
}

int range_code(int range_g)
{
    switch (range_g) {
    case 2:
        return 0;
    case 4:
        return 1;
    case 8:
        return 2;
    case 16:
        return 3;
    default:
        return -1;
    }
}

} // namespace

Result<RegisterTable> register_table(const Adxl345Config& config)
{
    const int range = range_code(config.range_g);
    if (range < 0)
        return Error(EINVAL, "range +-" + std::to_string(config.range_g) + " g is not one of 2, 4, 8, 16");
    if (config.rate_code >= reg::kRateCodes)
        return Error(EINVAL, "rate code " + hex2(config.rate_code) + " is not 0x00..0x0F");
    if (config.fifo_mode == FifoMode::kStream && (config.watermark < 1 || config.watermark > 31))
        return Error(EINVAL, "FIFO watermark " + std::to_string(config.watermark) + " is not 1..31");
    if (config.fifo_mode == FifoMode::kBypass && config.interrupt == DataInterrupt::kWatermark)
        return Error(EINVAL, "the Watermark interrupt needs the FIFO in stream mode");

    const uint8_t bw_rate
        = static_cast<uint8_t>(config.rate_code | (config.low_power ? reg::bw_rate::LOW_POWER : 0));
    const uint8_t data_format = static_cast<uint8_t>(
        range | (config.full_resolution ? reg::data_format::FULL_RES : 0)); // active-high, right-justified
    const uint8_t fifo_ctl = config.fifo_mode == FifoMode::kStream
        ? static_cast<uint8_t>(reg::fifo_ctl::MODE_STREAM | (config.watermark & reg::fifo_ctl::SAMPLES_MASK))
        : reg::fifo_ctl::MODE_BYPASS;
    uint8_t int_enable = 0;
    if (config.interrupt == DataInterrupt::kDataReady)
        int_enable |= reg::interrupt::DATA_READY;
    if (config.interrupt == DataInterrupt::kWatermark)
        int_enable |= reg::interrupt::WATERMARK;
    if (config.overrun_interrupt && config.interrupt != DataInterrupt::kNone)
        int_enable |= reg::interrupt::OVERRUN;
    const uint8_t int_map = config.pin == InterruptPin::kInt2 ? int_enable : 0; // a set bit means INT2
    const uint8_t power_ctl = config.measure ? reg::power_ctl::MEASURE : 0;

    // INT_MAP before INT_ENABLE so that no interrupt is raised on the wrong pin.
    return RegisterTable { {
        { Register::BW_RATE, bw_rate },
        { Register::DATA_FORMAT, data_format },
        { Register::FIFO_CTL, fifo_ctl },
        { Register::INT_MAP, int_map },
        { Register::INT_ENABLE, int_enable },
        { Register::POWER_CTL, power_ctl },
    } };
}

double lsb_per_g(int range_g, bool full_resolution)
{
    if (full_resolution || range_g <= 2)
        return 256.0;
    return 256.0 * 2.0 / range_g;
}

int full_scale_counts(int range_g, bool full_resolution)
{
    if (!full_resolution)
        return 512;
    return 512 * std::max(1, range_g / 2);
}

RawSample decode_sample(std::span<const uint8_t, reg::kDataBytes> bytes)
{
    RawSample sample;
    for (size_t axis = 0; axis < 3; ++axis)
        sample.counts[axis] = static_cast<int16_t>(
            static_cast<uint16_t>(bytes[2 * axis]) | static_cast<uint16_t>(bytes[2 * axis + 1] << 8));
    return sample;
}

void self_test_limits(double supply_voltage, std::array<double, 3>& min, std::array<double, 3>& max)
{
    const double v = std::clamp(supply_voltage, 2.0, 3.6);
    const double t = (v - 2.5) / (3.3 - 2.5);
    const double scale_xy = 1.0 + t * (1.77 - 1.0);
    const double scale_z = 1.0 + t * (1.47 - 1.0);
    min = { 50 * scale_xy, -540 * scale_xy, 75 * scale_z };
    max = { 540 * scale_xy, -50 * scale_xy, 875 * scale_z };
}

Adxl345::Adxl345(I2cBus& bus, uint8_t address, const Clock& clock, RetryPolicy retry, SleepFunction sleep)
    : device_(bus, address, retry, sleep)
    , clock_(clock)
    , sleep_(std::move(sleep))
{
}

std::string Adxl345::where() const
{
    char text[8];
    std::snprintf(text, sizeof text, "0x%02x", device_.address());
    return std::string(text) + " on " + device_.bus().name();
}

Status Adxl345::write(Register r, uint8_t value)
{
    return device_.write_register(reg::address_of(r), value);
}

Result<uint8_t> Adxl345::read(Register r)
{
    return device_.read_register(reg::address_of(r));
}

Result<uint8_t> Adxl345::probe()
{
    auto devid = read(Register::DEVID);
    last_devid_.reset();
    if (!devid)
        return devid.error();
    last_devid_ = *devid;
    if (*devid != reg::kDevId)
        return Error(ENODEV,
            "DEVID at 0x00 of " + where() + " reads " + hex2(*devid) + ", expected " + hex2(reg::kDevId)
                + " (an ADXL345)");
    return *devid;
}

Status Adxl345::standby()
{
    return write(Register::POWER_CTL, 0);
}

Status Adxl345::configure(const Adxl345Config& config)
{
    auto table = register_table(config);
    if (!table)
        return table.error();
    config_.reset();
    mismatch_ = false;
    // Standby with interrupts off first: rate, format and FIFO may only change while not measuring,
    // and passing through bypass mode empties the FIFO.
    if (auto ok = write(Register::POWER_CTL, 0); !ok)
        return ok;
    if (auto ok = write(Register::INT_ENABLE, 0); !ok)
        return ok;
    if (auto ok = write(Register::FIFO_CTL, reg::fifo_ctl::MODE_BYPASS); !ok)
        return ok;
    for (const RegisterSetting& setting : *table)
        if (auto ok = write(setting.reg, setting.value); !ok)
            return ok;
    table_ = *table;
    config_ = config;
    return verify();
}

Status Adxl345::verify()
{
    if (!config_)
        return Error(EINVAL, "the ADXL345 at " + where() + " is not configured");
    for (const RegisterSetting& setting : table_) {
        auto value = read(setting.reg);
        if (!value)
            return value.error();
        if (*value != setting.value) {
            mismatch_ = true;
            return Error(EIO,
                std::string(register_name(setting.reg)) + " (" + hex2(reg::address_of(setting.reg)) + ") of "
                    + where() + " reads " + hex2(*value) + ", expected " + hex2(setting.value));
        }
    }
    mismatch_ = false;
    return {};
}

Result<RawSample> Adxl345::read_sample()
{
    uint8_t bytes[reg::kDataBytes];
    if (auto ok = device_.read_registers(reg::address_of(Register::DATAX0), bytes); !ok)
        return ok.error();
    last_data_read_ns_ = clock_.now_ns();
    return decode_sample(std::span<const uint8_t, reg::kDataBytes>(bytes));
}

Result<int> Adxl345::fifo_entries()
{
    auto status = read(Register::FIFO_STATUS);
    if (!status)
        return status.error();
    return static_cast<int>(*status & reg::fifo_status::ENTRIES_MASK);
}

Result<size_t> Adxl345::read_fifo(size_t entries, std::span<RawSample> out)
{
    const size_t count = std::min(entries, out.size());
    for (size_t i = 0; i < count; ++i) {
        // The datasheet asks for 5 us from the end of one data read to the next FIFO read; on a real
        // bus the next transfer's start and address bytes take longer, so this rarely sleeps.
        const int64_t since = clock_.now_ns() - last_data_read_ns_;
        if (since < fifo_read_gap_ns_ && sleep_)
            sleep_(fifo_read_gap_ns_ - since);
        auto sample = read_sample();
        if (!sample)
            return sample.error();
        out[i] = *sample;
    }
    return count;
}

Result<uint8_t> Adxl345::read_int_source()
{
    auto source = read(Register::INT_SOURCE);
    if (!source)
        return source.error();
    if (*source & reg::interrupt::OVERRUN)
        ++overruns_;
    return *source;
}

Result<std::array<double, 3>> Adxl345::average_samples(int count, double rate_hz)
{
    const auto period_ns = static_cast<int64_t>(1e9 / rate_hz);
    std::array<double, 3> sum {};
    for (int i = 0; i < count; ++i) {
        if (sleep_)
            sleep_(period_ns);
        auto sample = read_sample();
        if (!sample)
            return sample.error();
        for (size_t axis = 0; axis < 3; ++axis)
            sum[axis] += sample->counts[axis];
    }
    for (double& s : sum)
        s /= count;
    return sum;
}

Result<SelfTestResult> Adxl345::self_test(const SelfTestOptions& options)
{
    const std::optional<Adxl345Config> previous = config_;
    Adxl345Config test;
    test.range_g = 16; // the datasheet's recommended self-test setting: +-16 g, full resolution
    test.full_resolution = true;
    test.rate_code = 0xA; // 100 Hz
    test.fifo_mode = FifoMode::kBypass;
    test.interrupt = DataInterrupt::kNone;
    test.overrun_interrupt = false;
    if (auto ok = configure(test); !ok)
        return ok.error();
    const double rate = reg::kRateHz[test.rate_code];
    const int samples = std::max(1, options.samples);
    const auto data_format = register_table(test).value()[1].value;
    constexpr int kSettleSamples = 4; // the output settles within a few samples of a change

    SelfTestResult result;
    result.supply_voltage = options.supply_voltage;
    auto settle = average_samples(kSettleSamples, rate);
    if (!settle)
        return settle.error();
    auto off = average_samples(samples, rate);
    if (!off)
        return off.error();
    if (auto ok = write(Register::DATA_FORMAT, data_format | reg::data_format::SELF_TEST); !ok)
        return ok.error();
    settle = average_samples(kSettleSamples, rate);
    if (!settle)
        return settle.error();
    auto on = average_samples(samples, rate);
    if (!on)
        return on.error();
    if (auto ok = write(Register::DATA_FORMAT, data_format); !ok)
        return ok.error();

    result.off = *off;
    result.on = *on;
    self_test_limits(options.supply_voltage, result.min, result.max);
    const double to_datasheet_lsb = 256.0 / lsb_per_g(test.range_g, test.full_resolution);
    result.pass = true;
    for (size_t axis = 0; axis < 3; ++axis) {
        result.delta[axis] = (result.on[axis] - result.off[axis]) * to_datasheet_lsb;
        result.axis_pass[axis]
            = result.delta[axis] >= result.min[axis] && result.delta[axis] <= result.max[axis];
        result.pass = result.pass && result.axis_pass[axis];
    }
    if (previous) {
        if (auto ok = configure(*previous); !ok)
            return ok.error();
    } else if (auto ok = standby(); !ok) {
        return ok.error();
    } else {
        config_.reset();
    }
    return result;
}

} // namespace acceld::driver
