// SPDX-License-Identifier: MIT
// A register-level ADXL345 (datasheet Rev E) behind the driver's I2C seam: register file, FIFO,
// interrupts on INT1/INT2, output encodings, fed by the physics of sim/physics.h, with fault injection.
// A test fixture and demo mode; the driver code on top of it is the real one.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <span>
#include <string>

#include <Eigen/Dense>

#include "common/clock.h"
#include "common/status.h"
#include "driver/i2c_bus.h"
#include "driver/interrupt_source.h"
#include "sim/physics.h"

namespace acceld::sim {

struct SimConfig {
    // How the device moves; null means StillMotion (flat, face up).
    std::shared_ptr<const Motion> motion;
    // How the sensor errs. The default is a perfect, noise-free sensor at 256 LSB/g, so register-level
    // tests see exact values; scenarios use ErrorModel::paper_like().
    ErrorModel error_model = ErrorModel::ideal();
    uint64_t seed = 1; // noise generator seed
    uint8_t address = 0x53; // 7-bit address; others NACK
    // Self-test deflection (g, added to the specific force while DATA_FORMAT SELF_TEST is set), about
    // x +250, y -250, z +400 LSB at 256 LSB/g: inside the datasheet's limits at 2.5-3.3 V.
    Eigen::Vector3d self_test_g = Eigen::Vector3d(250.0, -250.0, 400.0) / 256.0;
    std::string name = "simulated";
};

class SimulatedAdxl345;

// One of the device's interrupt pins. fd() is readable after a rising edge: an eventfd written by
// update() when the clock is a ManualClock; otherwise a CLOCK_MONOTONIC timerfd armed for the predicted
// time of the next edge, so a poll wakes without busy-waiting. consume() brings the device up to now
// and returns the time of the latest rising edge since the previous consume().
class SimulatedInterruptLine final : public driver::InterruptSource {
public:
    ~SimulatedInterruptLine() override;
    SimulatedInterruptLine(const SimulatedInterruptLine&) = delete;
    SimulatedInterruptLine& operator=(const SimulatedInterruptLine&) = delete;

    int fd() const override { return fd_; }
    Result<std::optional<int64_t>> consume() override;
    const std::string& name() const override { return name_; }

    // The pin's electrical level now (after the last update()).
    bool level() const;
    // Rising edges seen since construction.
    uint64_t edge_count() const;

private:
    friend class SimulatedAdxl345;
    SimulatedInterruptLine(SimulatedAdxl345& device, int pin, bool timer_driven);

    SimulatedAdxl345& device_;
    int pin_;
    bool timer_driven_;
    int fd_ = -1;
    std::string name_;
    // Guarded by the device's mutex.
    bool level_ = false;
    std::optional<int64_t> pending_edge_ns_;
    uint64_t edges_ = 0;
    int64_t armed_for_ns_ = -1; // the timer's next expiry (-1: disarmed)
    int64_t armed_repeat_ns_ = 0; // its interval (0: one-shot)
    bool consuming_ = false; // inside consume(): an edge found is returned, not signalled
};

class SimulatedAdxl345 final : public driver::I2cBus {
public:
    // Register addresses (datasheet names) used by the model.
    enum Reg : uint8_t {
        kDevid = 0x00,
        kOfsx = 0x1E,
        kOfsy = 0x1F,
        kOfsz = 0x20,
        kActTapStatus = 0x2B,
        kBwRate = 0x2C,
        kPowerCtl = 0x2D,
        kIntEnable = 0x2E,
        kIntMap = 0x2F,
        kIntSource = 0x30,
        kDataFormat = 0x31,
        kDatax0 = 0x32,
        kDataz1 = 0x37,
        kFifoCtl = 0x38,
        kFifoStatus = 0x39,
        kRegisterCount = 0x3A,
    };
    static constexpr uint8_t kDevidValue = 0xE5;
    static constexpr int kFifoDepth = 32;

    SimulatedAdxl345(const Clock& clock, SimConfig config = {});
    ~SimulatedAdxl345() override;
    SimulatedAdxl345(const SimulatedAdxl345&) = delete;
    SimulatedAdxl345& operator=(const SimulatedAdxl345&) = delete;

    // driver::I2cBus. tx[0] (if any) sets the register pointer, the rest of tx is written from there;
    // then rx is read from the pointer; both auto-increment. Brings the model up to clock.now_ns()
    // first. Fails with EREMOTEIO (NACK) or ETIMEDOUT for injected faults, a wrong address or an
    // absent device; a failed transfer changes nothing.
    Status transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx) override;
    const std::string& name() const override { return config_.name; }

    // INT1 (pin 1) or INT2 (pin 2); any other value gives INT1.
    SimulatedInterruptLine& int_line(int pin);

    // Generates every sample due up to clock.now_ns(), updating FIFO, INT_SOURCE and the pins.
    void update();

    // Faults (thread-safe).
    void inject_nack(int n); // the next n transfers fail with EREMOTEIO
    void inject_timeouts(int n); // the next n transfers fail with ETIMEDOUT (after any NACKs)
    void reset_device(); // power cycle: registers to defaults, FIFO emptied, measurement off
    void set_devid(uint8_t value); // DEVID reads `value` (kept across reset_device)
    void set_stuck(bool stuck); // new samples repeat the last output
    void set_present(bool present); // absent: every transfer fails with EREMOTEIO
    // The offset drifts: from now, each axis' offset moves to `offset_g` (g of that axis' sensitivity,
    // relative to the error model's bias) linearly over ramp_s (0: at once). Zero ends the drift.
    void set_drift(const Eigen::Vector3d& offset_g, double ramp_s = 0.0);
    Eigen::Vector3d drift_g() const; // the extra offset now, g per axis

    // A register's value as the device holds it, with no side effects (no FIFO pop, no clearing).
    uint8_t peek(uint8_t reg) const;

    // Replaces the motion; its time starts now.
    void set_motion(std::shared_ptr<const Motion> motion);
    // Rotates smoothly (smooth-step slerp over transition_s) from the current attitude to the still
    // pose whose specific force is along `gravity_dir` (normalised), starting now, then holds it.
    void move_to(const Eigen::Vector3d& gravity_dir, double transition_s);
    // The specific force the sensor feels now (g), from the current motion.
    Eigen::Vector3d current_specific_force();

    // Introspection for tests and the demo.
    double odr_hz() const; // from BW_RATE
    int fifo_entries() const;
    uint64_t samples_generated() const; // device samples produced since construction
    uint64_t samples_lost() const; // samples dropped by FIFO overrun or overwritten unread

private:
    friend class SimulatedInterruptLine;

    struct Entry {
        std::array<int16_t, 3> value {};
    };

    void reset_registers_locked();
    void update_locked(int64_t now_ns);
    void generate_sample_locked(int64_t tick_ns);
    Entry encode_locked(const Eigen::Vector3d& full_res_counts, bool direct) const;
    void push_sample_locked(const Entry& entry);
    void pop_fifo_locked();
    void write_register_locked(uint8_t reg, uint8_t value, int64_t now_ns);
    uint8_t read_register_locked(uint8_t reg) const;
    void refresh_status_locked();
    void refresh_pins_locked(int64_t t_ns);
    // `popping`: the transfer only read FIFO data, which moves the next edge later, never earlier.
    void rearm_lines_locked(int64_t now_ns, bool popping = false);
    // When the next rising edge comes if nothing else is read, and the interval at which edges then
    // recur while each one's FIFO is drained at once (0: no such rhythm).
    struct EdgeTime {
        int64_t at_ns = 0;
        int64_t repeat_ns = 0;
    };
    std::optional<EdgeTime> predict_next_edge_locked(int pin, int64_t now_ns) const;
    int64_t period_ns_locked() const;
    bool measuring_locked() const;
    int fifo_mode_locked() const;
    Eigen::Vector3d motion_force_locked(int64_t t_ns) const;

    const Clock& clock_;
    SimConfig config_;
    mutable std::mutex mutex_;
    std::mt19937_64 rng_;
    std::normal_distribution<double> normal_ { 0.0, 1.0 };

    std::array<uint8_t, kRegisterCount> regs_ {};
    uint8_t pointer_ = 0;
    uint8_t devid_ = kDevidValue;
    std::array<Entry, kFifoDepth> fifo_ {};
    int fifo_head_ = 0;
    int fifo_count_ = 0;
    Entry output_ {}; // the output registers in bypass mode (the last popped entry otherwise)
    Entry last_sample_ {}; // the newest sample generated (what a stuck output repeats)
    bool data_unread_ = false; // bypass: a sample not yet read
    bool overrun_ = false;
    std::shared_ptr<const Motion> motion_;
    int64_t motion_epoch_ns_ = 0;
    int64_t tick_origin_ns_ = 0; // time measurement (or the current rate) started
    uint64_t ticks_done_ = 0; // ticks since tick_origin_ns_ already generated
    bool stuck_ = false;
    bool present_ = true;
    // The injected offset drift: from drift_from_g_ at drift_.start_s (device time, s) towards
    // drift_from_g_ + drift_.offset_g.
    OffsetDrift drift_;
    Eigen::Vector3d drift_from_g_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d drift_g_locked(int64_t t_ns) const;
    int nacks_ = 0;
    int timeouts_ = 0;
    uint64_t generated_ = 0;
    uint64_t lost_ = 0;

    std::unique_ptr<SimulatedInterruptLine> int1_;
    std::unique_ptr<SimulatedInterruptLine> int2_;
};

} // namespace acceld::sim
