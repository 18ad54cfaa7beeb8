// SPDX-License-Identifier: MIT
// See adxl345_backend.h.
#include "daemon/adxl345_backend.h"

#include <cmath>
#include <cstdio>

#include "driver/adxl345.h"

namespace acceld::daemon {

Adxl345Backend::Adxl345Backend(const Config& config, std::unique_ptr<MonotonicClock> device_clock,
    std::unique_ptr<driver::I2cBus> bus, std::unique_ptr<driver::InterruptSource> own_interrupt)
    : SamplerBackend(config.sensor.ring_capacity)
    , config_(config.sensor)
    , device_clock_(std::move(device_clock))
    , bus_(std::move(bus))
    , own_interrupt_(std::move(own_interrupt))
{
}

Result<std::unique_ptr<Adxl345Backend>> Adxl345Backend::create(const Config& config,
    std::unique_ptr<MonotonicClock> device_clock, std::unique_ptr<driver::I2cBus> bus,
    std::unique_ptr<driver::InterruptSource> own_interrupt, driver::InterruptSource* interrupt,
    bool simulated)
{
    if (!bus)
        return Error(EINVAL, "sensor: no bus");
    driver::SamplerConfig sc;
    sc.address = config.sensor.address;
    sc.output_hz = config.sensor.rate_hz;
    sc.range_g = config.sensor.range_g;
    sc.full_resolution = config.sensor.full_resolution;
    sc.pin = config.interrupt.pin == 2 ? driver::InterruptPin::kInt2 : driver::InterruptPin::kInt1;
    if (auto s = driver::Sampler::validate(sc); !s)
        return s.error().with_context("sensor configuration");
    // The simulated FIFO pops at once and its transfers take no bus time: the 5 us between FIFO reads,
    // which a real bus's address bytes already cover, would here only spin.
    if (simulated)
        sc.fifo_read_gap_ns = 0;
    std::unique_ptr<Adxl345Backend> backend(
        new Adxl345Backend(config, std::move(device_clock), std::move(bus), std::move(own_interrupt)));
    backend->sampler_ = std::make_unique<driver::Sampler>(*backend->bus_, sc, backend->clock_, backend->ring_,
        interrupt ? interrupt : backend->own_interrupt_.get());
    return backend;
}

calib::SensorIdentity Adxl345Backend::identity() const
{
    const driver::SamplerStatus st = sampler_->status();
    calib::SensorIdentity id;
    id.bus = bus_->name();
    id.address = config_.address;
    id.devid = st.devid ? *st.devid : -1;
    id.range_g = config_.range_g;
    id.full_resolution = config_.full_resolution;
    id.lsb_per_g = driver::lsb_per_g(id.range_g, id.full_resolution);
    id.full_scale_counts = driver::full_scale_counts(id.range_g, id.full_resolution);
    return id;
}

nlohmann::json Adxl345Backend::status_json() const
{
    const driver::SamplerStatus st = sampler_->status();
    const auto& c = st.counters;
    nlohmann::json reinits = nlohmann::json::object();
    for (size_t i = 0; i < driver::kReinitCauses; ++i)
        reinits[driver::to_string(static_cast<driver::ReinitCause>(i))] = c.reinits_by_cause[i];
    char devid[8] = "";
    if (st.devid)
        std::snprintf(devid, sizeof devid, "0x%02X", *st.devid);
    char address[8];
    std::snprintf(address, sizeof address, "0x%02X", config_.address);
    return {
        { "state", st.state_name },
        { "backend", "i2c-dev" },
        { "bus", bus_->name() },
        { "address", address },
        { "devid", st.devid ? nlohmann::json(devid) : nlohmann::json(nullptr) },
        { "last_error", st.last_error },
        { "data_stuck", st.data_stuck },
        { "interrupt", st.interrupt_name },
        { "rate_hz", st.plan.output_hz },
        { "native_hz", st.plan.native_hz },
        { "rate_code", st.plan.rate_code },
        { "averaging", st.plan.averaging },
        { "watermark", st.plan.watermark },
        { "fifo_slack_ms", st.plan.native_hz > 0 ? std::round(st.plan.fifo_slack_s * 1e4) / 10 : 0.0 },
        { "range_g", st.range_g },
        { "full_resolution", st.full_resolution },
        { "lsb_per_g", st.lsb_per_g },
        { "last_sample_mono", static_cast<double>(st.last_sample_ns) / 1e9 },
        { "counters",
            {
                { "samples", c.output_samples },
                { "device_samples", c.device_samples },
                { "lost_device_samples", c.lost_device_samples },
                { "gaps", c.gaps },
                { "dropped_partial_blocks", c.dropped_partial_blocks },
                { "saturated_samples", c.saturated_samples },
                { "overruns", c.overruns },
                { "i2c_errors", c.i2c_errors },
                { "i2c_retries", c.i2c_retries },
                { "i2c_failures", c.i2c_failures },
                { "interrupts", c.interrupts },
                { "interrupt_errors", c.interrupt_errors },
                { "missed_interrupts", c.missed_interrupts },
                { "block_polls", c.block_polls },
                { "verifies", c.verifies },
                { "probe_failures", c.probe_failures },
                { "configure_failures", c.configure_failures },
                { "reinits", c.reinits },
                { "reinits_by_cause", reinits },
            } },
    };
}

} // namespace acceld::daemon
