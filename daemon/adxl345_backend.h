// SPDX-License-Identifier: MIT
// The i2c-dev backend: the daemon's own ADXL345 driver (driver::Sampler) on a driver::I2cBus, the
// kernel's /dev/i2c-N or the simulated part, with its interrupt source.
#pragma once

#include <memory>
#include <string>

#include "common/clock.h"
#include "common/status.h"
#include "daemon/config.h"
#include "daemon/sensor_backend.h"
#include "driver/i2c_bus.h"
#include "driver/interrupt_source.h"
#include "driver/sampler.h"

namespace acceld::daemon {

class Adxl345Backend final : public SamplerBackend<driver::Sampler> {
public:
    // Samples the ADXL345 at config.sensor.address on `bus` at config.sensor.rate_hz; `interrupt` is the
    // INT line (owned by `own_interrupt` or by the bus's simulated device), or null for a timer.
    // `device_clock` (the simulated device's; null for a real one) is kept for as long as the bus is.
    // `simulated`: the simulated part's transfers take no bus time, so no gap between FIFO reads.
    static Result<std::unique_ptr<Adxl345Backend>> create(const Config& config,
        std::unique_ptr<MonotonicClock> device_clock, std::unique_ptr<driver::I2cBus> bus,
        std::unique_ptr<driver::InterruptSource> own_interrupt, driver::InterruptSource* interrupt,
        bool simulated);

    ~Adxl345Backend() override { sampler_.reset(); } // before the bus it holds
    std::string buffer_name() const override { return "the FIFO"; }
    calib::SensorIdentity identity() const override;
    nlohmann::json status_json() const override;

private:
    Adxl345Backend(const Config& config, std::unique_ptr<MonotonicClock> device_clock,
        std::unique_ptr<driver::I2cBus> bus, std::unique_ptr<driver::InterruptSource> own_interrupt);

    SensorConfig config_;
    // The simulated device's clock, declared before `bus_`, which holds a reference to it.
    std::unique_ptr<MonotonicClock> device_clock_;
    std::unique_ptr<driver::I2cBus> bus_;
    std::unique_ptr<driver::InterruptSource> own_interrupt_;
};

} // namespace acceld::daemon
