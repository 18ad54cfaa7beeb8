// SPDX-License-Identifier: MIT
// The sampler state machine, FIFO servicing, timestamp reconstruction and block averaging.
#include "driver/sampler.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include <unistd.h>

#include "driver/timer_pacer.h"

namespace acceld::driver {

namespace {

// Phase and period gains of the timestamp smoother: a batch moves the timeline a tenth of the way
// to what the interrupt time says, so jitter in interrupt latency is spread thin.
constexpr double kPhaseGain = 0.1;
constexpr double kPeriodGain = 0.01;
constexpr double kMaxPeriodDeviation = 0.05; // the ADXL345's ODR is within a few percent
constexpr double kMaxStepPeriods = 4; // a larger disagreement counts as this much
constexpr int kMaxDrainRounds = 4; // re-read FIFO_STATUS while the watermark is still reached
constexpr int64_t kRetryAfterNs = 10'000'000; // a failed service is tried again this much later
constexpr double kBlockDueMargin = 0.25; // periods after a block's last sample is due before it is read

std::string hex_byte(uint8_t value)
{
    char text[8];
    std::snprintf(text, sizeof text, "0x%02X", value);
    return text;
}

} // namespace

const char* to_string(SamplerState state)
{
    switch (state) {
    case SamplerState::kProbing:
        return "probing";
    case SamplerState::kAbsent:
        return "absent";
    case SamplerState::kConfiguring:
        return "configuring";
    case SamplerState::kFifoReset:
        return "fifo-reset";
    case SamplerState::kStreaming:
        return "streaming";
    case SamplerState::kFault:
        return "fault";
    }
    return "unknown";
}

const char* to_string(ReinitCause cause)
{
    switch (cause) {
    case ReinitCause::kDevidLost:
        return "devid_lost";
    case ReinitCause::kRegisterMismatch:
        return "register_mismatch";
    case ReinitCause::kI2cErrors:
        return "i2c_errors";
    case ReinitCause::kStuckData:
        return "stuck_data";
    case ReinitCause::kAbsent:
        return "absent";
    case ReinitCause::kCount:
        break;
    }
    return "unknown";
}

Status Sampler::validate(const SamplerConfig& config)
{
    auto plan = plan_rate(config.output_hz);
    if (!plan)
        return plan.error();
    Adxl345Config device;
    device.range_g = config.range_g;
    device.rate_code = plan->rate_code;
    device.watermark = plan->watermark;
    if (auto table = register_table(device); !table)
        return table.error();
    if (config.max_consecutive_i2c_failures < 1)
        return Error(EINVAL, "max_consecutive_i2c_failures must be at least 1");
    return {};
}

Sampler::Sampler(
    I2cBus& bus, SamplerConfig config, const Clock& clock, RingBuffer<Sample>& ring, InterruptSource* irq)
    : bus_(bus)
    , config_(std::move(config))
    , clock_(clock)
    , averager_(ring)
    , irq_(irq)
    , device_(bus_, config_.address, clock_, config_.retry, config_.sleep)
    , edge_anchored_(irq != nullptr)
{
    device_.set_fifo_read_gap_ns(config_.fifo_read_gap_ns);
    if (auto ok = validate(config_); !ok) {
        config_error_ = ok.error();
    } else {
        plan_ = plan_rate(config_.output_hz).value();
    }
    device_config_.range_g = config_.range_g;
    device_config_.full_resolution = config_.full_resolution;
    device_config_.rate_code = plan_.rate_code;
    device_config_.fifo_mode = FifoMode::kStream;
    device_config_.watermark = plan_.watermark;
    device_config_.pin = config_.pin;
    device_config_.interrupt = irq_ ? DataInterrupt::kWatermark : DataInterrupt::kNone;
    device_config_.overrun_interrupt = irq_ != nullptr;

    if (!config_error_ && !irq_) {
        auto pacer = TimerPacer::create(plan_.service_hz);
        if (pacer) {
            own_pacer_ = std::move(*pacer);
            irq_ = own_pacer_.get();
        } else {
            config_error_ = pacer.error();
        }
    }
    if (waits_.error() && !config_error_)
        config_error_ = *waits_.error();

    if (!config_error_) {
        nominal_period_ns_ = 1e9 / plan_.native_hz;
        period_ns_ = nominal_period_ns_;
        service_period_ns_ = static_cast<int64_t>(1e9 / plan_.service_hz);
        averager_.set_rates(
            adxl345::rate_hz_x1024(plan_.rate_code), static_cast<uint64_t>(plan_.output_hz) * 1024);
        averager_.set_full_scale(full_scale_counts(config_.range_g, config_.full_resolution));
        // Coarse formats and low rates (narrow bandwidth) leave less than one LSB of noise, so identical
        // samples need longer to mean "stuck": by the square of the coarseness, and by 100 Hz / ODR.
        const double coarseness = 256.0 / lsb_per_g(config_.range_g, config_.full_resolution);
        const double slowness = std::max(1.0, 100.0 / plan_.native_hz);
        stuck_window_ns_ = static_cast<int64_t>(
            static_cast<double>(config_.stuck_after_ns) * coarseness * coarseness * slowness);
    } else {
        state_ = SamplerState::kFault;
        note_error(*config_error_);
    }
    published_.plan = plan_;
    published_.range_g = config_.range_g;
    published_.full_resolution = config_.full_resolution;
    published_.lsb_per_g = lsb_per_g(config_.range_g, config_.full_resolution);
    published_.interrupt_name = irq_ ? irq_->name() : std::string("none");
    next_attempt_ns_ = clock_.now_ns();
    publish();
}

Sampler::~Sampler() = default;

void Sampler::wake()
{
    waits_.wake();
}

SamplerStatus Sampler::status() const
{
    std::lock_guard lock(status_mutex_);
    return published_;
}

void Sampler::note_error(const Error& error)
{
    last_error_ = error.message();
    error_changed_ = true;
}

void Sampler::publish()
{
    const I2cCounters& i2c = device_.device().counters();
    counters_.i2c_errors = i2c.errors;
    counters_.i2c_retries = i2c.retries;
    counters_.i2c_failures = i2c.failures;
    counters_.overruns = device_.overruns();
    const AveragerCounters& a = averager_.counters();
    counters_.device_samples = a.device_samples;
    counters_.output_samples = a.output_samples;
    counters_.lost_device_samples = a.lost_device_samples;
    counters_.gaps = a.gaps;
    counters_.dropped_partial_blocks = a.dropped_partial_blocks;
    counters_.saturated_samples = a.saturated_samples;
    std::lock_guard lock(status_mutex_);
    published_.state = state_;
    published_.state_name = to_string(state_);
    if (error_changed_) {
        published_.last_error = last_error_;
        error_changed_ = false;
    }
    published_.devid = devid_;
    published_.last_sample_ns = averager_.last_output_ns();
    published_.data_stuck = averager_.stuck();
    published_.next_seq = averager_.next_seq();
    published_.counters = counters_;
}

int64_t Sampler::next_deadline_ns(int64_t now) const
{
    switch (state_) {
    case SamplerState::kStreaming: {
        if (service_pending_)
            return retry_at_ns_;
        int64_t deadline = std::min(
            last_service_ns_ + 2 * service_period_ns_, last_verify_ns_ + config_.verify_interval_ns);
        if (config_.stuck_after_ns > 0)
            deadline = std::min(deadline, last_data_ns_ + stuck_window_ns_);
        if (const int64_t due = block_due_ns(); due > 0)
            deadline = std::min(deadline, due);
        return deadline;
    }
    default:
        return config_error_ ? now + 60 * kNsPerSecond : next_attempt_ns_;
    }
}

int64_t Sampler::block_due_ns() const
{
    // A service that stopped inside an averaging block (a late one read more than the watermark)
    // leaves the blocks out of step with the Watermark interrupts: each block would then wait for
    // the next interrupt. Reading the FIFO when the block's last device sample is due puts them back
    // in step, since the FIFO is then empty at a block boundary.
    if (!edge_anchored_ || !plan_.integer_ratio || averager_.block_count() == 0 || !have_device_time_)
        return 0;
    const double remaining = plan_.averaging - averager_.block_count();
    const auto due = static_cast<int64_t>(last_device_ns_ + (remaining + kBlockDueMargin) * period_ns_);
    return std::max(due, next_block_poll_ns_); // a poll that found too few entries waits a period
}

int Sampler::timeout_ms() const
{
    const int64_t now = clock_.now_ns();
    return ms_until(next_deadline_ns(now), now);
}

void Sampler::watch_irq_while_streaming()
{
    const int wanted = irq_ != nullptr && state_ == SamplerState::kStreaming ? irq_->fd() : -1;
    if (wanted == waits_.watched())
        return;
    if (auto watched = waits_.watch(wanted); !watched) {
        ++counters_.interrupt_errors;
        note_error(watched.error().with_context("watching " + irq_->name()));
    }
}

void Sampler::wait(int timeout_ms, bool& irq_ready)
{
    watch_irq_while_streaming();
    irq_ready = waits_.wait(timeout_ms);
}

void Sampler::step(int timeout_ms)
{
    int64_t now = clock_.now_ns();
    const int bounded = std::min(timeout_ms, ms_until(next_deadline_ns(now), now));
    bool irq_ready = false;
    const bool streaming = state_ == SamplerState::kStreaming;
    wait(bounded, irq_ready);
    now = clock_.now_ns();

    if (config_error_) {
        publish();
        return;
    }
    if (!streaming) {
        if (now >= next_attempt_ns_)
            try_init(now);
        watch_irq_while_streaming();
        publish();
        return;
    }

    std::optional<int64_t> edge;
    if (irq_ready) {
        auto consumed = irq_->consume();
        if (!consumed) {
            ++counters_.interrupt_errors;
            note_error(consumed.error());
        } else if (*consumed) {
            ++counters_.interrupts;
            edge = *consumed;
        }
    }
    if (edge || service_pending_) {
        service(edge, now);
    } else if (const int64_t due = block_due_ns(); due > 0 && now >= due) {
        ++counters_.block_polls;
        next_block_poll_ns_ = now + static_cast<int64_t>(period_ns_);
        // It knows the newest entry's time only to half a period, between edges that know it well:
        // it does not steer the timeline.
        service(std::nullopt, now, false);
    } else if (now - last_service_ns_ >= 2 * service_period_ns_) {
        // No edge for two service periods: poll, and check the registers, since a device that was
        // reset or lost its configuration stops interrupting.
        ++counters_.missed_interrupts;
        service(std::nullopt, now);
        if (state_ == SamplerState::kStreaming)
            last_verify_ns_ = now - config_.verify_interval_ns;
    }
    if (state_ == SamplerState::kStreaming)
        periodic(clock_.now_ns());
    watch_irq_while_streaming();
    publish();
}

void Sampler::run(std::stop_token stop)
{
    std::stop_callback on_stop(stop, [this] { wake(); });
    while (!stop.stop_requested())
        step(1000);
}

void Sampler::enter_absent(const Error& error, int64_t now, bool already_absent)
{
    note_error(error);
    if (!already_absent) {
        ++counters_.reinits;
        ++counters_.reinits_by_cause[static_cast<size_t>(ReinitCause::kAbsent)];
    }
    state_ = SamplerState::kAbsent;
    next_attempt_ns_ = now + config_.reprobe_interval_ns;
}

void Sampler::enter_fault(ReinitCause cause, const Error& error, int64_t now)
{
    note_error(error);
    ++counters_.reinits;
    ++counters_.reinits_by_cause[static_cast<size_t>(cause)];
    state_ = SamplerState::kFault;
    next_attempt_ns_ = now; // the first re-init is immediate; failures back off in try_init
    averager_.drop_block();
    resync_ = true;
}

void Sampler::try_init(int64_t now)
{
    const bool was_absent = state_ == SamplerState::kAbsent;
    state_ = SamplerState::kProbing;
    auto devid = device_.probe();
    if (!devid) {
        ++counters_.probe_failures;
        devid_ = device_.last_devid();
        if (devid_ || !is_absence_error(devid.error().code())) {
            // Something answers, but not as an ADXL345 (another part, a glitched one), or the bus
            // misbehaves (timeouts): a fault of unknown cause, tried again as for absence.
            note_error(devid.error());
            state_ = SamplerState::kFault;
            next_attempt_ns_ = now + config_.reprobe_interval_ns;
        } else {
            enter_absent(devid.error(), now, was_absent);
        }
        return;
    }
    devid_ = *devid;

    state_ = SamplerState::kConfiguring;
    if (auto ok = device_.configure(device_config_); !ok) {
        ++counters_.configure_failures;
        note_error(ok.error().with_context("configuring"));
        state_ = SamplerState::kFault;
        next_attempt_ns_ = now + config_.fault_retry_ns;
        return;
    }

    // A latched interrupt line would starve an edge-triggered GPIO: empty the FIFO, read INT_SOURCE
    // and swallow any stale events before waiting for the next edge.
    state_ = SamplerState::kFifoReset;
    Status reset_status;
    for (int round = 0; round < kMaxDrainRounds && reset_status.ok(); ++round) {
        auto entries = device_.fifo_entries();
        if (!entries) {
            reset_status = entries.error();
            break;
        }
        if (*entries == 0)
            break;
        if (auto read = device_.read_fifo(static_cast<size_t>(*entries), fifo_buffer_); !read)
            reset_status = read.error();
    }
    if (reset_status.ok())
        if (auto source = device_.read_int_source(); !source)
            reset_status = source.error();
    if (!reset_status.ok()) {
        ++counters_.configure_failures;
        note_error(reset_status.error().with_context("resetting the FIFO"));
        state_ = SamplerState::kFault;
        next_attempt_ns_ = now + config_.fault_retry_ns;
        return;
    }
    if (irq_)
        (void)irq_->consume();

    state_ = SamplerState::kStreaming;
    now = clock_.now_ns();
    last_service_ns_ = now;
    last_verify_ns_ = now;
    last_data_ns_ = now;
    consecutive_failures_ = 0;
    service_pending_ = false;
    resync_ = true;
    averager_.reset_block();
    if (have_device_time_)
        averager_.mark_gap(); // whatever the device measured while we were away is lost
}

bool Sampler::i2c_failed(const Error& error, int64_t now)
{
    note_error(error);
    retry_at_ns_ = now + kRetryAfterNs;
    service_pending_ = true;
    if (++consecutive_failures_ >= config_.max_consecutive_i2c_failures) {
        enter_fault(ReinitCause::kI2cErrors, error, now);
        return true;
    }
    return false;
}

void Sampler::service(std::optional<int64_t> edge_ns, int64_t now, bool steer)
{
    // INT_SOURCE first: its Overrun bit says whether the FIFO overflowed before this drain.
    auto source = device_.read_int_source();
    if (!source) {
        i2c_failed(source.error(), now);
        return;
    }
    bool overrun = (*source & adxl345::interrupt::OVERRUN) != 0;
    bool first_round = true;
    for (int round = 0; round < kMaxDrainRounds; ++round) {
        const int64_t before_ns = clock_.now_ns();
        auto entries = device_.fifo_entries();
        if (!entries) {
            i2c_failed(entries.error(), now);
            return;
        }
        // The count is a snapshot taken somewhere inside the transfer: take its middle.
        const int64_t status_ns = before_ns + (clock_.now_ns() - before_ns) / 2;
        last_service_ns_ = status_ns;
        const auto n = static_cast<size_t>(std::min<int>(*entries, adxl345::kFifoDepth));
        if (n == 0)
            break;
        auto read = device_.read_fifo(n, fifo_buffer_);
        if (!read) {
            i2c_failed(read.error(), now);
            return;
        }
        // Where the batch sits in time. After an edge: the watermark-th entry arrived at the edge.
        // Otherwise (polls, later rounds, overruns): the newest entry arrived within the last period.
        double first_ns;
        const bool at_edge = first_round && edge_anchored_ && edge_ns && !overrun && *edge_ns <= status_ns;
        if (at_edge)
            first_ns = static_cast<double>(*edge_ns) - (plan_.watermark - 1) * period_ns_;
        else
            first_ns = static_cast<double>(status_ns) - (static_cast<double>(n) - 0.5) * period_ns_;
        process_batch(n, static_cast<int64_t>(first_ns), overrun, n == adxl345::kFifoDepth, steer || at_edge);
        last_data_ns_ = now;
        overrun = false;
        first_round = false;
        if (*entries < plan_.watermark)
            break;
    }
    consecutive_failures_ = 0;
    service_pending_ = false;
}

void Sampler::process_batch(size_t n, int64_t first_ns_measured, bool overrun, bool fifo_full, bool steer)
{
    const double measured = static_cast<double>(first_ns_measured);
    double first;
    if (resync_ || !have_device_time_) {
        if (have_device_time_) {
            const double missing = std::round((measured - last_device_ns_) / nominal_period_ns_) - 1;
            if (missing > 0)
                skip_device_samples(static_cast<uint64_t>(missing));
        }
        first = std::max(measured, have_device_time_ ? last_device_ns_ + 1 : measured);
        resync_ = false;
    } else {
        const double predicted = last_device_ns_ + period_ns_;
        const double error = measured - predicted;
        // In stream mode samples are lost only when the FIFO overflows; a full FIFO may have just
        // done so (and reading it clears Overrun). Only then does a late timeline mean lost samples.
        const double missing = std::round(error / period_ns_);
        if (overrun || (fifo_full && missing >= 1)) {
            // Count the lost samples, skip the output sequence past them, restart the timeline there.
            skip_device_samples(static_cast<uint64_t>(std::max(1.0, missing)));
            first = std::max(measured, predicted);
        } else if (!steer) {
            first = predicted;
        } else {
            // Pull the timeline gently towards the measurement, limiting the weight of outliers
            // (a late status read on a loaded machine); keep it strictly increasing.
            const double bounded
                = std::clamp(error, -kMaxStepPeriods * period_ns_, kMaxStepPeriods * period_ns_);
            first = std::max(predicted + kPhaseGain * bounded, last_device_ns_ + 0.5 * period_ns_);
            period_ns_ += kPeriodGain * bounded / static_cast<double>(n);
            period_ns_ = std::clamp(period_ns_, nominal_period_ns_ * (1 - kMaxPeriodDeviation),
                nominal_period_ns_ * (1 + kMaxPeriodDeviation));
        }
    }
    for (size_t i = 0; i < n; ++i)
        add_device_sample(fifo_buffer_[i], static_cast<int64_t>(first + static_cast<double>(i) * period_ns_));
    last_device_ns_ = first + static_cast<double>(n - 1) * period_ns_;
    have_device_time_ = true;
}

void Sampler::skip_device_samples(uint64_t lost)
{
    averager_.skip(lost);
}

void Sampler::tap_device_samples(RingBuffer<DeviceSample>* ring)
{
    averager_.tap(ring);
}

void Sampler::add_device_sample(const RawSample& sample, int64_t t_ns)
{
    averager_.add({ static_cast<double>(sample.counts[0]), static_cast<double>(sample.counts[1]),
                      static_cast<double>(sample.counts[2]) },
        t_ns);
}

void Sampler::periodic(int64_t now)
{
    if (config_.stuck_after_ns > 0 && have_device_time_) {
        const bool identical_too_long
            = last_device_ns_ - averager_.identical_since_ns() >= static_cast<double>(stuck_window_ns_);
        const bool silent_too_long = now - last_data_ns_ >= stuck_window_ns_;
        if (identical_too_long || silent_too_long) {
            if (identical_too_long)
                averager_.mark_stuck();
            enter_fault(ReinitCause::kStuckData,
                Error(EIO,
                    identical_too_long ? "the ADXL345 at " + device_.where() + " repeats the same sample"
                                       : "the ADXL345 at " + device_.where() + " delivers no samples"),
                now);
            averager_.restart_identical_run(last_device_ns_);
            return;
        }
    }
    if (now - last_verify_ns_ < config_.verify_interval_ns)
        return;
    last_verify_ns_ = now;
    ++counters_.verifies;
    auto devid = device_.device().read_register(adxl345::address_of(adxl345::Register::DEVID));
    if (!devid) {
        i2c_failed(devid.error(), now);
        return;
    }
    devid_ = *devid;
    if (*devid != adxl345::kDevId) {
        enter_fault(ReinitCause::kDevidLost,
            Error(ENODEV,
                "DEVID at 0x00 of " + device_.where() + " now reads " + hex_byte(*devid) + ", expected 0xE5"),
            now);
        return;
    }
    if (auto ok = device_.verify(); !ok) {
        if (device_.register_mismatch())
            enter_fault(ReinitCause::kRegisterMismatch, ok.error(), now);
        else
            i2c_failed(ok.error(), now);
        return;
    }
    consecutive_failures_ = 0;
}

} // namespace acceld::driver
