// SPDX-License-Identifier: MIT
// The iio backend: an accelerometer a kernel driver owns, read through its Industrial I/O device by
// driver::IioSampler (sysfs polling or the buffer), its identity the device's (docs/IIO.md).
#pragma once

#include <memory>
#include <string>

#include "common/clock.h"
#include "common/status.h"
#include "daemon/config.h"
#include "daemon/sensor_backend.h"
#include "driver/iio_sampler.h"

namespace acceld::daemon {

// Where the IIO devices are: the real /sys and /dev, or a test's own tree.
struct IioRoots {
    std::string sysfs = driver::kIioSysfsRoot;
    std::string dev = driver::kIioDevRoot;
};

class IioBackend final : public SamplerBackend<driver::IioSampler> {
public:
    // Samples config.sensor.iio_device at config.sensor.rate_hz. A device missing at start reads as an
    // absent sensor that keeps being looked for.
    static Result<std::unique_ptr<IioBackend>> create(const Config& config, const IioRoots& roots = {});

    std::string buffer_name() const override { return "the kernel buffer"; }
    calib::SensorIdentity identity() const override;
    nlohmann::json status_json() const override;

private:
    explicit IioBackend(const Config& config);

    SensorConfig config_;
};

// The identity a calibration made on this device is tied to: IIO name, bus and address where sysfs
// has them, and the scale in force.
calib::SensorIdentity iio_identity(const driver::IioStatus& status);

} // namespace acceld::daemon
