// SPDX-License-Identifier: MIT
// The ADXL345 register map with the datasheet's names (Analog Devices ADXL345 data sheet, Rev. E,
// Table 19 and "Register Definitions"), so that driver code never carries a bare register number.
#pragma once

#include <array>
#include <cstdint>

namespace acceld::driver::adxl345 {

enum class Register : uint8_t {
    DEVID = 0x00, // device ID, reads 0xE5
    THRESH_TAP = 0x1D, // tap threshold, 62.5 mg/LSB
    OFSX = 0x1E, // x offset, 15.6 mg/LSB, two's complement
    OFSY = 0x1F, // y offset
    OFSZ = 0x20, // z offset
    DUR = 0x21, // tap duration, 625 us/LSB
    LATENT = 0x22, // tap latency, 1.25 ms/LSB
    WINDOW = 0x23, // tap window, 1.25 ms/LSB
    THRESH_ACT = 0x24, // activity threshold, 62.5 mg/LSB
    THRESH_INACT = 0x25, // inactivity threshold, 62.5 mg/LSB
    TIME_INACT = 0x26, // inactivity time, 1 s/LSB
    ACT_INACT_CTL = 0x27, // axis enable for activity and inactivity detection
    THRESH_FF = 0x28, // free-fall threshold, 62.5 mg/LSB
    TIME_FF = 0x29, // free-fall time, 5 ms/LSB
    TAP_AXES = 0x2A, // axis control for single/double tap
    ACT_TAP_STATUS = 0x2B, // source of single/double tap (read only)
    BW_RATE = 0x2C, // data rate and power mode control
    POWER_CTL = 0x2D, // power-saving features control
    INT_ENABLE = 0x2E, // interrupt enable control
    INT_MAP = 0x2F, // interrupt mapping control: a set bit sends that interrupt to INT2
    INT_SOURCE = 0x30, // source of interrupts (read only; reading data clears DATA_READY/Watermark/Overrun)
    DATA_FORMAT = 0x31, // data format control
    DATAX0 = 0x32, // x-axis data 0 (low byte)
    DATAX1 = 0x33, // x-axis data 1 (high byte)
    DATAY0 = 0x34,
    DATAY1 = 0x35,
    DATAZ0 = 0x36,
    DATAZ1 = 0x37,
    FIFO_CTL = 0x38, // FIFO control
    FIFO_STATUS = 0x39, // FIFO status (read only)
};

constexpr uint8_t address_of(Register r)
{
    return static_cast<uint8_t>(r);
}

// DEVID: the fixed device ID of an ADXL345.
inline constexpr uint8_t kDevId = 0xE5;

// The two 7-bit addresses: ALT ADDRESS pin low (0x53) or high (0x1D).
inline constexpr uint8_t kAddressAltLow = 0x53;
inline constexpr uint8_t kAddressAltHigh = 0x1D;

// The six data bytes DATAX0..DATAZ1, read in one burst so that all axes come from one sample.
inline constexpr size_t kDataBytes = 6;

// The FIFO holds 32 samples (plus the one in the output registers, which the count includes).
inline constexpr size_t kFifoDepth = 32;

// After a data read, wait this long before the next FIFO read ("Retrieving Data from FIFO": 5 us).
inline constexpr int64_t kFifoReadGapNs = 5'000;

namespace bw_rate {
inline constexpr uint8_t LOW_POWER = 1u << 4; // reduced power, somewhat higher noise
inline constexpr uint8_t RATE_MASK = 0x0F; // output data rate code, see kRateHz
} // namespace bw_rate

namespace power_ctl {
inline constexpr uint8_t LINK = 1u << 5; // links activity and inactivity
inline constexpr uint8_t AUTO_SLEEP = 1u << 4;
inline constexpr uint8_t MEASURE = 1u << 3; // 0 = standby, 1 = measurement mode
inline constexpr uint8_t SLEEP = 1u << 2;
inline constexpr uint8_t WAKEUP_MASK = 0x03;
} // namespace power_ctl

// Bits shared by INT_ENABLE, INT_MAP and INT_SOURCE.
namespace interrupt {
inline constexpr uint8_t DATA_READY = 1u << 7; // new data is available
inline constexpr uint8_t SINGLE_TAP = 1u << 6;
inline constexpr uint8_t DOUBLE_TAP = 1u << 5;
inline constexpr uint8_t ACTIVITY = 1u << 4;
inline constexpr uint8_t INACTIVITY = 1u << 3;
inline constexpr uint8_t FREE_FALL = 1u << 2;
inline constexpr uint8_t WATERMARK = 1u << 1; // FIFO entries reached the FIFO_CTL samples field
inline constexpr uint8_t OVERRUN = 1u << 0; // new data replaced unread data
} // namespace interrupt

namespace data_format {
inline constexpr uint8_t SELF_TEST = 1u << 7; // applies a self-test force to the sensor
inline constexpr uint8_t SPI = 1u << 6; // 1 = 3-wire SPI
inline constexpr uint8_t INT_INVERT = 1u << 5; // 1 = interrupts active low
inline constexpr uint8_t FULL_RES = 1u << 3; // 1 = 4 mg/LSB in every range; 0 = 10 bits
inline constexpr uint8_t JUSTIFY = 1u << 2; // 1 = left-justified (MSB) mode
inline constexpr uint8_t RANGE_MASK = 0x03; // 0 = +-2 g, 1 = +-4 g, 2 = +-8 g, 3 = +-16 g
} // namespace data_format

namespace fifo_ctl {
inline constexpr uint8_t MODE_SHIFT = 6;
inline constexpr uint8_t MODE_MASK = 0xC0;
inline constexpr uint8_t MODE_BYPASS = 0u << 6; // FIFO bypassed (and cleared)
inline constexpr uint8_t MODE_FIFO = 1u << 6; // collects up to 32 samples, then stops
inline constexpr uint8_t MODE_STREAM = 2u << 6; // holds the last 32 samples, oldest overwritten
inline constexpr uint8_t MODE_TRIGGER = 3u << 6;
inline constexpr uint8_t TRIGGER = 1u << 5; // trigger event to INT2 (1) or INT1 (0)
inline constexpr uint8_t SAMPLES_MASK = 0x1F; // watermark level in stream/FIFO mode
} // namespace fifo_ctl

namespace fifo_status {
inline constexpr uint8_t FIFO_TRIG = 1u << 7; // a trigger event occurred
inline constexpr uint8_t ENTRIES_MASK = 0x3F; // samples stored in the FIFO (0..32)
} // namespace fifo_status

// BW_RATE rate codes 0x0..0xF and their output data rates in Hz (Table 7): each code doubles the rate,
// 0xF = 3200 Hz. The bandwidth is half the output data rate.
inline constexpr size_t kRateCodes = 16;
inline constexpr std::array<double, kRateCodes> kRateHz = {
    0.09765625, // 0x0: 0.10 Hz
    0.1953125, // 0x1: 0.20 Hz
    0.390625, // 0x2: 0.39 Hz
    0.78125, // 0x3: 0.78 Hz
    1.5625, // 0x4: 1.56 Hz
    3.125, // 0x5: 3.13 Hz
    6.25, // 0x6
    12.5, // 0x7
    25.0, // 0x8
    50.0, // 0x9
    100.0, // 0xA (reset default)
    200.0, // 0xB
    400.0, // 0xC
    800.0, // 0xD
    1600.0, // 0xE
    3200.0, // 0xF
};
static_assert(kRateHz[0xF] == 3200.0 && kRateHz[0xA] == 100.0);

// The rate times 1024, exact: 100 * 2^code (0x0 is 100/1024 Hz). Integer arithmetic for timing.
constexpr uint64_t rate_hz_x1024(uint8_t code)
{
    return uint64_t { 100 } << code;
}
static_assert(rate_hz_x1024(0xF) == 3200u * 1024u);

} // namespace acceld::driver::adxl345
