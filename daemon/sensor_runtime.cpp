// SPDX-License-Identifier: MIT
// See sensor_runtime.h.
#include "daemon/sensor_runtime.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>

#include <poll.h>
#include <sched.h>

#include "calib/recording.h"
#include "common/unique_fd.h"
#include "daemon/log.h"
#include "driver/gpio_interrupt.h"
#include "driver/i2c_dev_bus.h"
#include "driver/sampler.h"
#include "sim/physics.h"
#include "sim/simulated_adxl345.h"

namespace acceld::daemon {

namespace {

// /dev/i2c-N opened on first use and re-opened after it vanished, so that a bus missing at start
// (module not loaded yet, adapter unplugged) reads as an absent sensor that keeps being probed.
class ReopeningBus final : public driver::I2cBus {
public:
    explicit ReopeningBus(std::string path)
        : path_(std::move(path))
    {
    }

    Status transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx) override
    {
        if (!bus_) {
            auto opened = driver::I2cDevBus::open(path_);
            if (!opened) {
                if (opened.error().message() != last_open_error_) {
                    last_open_error_ = opened.error().message();
                    log::warning(last_open_error_);
                }
                return Error(ENODEV, last_open_error_);
            }
            bus_ = std::move(*opened);
            last_open_error_.clear();
        }
        Status s = bus_->transfer(address, tx, rx);
        if (!s && (s.error().code() == ENODEV || s.error().code() == ENXIO))
            bus_.reset(); // the adapter went away: open it again next time
        return s;
    }
    const std::string& name() const override { return path_; }

private:
    std::string path_;
    std::unique_ptr<driver::I2cDevBus> bus_;
    std::string last_open_error_;
};

} // namespace

struct SensorRuntime::Impl {
    Config config;
    RunMode mode;
    MonotonicClock clock;
    std::unique_ptr<RingBuffer<driver::Sample>> ring;
    std::unique_ptr<driver::I2cBus> bus;
    sim::SimulatedAdxl345* simulated = nullptr; // owned by `bus` when simulating
    std::unique_ptr<driver::InterruptSource> own_irq;
    driver::InterruptSource* irq = nullptr;
    std::unique_ptr<driver::Sampler> sampler;
    uint64_t seen = 0; // ring position after the last service()
    std::string scheduling = "normal"; // the event loop's, once use_realtime_priority() chose
    std::shared_ptr<const sim::Motion> replay_motion;
    std::atomic<bool> replay_started { false };
    std::string source_description;
};

SensorRuntime::SensorRuntime(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl))
{
}

SensorRuntime::~SensorRuntime() = default;

Result<std::unique_ptr<SensorRuntime>> SensorRuntime::create(const Config& config, const RunMode& mode)
{
    auto impl = std::make_unique<Impl>();
    impl->config = config;
    impl->mode = mode;
    impl->ring = std::make_unique<RingBuffer<driver::Sample>>(config.sensor.ring_capacity);

    driver::SamplerConfig sc;
    sc.address = config.sensor.address;
    sc.output_hz = config.sensor.rate_hz;
    sc.range_g = config.sensor.range_g;
    sc.full_resolution = config.sensor.full_resolution;
    sc.pin = config.interrupt.pin == 2 ? driver::InterruptPin::kInt2 : driver::InterruptPin::kInt1;
    if (auto s = driver::Sampler::validate(sc); !s)
        return s.error().with_context("sensor configuration");

    if (!mode.simulate.empty() || !mode.replay.empty()) {
        sim::SimConfig simc;
        simc.address = config.sensor.address;
        simc.seed = config.simulation.seed;
        if (!mode.replay.empty()) {
            auto rec = calib::load_recording(mode.replay);
            if (!rec)
                return rec.error().with_context("--replay");
            if (rec->size() == 0)
                return Error(EINVAL, "--replay " + mode.replay + ": no samples");
            std::vector<sim::ReplayPoint> points;
            points.reserve(rec->size());
            const double period = 1.0 / config.sensor.rate_hz;
            for (size_t i = 0; i < rec->size(); ++i)
                points.push_back(
                    { rec->has_time() ? rec->t[i] : static_cast<double>(i) * period, rec->h[i] });
            impl->replay_motion = std::make_shared<sim::Replay>(std::move(points));
            // Until a client watches, the device holds the recording's first value.
            simc.motion
                = std::make_shared<sim::Replay>(std::vector<sim::ReplayPoint> { { 0.0, rec->h.front() } });
            simc.error_model = sim::ErrorModel::ideal();
            simc.name = "replay " + mode.replay;
            impl->source_description = "replay of " + mode.replay;
        } else {
            auto scenario = sim::make_scenario(mode.simulate, config.simulation.seed);
            if (!scenario)
                return scenario.error().with_context("--simulate");
            simc.motion = scenario->motion;
            simc.error_model = scenario->error_model;
            impl->source_description = "simulated ADXL345, scenario " + scenario->name;
        }
        // Its FIFO pops at once and its transfers take no bus time: the 5 us between FIFO reads, which
        // a real bus's address bytes already cover, would here only spin.
        sc.fifo_read_gap_ns = 0;
        auto device = std::make_unique<sim::SimulatedAdxl345>(impl->clock, simc);
        impl->simulated = device.get();
        impl->irq = &device->int_line(config.interrupt.pin);
        impl->bus = std::move(device);
    } else {
        impl->bus = std::make_unique<ReopeningBus>(config.sensor.bus);
        char where[64];
        std::snprintf(where, sizeof where, "ADXL345 at 0x%02X on ", config.sensor.address);
        impl->source_description = where + config.sensor.bus;
        if (!config.interrupt.chip.empty()) {
            auto gpio = driver::GpioInterrupt::open(config.interrupt.chip, config.interrupt.line);
            if (gpio) {
                impl->own_irq = std::move(*gpio);
                impl->irq = impl->own_irq.get();
            } else {
                log::error(gpio.error().message() + "; polling the FIFO on a timer instead");
            }
        }
    }
    impl->sampler = std::make_unique<driver::Sampler>(*impl->bus, sc, impl->clock, *impl->ring, impl->irq);
    impl->seen = impl->ring->next_position();
    return std::unique_ptr<SensorRuntime>(new SensorRuntime(std::move(impl)));
}

void SensorRuntime::use_realtime_priority()
{
    const int priority = impl_->config.sensor.realtime_priority;
    if (priority <= 0)
        return;
    // Realtime scheduling is for a FIFO that overflows within a scheduling delay: with more room than
    // that it would only cost every wake-up the realtime class's bookkeeping.
    const driver::RatePlan& plan = impl_->sampler->plan();
    if (plan.native_hz <= 0)
        return; // an invalid rate: the sampler never streams
    const double slack_s = plan.fifo_slack_s;
    char slack[32];
    std::snprintf(slack, sizeof slack, "%.0f ms", slack_s * 1e3);
    if (slack_s >= kRealtimeBelowSlackS) {
        log::info(std::string("event loop: normal scheduling; the FIFO holds ") + slack
            + " beyond the watermark, more than a scheduling delay");
        return;
    }
    sched_param param {};
    param.sched_priority = priority;
    if (::sched_setscheduler(0, SCHED_FIFO | SCHED_RESET_ON_FORK, &param) == 0) {
        impl_->scheduling = "SCHED_FIFO " + std::to_string(priority);
        log::info("event loop: SCHED_FIFO priority " + std::to_string(priority) + ", as the FIFO holds only "
            + slack + " beyond the watermark");
    } else {
        log::notice("event loop: normal scheduling, as SCHED_FIFO priority " + std::to_string(priority)
            + " was refused (" + std::strerror(errno) + "): it needs CAP_SYS_NICE or LimitRTPRIO="
            + std::to_string(priority) + ", or set sensor.realtime_priority = 0; the FIFO holds only " + slack
            + " beyond the watermark");
    }
}

int SensorRuntime::fd() const
{
    return impl_->sampler->poll_fd();
}

int SensorRuntime::timeout_ms() const
{
    return impl_->sampler->timeout_ms();
}

bool SensorRuntime::due() const
{
    if (timeout_ms() == 0)
        return true;
    pollfd p { fd(), POLLIN, 0 };
    return ::poll(&p, 1, 0) > 0;
}

bool SensorRuntime::service()
{
    impl_->sampler->step(0);
    const uint64_t head = impl_->ring->next_position();
    if (head == impl_->seen)
        return false;
    impl_->seen = head;
    return true;
}

const RingBuffer<driver::Sample>& SensorRuntime::ring() const
{
    return *impl_->ring;
}

calib::SensorIdentity SensorRuntime::identity() const
{
    const driver::SamplerStatus st = impl_->sampler->status();
    calib::SensorIdentity id;
    id.bus = impl_->bus->name();
    id.address = impl_->config.sensor.address;
    id.devid = st.devid ? *st.devid : -1;
    id.range_g = impl_->config.sensor.range_g;
    id.full_resolution = impl_->config.sensor.full_resolution;
    id.lsb_per_g = driver::lsb_per_g(id.range_g, id.full_resolution);
    return id;
}

std::string SensorRuntime::state() const
{
    return impl_->sampler->status().state_name;
}

bool SensorRuntime::absent() const
{
    return impl_->sampler->status().state == driver::SamplerState::kAbsent;
}

bool SensorRuntime::data_stuck() const
{
    return impl_->sampler->status().data_stuck;
}

double SensorRuntime::output_hz() const
{
    return impl_->config.sensor.rate_hz;
}

bool SensorRuntime::simulated() const
{
    return impl_->simulated != nullptr && !impl_->replay_motion;
}

void SensorRuntime::move_to(const Eigen::Vector3d& direction, double transition_s)
{
    if (simulated())
        impl_->simulated->move_to(direction, transition_s);
}

bool SensorRuntime::replaying() const
{
    return impl_->replay_motion != nullptr;
}

Status SensorRuntime::inject_fault(const std::string& fault, int count)
{
    if (!simulated())
        return Error(EPERM, "simulate_fault needs the simulated sensor (acceld --simulate)");
    sim::SimulatedAdxl345& d = *impl_->simulated;
    const int n = count > 0 ? count : std::numeric_limits<int>::max();
    if (fault == "nack")
        d.inject_nack(n);
    else if (fault == "timeout")
        d.inject_timeouts(n);
    else if (fault == "reset")
        d.reset_device();
    else if (fault == "devid")
        d.set_devid(0x00);
    else if (fault == "stuck")
        d.set_stuck(true);
    else if (fault == "vanish")
        d.set_present(false);
    else if (fault == "clear") {
        d.inject_nack(0);
        d.inject_timeouts(0);
        d.set_devid(sim::SimulatedAdxl345::kDevidValue);
        d.set_stuck(false);
        d.set_present(true);
    } else {
        return Error(EINVAL, "unknown fault \"" + fault + "\"");
    }
    log::notice("simulated fault: " + fault + (count > 0 ? " x" + std::to_string(count) : ""));
    return {};
}

void SensorRuntime::start_replay()
{
    if (impl_->replay_motion && !impl_->replay_started.exchange(true))
        impl_->simulated->set_motion(impl_->replay_motion);
}

nlohmann::json SensorRuntime::status_json() const
{
    const driver::SamplerStatus st = impl_->sampler->status();
    const auto& c = st.counters;
    nlohmann::json reinits = nlohmann::json::object();
    for (size_t i = 0; i < driver::kReinitCauses; ++i)
        reinits[driver::to_string(static_cast<driver::ReinitCause>(i))] = c.reinits_by_cause[i];
    char devid[8] = "";
    if (st.devid)
        std::snprintf(devid, sizeof devid, "0x%02X", *st.devid);
    char address[8];
    std::snprintf(address, sizeof address, "0x%02X", impl_->config.sensor.address);
    return {
        { "state", st.state_name },
        { "source", impl_->source_description },
        { "bus", impl_->bus->name() },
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
        { "scheduling", impl_->scheduling },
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
