// SPDX-License-Identifier: MIT
// Where the samples come from, chosen once by acceld_main.cpp: the real ADXL345 on /dev/i2c-N with its
// INT line through libgpiod, the simulated one (sim/, a test fixture and demo mode) behind the same
// driver::I2cBus and driver::InterruptSource seams, or any accelerometer a kernel driver owns, through
// its IIO device. Each is a SensorBackend (daemon/sensor_backend.h); SensorRuntime takes any and never
// asks which.
#pragma once

#include <memory>
#include <string>

#include "common/status.h"
#include "daemon/config.h"
#include "daemon/iio_backend.h"
#include "daemon/sensor_backend.h"

namespace acceld::sim {
class Motion;
class SimulatedAdxl345;
} // namespace acceld::sim

namespace acceld::daemon {

struct SensorSource {
    std::string description; // "ADXL345 at 0x53 on /dev/i2c-1", "simulated ADXL345, scenario level"
    std::unique_ptr<SensorBackend> backend;
    // The simulated device (owned by `backend`) for poses and faults; null on a real sensor.
    sim::SimulatedAdxl345* simulated = nullptr;
    // --replay: the recording to play once a client watches; the device holds its first value until then.
    std::shared_ptr<const sim::Motion> replay;

    SensorSource();
    SensorSource(SensorSource&&) noexcept;
    SensorSource& operator=(SensorSource&&) noexcept;
    ~SensorSource();
};

// The ADXL345 at config.sensor.address on config.sensor.bus; a bus missing at start reads as an absent
// sensor that keeps being probed. An INT line that cannot be opened is logged and the FIFO polled instead.
Result<SensorSource> real_sensor(const Config& config);
// config.sensor.iio_device through the kernel's IIO interface under `roots` (sensor.backend = "iio"); a
// device missing at start reads as an absent sensor that keeps being looked for.
Result<SensorSource> iio_sensor(const Config& config, const IioRoots& roots = {});
// The simulated ADXL345 running `scenario` (sim::make_scenario's names), seeded by config.simulation.seed.
Result<SensorSource> simulated_sensor(const Config& config, const std::string& scenario);
// The simulated ADXL345 playing a recording of raw counts (t x y z) at config.sensor.rate_hz when it has
// no times.
Result<SensorSource> replayed_sensor(const Config& config, const std::string& path);

} // namespace acceld::daemon
