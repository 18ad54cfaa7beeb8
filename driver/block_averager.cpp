// SPDX-License-Identifier: MIT
// See block_averager.h.
#include "driver/block_averager.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace acceld::driver {
namespace {

int16_t to_int16(double v)
{
    const double r = std::round(v);
    return static_cast<int16_t>(std::clamp(r, static_cast<double>(std::numeric_limits<int16_t>::min()),
        static_cast<double>(std::numeric_limits<int16_t>::max())));
}

} // namespace

BlockAverager::BlockAverager(RingBuffer<Sample>& ring)
    : ring_(ring)
{
}

void BlockAverager::set_rates(uint64_t native_x1024, uint64_t output_x1024)
{
    native_x1024_ = std::max<uint64_t>(native_x1024, 1);
    output_x1024_ = std::max<uint64_t>(output_x1024, 1);
}

void BlockAverager::add(const std::array<double, 3>& counts, int64_t t_ns)
{
    ++counters_.device_samples;
    if (counts != last_counts_ || counters_.device_samples == 1) {
        last_counts_ = counts;
        same_since_ns_ = static_cast<double>(t_ns);
        stuck_ = false;
    }
    bool saturated = false;
    for (size_t axis = 0; axis < 3; ++axis) {
        const double v = counts[axis];
        block_.sum[axis] += v;
        if (full_scale_ > 0
            && (v >= static_cast<double>(full_scale_ - 1) || v <= -static_cast<double>(full_scale_)))
            saturated = true;
    }
    block_.saturated = block_.saturated || saturated;
    ++block_.count;
    // The tap sees every sample the device delivered; its sequence counts the lost ones too.
    const uint64_t device_seq = next_device_seq_++;
    if (RingBuffer<DeviceSample>* tap = tap_.load(std::memory_order_acquire)) {
        DeviceSample d;
        d.seq = device_seq;
        d.mono_ns = t_ns;
        d.counts = { to_int16(counts[0]), to_int16(counts[1]), to_int16(counts[2]) };
        d.flags = static_cast<uint16_t>(
            (saturated ? Sample::kSaturated : 0) | (device_gap_pending_ ? Sample::kAfterGap : 0));
        tap->push(d);
    }
    device_gap_pending_ = false;

    rate_accumulator_ += output_x1024_;
    if (rate_accumulator_ < native_x1024_)
        return;
    rate_accumulator_ -= native_x1024_;

    Sample out;
    out.seq = next_seq_++;
    // The block's newest device sample: when the output sample was complete. Its window spans
    // `averaged` device periods up to that time.
    out.mono_ns = t_ns;
    for (size_t axis = 0; axis < 3; ++axis)
        out.counts[axis] = block_.sum[axis] / block_.count;
    out.averaged = block_.count;
    if (block_.saturated) {
        out.flags |= Sample::kSaturated;
        ++counters_.saturated_samples;
    }
    if (gap_pending_) {
        out.flags |= Sample::kAfterGap;
        ++counters_.gaps;
        gap_pending_ = false;
    }
    ring_.push(out);
    ++counters_.output_samples;
    last_output_ns_ = out.mono_ns;
    block_ = Block {};
}

void BlockAverager::skip(uint64_t lost)
{
    counters_.lost_device_samples += lost;
    if (block_.count > 0)
        ++counters_.dropped_partial_blocks;
    block_ = Block {};
    const uint64_t advanced = rate_accumulator_ + lost * output_x1024_;
    next_seq_ += advanced / native_x1024_;
    rate_accumulator_ = advanced % native_x1024_;
    gap_pending_ = true;
    next_device_seq_ += lost;
    device_gap_pending_ = true;
}

void BlockAverager::drop_block()
{
    if (block_.count > 0)
        ++counters_.dropped_partial_blocks;
    reset_block();
}

void BlockAverager::reset_block()
{
    block_ = Block {};
    rate_accumulator_ = 0;
}

void BlockAverager::mark_gap()
{
    gap_pending_ = true;
    device_gap_pending_ = true;
}

} // namespace acceld::driver
