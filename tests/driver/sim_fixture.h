// SPDX-License-Identifier: MIT
// Shared test fixtures: a bus that records the transfers it forwards to the simulated ADXL345, and
// a sleep that advances the ManualClock (so retries and self-test waits take simulated time).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/clock.h"
#include "driver/i2c_bus.h"
#include "sim/simulated_adxl345.h"

namespace acceld::driver::testing {

struct Transfer {
    std::vector<uint8_t> tx;
    size_t rx_size = 0;
    std::vector<uint8_t> rx; // what came back, when it succeeded
    bool ok = false;
    int64_t at_ns = 0;
};

class RecordingBus final : public I2cBus {
public:
    explicit RecordingBus(I2cBus& inner, const Clock* clock = nullptr)
        : inner_(inner)
        , clock_(clock)
    {
    }
    Status transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx) override
    {
        Status status = inner_.transfer(address, tx, rx);
        Transfer t { std::vector<uint8_t>(tx.begin(), tx.end()), rx.size(), {}, status.ok(),
            clock_ ? clock_->now_ns() : 0 };
        if (status.ok())
            t.rx.assign(rx.begin(), rx.end());
        transfers.push_back(std::move(t));
        return status;
    }
    const std::string& name() const override { return inner_.name(); }

    // The (register, value) pairs written, in order.
    std::vector<std::pair<uint8_t, uint8_t>> writes() const
    {
        std::vector<std::pair<uint8_t, uint8_t>> out;
        for (const Transfer& t : transfers)
            if (t.tx.size() == 2 && t.rx_size == 0)
                out.emplace_back(t.tx[0], t.tx[1]);
        return out;
    }

    std::vector<Transfer> transfers;

private:
    I2cBus& inner_;
    const Clock* clock_;
};

// A sleep that moves simulated time on and lets the device catch up.
inline auto advancing_sleep(ManualClock& clock, sim::SimulatedAdxl345& sim)
{
    return [&clock, &sim](int64_t ns) {
        clock.advance_ns(ns);
        sim.update();
    };
}

// A still, level device with the datasheet's noise: identical samples then mean "stuck".
inline sim::SimConfig noisy_level(uint64_t seed = 7)
{
    sim::SimConfig config;
    config.error_model = sim::ErrorModel::ideal().with_noise();
    config.seed = seed;
    return config;
}

} // namespace acceld::driver::testing
