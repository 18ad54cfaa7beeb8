// SPDX-License-Identifier: MIT
// See iio_backend.h.
#include "daemon/iio_backend.h"

#include <cmath>
#include <cstdio>

namespace acceld::daemon {
namespace {

// Until the device is found, the counts per g of an ADXL345 in full resolution: what uncalibrated
// readings use should the device appear only after start (SensorRuntime warns when it differs).
constexpr double kUnknownLsbPerG = 256;
// A clip level no count reaches, where the driver does not say how many bits its counts have.
constexpr int kNoClipCounts = 1 << 30;

nlohmann::json hz_or_null(double hz)
{
    return hz > 0 ? nlohmann::json(hz) : nlohmann::json(nullptr);
}

} // namespace

calib::SensorIdentity iio_identity(const driver::IioStatus& st)
{
    calib::SensorIdentity id;
    id.bus = st.device.bus;
    id.address = st.device.address;
    id.devid = -1;
    id.range_g = static_cast<int>(std::lround(st.range_g));
    id.full_resolution = false;
    id.lsb_per_g = st.lsb_per_g > 0 ? st.lsb_per_g : kUnknownLsbPerG;
    id.iio_name = st.device.name;
    id.iio_scale = st.scale_text;
    id.full_scale_counts = st.full_scale_counts > 0 && st.full_scale_counts < kNoClipCounts
        ? static_cast<int>(st.full_scale_counts)
        : kNoClipCounts;
    return id;
}

IioBackend::IioBackend(const Config& config)
    : SamplerBackend(config.sensor.ring_capacity)
    , config_(config.sensor)
{
}

Result<std::unique_ptr<IioBackend>> IioBackend::create(const Config& config, const IioRoots& roots)
{
    driver::IioSamplerConfig sc;
    sc.device = config.sensor.iio_device;
    sc.sysfs_root = roots.sysfs;
    sc.dev_root = roots.dev;
    sc.output_hz = config.sensor.rate_hz;
    if (auto s = driver::IioSampler::validate(sc); !s)
        return s.error().with_context("sensor configuration");
    std::unique_ptr<IioBackend> backend(new IioBackend(config));
    backend->sampler_ = std::make_unique<driver::IioSampler>(sc, backend->clock_, backend->ring_);
    // The first look at once: the device's counts per g and identity are known before anything asks.
    backend->sampler_->step(0);
    return backend;
}

calib::SensorIdentity IioBackend::identity() const
{
    const driver::IioStatus st = sampler_->status();
    calib::SensorIdentity id = iio_identity(st);
    if (id.iio_name.empty())
        id.iio_name = config_.iio_device; // not found yet: the device as configured
    return id;
}

nlohmann::json IioBackend::status_json() const
{
    const driver::IioStatus st = sampler_->status();
    const auto& c = st.counters;
    // The causes as the IIO backend meets them: a changed scale or rate, failed reads, stuck or
    // missing data, the device gone.
    static const char* const kCauses[driver::kReinitCauses]
        = { "devid_lost", "configuration_changed", "read_errors", "stuck_data", "absent" };
    nlohmann::json reinits = nlohmann::json::object();
    for (size_t i = 0; i < driver::kReinitCauses; ++i)
        if (i != static_cast<size_t>(driver::ReinitCause::kDevidLost))
            reinits[kCauses[i]] = c.reinits_by_cause[i];
    char address[8] = "";
    if (st.device.address >= 0)
        std::snprintf(address, sizeof address, "0x%02X", static_cast<unsigned>(st.device.address) & 0x7Fu);
    nlohmann::json device = nullptr;
    if (st.found) {
        device = {
            { "id", st.device.id },
            { "name", st.device.name },
            { "path", st.device.dir },
            { "driver", st.device.driver },
        };
    }
    return {
        { "state", st.state_name },
        { "backend", "iio" },
        { "iio_device", config_.iio_device },
        { "device", device },
        { "bus", st.device.bus },
        { "address", st.device.address >= 0 ? nlohmann::json(address) : nlohmann::json(nullptr) },
        { "devid", nullptr },
        { "last_error", st.last_error },
        { "data_stuck", st.data_stuck },
        { "mode", driver::to_string(st.mode) },
        { "mode_note", st.mode_note },
        { "interrupt",
            st.mode == driver::IioMode::kBuffer ? "/dev/" + st.device.id
                : st.mode == driver::IioMode::kSysfs
                ? "timer " + std::to_string(static_cast<int>(std::lround(st.plan.native_hz))) + " Hz"
                : std::string("none") },
        { "rate_hz", st.plan.output_hz },
        { "achieved_hz", std::round(st.achieved_hz * 100) / 100 },
        { "native_hz", st.plan.native_hz },
        { "averaging", st.plan.averaging },
        { "watermark", st.plan.watermark },
        { "sampling_frequency", hz_or_null(st.sampling_frequency_hz) },
        { "sampling_frequency_requested", hz_or_null(st.requested_frequency_hz) },
        { "sampling_frequency_available", st.available_frequencies_hz },
        { "sampling_frequency_note", st.frequency_note },
        { "buffer_length", st.buffer_length },
        { "trigger", st.trigger },
        { "timestamps", st.timestamps },
        { "scale", st.scale_text },
        { "scale_available", st.available_scales },
        { "offset", { st.offset[0], st.offset[1], st.offset[2] } },
        { "lsb_per_g", st.lsb_per_g },
        { "realbits", st.realbits > 0 ? nlohmann::json(st.realbits) : nlohmann::json(nullptr) },
        // As the ADXL345's, a whole number of g (0: the driver does not say its bits).
        { "range_g", static_cast<int>(std::lround(st.range_g)) },
        { "full_resolution", false },
        { "driver_mount_matrix", st.mount_matrix },
        { "last_sample_mono", static_cast<double>(st.last_sample_ns) / 1e9 },
        { "counters",
            {
                { "samples", c.samples },
                { "device_samples", c.device_samples },
                { "lost_device_samples", c.lost_device_samples },
                { "missed_polls", c.missed_polls },
                { "gaps", c.gaps },
                { "dropped_partial_blocks", c.dropped_partial_blocks },
                { "saturated_samples", c.saturated_samples },
                { "read_errors", c.read_errors },
                { "verifies", c.verifies },
                { "probe_failures", c.probe_failures },
                { "configure_failures", c.configure_failures },
                { "reinits", c.reinits },
                { "reinits_by_cause", reinits },
            } },
    };
}

} // namespace acceld::daemon
