// SPDX-License-Identifier: MIT
// Register access to one device on an I2cBus, with bounded retries on transient errors and errors
// that say what was being done where ("read 6 bytes at 0x32 from 0x53 on /dev/i2c-1: Remote I/O error").
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include "common/status.h"
#include "driver/i2c_bus.h"

namespace acceld::driver {

// Sleeps for the given nanoseconds; injected so that tests advance a ManualClock instead.
using SleepFunction = std::function<void(int64_t ns)>;

// nanosleep(2) on CLOCK_MONOTONIC.
void sleep_for_ns(int64_t ns);

struct RetryPolicy {
    int attempts = 3; // tries per operation, including the first
    int64_t backoff_ns = 200'000; // sleep before the first retry
    int backoff_multiplier = 2; // each further retry waits this much longer
};

struct I2cCounters {
    uint64_t errors = 0; // failed attempts (each retry's cause counts)
    uint64_t retries = 0; // attempts after the first
    uint64_t failures = 0; // operations that failed after every attempt
};

// EREMOTEIO (NACK), EIO, ETIMEDOUT and EAGAIN are worth another attempt; anything else is not.
bool is_transient_i2c_error(int code);
// Errors that mean nothing is there to talk to: a NACK of the address (EREMOTEIO, or ENXIO from some
// adapters), no bus device node or adapter (ENOENT, ENODEV), no permission to open it (EACCES, EPERM).
// A timeout or EIO is not one: something is there, and misbehaving.
bool is_absence_error(int code);

class I2cDevice {
public:
    I2cDevice(I2cBus& bus, uint8_t address, RetryPolicy retry = {}, SleepFunction sleep = sleep_for_ns);

    Result<uint8_t> read_register(uint8_t reg);
    // Reads out.size() bytes from `reg` onwards in one transaction.
    Status read_registers(uint8_t reg, std::span<uint8_t> out);
    Status write_register(uint8_t reg, uint8_t value);

    uint8_t address() const { return address_; }
    I2cBus& bus() const { return bus_; }
    const I2cCounters& counters() const { return counters_; }
    const RetryPolicy& retry_policy() const { return retry_; }

private:
    Status with_retries(
        std::span<const uint8_t> tx, std::span<uint8_t> rx, const char* verb, size_t bytes, uint8_t reg);

    I2cBus& bus_;
    uint8_t address_;
    RetryPolicy retry_;
    SleepFunction sleep_;
    I2cCounters counters_;
};

} // namespace acceld::driver
