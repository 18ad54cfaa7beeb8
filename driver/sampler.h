// SPDX-License-Identifier: MIT
// The sampler: the explicit state machine that keeps an ADXL345 streaming (probe, configure, FIFO
// reset, stream, fault, re-init), turns FIFO batches into timestamped, block-averaged output samples
// in a RingBuffer, and counts every error, drop and re-initialisation. It runs inside the caller's event
// loop (poll_fd(), deadline_ns(), step(0)) or on a thread of its own (run()); docs/SAMPLING.md explains
// the timing.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>

#include "common/clock.h"
#include "common/ring_buffer.h"
#include "common/status.h"
#include "common/unique_fd.h"
#include "driver/adxl345.h"
#include "driver/block_averager.h"
#include "driver/i2c_bus.h"
#include "driver/interrupt_source.h"
#include "driver/rate_plan.h"
#include "driver/sample.h"
#include "driver/wait_set.h"

namespace acceld::driver {

enum class SamplerState : uint8_t {
    kProbing, // reading DEVID
    kAbsent, // nothing answers at the address; re-probed periodically
    kConfiguring, // writing and verifying the register table
    kFifoReset, // draining the FIFO and INT_SOURCE before waiting for edges
    kStreaming,
    kFault, // an error stopped streaming; re-initialisation follows
};
const char* to_string(SamplerState state);

enum class ReinitCause : uint8_t {
    kDevidLost, // DEVID no longer reads 0xE5
    kRegisterMismatch, // a configured register lost its value (e.g. the device was re-powered)
    kI2cErrors, // consecutive I2C operations failed even after their retries
    kStuckData, // identical samples, or none at all, for too long
    kAbsent, // the device stopped answering at probe
    kCount,
};
inline constexpr size_t kReinitCauses = static_cast<size_t>(ReinitCause::kCount);
const char* to_string(ReinitCause cause);

struct SamplerConfig {
    uint8_t address = adxl345::kAddressAltLow;
    int output_hz = 40; // 1..3200
    int range_g = 2; // 2, 4, 8, 16
    bool full_resolution = true;
    InterruptPin pin = InterruptPin::kInt1; // the ADXL345 pin wired to the interrupt source
    RetryPolicy retry;
    SleepFunction sleep = sleep_for_ns; // retry backoff and the FIFO read gap
    int64_t fifo_read_gap_ns = adxl345::kFifoReadGapNs; // see Adxl345::set_fifo_read_gap_ns
    int64_t verify_interval_ns = 500'000'000; // DEVID and the register table are read back this often
    int64_t reprobe_interval_ns = 500'000'000; // absent device or wrong DEVID: probe again this often
    int64_t fault_retry_ns = 100'000'000; // a failed configuration is retried after this
    int max_consecutive_i2c_failures = 3; // failed operations in a row before a re-init
    int64_t stuck_after_ns = 1'000'000'000; // identical samples this long (0: never) force a re-init
};

struct SamplerCounters {
    uint64_t i2c_errors = 0; // failed I2C attempts
    uint64_t i2c_retries = 0;
    uint64_t i2c_failures = 0; // operations that failed after every retry
    uint64_t overruns = 0; // INT_SOURCE Overrun seen: the FIFO overflowed
    uint64_t lost_device_samples = 0; // device samples lost to overruns and re-inits (estimated)
    uint64_t gaps = 0; // output samples flagged kAfterGap
    uint64_t device_samples = 0; // read from the FIFO
    uint64_t output_samples = 0; // pushed to the ring
    uint64_t dropped_partial_blocks = 0; // half-filled averaging blocks discarded at a fault
    uint64_t saturated_samples = 0; // output samples with a clipped device sample
    uint64_t interrupts = 0; // events taken from the interrupt source
    uint64_t interrupt_errors = 0;
    uint64_t missed_interrupts = 0; // services done by the fallback poll because no edge came
    uint64_t block_polls = 0; // FIFO reads that brought the averaging blocks back in step with the interrupts
    uint64_t verifies = 0;
    uint64_t probe_failures = 0;
    uint64_t configure_failures = 0;
    uint64_t reinits = 0;
    std::array<uint64_t, kReinitCauses> reinits_by_cause {};
};

struct SamplerStatus {
    SamplerState state = SamplerState::kProbing;
    const char* state_name = "probing";
    std::string last_error; // empty until something fails; kept after recovery
    std::optional<uint8_t> devid; // the DEVID last read
    RatePlan plan; // rate code, native Hz, output Hz, averaging, watermark
    int range_g = 0;
    bool full_resolution = false;
    double lsb_per_g = 0;
    std::string interrupt_name;
    int64_t last_sample_ns = 0; // mono_ns of the newest output sample (0: none yet)
    // The device repeated one sample for too long and has not delivered a different one since: its
    // samples flow but carry no measurement.
    bool data_stuck = false;
    uint64_t next_seq = 0;
    SamplerCounters counters;
};

class Sampler {
public:
    // `irq`: the interrupt source wired to the configured pin; null polls FIFO_STATUS from a
    // TimerPacer instead. `ring` receives the output samples. All references must outlive the sampler.
    Sampler(I2cBus& bus, SamplerConfig config, const Clock& clock, RingBuffer<Sample>& ring,
        InterruptSource* irq);
    ~Sampler();
    Sampler(const Sampler&) = delete;
    Sampler& operator=(const Sampler&) = delete;

    // The configuration's own errors (bad rate or range); a sampler built from it never streams.
    static Status validate(const SamplerConfig& config);

    // One round: waits up to timeout_ms for an interrupt (or wake()), services the device, and does
    // whatever periodic work (verify, stuck check, re-probe) is due by the clock.
    void step(int timeout_ms);
    // Steps until `stop` is requested; a stop request wakes it at once.
    void run(std::stop_token stop);
    // Makes a blocked step() return promptly (thread-safe). wake_fd() is the eventfd behind it.
    void wake();
    int wake_fd() const { return waits_.wake_fd(); }

    // For an event loop that owns the thread: poll_fd() (an epoll descriptor holding the wake eventfd
    // and, while streaming, the interrupt source) is readable when step(0) has an event to take, and
    // deadline_ns() is the clock time of its next timed duty (re-probe, verify, missed-edge poll).
    int poll_fd() const { return waits_.fd(); }
    int64_t deadline_ns() const { return next_deadline_ns(clock_.now_ns()); }
    int timeout_ms() const; // until deadline_ns(), rounded up; 0: due now

    // A consistent snapshot, safe from any thread.
    SamplerStatus status() const;
    // Also publishes every device sample, unaveraged, into `ring` (null: stops). Off by default, so
    // that nothing is paid per device sample unless someone reads them; thread-safe. `ring` must
    // outlive the tap.
    void tap_device_samples(RingBuffer<DeviceSample>* ring);
    SamplerState state() const { return state_; }
    const RatePlan& plan() const { return plan_; }
    // The device (for tests and accelctl probe, from the thread that steps the sampler only).
    Adxl345& device() { return device_; }

private:
    int64_t next_deadline_ns(int64_t now) const;
    int64_t block_due_ns() const; // when a partly filled block completes (0: no such poll needed)
    void wait(int timeout_ms, bool& irq_ready);
    // Keeps the interrupt source in poll_fd() exactly while streaming: edges mean nothing in other
    // states, and a pending one must not keep a level-triggered poll_fd() readable.
    void watch_irq_while_streaming();
    void try_init(int64_t now);
    void enter_fault(ReinitCause cause, const Error& error, int64_t now);
    void enter_absent(const Error& error, int64_t now, bool already_absent);
    void note_error(const Error& error);
    bool i2c_failed(const Error& error, int64_t now); // true when it forced a re-init
    // `steer`: a batch measured without an edge may correct the timeline.
    void service(std::optional<int64_t> edge_ns, int64_t now, bool steer = true);
    // `steer`: the measured time may correct the timeline (else it only detects lost samples).
    void process_batch(size_t n, int64_t first_ns_measured, bool overrun, bool fifo_full, bool steer);
    void skip_device_samples(uint64_t lost);
    void add_device_sample(const RawSample& sample, int64_t t_ns);
    void periodic(int64_t now);
    void publish();

    I2cBus& bus_;
    SamplerConfig config_;
    const Clock& clock_;
    BlockAverager averager_; // writes the ring
    InterruptSource* irq_;
    std::unique_ptr<InterruptSource> own_pacer_;
    WaitSet waits_;
    Adxl345 device_;
    bool edge_anchored_; // irq edges are Watermark interrupts (not timer ticks) and anchor timestamps
    RatePlan plan_;
    Adxl345Config device_config_;
    std::optional<Error> config_error_;

    // Sampler-thread state.
    SamplerState state_ = SamplerState::kProbing;
    int64_t next_attempt_ns_ = 0;
    int64_t last_service_ns_ = 0; // when FIFO_STATUS was last read
    int64_t last_verify_ns_ = 0;
    int64_t service_period_ns_ = 0;
    int consecutive_failures_ = 0;
    bool service_pending_ = false; // the last service failed: try again soon
    int64_t retry_at_ns_ = 0; // when, while service_pending_
    std::optional<uint8_t> devid_;
    std::string last_error_;
    bool error_changed_ = false;
    SamplerCounters counters_;

    // Timing and averaging.
    double period_ns_ = 0; // estimated device sample period
    double nominal_period_ns_ = 0;
    bool resync_ = true; // the next batch starts a new timeline (first batch, after re-init)
    bool have_device_time_ = false;
    double last_device_ns_ = 0; // timestamp given to the newest device sample
    int64_t next_block_poll_ns_ = 0; // block polls no sooner than this
    int64_t stuck_window_ns_ = 0;
    int64_t last_data_ns_ = 0; // clock time device samples last arrived
    std::array<RawSample, adxl345::kFifoDepth> fifo_buffer_ {};

    mutable std::mutex status_mutex_;
    SamplerStatus published_;
};

} // namespace acceld::driver
