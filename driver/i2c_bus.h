// SPDX-License-Identifier: MIT
// The one seam between the ADXL345 driver and the wire: a single transfer. The kernel's /dev/i2c-N
// and the simulated ADXL345 both sit behind it, so the driver code is the same in both cases.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "common/status.h"

namespace acceld::driver {

class I2cBus {
public:
    virtual ~I2cBus() = default;

    // One transaction with the device at 7-bit `address`: write `tx`, then (repeated start) read
    // rx.size() bytes. Either may be empty. Fails with the errno the bus reported (EREMOTEIO for a
    // NACK, ETIMEDOUT, ...); the caller adds the context and decides on retries.
    virtual Status transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx) = 0;

    // How the bus is named in messages: "/dev/i2c-1", "simulated".
    virtual const std::string& name() const = 0;
};

} // namespace acceld::driver
