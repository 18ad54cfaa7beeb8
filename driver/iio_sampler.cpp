// SPDX-License-Identifier: MIT
// The IIO sampler's state machine, its two reading modes and the sampling frequency it asks for.
#include "driver/iio_sampler.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

#include <unistd.h>

namespace acceld::driver {
namespace {

constexpr const char* kAxisNames[3] = { "x", "y", "z" };
constexpr int kMaxDrainRounds = 4;
constexpr double kLostAfterPeriods = 1.5; // a timestamp step longer than this says scans were lost
constexpr double kRateWindowS = 2.0; // the achieved rate is measured over windows this long

std::string hz_text(double hz)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g Hz", hz);
    return buf;
}

// A rate as sysfs takes it: "200", "12.5", "0.09765625".
std::string frequency_value(double hz)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", hz);
    return buf;
}

bool near(double a, double b, double relative)
{
    return std::abs(a - b) <= relative * std::max(std::abs(a), std::abs(b));
}

// A raw attribute's value, read again from offset 0 (sysfs runs the driver's show() on each such read)
// into a buffer on the stack.
Result<int64_t> read_raw(const RegularFile& file, const std::string& what)
{
    char text[32];
    ssize_t n;
    do {
        n = ::pread(file.fd(), text, sizeof text - 1, 0);
    } while (n < 0 && errno == EINTR);
    if (n < 0)
        return Error::from_errno(errno, "reading " + what);
    const char* begin = text;
    const char* end = text + n;
    while (begin < end && *begin == ' ')
        ++begin;
    while (end > begin && (end[-1] == '\n' || end[-1] == ' '))
        --end;
    int64_t v = 0;
    const auto [stop, ec] = std::from_chars(begin, end, v);
    if (n == 0 || ec != std::errc() || stop != end)
        return Error(EIO,
            what + ": " + quoted_excerpt(std::string_view(text, static_cast<size_t>(n))) + " is no count");
    return v;
}

} // namespace

Status IioSampler::validate(const IioSamplerConfig& config)
{
    if (config.output_hz < kMinOutputHz || config.output_hz > kMaxOutputHz)
        return Error(EINVAL,
            "output rate " + std::to_string(config.output_hz) + " Hz is outside "
                + std::to_string(kMinOutputHz) + ".." + std::to_string(kMaxOutputHz) + " Hz");
    if (config.device.empty())
        return Error(EINVAL, "no IIO device named (sensor.iio_device)");
    if (config.max_consecutive_failures < 1)
        return Error(EINVAL, "max_consecutive_failures must be at least 1");
    return {};
}

IioSampler::IioSampler(IioSamplerConfig config, const Clock& clock, RingBuffer<Sample>& ring)
    : config_(std::move(config))
    , clock_(clock)
    , averager_(ring)
{
    if (auto ok = validate(config_); !ok)
        config_error_ = ok.error();
    else if (waits_.error())
        config_error_ = *waits_.error();
    plan_ = plan_iio_rate(config_.output_hz, 0, IioMode::kSysfs);
    if (config_error_) {
        state_ = SamplerState::kFault;
        last_error_ = config_error_->message();
        error_changed_ = true;
    }
    next_attempt_ns_ = clock_.now_ns();
    rate_window_start_ns_ = next_attempt_ns_;
    publish();
}

IioSampler::~IioSampler()
{
    close_buffer();
}

int64_t IioSampler::next_deadline_ns(int64_t now) const
{
    if (config_error_)
        return now + 60 * kNsPerSecond;
    if (state_ != SamplerState::kStreaming)
        return next_attempt_ns_;
    int64_t deadline = last_verify_ns_ + config_.verify_interval_ns;
    if (config_.stuck_after_ns > 0)
        deadline = std::min(deadline, last_data_ns_ + stuck_window_ns());
    return deadline;
}

int64_t IioSampler::stuck_window_ns() const
{
    // Coarse counts and low rates leave less noise between samples, as for the ADXL345 sampler.
    const double coarseness = std::max(1.0, 256.0 / std::max(lsb_per_g_, 1e-9));
    const double slowness = std::max(1.0, 100.0 / std::max(plan_.native_hz, 1e-9));
    return static_cast<int64_t>(
        static_cast<double>(config_.stuck_after_ns) * std::min(coarseness * coarseness, 100.0) * slowness);
}

int IioSampler::timeout_ms() const
{
    const int64_t now = clock_.now_ns();
    return ms_until(next_deadline_ns(now), now);
}

void IioSampler::watch(int fd)
{
    if (auto watched = waits_.watch(fd); !watched) {
        last_error_ = watched.error().message();
        error_changed_ = true;
    }
}

void IioSampler::step(int timeout_ms)
{
    int64_t now = clock_.now_ns();
    const int bounded = std::min(timeout_ms, ms_until(next_deadline_ns(now), now));
    const bool ready = waits_.wait(bounded);
    now = clock_.now_ns();
    if (config_error_) {
        publish();
        return;
    }
    if (state_ != SamplerState::kStreaming) {
        if (now >= next_attempt_ns_)
            try_init(now);
        publish();
        return;
    }
    if (ready)
        mode_ == IioMode::kBuffer ? service_buffer(now) : service_poll(now);
    if (state_ == SamplerState::kStreaming)
        periodic(clock_.now_ns());
    const double window_s = static_cast<double>(now - rate_window_start_ns_) / 1e9;
    if (window_s >= kRateWindowS) {
        const uint64_t samples = averager_.counters().output_samples;
        achieved_hz_ = static_cast<double>(samples - rate_window_start_samples_) / window_s;
        rate_window_start_ns_ = now;
        rate_window_start_samples_ = samples;
    }
    publish();
}

void IioSampler::enter_absent(const Error& error, int64_t now, bool already_absent)
{
    last_error_ = error.message();
    error_changed_ = true;
    if (!already_absent) {
        ++counters_.reinits;
        ++counters_.reinits_by_cause[static_cast<size_t>(ReinitCause::kAbsent)];
    }
    state_ = SamplerState::kAbsent;
    next_attempt_ns_ = now + config_.reprobe_interval_ns;
}

void IioSampler::enter_fault(ReinitCause cause, const Error& error, int64_t now)
{
    last_error_ = error.message();
    error_changed_ = true;
    ++counters_.reinits;
    ++counters_.reinits_by_cause[static_cast<size_t>(cause)];
    state_ = SamplerState::kFault;
    next_attempt_ns_ = now; // the first re-init is immediate; failures back off in try_init
    unwatch();
    averager_.drop_block();
}

bool IioSampler::read_failed(const Error& error, int64_t now)
{
    ++counters_.read_errors;
    last_error_ = error.message();
    error_changed_ = true;
    if (++consecutive_failures_ >= config_.max_consecutive_failures) {
        enter_fault(ReinitCause::kI2cErrors, error, now);
        return true;
    }
    return false;
}

Status IioSampler::find_and_describe()
{
    auto found = find_iio_device(config_.device, config_.sysfs_root);
    if (!found)
        return found.error();
    device_ = *found;
    found_ = true;
    return {};
}

Status IioSampler::read_scale_and_offset()
{
    const std::string& dir = device_.dir;
    auto shared_scale = read_attribute(dir, "in_accel_scale");
    for (size_t a = 0; a < 3; ++a) {
        const std::string axis = kAxisNames[a];
        auto own = read_attribute(dir, "in_accel_" + axis + "_scale");
        const Result<std::string>& text = own ? own : shared_scale;
        if (!text)
            return Error(ENODEV,
                device_.name + " (" + device_.id + ") gives no in_accel_scale: its counts per g are unknown");
        auto scale = parse_number(*text);
        if (!scale)
            return scale.error().with_context(dir + "/in_accel_scale");
        if (!(*scale > 0))
            return Error(EINVAL, dir + "/in_accel_scale: " + *text + " is not a positive scale");
        axes_[a].scale = *scale;
        if (a == 0)
            scale_text_ = *text;
        auto offset = read_attribute(dir, "in_accel_" + axis + "_offset");
        if (!offset)
            offset = read_attribute(dir, "in_accel_offset");
        axes_[a].offset = 0;
        if (offset) {
            auto v = parse_number(*offset);
            if (!v)
                return v.error().with_context(dir + "/in_accel_offset");
            axes_[a].offset = *v;
        }
    }
    lsb_per_g_ = kStandardGravity / axes_[0].scale;
    realbits_ = 0;
    if (auto type = read_attribute(dir, "scan_elements/in_accel_x_type"))
        if (auto parsed = parse_channel_type(*type))
            realbits_ = parsed->realbits;
    available_scales_.clear();
    if (auto list = read_attribute(dir, "in_accel_scale_available"))
        if (auto parsed = parse_number_list(*list))
            available_scales_ = *parsed;
    mount_matrix_.clear();
    if (auto m = read_attribute(dir, "in_accel_mount_matrix"))
        mount_matrix_ = *m;
    return {};
}

void IioSampler::set_sampling_frequency()
{
    const std::string& dir = device_.dir;
    frequency_note_.clear();
    requested_frequency_ = 0;
    sampling_frequency_ = 0;
    frequency_attribute_ = first_attribute(dir, { "sampling_frequency", "in_accel_sampling_frequency" });
    const std::string list_attribute
        = first_attribute(dir, { "sampling_frequency_available", "in_accel_sampling_frequency_available" });
    available_frequencies_.clear();
    if (!list_attribute.empty())
        if (auto list = read_attribute(dir, list_attribute)) {
            auto parsed = parse_number_list(*list);
            if (parsed)
                available_frequencies_ = *parsed;
            else
                frequency_note_ = list_attribute + ": " + parsed.error().message() + "; ";
        }
    if (frequency_attribute_.empty()) {
        frequency_note_
            += "the driver offers no sampling_frequency: the device runs at a rate of its own, which "
               "acceld does not know, so it reads at rate_hz without averaging";
        return;
    }
    double current = 0;
    if (auto text = read_attribute(dir, frequency_attribute_))
        if (auto v = parse_number(*text))
            current = *v;
    const double desired = available_frequencies_.empty()
        ? static_cast<double>(config_.output_hz)
        : choose_sampling_frequency(config_.output_hz, available_frequencies_);
    requested_frequency_ = desired;
    if (!near(current, desired, 1e-6)) {
        if (auto w = write_attribute(dir, frequency_attribute_, frequency_value(desired)); !w)
            frequency_note_ += "not set to " + hz_text(desired) + ", left at " + hz_text(current) + ": "
                + w.error().message() + attribute_write_hint(w.error().code());
    }
    sampling_frequency_ = current;
    if (auto text = read_attribute(dir, frequency_attribute_))
        if (auto v = parse_number(*text))
            sampling_frequency_ = *v;
    if (frequency_note_.empty() && !near(sampling_frequency_, desired, 5e-3))
        frequency_note_
            = "asked for " + hz_text(desired) + ", the driver took " + hz_text(sampling_frequency_);
    if (available_frequencies_.empty() && frequency_note_.empty())
        frequency_note_ = "the driver lists no sampling frequencies: asked for rate_hz";
}

Status IioSampler::open_buffer()
{
    const IioBufferRequest request { config_.sysfs_root, config_.dev_root, config_.output_hz,
        sampling_frequency_, config_.buffer_seconds };
    auto buffer = IioBuffer::open(device_, request);
    if (!buffer)
        return buffer.error();
    buffer_ = std::move(*buffer);
    plan_ = buffer_->plan();
    watch(buffer_->fd());
    return {};
}

void IioSampler::close_buffer()
{
    unwatch();
    buffer_.reset();
}

Status IioSampler::open_sysfs()
{
    for (size_t a = 0; a < 3; ++a) {
        axes_[a].path = device_.dir + "/in_accel_" + kAxisNames[a] + "_raw";
        auto file = RegularFile::open(axes_[a].path, 4096);
        if (!file)
            return file.error();
        axes_[a].raw = std::move(*file);
        if (auto v = read_raw(*axes_[a].raw, axes_[a].path); !v)
            return v.error();
    }
    plan_ = plan_iio_rate(config_.output_hz, sampling_frequency_, IioMode::kSysfs);
    auto pacer = TimerPacer::create(plan_.native_hz);
    if (!pacer)
        return pacer.error();
    pacer_ = std::move(*pacer);
    pacer_missed_seen_ = 0;
    watch(pacer_->fd());
    return {};
}

void IioSampler::try_init(int64_t now)
{
    const bool was_absent = state_ == SamplerState::kAbsent;
    close_buffer(); // unwatches
    pacer_.reset();
    for (Axis& a : axes_)
        a.raw.reset();
    mode_ = IioMode::kNone;

    state_ = SamplerState::kProbing;
    if (auto found = find_and_describe(); !found) {
        ++counters_.probe_failures;
        if (found.error().code() == ENOENT) {
            enter_absent(found.error(), now, was_absent);
        } else {
            last_error_ = found.error().message();
            error_changed_ = true;
            state_ = SamplerState::kFault;
            next_attempt_ns_ = now + config_.reprobe_interval_ns;
        }
        return;
    }

    state_ = SamplerState::kConfiguring;
    auto configure_failed = [&](const Error& e) {
        ++counters_.configure_failures;
        last_error_ = e.message();
        error_changed_ = true;
        state_ = SamplerState::kFault;
        next_attempt_ns_ = now + config_.fault_retry_ns;
        close_buffer(); // unwatches
        pacer_.reset();
    };
    if (auto s = read_scale_and_offset(); !s)
        return configure_failed(s.error());
    set_sampling_frequency();
    mode_note_.clear();
    if (!config_.prefer_buffer) {
        mode_note_ = "sysfs polling chosen by configuration";
    } else if (buffer_failed_) {
        mode_note_ = "the buffer delivered no scans: polling sysfs instead";
    } else if (auto b = open_buffer(); b) {
        mode_ = IioMode::kBuffer;
    } else {
        mode_note_ = "no buffered reading: " + b.error().message();
    }
    if (mode_ != IioMode::kBuffer) {
        if (auto s = open_sysfs(); !s)
            return configure_failed(s.error());
        mode_ = IioMode::kSysfs;
    }

    const int64_t full_scale = realbits_ > 1 && realbits_ < 63 ? int64_t { 1 } << (realbits_ - 1) : 0;
    averager_.set_rates(static_cast<uint64_t>(std::llround(plan_.native_hz * 1024)),
        static_cast<uint64_t>(config_.output_hz) * 1024);
    averager_.set_full_scale(full_scale);
    period_ns_ = 1e9 / plan_.native_hz;
    averager_.reset_block();
    if (have_device_time_)
        averager_.mark_gap(); // whatever the device measured while acceld was away is lost
    state_ = SamplerState::kStreaming;
    now = clock_.now_ns();
    last_verify_ns_ = now;
    last_data_ns_ = now;
    consecutive_failures_ = 0;
}

void IioSampler::add_device_sample(const std::array<double, 3>& counts, int64_t t_ns)
{
    averager_.add(counts, t_ns);
    last_device_ns_ = static_cast<double>(t_ns);
    have_device_time_ = true;
}

void IioSampler::service_poll(int64_t now)
{
    auto tick = pacer_->consume();
    if (!tick) {
        read_failed(tick.error(), now);
        return;
    }
    if (!*tick)
        return;
    // Expirations that passed unserviced are polls made late, once: counted, while the output sample
    // waits for its polls (its time says when it was complete, achieved_hz what that cost).
    if (const uint64_t missed = pacer_->missed(); missed > pacer_missed_seen_) {
        counters_.missed_polls += missed - pacer_missed_seen_;
        pacer_missed_seen_ = missed;
    }
    std::array<double, 3> counts {};
    const int64_t before = clock_.now_ns();
    for (size_t a = 0; a < 3; ++a) {
        auto v = read_raw(*axes_[a].raw, axes_[a].path);
        if (!v) {
            read_failed(v.error(), now);
            return;
        }
        counts[a] = (static_cast<double>(*v) + axes_[a].offset) * (axes_[a].scale / axes_[0].scale);
    }
    // The three reads are three transfers: the sample is dated at their middle.
    const int64_t t = before + (clock_.now_ns() - before) / 2;
    add_device_sample(counts, std::max<int64_t>(t, static_cast<int64_t>(last_device_ns_) + 1));
    last_data_ns_ = now;
    consecutive_failures_ = 0;
}

void IioSampler::service_buffer(int64_t now)
{
    for (int round = 0; round < kMaxDrainRounds; ++round) {
        auto read = buffer_->read(clock_, [&](const std::array<int64_t, 3>& raw, int64_t t) {
            std::array<double, 3> counts {};
            for (size_t a = 0; a < 3; ++a)
                counts[a]
                    = (static_cast<double>(raw[a]) + axes_[a].offset) * (axes_[a].scale / axes_[0].scale);
            if (have_device_time_) {
                // A step in the kernel's times longer than a period and a half: scans that never came.
                const double step = static_cast<double>(t) - last_device_ns_;
                if (step > kLostAfterPeriods * period_ns_) {
                    const auto lost = static_cast<uint64_t>(std::llround(step / period_ns_) - 1);
                    if (lost > 0)
                        averager_.skip(lost);
                }
                t = std::max<int64_t>(t, static_cast<int64_t>(last_device_ns_) + 1);
            }
            add_device_sample(counts, t);
        });
        if (!read) {
            read_failed(read.error(), now);
            return;
        }
        if (read->scans > 0)
            last_data_ns_ = now;
        if (read->drained)
            break;
    }
    consecutive_failures_ = 0;
}

void IioSampler::periodic(int64_t now)
{
    if (config_.stuck_after_ns > 0) {
        const int64_t window = stuck_window_ns();
        const bool identical_too_long = have_device_time_
            && last_device_ns_ - averager_.identical_since_ns() >= static_cast<double>(window);
        const bool silent_too_long = now - last_data_ns_ >= window;
        if (identical_too_long || silent_too_long) {
            if (identical_too_long)
                averager_.mark_stuck();
            if (silent_too_long && mode_ == IioMode::kBuffer)
                buffer_failed_ = true; // a trigger that never fires: poll sysfs from the next init on
            enter_fault(ReinitCause::kStuckData,
                Error(EIO,
                    device_.name + " (" + device_.id + ") "
                        + (identical_too_long ? "repeats the same sample" : "delivers no samples")),
                now);
            averager_.restart_identical_run(last_device_ns_);
            return;
        }
    }
    if (now - last_verify_ns_ < config_.verify_interval_ns)
        return;
    last_verify_ns_ = now;
    ++counters_.verifies;
    // What the counts mean: a scale or rate changed under acceld (by another program, or a re-probed
    // driver) changes the identity and the averaging, so the device is taken again from the start.
    const std::string scale_name
        = has_attribute(device_.dir, "in_accel_x_scale") ? "in_accel_x_scale" : "in_accel_scale";
    auto scale = read_attribute(device_.dir, scale_name);
    if (!scale) {
        // Gone from sysfs (the driver unbound, the device removed): looked for again at once.
        if (scale.error().code() == ENOENT || scale.error().code() == ENODEV)
            enter_fault(ReinitCause::kI2cErrors, scale.error(), now);
        else
            read_failed(scale.error(), now);
        return;
    }
    if (*scale != scale_text_) {
        enter_fault(ReinitCause::kRegisterMismatch,
            Error(EIO, device_.dir + "/" + scale_name + " changed from " + scale_text_ + " to " + *scale),
            now);
        return;
    }
    if (!frequency_attribute_.empty())
        if (auto text = read_attribute(device_.dir, frequency_attribute_))
            if (auto hz = parse_number(*text); hz && !near(*hz, sampling_frequency_, 5e-3)) {
                enter_fault(ReinitCause::kRegisterMismatch,
                    Error(EIO,
                        device_.dir + "/" + frequency_attribute_ + " changed from "
                            + hz_text(sampling_frequency_) + " to " + hz_text(*hz)),
                    now);
                return;
            }
}

void IioSampler::publish()
{
    const AveragerCounters& a = averager_.counters();
    counters_.samples = a.output_samples;
    counters_.device_samples = a.device_samples;
    counters_.lost_device_samples = a.lost_device_samples;
    counters_.gaps = a.gaps;
    counters_.dropped_partial_blocks = a.dropped_partial_blocks;
    counters_.saturated_samples = a.saturated_samples;
    std::lock_guard lock(status_mutex_);
    IioStatus& p = published_;
    p.state = state_;
    p.state_name = to_string(state_);
    if (error_changed_) {
        p.last_error = last_error_;
        error_changed_ = false;
    }
    p.found = found_;
    p.device = device_;
    p.mode = mode_;
    p.mode_note = mode_note_;
    p.plan = plan_;
    p.sampling_frequency_hz = sampling_frequency_;
    p.requested_frequency_hz = requested_frequency_;
    p.available_frequencies_hz = available_frequencies_;
    p.frequency_note = frequency_note_;
    p.scale_text = scale_text_;
    p.scale = axes_[0].scale;
    for (size_t i = 0; i < 3; ++i)
        p.offset[i] = axes_[i].offset;
    p.lsb_per_g = lsb_per_g_;
    p.realbits = realbits_;
    p.full_scale_counts = realbits_ > 1 && realbits_ < 63 ? int64_t { 1 } << (realbits_ - 1) : 0;
    p.range_g = p.full_scale_counts > 0
        ? static_cast<double>(p.full_scale_counts) * axes_[0].scale / kStandardGravity
        : 0;
    p.available_scales = available_scales_;
    p.mount_matrix = mount_matrix_;
    p.timestamps = mode_ == IioMode::kNone ? "" : buffer_ ? buffer_->timestamps() : "read time";
    p.trigger = buffer_ ? buffer_->trigger() : "";
    p.buffer_length = buffer_ ? buffer_->length() : 0;
    p.achieved_hz = achieved_hz_;
    p.last_sample_ns = averager_.last_output_ns();
    p.data_stuck = averager_.stuck();
    p.next_seq = averager_.next_seq();
    p.counters = counters_;
}

IioStatus IioSampler::status() const
{
    std::lock_guard lock(status_mutex_);
    return published_;
}

} // namespace acceld::driver
