// SPDX-License-Identifier: MIT
// The ADXL345 driver: probe, configuration as a register table (written in standby, then read back),
// single samples, FIFO drains, INT_SOURCE and the datasheet's self-test. It knows nothing of threads
// or timing policy; the Sampler drives it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "common/clock.h"
#include "common/status.h"
#include "driver/adxl345_registers.h"
#include "driver/i2c_device.h"

namespace acceld::driver {

enum class FifoMode : uint8_t { kBypass, kStream };
enum class InterruptPin : uint8_t { kInt1, kInt2 };
// Which interrupt tells the host there is data. kNone: the host polls FIFO_STATUS.
enum class DataInterrupt : uint8_t { kNone, kDataReady, kWatermark };

struct Adxl345Config {
    int range_g = 2; // 2, 4, 8 or 16
    bool full_resolution = true; // 3.9 mg/LSB in every range; otherwise 10 bits
    uint8_t rate_code = 0xA; // BW_RATE rate code, see adxl345::kRateHz
    bool low_power = false;
    FifoMode fifo_mode = FifoMode::kStream;
    int watermark = 16; // FIFO_CTL samples, 1..31 in stream mode
    DataInterrupt interrupt = DataInterrupt::kWatermark;
    bool overrun_interrupt = true; // also raise the line on Overrun
    InterruptPin pin = InterruptPin::kInt1;
    bool measure = true; // POWER_CTL Measure; false leaves the device in standby

    bool operator==(const Adxl345Config&) const = default;
};

struct RegisterSetting {
    adxl345::Register reg;
    uint8_t value;
    bool operator==(const RegisterSetting&) const = default;
};

// The registers a configuration sets, in the order they are written after entering standby. The
// last entry is POWER_CTL, so measurement starts only once everything else holds.
inline constexpr size_t kConfigRegisters = 6;
using RegisterTable = std::array<RegisterSetting, kConfigRegisters>;

// Fails with EINVAL and says which field is out of range.
Result<RegisterTable> register_table(const Adxl345Config& config);

// Counts per g: 256 in full resolution (3.9 mg/LSB), else 256/128/64/32 for +-2/4/8/16 g.
double lsb_per_g(int range_g, bool full_resolution);

// The largest magnitude a sample can take in that format (it clips there): 10 bits, or up to 13 in
// full resolution at +-16 g.
int full_scale_counts(int range_g, bool full_resolution);

struct RawSample {
    std::array<int16_t, 3> counts {};
    bool operator==(const RawSample&) const = default;
};

// Decodes DATAX0..DATAZ1 (little endian, two's complement).
RawSample decode_sample(std::span<const uint8_t, adxl345::kDataBytes> bytes);

struct SelfTestOptions {
    double supply_voltage = 3.3; // Vs, scales the limits (datasheet Table 14 and Figure 37)
    int samples = 16; // averaged with the self-test force off, then on
};

struct SelfTestResult {
    std::array<double, 3> off {}; // mean counts (256 LSB/g) without the self-test force
    std::array<double, 3> on {};
    std::array<double, 3> delta {}; // on - off, LSB at 3.9 mg/LSB
    std::array<double, 3> min {}; // the datasheet limits for delta at the supply voltage
    std::array<double, 3> max {};
    std::array<bool, 3> axis_pass {};
    bool pass = false;
    double supply_voltage = 0;
};

// The datasheet limits on the self-test change at `supply_voltage` (clamped to 2.0..3.6 V): +50..+540
// (x), -540..-50 (y), +75..+875 (z) LSB at 2.5 V, scaled linearly to x1.77 (x, y) and x1.47 (z) at 3.3 V.
void self_test_limits(double supply_voltage, std::array<double, 3>& min, std::array<double, 3>& max);

class Adxl345 {
public:
    // `sleep` serves the retry backoff, the FIFO read gap and the self-test's waits; `clock` times them.
    Adxl345(I2cBus& bus, uint8_t address, const Clock& clock, RetryPolicy retry = {},
        SleepFunction sleep = sleep_for_ns);

    // Reads DEVID; anything but 0xE5 is an error that says what was read where.
    Result<uint8_t> probe();
    // The DEVID the last probe() read; nullopt when its transfer failed (nothing answered).
    std::optional<uint8_t> last_devid() const { return last_devid_; }
    // Enters standby, clears the FIFO, writes the register table, then reads it back.
    Status configure(const Adxl345Config& config);
    // Reads every register of the configuration in force back; a difference is an error (EIO) that
    // names the register, and register_mismatch() then says true.
    Status verify();
    bool register_mismatch() const { return mismatch_; }
    // Standby (POWER_CTL = 0).
    Status standby();

    // One sample from DATAX0..DATAZ1 in a single 6-byte burst (in stream mode: the oldest FIFO entry).
    Result<RawSample> read_sample();
    // FIFO_STATUS entries.
    Result<int> fifo_entries();
    // Pops `entries` FIFO entries (at most out.size()) into `out`, one burst each, 5 us apart.
    // Returns how many were read; on an error, the ones read before it are in `out`.
    Result<size_t> read_fifo(size_t entries, std::span<RawSample> out);
    // The wait read_fifo() leaves between entries: the datasheet's 5 us by default; 0 for a device that
    // pops its FIFO at once (the simulated ADXL345, whose transfers take no bus time).
    void set_fifo_read_gap_ns(int64_t gap_ns) { fifo_read_gap_ns_ = gap_ns; }
    // Reads INT_SOURCE, which clears its latched bits; counts overruns.
    Result<uint8_t> read_int_source();

    // The datasheet self-test at +-16 g full resolution and 100 Hz; the configuration in force (if
    // any) is restored afterwards.
    Result<SelfTestResult> self_test(const SelfTestOptions& options);

    const std::optional<Adxl345Config>& config() const { return config_; }
    I2cDevice& device() { return device_; }
    const I2cDevice& device() const { return device_; }
    uint64_t overruns() const { return overruns_; }
    // "0x53 on /dev/i2c-1"
    std::string where() const;

private:
    Status write(adxl345::Register reg, uint8_t value);
    Result<uint8_t> read(adxl345::Register reg);
    Result<std::array<double, 3>> average_samples(int count, double rate_hz);

    I2cDevice device_;
    const Clock& clock_;
    SleepFunction sleep_;
    int64_t fifo_read_gap_ns_ = adxl345::kFifoReadGapNs;
    std::optional<Adxl345Config> config_;
    RegisterTable table_ {};
    bool mismatch_ = false;
    std::optional<uint8_t> last_devid_;
    uint64_t overruns_ = 0;
    int64_t last_data_read_ns_ = 0;
};

} // namespace acceld::driver
