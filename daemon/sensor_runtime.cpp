// SPDX-License-Identifier: MIT
// See sensor_runtime.h.
#include "daemon/sensor_runtime.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>

#include <poll.h>
#include <sched.h>

#include "daemon/log.h"
#include "driver/sampler.h"
#include "sim/simulated_adxl345.h"

namespace acceld::daemon {

// Hands turning a device shake it by a few hundredths of a g.
constexpr double kTurnTremorG = 0.05;

struct SensorRuntime::Impl {
    Config config;
    MonotonicClock clock;
    std::unique_ptr<RingBuffer<driver::Sample>> ring;
    std::unique_ptr<RingBuffer<driver::DeviceSample>> device_ring;
    bool device_tap = false;
    SensorSource source;
    std::unique_ptr<driver::Sampler> sampler;
    uint64_t seen = 0; // ring position after the last service()
    std::string scheduling = "normal"; // the event loop's, once use_realtime_priority() chose
    std::atomic<bool> replay_started { false };
    sim::Placement placement; // --simulate: where the simulated device stands
};

SensorRuntime::SensorRuntime(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl))
{
}

SensorRuntime::~SensorRuntime() = default;

Result<std::unique_ptr<SensorRuntime>> SensorRuntime::create(const Config& config, SensorSource source)
{
    if (!source.bus)
        return Error(EINVAL, "sensor: no bus");
    auto impl = std::make_unique<Impl>();
    impl->config = config;
    const SimulationConfig& simc = config.simulation;
    impl->placement = { simc.mount_pitch_deg, simc.mount_roll_deg, simc.surface_pitch_deg,
        simc.surface_roll_deg, simc.yaw_deg };
    impl->ring = std::make_unique<RingBuffer<driver::Sample>>(config.sensor.ring_capacity);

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
    if (source.simulated)
        sc.fifo_read_gap_ns = 0;
    impl->source = std::move(source);
    impl->sampler = std::make_unique<driver::Sampler>(
        *impl->source.bus, sc, impl->clock, *impl->ring, impl->source.interrupt);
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

void SensorRuntime::set_device_tap(bool on)
{
    // Allocated by the first tap, not at start: ring_capacity x averaging slots, 640 KiB at the defaults.
    if (on && !impl_->device_ring) {
        const double averaging = std::max(1.0, std::ceil(impl_->sampler->plan().averaging));
        impl_->device_ring = std::make_unique<RingBuffer<driver::DeviceSample>>(
            impl_->config.sensor.ring_capacity * static_cast<size_t>(averaging));
    }
    impl_->device_tap = on;
    impl_->sampler->tap_device_samples(on ? impl_->device_ring.get() : nullptr);
}

bool SensorRuntime::device_tap() const
{
    return impl_->device_tap;
}

const RingBuffer<driver::DeviceSample>& SensorRuntime::device_ring() const
{
    return *impl_->device_ring;
}

calib::SensorIdentity SensorRuntime::identity() const
{
    const driver::SamplerStatus st = impl_->sampler->status();
    calib::SensorIdentity id;
    id.bus = impl_->source.bus->name();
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

double SensorRuntime::native_hz() const
{
    return impl_->sampler->plan().native_hz;
}

bool SensorRuntime::simulated() const
{
    return impl_->source.simulated != nullptr && !impl_->source.replay;
}

void SensorRuntime::move_to(const Eigen::Vector3d& direction, double transition_s)
{
    if (simulated())
        impl_->source.simulated->move_to(direction, transition_s);
}

bool SensorRuntime::turn_simulated(double yaw_deg, double transition_s)
{
    if (!simulated())
        return false;
    sim::Placement to = impl_->placement;
    to.yaw_deg += yaw_deg;
    impl_->source.simulated->set_motion(std::make_shared<sim::PlacementMove>(
        impl_->placement, to, transition_s, kTurnTremorG, impl_->config.simulation.seed));
    impl_->placement = to;
    return true;
}

bool SensorRuntime::replaying() const
{
    return impl_->source.replay != nullptr;
}

Status SensorRuntime::inject_fault(const std::string& fault, int count, int axis, double offset_g)
{
    if (!simulated())
        return Error(EPERM, "simulate_fault needs the simulated sensor (acceld --simulate)");
    sim::SimulatedAdxl345& d = *impl_->source.simulated;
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
    else if (fault == "drift") {
        Eigen::Vector3d offset = d.drift_g();
        offset[std::clamp(axis, 0, 2)] = offset_g;
        d.set_drift(offset);
    } else if (fault == "clear") {
        d.set_drift(Eigen::Vector3d::Zero());
        d.inject_nack(0);
        d.inject_timeouts(0);
        d.set_devid(sim::SimulatedAdxl345::kDevidValue);
        d.set_stuck(false);
        d.set_present(true);
    } else {
        return Error(EINVAL, "unknown fault \"" + fault + "\"");
    }
    std::string detail = count > 0 ? " x" + std::to_string(count) : "";
    if (fault == "drift") {
        char buf[64];
        std::snprintf(
            buf, sizeof buf, " of %+.4f g on %c", offset_g, static_cast<char>('x' + std::clamp(axis, 0, 2)));
        detail = buf;
    }
    log::notice("simulated fault: " + fault + detail);
    return {};
}

void SensorRuntime::start_replay()
{
    if (impl_->source.replay && !impl_->replay_started.exchange(true))
        impl_->source.simulated->set_motion(impl_->source.replay);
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
        { "source", impl_->source.description },
        { "bus", impl_->source.bus->name() },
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
