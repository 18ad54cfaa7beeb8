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

class IioBackend final : public SensorBackend {
public:
    // Samples config.sensor.iio_device at config.sensor.rate_hz. A device missing at start reads as an
    // absent sensor that keeps being looked for.
    static Result<std::unique_ptr<IioBackend>> create(const Config& config, const IioRoots& roots = {});

    const RingBuffer<driver::Sample>& ring() const override { return ring_; }
    int poll_fd() const override { return sampler_->poll_fd(); }
    int timeout_ms() const override { return sampler_->timeout_ms(); }
    void step() override { sampler_->step(0); }
    void tap_device_samples(RingBuffer<driver::DeviceSample>* ring) override
    {
        sampler_->tap_device_samples(ring);
    }
    driver::RatePlan plan() const override { return sampler_->plan(); }
    std::string buffer_name() const override { return "the kernel buffer"; }
    std::string state() const override;
    bool absent() const override;
    bool data_stuck() const override;
    calib::SensorIdentity identity() const override;
    nlohmann::json status_json() const override;

private:
    explicit IioBackend(const Config& config);

    SensorConfig config_;
    MonotonicClock clock_;
    RingBuffer<driver::Sample> ring_;
    std::unique_ptr<driver::IioSampler> sampler_;
};

// The identity a calibration made on this device is tied to: IIO name, bus and address where sysfs
// has them, and the scale in force.
calib::SensorIdentity iio_identity(const driver::IioStatus& status);

} // namespace acceld::daemon
