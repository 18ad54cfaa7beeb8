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
#include "daemon/sensor_backend.h"
#include "sim/simulated_adxl345.h"

namespace acceld::daemon {

// Hands turning a device shake it by a few hundredths of a g.
constexpr double kTurnTremorG = 0.05;

struct SensorRuntime::Impl {
    Config config;
    std::unique_ptr<RingBuffer<driver::DeviceSample>> device_ring;
    bool device_tap = false;
    SensorSource source;
    SensorBackend* backend = nullptr; // source.backend
    uint64_t seen = 0; // ring position after the last service()
    std::string scheduling = "normal"; // the event loop's, once use_realtime_priority() chose
    std::atomic<bool> replay_started { false };
    sim::Placement placement; // --simulate: where the simulated device stands
    // Counts per g as the daemon took them at start, and the last value warned about.
    double start_lsb_per_g = 0;
    mutable double warned_lsb_per_g = 0;
    mutable std::mutex warn_mutex;
};

SensorRuntime::SensorRuntime(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl))
{
}

SensorRuntime::~SensorRuntime() = default;

Result<std::unique_ptr<SensorRuntime>> SensorRuntime::create(const Config& config, SensorSource source)
{
    if (!source.backend)
        return Error(EINVAL, "sensor: no backend");
    auto impl = std::make_unique<Impl>();
    impl->config = config;
    const SimulationConfig& simc = config.simulation;
    impl->placement = { simc.mount_pitch_deg, simc.mount_roll_deg, simc.surface_pitch_deg,
        simc.surface_roll_deg, simc.yaw_deg };
    impl->source = std::move(source);
    impl->backend = impl->source.backend.get();
    impl->seen = impl->backend->ring().next_position();
    impl->start_lsb_per_g = impl->backend->identity().lsb_per_g;
    impl->warned_lsb_per_g = impl->start_lsb_per_g;
    return std::unique_ptr<SensorRuntime>(new SensorRuntime(std::move(impl)));
}

void SensorRuntime::use_realtime_priority()
{
    const int priority = impl_->config.sensor.realtime_priority;
    if (priority <= 0)
        return;
    // Realtime scheduling is for a FIFO that overflows within a scheduling delay: with more room than
    // that it would only cost every wake-up the realtime class's bookkeeping.
    const driver::RatePlan plan = impl_->backend->plan();
    if (plan.native_hz <= 0)
        return; // an invalid rate: the sampler never streams
    const double slack_s = plan.fifo_slack_s;
    const std::string buffer = impl_->backend->buffer_name();
    if (std::isinf(slack_s)) {
        log::info("event loop: normal scheduling; nothing overflows when a read is late (" + buffer
            + " is not used)");
        return;
    }
    char slack[32];
    std::snprintf(slack, sizeof slack, "%.0f ms", slack_s * 1e3);
    if (slack_s >= kRealtimeBelowSlackS) {
        log::info("event loop: normal scheduling; " + buffer + " holds " + slack
            + " beyond the watermark, more than a scheduling delay");
        return;
    }
    sched_param param {};
    param.sched_priority = priority;
    if (::sched_setscheduler(0, SCHED_FIFO | SCHED_RESET_ON_FORK, &param) == 0) {
        impl_->scheduling = "SCHED_FIFO " + std::to_string(priority);
        log::info("event loop: SCHED_FIFO priority " + std::to_string(priority) + ", as " + buffer
            + " holds only " + slack + " beyond the watermark");
    } else {
        log::notice("event loop: normal scheduling, as SCHED_FIFO priority " + std::to_string(priority)
            + " was refused (" + std::strerror(errno) + "): it needs CAP_SYS_NICE or LimitRTPRIO="
            + std::to_string(priority) + ", or set sensor.realtime_priority = 0; " + buffer + " holds only "
            + slack + " beyond the watermark");
    }
}

int SensorRuntime::fd() const
{
    return impl_->backend->poll_fd();
}

int SensorRuntime::timeout_ms() const
{
    return impl_->backend->timeout_ms();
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
    impl_->backend->step();
    const uint64_t head = impl_->backend->ring().next_position();
    if (head == impl_->seen)
        return false;
    impl_->seen = head;
    return true;
}

const RingBuffer<driver::Sample>& SensorRuntime::ring() const
{
    return impl_->backend->ring();
}

void SensorRuntime::set_device_tap(bool on)
{
    // Allocated by the first tap, not at start: ring_capacity x averaging slots, 640 KiB at the defaults.
    if (on && !impl_->device_ring) {
        const double averaging = std::max(1.0, std::ceil(impl_->backend->plan().averaging));
        impl_->device_ring = std::make_unique<RingBuffer<driver::DeviceSample>>(
            impl_->config.sensor.ring_capacity * static_cast<size_t>(averaging));
    }
    impl_->device_tap = on;
    impl_->backend->tap_device_samples(on ? impl_->device_ring.get() : nullptr);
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
    calib::SensorIdentity id = impl_->backend->identity();
    // What the event loop and the calibration took at start: uncalibrated readings stay in those
    // counts per g until a restart, which a device found later, or a scale changed, needs saying.
    std::lock_guard lock(impl_->warn_mutex);
    if (id.lsb_per_g != impl_->warned_lsb_per_g) {
        impl_->warned_lsb_per_g = id.lsb_per_g;
        if (id.lsb_per_g != impl_->start_lsb_per_g)
            log::warning("the sensor now gives " + std::to_string(id.lsb_per_g)
                + " counts per g, acceld started with " + std::to_string(impl_->start_lsb_per_g)
                + ": uncalibrated readings use the start value until acceld is restarted");
    }
    return id;
}

std::string SensorRuntime::state() const
{
    return impl_->backend->state();
}

bool SensorRuntime::absent() const
{
    return impl_->backend->absent();
}

bool SensorRuntime::data_stuck() const
{
    return impl_->backend->data_stuck();
}

double SensorRuntime::output_hz() const
{
    return impl_->config.sensor.rate_hz;
}

double SensorRuntime::native_hz() const
{
    return impl_->backend->plan().native_hz;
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
    nlohmann::json j = impl_->backend->status_json();
    j["source"] = impl_->source.description;
    j["scheduling"] = impl_->scheduling;
    return j;
}

} // namespace acceld::daemon
