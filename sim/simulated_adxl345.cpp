// SPDX-License-Identifier: MIT
// The register-level ADXL345 model: lazily generated samples at exact ODR ticks, FIFO modes,
// INT_SOURCE/INT_ENABLE/INT_MAP and the two interrupt pins, output encodings and injected faults.
#include "sim/simulated_adxl345.h"

#include <algorithm>
#include <cerrno>
#include <cmath>

#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

namespace acceld::sim {
namespace {

// Register bits (datasheet Rev E).
constexpr uint8_t kMeasure = 1u << 3; // POWER_CTL
constexpr uint8_t kDataReady = 1u << 7; // INT_ENABLE / INT_MAP / INT_SOURCE
constexpr uint8_t kWatermark = 1u << 1;
constexpr uint8_t kOverrun = 1u << 0;
constexpr uint8_t kSelfTest = 1u << 7; // DATA_FORMAT
constexpr uint8_t kIntInvert = 1u << 5;
constexpr uint8_t kFullRes = 1u << 3;
constexpr uint8_t kJustify = 1u << 2;
constexpr uint8_t kRangeMask = 0x03;
constexpr uint8_t kRateMask = 0x0F; // BW_RATE
constexpr uint8_t kBwRateWritable = 0x1F; // LOW_POWER + rate
constexpr uint8_t kBwRateDefault = 0x0A;
constexpr int kFifoBypass = 0, kFifoFifo = 1, kFifoStream = 2, kFifoTrigger = 3;
constexpr uint8_t kFifoSamplesMask = 0x1F;
constexpr uint8_t kFifoEntriesMask = 0x3F;
// OFSx: 15.6 mg/LSB, i.e. 4 LSB at full resolution (3.9 mg/LSB).
constexpr double kOffsetFullResLsb = 4.0;

bool is_writable(uint8_t reg)
{
    using R = SimulatedAdxl345;
    if (reg >= 0x1D && reg <= 0x2A)
        return true;
    return reg == R::kBwRate || reg == R::kPowerCtl || reg == R::kIntEnable || reg == R::kIntMap
        || reg == R::kDataFormat || reg == R::kFifoCtl;
}

} // namespace

// --- SimulatedInterruptLine ---------------------------------------------------------------------

SimulatedInterruptLine::SimulatedInterruptLine(SimulatedAdxl345& device, int pin, bool timer_driven)
    : device_(device)
    , pin_(pin)
    , timer_driven_(timer_driven)
    , name_(device.name() + " INT" + std::to_string(pin))
{
    fd_ = timer_driven_ ? timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC)
                        : eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

SimulatedInterruptLine::~SimulatedInterruptLine()
{
    if (fd_ >= 0)
        ::close(fd_);
}

Result<std::optional<int64_t>> SimulatedInterruptLine::consume()
{
    if (fd_ < 0)
        return Error(EBADF, name_ + ": no descriptor");
    std::lock_guard lock(device_.mutex_);
    uint64_t count = 0;
    if (::read(fd_, &count, sizeof count) < 0) {
        if (errno != EAGAIN)
            return Error::from_errno(errno, name_ + ": read");
    } else if (timer_driven_ && count > 0) {
        // It fired `count` times: a one-shot timer is now disarmed, a periodic one is due again.
        armed_for_ns_
            = armed_repeat_ns_ > 0 ? armed_for_ns_ + static_cast<int64_t>(count) * armed_repeat_ns_ : -1;
    }
    const int64_t now = device_.clock_.now_ns();
    // An edge found now is taken by this call: no need to make the descriptor readable for it.
    consuming_ = true;
    device_.update_locked(now);
    consuming_ = false;
    std::optional<int64_t> edge = pending_edge_ns_;
    pending_edge_ns_.reset();
    if (!timer_driven_) {
        // update() may have signalled again for the edge just taken.
        (void)::read(fd_, &count, sizeof count);
    }
    device_.rearm_lines_locked(now);
    return edge;
}

bool SimulatedInterruptLine::level() const
{
    std::lock_guard lock(device_.mutex_);
    return level_;
}

uint64_t SimulatedInterruptLine::edge_count() const
{
    std::lock_guard lock(device_.mutex_);
    return edges_;
}

// --- SimulatedAdxl345 ---------------------------------------------------------------------------

SimulatedAdxl345::SimulatedAdxl345(const Clock& clock, SimConfig config)
    : clock_(clock)
    , config_(std::move(config))
    , rng_(config_.seed)
{
    motion_ = config_.motion ? config_.motion : std::make_shared<StillMotion>();
    const int64_t now = clock_.now_ns();
    motion_epoch_ns_ = now;
    reset_registers_locked();
    const bool timer_driven = dynamic_cast<const ManualClock*>(&clock_) == nullptr;
    int1_.reset(new SimulatedInterruptLine(*this, 1, timer_driven));
    int2_.reset(new SimulatedInterruptLine(*this, 2, timer_driven));
}

SimulatedAdxl345::~SimulatedAdxl345() = default;

void SimulatedAdxl345::reset_registers_locked()
{
    regs_.fill(0);
    regs_[kBwRate] = kBwRateDefault;
    pointer_ = 0;
    fifo_head_ = 0;
    fifo_count_ = 0;
    output_ = {};
    last_sample_ = {};
    data_unread_ = false;
    overrun_ = false;
    tick_origin_ns_ = clock_.now_ns();
    ticks_done_ = 0;
}

SimulatedInterruptLine& SimulatedAdxl345::int_line(int pin)
{
    return pin == 2 ? *int2_ : *int1_;
}

bool SimulatedAdxl345::measuring_locked() const
{
    return (regs_[kPowerCtl] & kMeasure) != 0;
}
int SimulatedAdxl345::fifo_mode_locked() const
{
    return regs_[kFifoCtl] >> 6;
}

int64_t SimulatedAdxl345::period_ns_locked() const
{
    // ODR = 3200 Hz / 2^(15 - code): the period is an exact number of nanoseconds.
    const int code = regs_[kBwRate] & kRateMask;
    return int64_t { 312'500 } << (15 - code);
}

double SimulatedAdxl345::odr_hz() const
{
    std::lock_guard lock(mutex_);
    return 1e9 / static_cast<double>(period_ns_locked());
}

int SimulatedAdxl345::fifo_entries() const
{
    std::lock_guard lock(mutex_);
    return fifo_count_;
}

uint64_t SimulatedAdxl345::samples_generated() const
{
    std::lock_guard lock(mutex_);
    return generated_;
}

uint64_t SimulatedAdxl345::samples_lost() const
{
    std::lock_guard lock(mutex_);
    return lost_;
}

Eigen::Vector3d SimulatedAdxl345::motion_force_locked(int64_t t_ns) const
{
    return motion_->specific_force_g(t_ns - motion_epoch_ns_);
}

void SimulatedAdxl345::update()
{
    std::lock_guard lock(mutex_);
    const int64_t now = clock_.now_ns();
    update_locked(now);
    rearm_lines_locked(now);
}

void SimulatedAdxl345::update_locked(int64_t now_ns)
{
    if (!measuring_locked() || now_ns <= tick_origin_ns_) {
        refresh_pins_locked(now_ns);
        return;
    }
    const int64_t period = period_ns_locked();
    const auto due = static_cast<uint64_t>((now_ns - tick_origin_ns_) / period);
    if (due <= ticks_done_) {
        refresh_pins_locked(now_ns);
        return;
    }
    // After a long gap only the newest samples can still be in the device (bypass, stream), so the
    // older ones are counted as lost without being computed.
    constexpr uint64_t kKeep = kFifoDepth + 8;
    const uint64_t pending = due - ticks_done_;
    if (fifo_mode_locked() != kFifoFifo && pending > kKeep) {
        const uint64_t skipped = pending - kKeep;
        ticks_done_ += skipped;
        generated_ += skipped;
        lost_ += skipped;
        overrun_ = true;
    }
    while (ticks_done_ < due) {
        if (fifo_mode_locked() == kFifoFifo && fifo_count_ == kFifoDepth && overrun_) {
            // FIFO mode stops collecting when full: the rest are lost and change nothing.
            const uint64_t rest = due - ticks_done_;
            generated_ += rest;
            lost_ += rest;
            ticks_done_ = due;
            break;
        }
        ++ticks_done_;
        const int64_t tick_ns = tick_origin_ns_ + static_cast<int64_t>(ticks_done_) * period;
        generate_sample_locked(tick_ns);
        refresh_pins_locked(tick_ns);
    }
    refresh_pins_locked(now_ns);
}

void SimulatedAdxl345::generate_sample_locked(int64_t tick_ns)
{
    ++generated_;
    Entry entry = last_sample_;
    if (!stuck_) {
        const int64_t t = tick_ns - motion_epoch_ns_;
        if (const auto raw = motion_->raw_counts(t)) {
            entry = encode_locked(*raw, true);
        } else {
            Eigen::Vector3d f = motion_->specific_force_g(t);
            if (regs_[kDataFormat] & kSelfTest)
                f += config_.self_test_g;
            Eigen::Vector3d h = config_.error_model.apply(f)
                + drift_g_locked(tick_ns).cwiseProduct(config_.error_model.scale);
            const Eigen::Vector3d sigma
                = config_.error_model.noise_rms(1e9 / static_cast<double>(period_ns_locked()));
            for (int i = 0; i < 3; ++i) {
                if (sigma[i] > 0.0)
                    h[i] += sigma[i] * normal_(rng_);
                h[i] += kOffsetFullResLsb * static_cast<int8_t>(regs_[kOfsx + i]);
            }
            entry = encode_locked(h, false);
        }
    }
    last_sample_ = entry;
    push_sample_locked(entry);
}

SimulatedAdxl345::Entry SimulatedAdxl345::encode_locked(const Eigen::Vector3d& counts, bool direct) const
{
    const uint8_t format = regs_[kDataFormat];
    const int range = format & kRangeMask;
    const bool full_res = (format & kFullRes) != 0;
    // 10 bits at any range, or full resolution: 10 bits at 2 g up to 13 bits at 16 g.
    const int bits = full_res ? 10 + range : 10;
    const double divisor = (full_res || direct) ? 1.0 : static_cast<double>(1 << range);
    const double hi = static_cast<double>((1 << (bits - 1)) - 1);
    const double lo = -static_cast<double>(1 << (bits - 1));
    const int shift = (format & kJustify) ? 16 - bits : 0;
    Entry e;
    for (size_t i = 0; i < 3; ++i) {
        const double v = std::clamp(std::round(counts[static_cast<int>(i)] / divisor), lo, hi);
        e.value[i] = static_cast<int16_t>(static_cast<int32_t>(v) * (1 << shift));
    }
    return e;
}

void SimulatedAdxl345::push_sample_locked(const Entry& entry)
{
    switch (fifo_mode_locked()) {
    case kFifoBypass:
        if (data_unread_) {
            overrun_ = true;
            ++lost_;
        }
        output_ = entry;
        data_unread_ = true;
        break;
    case kFifoFifo:
        if (fifo_count_ == kFifoDepth) {
            overrun_ = true;
            ++lost_;
            break;
        }
        fifo_[static_cast<size_t>((fifo_head_ + fifo_count_) % kFifoDepth)] = entry;
        ++fifo_count_;
        break;
    default: // stream; trigger mode behaves as stream since no trigger event is modelled
        if (fifo_count_ == kFifoDepth) {
            fifo_head_ = (fifo_head_ + 1) % kFifoDepth;
            --fifo_count_;
            overrun_ = true;
            ++lost_;
        }
        fifo_[static_cast<size_t>((fifo_head_ + fifo_count_) % kFifoDepth)] = entry;
        ++fifo_count_;
        break;
    }
}

void SimulatedAdxl345::pop_fifo_locked()
{
    if (fifo_count_ == 0)
        return;
    output_ = fifo_[static_cast<size_t>(fifo_head_)];
    fifo_head_ = (fifo_head_ + 1) % kFifoDepth;
    --fifo_count_;
}

uint8_t SimulatedAdxl345::read_register_locked(uint8_t reg) const
{
    if (reg == kDevid)
        return devid_;
    if (reg >= kRegisterCount)
        return 0;
    if (reg == kIntSource) {
        uint8_t source = 0;
        const int mode = fifo_mode_locked();
        if (mode == kFifoBypass ? data_unread_ : fifo_count_ > 0)
            source |= kDataReady;
        if (mode != kFifoBypass && fifo_count_ >= (regs_[kFifoCtl] & kFifoSamplesMask))
            source |= kWatermark;
        if (overrun_)
            source |= kOverrun;
        return source;
    }
    if (reg == kFifoStatus)
        return static_cast<uint8_t>(fifo_count_ & kFifoEntriesMask);
    if (reg >= kDatax0 && reg <= kDataz1) {
        const Entry& e = (fifo_mode_locked() == kFifoBypass || fifo_count_ == 0)
            ? output_
            : fifo_[static_cast<size_t>(fifo_head_)];
        const auto raw = static_cast<uint16_t>(e.value[static_cast<size_t>((reg - kDatax0) / 2)]);
        return static_cast<uint8_t>(((reg - kDatax0) % 2 == 0) ? (raw & 0xFF) : (raw >> 8));
    }
    return regs_[reg];
}

void SimulatedAdxl345::write_register_locked(uint8_t reg, uint8_t value, int64_t now_ns)
{
    if (!is_writable(reg))
        return; // read-only and reserved registers ignore writes
    const uint8_t old = regs_[reg];
    switch (reg) {
    case kBwRate:
        value &= kBwRateWritable;
        regs_[reg] = value;
        if (((old ^ value) & kRateMask) && measuring_locked()) {
            tick_origin_ns_ = now_ns;
            ticks_done_ = 0;
        }
        return;
    case kPowerCtl:
        value &= 0x3F;
        regs_[reg] = value;
        if (!(old & kMeasure) && (value & kMeasure)) {
            tick_origin_ns_ = now_ns;
            ticks_done_ = 0;
        }
        return;
    case kDataFormat:
        regs_[reg] = value & 0xEF; // bit 4 is reserved, reads 0
        return;
    case kFifoCtl:
        regs_[reg] = value;
        if ((old >> 6) != (value >> 6)) {
            // A mode change starts the FIFO afresh (entering bypass clears it on the device).
            fifo_head_ = 0;
            fifo_count_ = 0;
        }
        return;
    default:
        regs_[reg] = value;
        return;
    }
}

Status SimulatedAdxl345::transfer(uint8_t address, std::span<const uint8_t> tx, std::span<uint8_t> rx)
{
    std::lock_guard lock(mutex_);
    if (!present_)
        return Error::from_errno(EREMOTEIO, "no ACK from 0x" + std::to_string(address) + " (device absent)");
    if (address != config_.address)
        return Error::from_errno(EREMOTEIO, "no ACK from address " + std::to_string(address));
    if (nacks_ > 0) {
        --nacks_;
        return Error::from_errno(EREMOTEIO, "NACK (injected)");
    }
    if (timeouts_ > 0) {
        --timeouts_;
        return Error::from_errno(ETIMEDOUT, "bus timeout (injected)");
    }
    const int64_t now = clock_.now_ns();
    update_locked(now);
    if (!tx.empty()) {
        pointer_ = tx[0];
        for (size_t i = 1; i < tx.size(); ++i)
            write_register_locked(pointer_++, tx[i], now);
    }
    bool data_read = false;
    for (uint8_t& byte : rx) {
        byte = read_register_locked(pointer_);
        data_read = data_read || pointer_ == kDataz1;
        ++pointer_;
    }
    if (data_read) {
        // A read through DATAZ1 completes a sample: it pops the FIFO and clears DATA_READY/Overrun.
        if (fifo_mode_locked() == kFifoBypass)
            data_unread_ = false;
        else
            pop_fifo_locked();
        overrun_ = false;
    }
    refresh_pins_locked(now);
    rearm_lines_locked(now, data_read && tx.size() <= 1);
    return {};
}

void SimulatedAdxl345::refresh_pins_locked(int64_t t_ns)
{
    const uint8_t active = read_register_locked(kIntSource) & regs_[kIntEnable];
    const bool invert = (regs_[kDataFormat] & kIntInvert) != 0;
    for (SimulatedInterruptLine* line : { int1_.get(), int2_.get() }) {
        if (!line)
            continue;
        const uint8_t mapped = line->pin_ == 2 ? regs_[kIntMap] : static_cast<uint8_t>(~regs_[kIntMap]);
        const bool level = ((active & mapped) != 0) != invert;
        if (level && !line->level_) {
            line->pending_edge_ns_ = t_ns;
            ++line->edges_;
            if (line->consuming_) {
                // consume() takes it directly.
            } else if (line->timer_driven_) {
                // Fire at once: an absolute time in the past expires immediately.
                itimerspec spec {};
                spec.it_value.tv_nsec = 1;
                timerfd_settime(line->fd_, TFD_TIMER_ABSTIME, &spec, nullptr);
                line->armed_for_ns_ = 0;
                line->armed_repeat_ns_ = 0;
            } else {
                const uint64_t one = 1;
                (void)::write(line->fd_, &one, sizeof one);
            }
        }
        line->level_ = level;
    }
}

std::optional<SimulatedAdxl345::EdgeTime> SimulatedAdxl345::predict_next_edge_locked(int pin, int64_t) const
{
    const SimulatedInterruptLine& line = pin == 2 ? *int2_ : *int1_;
    if (line.level_ || !measuring_locked() || (regs_[kDataFormat] & kIntInvert))
        return std::nullopt; // only a transfer can make the next edge possible
    const uint8_t mapped = pin == 2 ? regs_[kIntMap] : static_cast<uint8_t>(~regs_[kIntMap]);
    const uint8_t watched = regs_[kIntEnable] & mapped;
    const int mode = fifo_mode_locked();
    uint64_t ticks = UINT64_MAX;
    uint64_t repeat_ticks = 0;
    if (watched & kDataReady) {
        ticks = 1;
        repeat_ticks = 1;
    }
    if ((watched & kWatermark) && mode != kFifoBypass) {
        const int wm = regs_[kFifoCtl] & kFifoSamplesMask;
        const auto to_watermark = static_cast<uint64_t>(std::max(1, wm - fifo_count_));
        if (to_watermark < ticks) {
            ticks = to_watermark;
            repeat_ticks = static_cast<uint64_t>(std::max(1, wm));
        }
    }
    if (watched & kOverrun) {
        const int to_overrun = mode == kFifoBypass ? (data_unread_ ? 1 : 2) : kFifoDepth + 1 - fifo_count_;
        const auto overrun_ticks = static_cast<uint64_t>(std::max(1, to_overrun));
        if (overrun_ticks < ticks) {
            ticks = overrun_ticks;
            repeat_ticks = 0;
        }
    }
    if (ticks == UINT64_MAX)
        return std::nullopt;
    const int64_t period = period_ns_locked();
    return EdgeTime { tick_origin_ns_ + static_cast<int64_t>(ticks_done_ + ticks) * period,
        static_cast<int64_t>(repeat_ticks) * period };
}

void SimulatedAdxl345::rearm_lines_locked(int64_t now_ns, bool popping)
{
    for (SimulatedInterruptLine* line : { int1_.get(), int2_.get() }) {
        if (!line || !line->timer_driven_ || line->fd_ < 0)
            continue;
        if (line->pending_edge_ns_)
            continue; // already armed to fire at once
        // A line that is high rises again only after a drain: leave a running timer alone (an expiry
        // before then finds no edge) rather than pay to stop it and start it again.
        if (line->level_ && line->armed_for_ns_ > 0 && measuring_locked())
            continue;
        // In the middle of a drain the FIFO still holds entries the reader is taking: the edge they
        // would bring is not coming. The drain's last entry, or the next register access, re-arms.
        if (popping && fifo_count_ > 0 && line->armed_for_ns_ > now_ns)
            continue;
        const auto next = predict_next_edge_locked(line->pin_, now_ns);
        const int64_t want = next ? std::max<int64_t>(next->at_ns, 1) : -1;
        const int64_t repeat = next ? next->repeat_ns : 0;
        if (want == line->armed_for_ns_ && repeat == line->armed_repeat_ns_)
            continue;
        // Edges recur every `repeat` while the reader drains the FIFO at each one: a periodic timer
        // then needs no re-arming at all.
        itimerspec spec {};
        if (want > 0) {
            spec.it_value.tv_sec = want / kNsPerSecond;
            spec.it_value.tv_nsec = want % kNsPerSecond;
            spec.it_interval.tv_sec = repeat / kNsPerSecond;
            spec.it_interval.tv_nsec = repeat % kNsPerSecond;
        }
        timerfd_settime(line->fd_, TFD_TIMER_ABSTIME, &spec, nullptr);
        line->armed_for_ns_ = want;
        line->armed_repeat_ns_ = want > 0 ? repeat : 0;
    }
}

void SimulatedAdxl345::inject_nack(int n)
{
    std::lock_guard lock(mutex_);
    nacks_ = std::max(0, n);
}

void SimulatedAdxl345::inject_timeouts(int n)
{
    std::lock_guard lock(mutex_);
    timeouts_ = std::max(0, n);
}

void SimulatedAdxl345::reset_device()
{
    std::lock_guard lock(mutex_);
    const int64_t now = clock_.now_ns();
    update_locked(now);
    reset_registers_locked();
    refresh_pins_locked(now);
    rearm_lines_locked(now);
}

void SimulatedAdxl345::set_devid(uint8_t value)
{
    std::lock_guard lock(mutex_);
    devid_ = value;
}

void SimulatedAdxl345::set_stuck(bool stuck)
{
    std::lock_guard lock(mutex_);
    update_locked(clock_.now_ns());
    stuck_ = stuck;
}

void SimulatedAdxl345::set_present(bool present)
{
    std::lock_guard lock(mutex_);
    present_ = present;
}

void SimulatedAdxl345::set_drift(const Eigen::Vector3d& offset_g, double ramp_s)
{
    std::lock_guard lock(mutex_);
    // Samples already due keep the offset they had.
    const int64_t now = clock_.now_ns();
    update_locked(now);
    const Eigen::Vector3d current = drift_g_locked(now);
    drift_from_g_ = current;
    drift_.offset_g = offset_g - current;
    drift_.start_s = static_cast<double>(now) * 1e-9;
    drift_.ramp_s = std::max(0.0, ramp_s);
    rearm_lines_locked(now);
}

Eigen::Vector3d SimulatedAdxl345::drift_g() const
{
    std::lock_guard lock(mutex_);
    return drift_g_locked(clock_.now_ns());
}

Eigen::Vector3d SimulatedAdxl345::drift_g_locked(int64_t t_ns) const
{
    return drift_from_g_ + drift_.progress(static_cast<double>(t_ns) * 1e-9) * drift_.offset_g;
}

uint8_t SimulatedAdxl345::peek(uint8_t reg) const
{
    std::lock_guard lock(mutex_);
    return read_register_locked(reg);
}

void SimulatedAdxl345::set_motion(std::shared_ptr<const Motion> motion)
{
    std::lock_guard lock(mutex_);
    const int64_t now = clock_.now_ns();
    update_locked(now);
    motion_ = motion ? std::move(motion) : std::make_shared<StillMotion>();
    motion_epoch_ns_ = now;
}

void SimulatedAdxl345::move_to(const Eigen::Vector3d& gravity_dir, double transition_s)
{
    std::lock_guard lock(mutex_);
    const int64_t now = clock_.now_ns();
    update_locked(now);
    const Eigen::Vector3d from = motion_force_locked(now);
    PoseSequence::Options options;
    options.hold_s = 0.0;
    options.move_s = std::max(0.0, transition_s);
    options.loop = false;
    motion_ = std::make_shared<PoseSequence>(std::vector<Eigen::Vector3d> { from, gravity_dir }, options);
    motion_epoch_ns_ = now;
}

Eigen::Vector3d SimulatedAdxl345::current_specific_force()
{
    std::lock_guard lock(mutex_);
    return motion_force_locked(clock_.now_ns());
}

} // namespace acceld::sim
