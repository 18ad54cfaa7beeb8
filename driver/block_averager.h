// SPDX-License-Identifier: MIT
// Device samples to output samples: blocks of device samples averaged at the output rate (time-bin
// averaging when the native rate is no integer multiple of it), sequence numbers that jump past lost
// samples, the device tap, and the run of identical samples that says the data is stuck. Shared by the
// ADXL345's sampler and the IIO sampler, so that both publish the same samples the same way.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

#include "common/ring_buffer.h"
#include "driver/sample.h"

namespace acceld::driver {

struct AveragerCounters {
    uint64_t device_samples = 0; // taken in
    uint64_t output_samples = 0; // pushed to the ring
    uint64_t lost_device_samples = 0; // skipped (overruns, missed reads, re-inits)
    uint64_t gaps = 0; // output samples flagged kAfterGap
    uint64_t dropped_partial_blocks = 0; // half-filled blocks discarded
    uint64_t saturated_samples = 0; // output samples with a clipped device sample
};

class BlockAverager {
public:
    // `ring` receives the output samples and must outlive the averager.
    explicit BlockAverager(RingBuffer<Sample>& ring);
    BlockAverager(const BlockAverager&) = delete;
    BlockAverager& operator=(const BlockAverager&) = delete;

    // A block ends each time output_x1024 (the output rate x 1024) has accumulated past native_x1024
    // (the device's rate x 1024).
    void set_rates(uint64_t native_x1024, uint64_t output_x1024);
    // A device sample with a count >= full_scale - 1 or <= -full_scale is saturated; 0: none is.
    void set_full_scale(int64_t full_scale) { full_scale_ = full_scale; }

    // One device sample, in the sensor's counts, at t_ns on the device's timeline.
    void add(const std::array<double, 3>& counts, int64_t t_ns);
    // `lost` device samples never arrived: the output sequence advances as if they had been averaged (so
    // readers see the jump), the partial block is dropped, and the next samples say they follow a gap.
    void skip(uint64_t lost);
    // A fault: the partial block is dropped (and counted) and the block timing starts again.
    void drop_block();
    // A fresh start (re-initialised device): the same, without counting what was in the block.
    void reset_block();
    // The next output sample and device sample follow lost time (a re-initialisation).
    void mark_gap();

    // Also publishes every device sample into `ring` (null: stops); thread-safe.
    void tap(RingBuffer<DeviceSample>* ring) { tap_.store(ring, std::memory_order_release); }

    uint16_t block_count() const { return block_.count; }
    uint64_t next_seq() const { return next_seq_; }
    int64_t last_output_ns() const { return last_output_ns_; }
    const AveragerCounters& counters() const { return counters_; }

    // The first sample of the current run of identical ones, on the device's timeline.
    double identical_since_ns() const { return same_since_ns_; }
    // Starts the run again at t_ns (after a stuck-data re-initialisation).
    void restart_identical_run(double t_ns) { same_since_ns_ = t_ns; }
    // The device repeated one sample too long; cleared by the first different sample.
    void mark_stuck() { stuck_ = true; }
    bool stuck() const { return stuck_; }

private:
    struct Block {
        std::array<double, 3> sum {};
        uint16_t count = 0;
        bool saturated = false;
    };

    RingBuffer<Sample>& ring_;
    uint64_t native_x1024_ = 1024;
    uint64_t output_x1024_ = 1024;
    uint64_t rate_accumulator_ = 0;
    int64_t full_scale_ = 0;
    Block block_;
    uint64_t next_seq_ = 0;
    uint64_t next_device_seq_ = 0; // DeviceSample::seq, counting lost device samples too
    bool gap_pending_ = false;
    bool device_gap_pending_ = false;
    std::atomic<RingBuffer<DeviceSample>*> tap_ { nullptr };
    int64_t last_output_ns_ = 0;
    std::array<double, 3> last_counts_ {};
    double same_since_ns_ = 0;
    bool stuck_ = false;
    AveragerCounters counters_;
};

} // namespace acceld::driver
