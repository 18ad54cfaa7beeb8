// SPDX-License-Identifier: MIT
// See sensor_source.h.
#include "daemon/sensor_source.h"

#include <cstdio>
#include <utility>
#include <vector>

#include "calib/recording.h"
#include "daemon/adxl345_backend.h"
#include "daemon/log.h"
#include "driver/gpio_interrupt.h"
#include "driver/i2c_dev_bus.h"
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

// The simulated device built from `simc`, its INT line the configured pin.
Result<SensorSource> simulated_source(const Config& config, sim::SimConfig simc, std::string description)
{
    SensorSource source;
    source.description = std::move(description);
    auto device_clock = std::make_unique<MonotonicClock>();
    auto device = std::make_unique<sim::SimulatedAdxl345>(*device_clock, std::move(simc));
    source.simulated = device.get();
    driver::InterruptSource* int_line = &device->int_line(config.interrupt.pin);
    auto backend
        = Adxl345Backend::create(config, std::move(device_clock), std::move(device), nullptr, int_line, true);
    if (!backend)
        return backend.error();
    source.backend = std::move(*backend);
    return source;
}

} // namespace

SensorSource::SensorSource() = default;
SensorSource::SensorSource(SensorSource&&) noexcept = default;
SensorSource& SensorSource::operator=(SensorSource&&) noexcept = default;
SensorSource::~SensorSource() = default;

Result<SensorSource> real_sensor(const Config& config)
{
    SensorSource source;
    char where[64];
    std::snprintf(where, sizeof where, "ADXL345 at 0x%02X on ", config.sensor.address);
    source.description = where + config.sensor.bus;
    std::unique_ptr<driver::InterruptSource> interrupt;
    if (!config.interrupt.chip.empty()) {
        auto gpio = driver::GpioInterrupt::open(config.interrupt.chip, config.interrupt.line);
        if (gpio)
            interrupt = std::move(*gpio);
        else
            log::error(gpio.error().message() + "; polling the FIFO on a timer instead");
    }
    auto backend = Adxl345Backend::create(config, nullptr, std::make_unique<ReopeningBus>(config.sensor.bus),
        std::move(interrupt), nullptr, false);
    if (!backend)
        return backend.error();
    source.backend = std::move(*backend);
    return source;
}

Result<SensorSource> iio_sensor(const Config& config, const IioRoots& roots)
{
    auto backend = IioBackend::create(config, roots);
    if (!backend)
        return backend.error();
    SensorSource source;
    const calib::SensorIdentity id = (*backend)->identity();
    source.description = "IIO device " + config.sensor.iio_device;
    if (id.iio_name != config.sensor.iio_device)
        source.description += " (" + id.iio_name + ")";
    source.description += ", through its kernel driver";
    source.backend = std::move(*backend);
    return source;
}

Result<SensorSource> simulated_sensor(const Config& config, const std::string& scenario_name)
{
    const SimulationConfig& c = config.simulation;
    auto scenario = sim::make_scenario(scenario_name, c.seed,
        { c.mount_pitch_deg, c.mount_roll_deg, c.surface_pitch_deg, c.surface_roll_deg, c.yaw_deg });
    if (!scenario)
        return scenario.error().with_context("--simulate");
    sim::SimConfig simc;
    simc.address = config.sensor.address;
    simc.seed = config.simulation.seed;
    simc.motion = scenario->motion;
    simc.error_model = scenario->error_model;
    return simulated_source(config, std::move(simc), "simulated ADXL345, scenario " + scenario->name);
}

Result<SensorSource> replayed_sensor(const Config& config, const std::string& path)
{
    auto rec = calib::load_recording(path);
    if (!rec)
        return rec.error().with_context("--replay");
    if (rec->size() == 0)
        return Error(EINVAL, "--replay " + path + ": no samples");
    std::vector<sim::ReplayPoint> points;
    points.reserve(rec->size());
    const double period = 1.0 / config.sensor.rate_hz;
    for (size_t i = 0; i < rec->size(); ++i)
        points.push_back({ rec->has_time() ? rec->t[i] : static_cast<double>(i) * period, rec->h[i] });
    sim::SimConfig simc;
    simc.address = config.sensor.address;
    simc.seed = config.simulation.seed;
    // Until a client watches, the device holds the recording's first value.
    simc.motion = std::make_shared<sim::Replay>(std::vector<sim::ReplayPoint> { { 0.0, rec->h.front() } });
    simc.error_model = sim::ErrorModel::ideal();
    simc.name = "replay " + path;
    auto source = simulated_source(config, std::move(simc), "replay of " + path);
    if (!source)
        return source.error();
    source->replay = std::make_shared<sim::Replay>(std::move(points));
    return source;
}

} // namespace acceld::daemon
