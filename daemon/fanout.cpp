// SPDX-License-Identifier: MIT
// See fanout.h. Samples are read from the ring once, by position, and formatted once per sample; each
// watcher gets a copy appended to its bounded output buffer or, when that is full, loses the whole
// message. Writes never block; a slow client never delays the sampler (which only writes the ring) or
// the other clients.
#include "daemon/fanout.h"

#include <algorithm>

#include "common/clock.h"
#include "protocol/replies.h"

namespace acceld::daemon {

using protocol::error_line;
using protocol::ErrorCode;
using protocol::to_line;

namespace {

// How long a fan-out to the watchers runs before the sensor is checked between two of them: a fifth of
// the FIFO's room beyond the watermark at 3200 Hz (16 samples, 5 ms).
constexpr int64_t kFanoutSliceNs = 1'000'000;

int64_t monotonic_ns()
{
    return MonotonicClock().now_ns();
}

} // namespace

Fanout::Fanout(const Config& config, SensorRuntime& sensor, const CalibrationStore& store,
    const LevelStore& level, const HealthWatch& health, ClientTable& clients, SampleObserver& observer)
    : config_(config)
    , sensor_(sensor)
    , store_(store)
    , level_(level)
    , health_(health)
    , clients_(clients)
    , observer_(observer)
{
}

void Fanout::start()
{
    lsb_per_g_ = sensor_.identity().lsb_per_g;
    cursor_ = sensor_.ring().next_position();
}

// ----- watches --------------------------------------------------------------------------------

// A client watches one stream, SAMPLE or RAW, or none (alarms alone), and with it the alarms if it
// asks (their states and changes are the alarms room's to send). RAW runs at the device's native rate,
// so only socket.max_native_watchers clients may have it at once.
std::string Fanout::start_watch(Client& c, const protocol::Request& r, bool& started)
{
    started = false;
    if (r.native && !(c.watching && c.native)) {
        const int limit = config_.socket.max_native_watchers;
        if (limit == 0)
            return error_line(
                ErrorCode::kUnavailable, "native watches are disabled here (socket.max_native_watchers = 0)");
        if (native_watchers_ >= limit)
            return error_line(ErrorCode::kBusy,
                "native watch refused: " + std::to_string(native_watchers_) + " of " + std::to_string(limit)
                    + " native watchers already streaming (socket.max_native_watchers); try again later");
    }
    stop_watch(c);
    c.watching = true;
    c.native = r.native;
    c.samples = r.samples && !r.native;
    c.alarms = r.alarms;
    c.raw = r.raw;
    c.rate_hz = r.rate_hz;
    c.next_due_ns = 0;
    std::vector<std::string> limits;
    for (const calib::TiltLimit& l : config_.alarm.limits)
        limits.push_back(calib::limit_name(l));
    nlohmann::json watch;
    if (c.samples) {
        ++watchers_;
        watch = protocol::watch_object(r.rate_hz, r.raw);
    } else if (!c.native) {
        watch = protocol::alarm_watch_object(limits);
    } else {
        if (native_watchers_++ == 0) {
            // The ring holds whatever a previous tap left: start after it.
            sensor_.set_device_tap(true);
            device_cursor_ = sensor_.device_ring().next_position();
        }
        watch = protocol::watch_object(protocol::NativeWatch {
            sensor_.native_hz(), lsb_per_g_, config_.sensor.range_g, config_.sensor.full_resolution });
    }
    if (c.alarms && (c.samples || c.native))
        protocol::add_watch_alarms(watch, limits);
    sensor_.start_replay();
    started = true;
    return to_line(watch);
}

void Fanout::stop_watch(Client& c)
{
    if (!c.watching)
        return;
    if (c.samples)
        --watchers_;
    else if (c.native && --native_watchers_ == 0)
        sensor_.set_device_tap(false);
    c.watching = false;
    c.native = false;
    c.samples = true;
    c.alarms = false;
}

// ----- samples --------------------------------------------------------------------------------

protocol::Reading Fanout::reading(const driver::Sample& s, bool calibrated, int64_t unix_offset_ns) const
{
    protocol::Reading r;
    r.seq = s.seq;
    r.mono_s = static_cast<double>(s.mono_ns) / 1e9;
    r.unix_s = static_cast<double>(s.mono_ns + unix_offset_ns) / 1e9;
    r.raw = s.counts;
    r.averaged = s.averaged;
    r.flags = s.flags;
    const calib::CoefficientsFile* cal = calibrated ? store_.active() : nullptr;
    const calib::CalibratedReading g = calib::read_counts(s.counts, cal ? &cal->coefficients : nullptr,
        lsb_per_g_, config_.sensor.mount, calibrated ? level_.rotation() : nullptr);
    r.g = g.g;
    r.calibrated = g.calibrated;
    if (g.calibrated)
        r.health = calib::verdict_name(health_.report().verdict);
    r.pitch_deg = g.tilt.pitch_deg;
    r.roll_deg = g.tilt.roll_deg;
    r.inclination_deg = g.tilt.inclination_deg;
    r.reference = g.referenced;
    r.frame_pitch_deg = g.frame_tilt.pitch_deg;
    r.frame_roll_deg = g.frame_tilt.roll_deg;
    r.frame_inclination_deg = g.frame_tilt.inclination_deg;
    return r;
}

bool Fanout::samples_waiting() const
{
    return cursor_ < sensor_.ring().next_position()
        || (native_watchers_ > 0 && device_cursor_ < sensor_.device_ring().next_position());
}

void Fanout::publish()
{
    const auto& ring = sensor_.ring();
    const uint64_t head = ring.next_position();
    const uint64_t oldest = ring.oldest_position();
    if (cursor_ < oldest) {
        samples_missed_ += oldest - cursor_;
        cursor_ = oldest;
    }
    const int64_t unix_offset = unix_offset_ns();
    bool any = false;
    for (; cursor_ < head; ++cursor_) {
        driver::Sample s;
        if (ring.read(cursor_, s) != RingBuffer<driver::Sample>::ReadResult::kOk) {
            ++samples_missed_;
            continue;
        }
        handle_sample(s, unix_offset);
        any = true;
    }
    if (native_watchers_ > 0)
        any = publish_device_samples(unix_offset) || any;
    if (!any)
        return;
    // A fan-out that runs long (many watchers, a high rate, a send that stalls on a busy machine) does
    // not hold the FIFO back: once a slice has passed, an interrupt that came meanwhile is taken between
    // two clients, and its samples go out on the loop's next round.
    int64_t slice_start = monotonic_ns();
    clients_.for_each([&](Client& c) {
        if (!c.dead && c.pending() > 0 && !c.epollout)
            clients_.flush(c);
        if (const int64_t now = monotonic_ns(); now - slice_start > kFanoutSliceNs) {
            slice_start = now;
            if (sensor_.due())
                sensor_.service();
        }
    });
}

// The device tap's samples, each formatted once, to the native watchers. A sample lost before it was
// read (the ring lapped the loop) or dropped for a slow client shows as a jump in seq.
bool Fanout::publish_device_samples(int64_t unix_offset)
{
    const auto& ring = sensor_.device_ring();
    const uint64_t head = ring.next_position();
    const uint64_t oldest = ring.oldest_position();
    if (device_cursor_ < oldest) {
        raw_missed_ += oldest - device_cursor_;
        device_cursor_ = oldest;
    }
    bool any = false;
    for (; device_cursor_ < head; ++device_cursor_) {
        driver::DeviceSample d;
        if (ring.read(device_cursor_, d) != RingBuffer<driver::DeviceSample>::ReadResult::kOk) {
            ++raw_missed_;
            continue;
        }
        protocol::RawReading r;
        r.seq = d.seq;
        r.mono_s = static_cast<double>(d.mono_ns) / 1e9;
        r.unix_s = static_cast<double>(d.mono_ns + unix_offset) / 1e9;
        r.raw = { d.counts[0], d.counts[1], d.counts[2] };
        r.rate_hz = sensor_.native_hz();
        r.lsb_per_g = lsb_per_g_;
        r.flags = d.flags;
        native_line_.clear();
        protocol::append_raw_open(native_line_, r);
        ++raw_published_;
        any = true;
        clients_.for_each([&](Client& c) {
            if (c.watching && c.native && !c.dead)
                queue_stream_line(c, native_line_);
        });
    }
    return any;
}

void Fanout::handle_sample(const driver::Sample& s, int64_t unix_offset)
{
    last_sample_ = s;
    ++samples_published_;
    observer_.on_sample(s);
    if (watchers_ == 0)
        return;
    sample_line_.clear();
    raw_line_.clear();
    const int64_t tolerance = static_cast<int64_t>(0.25e9 / std::max(1, config_.sensor.rate_hz));
    clients_.for_each([&](Client& c) {
        if (!c.watching || c.dead || !c.samples)
            return;
        if (c.rate_hz > 0) {
            if (s.mono_ns + tolerance < c.next_due_ns)
                return;
            const auto period = static_cast<int64_t>(1e9 / c.rate_hz);
            // Never faster than asked, even after a gap in the samples.
            c.next_due_ns = std::max(c.next_due_ns + period, s.mono_ns + period - tolerance);
        }
        std::string& line = c.raw ? raw_line_ : sample_line_;
        if (line.empty())
            protocol::append_sample_open(line, reading(s, !c.raw, unix_offset), config_.sensor.gravity);
        queue_stream_line(c, line);
    });
}

// Queues one streamed line (SAMPLE or RAW, still open) for a watcher, or drops it whole when the
// watcher's queue is full; the count of drops rides on the next line that goes out.
void Fanout::queue_stream_line(Client& c, const std::string& line)
{
    if (c.pending() + line.size() + 32 > config_.socket.client_queue_bytes) {
        ++c.dropped_pending;
        ++c.dropped_total;
        ++messages_dropped_;
        return;
    }
    c.out += line;
    protocol::close_sample(c.out, c.dropped_pending);
    c.dropped_pending = 0;
    ++c.sent_samples;
}

} // namespace acceld::daemon
