// SPDX-License-Identifier: MIT
// The seam below SensorRuntime: whatever samples the sensor and writes the ring, whichever part and path
// it reads (the ADXL345 through /dev/i2c-N, real or simulated; any accelerometer through its IIO device).
// SensorRuntime and everything above it (the event loop, calibration, health, the socket) use only this.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calib/reading.h"
#include "common/clock.h"
#include "common/ring_buffer.h"
#include "driver/rate_plan.h"
#include "driver/sample.h"
#include "driver/sampler.h"

namespace acceld::daemon {

class SensorBackend {
public:
    virtual ~SensorBackend() = default;

    // The output samples, in raw counts of the sensor's frame.
    virtual const RingBuffer<driver::Sample>& ring() const = 0;
    // For the event loop: readable when step() has an event to take, the time until its next timed
    // duty (0: now), and one round without blocking.
    virtual int poll_fd() const = 0;
    virtual int timeout_ms() const = 0;
    virtual void step() = 0;
    // Every device sample, unaveraged, into `ring` (null: stops); thread-safe.
    virtual void tap_device_samples(RingBuffer<driver::DeviceSample>* ring) = 0;

    // native_hz (device samples per second), averaging, and the buffer's room beyond the watermark
    // (fifo_slack_s: infinite where nothing overflows).
    virtual driver::RatePlan plan() const = 0;
    // What the room of fifo_slack_s is ("the FIFO", "the kernel buffer"), for the scheduling log.
    virtual std::string buffer_name() const = 0;
    virtual std::string state() const = 0; // "streaming", "absent", "fault", ...
    virtual bool absent() const = 0;
    virtual bool data_stuck() const = 0;
    // Who makes the samples: the calibration is tied to it.
    virtual calib::SensorIdentity identity() const = 0;
    // The backend's part of STATUS's "sensor" object: state, device, rate plan, counters.
    virtual nlohmann::json status_json() const = 0;
};

// What a backend only forwards to its sampler (driver::Sampler and driver::IioSampler have the same
// poll_fd, timeout_ms, step, plan and status shape), with the ring the sampler writes and its clock.
// The backend builds sampler_ and says its identity and STATUS.
template <typename SamplerT> class SamplerBackend : public SensorBackend {
public:
    const RingBuffer<driver::Sample>& ring() const override { return ring_; }
    int poll_fd() const override { return sampler_->poll_fd(); }
    int timeout_ms() const override { return sampler_->timeout_ms(); }
    void step() override { sampler_->step(0); }
    void tap_device_samples(RingBuffer<driver::DeviceSample>* ring) override
    {
        sampler_->tap_device_samples(ring);
    }
    driver::RatePlan plan() const override { return sampler_->plan(); }
    std::string state() const override { return sampler_->status().state_name; }
    bool absent() const override { return sampler_->status().state == driver::SamplerState::kAbsent; }
    bool data_stuck() const override { return sampler_->status().data_stuck; }

protected:
    explicit SamplerBackend(size_t ring_capacity)
        : ring_(ring_capacity)
    {
    }

    MonotonicClock clock_;
    RingBuffer<driver::Sample> ring_;
    std::unique_ptr<SamplerT> sampler_;
};

} // namespace acceld::daemon
