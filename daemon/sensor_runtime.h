// SPDX-License-Identifier: MIT
// The sensor side of acceld: the source acceld_main.cpp chose (the ADXL345 through the kernel's /dev/i2c-N
// or simulated, or an accelerometer through its IIO device; daemon/sensor_source.h) and its backend's
// sampler writing the ring. The daemon's event loop services the sampler itself (fd(), timeout_ms(),
// service()): one thread takes the interrupt and sends the sample, so a sample costs one wake-up, not two.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calib/reading.h"
#include "common/clock.h"
#include "common/ring_buffer.h"
#include "common/status.h"
#include "daemon/config.h"
#include "daemon/sensor_source.h"
#include "driver/rate_plan.h"
#include "driver/sample.h"

namespace acceld::daemon {

// Below this much FIFO room beyond the watermark (driver::RatePlan::fifo_slack_s) the event loop asks
// for realtime scheduling.
inline constexpr double kRealtimeBelowSlackS = 0.1;

class SensorRuntime {
public:
    // Samples `source` (whichever acceld_main.cpp chose) at config.sensor.rate_hz.
    static Result<std::unique_ptr<SensorRuntime>> create(const Config& config, SensorSource source);
    ~SensorRuntime();
    SensorRuntime(const SensorRuntime&) = delete;
    SensorRuntime& operator=(const SensorRuntime&) = delete;

    // Puts the calling thread (the event loop) at SCHED_FIFO sensor.realtime_priority when the FIFO's
    // room beyond the watermark is shorter than kRealtimeBelowSlackS (every output rate above 200 Hz),
    // so that a busy system delays no FIFO service; threads it starts afterwards (the calibration fit)
    // get normal scheduling. Without the privilege it logs why and keeps normal scheduling.
    void use_realtime_priority();

    // Readable when the sampler has an event to take (an interrupt, a wake-up).
    int fd() const;
    // Milliseconds until the sampler's next timed duty (re-probe, verify, missed-edge poll); 0: due now.
    int timeout_ms() const;
    // True when service() has something to do now: an event waits on fd() or a timed duty is due.
    bool due() const;
    // One round of the sampler without blocking; true when it put new samples in the ring.
    bool service();

    const RingBuffer<driver::Sample>& ring() const;
    // Every device sample at the native rate, unaveraged, while the tap is on (off at start, so that
    // a daemon nobody asks for them pays nothing per device sample, nor their memory). The ring holds as
    // long a time as ring(): sensor.ring_capacity times the averaging. device_ring() exists once the
    // tap has been on.
    void set_device_tap(bool on);
    bool device_tap() const;
    const RingBuffer<driver::DeviceSample>& device_ring() const;

    // The sampler's state and counters, and the configuration in force.
    nlohmann::json status_json() const;
    // Who makes the samples (calibrations are tied to it); devid -1 until the part was read, the IIO
    // scale empty until the device was found.
    calib::SensorIdentity identity() const;
    std::string state() const; // the sampler's state name ("streaming", "absent", ...)
    bool absent() const;
    bool data_stuck() const; // samples flow but repeat one value (driver::SamplerStatus::data_stuck)
    double output_hz() const;
    double native_hz() const; // the device's output data rate (0: an invalid rate, never streams)

    // The simulated device (--simulate, --replay): turn it to a pose, start the replay.
    bool simulated() const;
    void move_to(const Eigen::Vector3d& direction, double transition_s);
    // --simulate: turns the device standing on the simulated surface ([simulation] places it) about
    // the surface's normal by yaw_deg over transition_s, as hands do (with tremor); false elsewhere.
    bool turn_simulated(double yaw_deg, double transition_s);
    bool replaying() const;
    // --simulate only: injects a fault into the simulated device (see Request::fault); "clear" ends
    // every held fault. "drift" moves the offset of `axis` (0..2) by offset_g, at once.
    Status inject_fault(const std::string& fault, int count, int axis = 2, double offset_g = 0);
    void start_replay();

private:
    struct Impl;
    explicit SensorRuntime(std::unique_ptr<Impl> impl);

    std::unique_ptr<Impl> impl_;
};

} // namespace acceld::daemon
