// SPDX-License-Identifier: MIT
// The fan-out of acceld's event loop: takes the new samples from the sensor's rings once, by position,
// hands each to the loop's sample observers (SampleObserver), formats it once and queues a copy for
// every watcher (SAMPLE at the rate each asked for, RAW device samples for the native watchers). A
// watcher whose queue is full loses the whole message, counted and reported in its next line; the
// sensor is serviced between two clients when a fan-out runs long.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "calib/reading.h"
#include "daemon/calibration_store.h"
#include "daemon/client_table.h"
#include "daemon/config.h"
#include "daemon/health_watch.h"
#include "daemon/level_store.h"
#include "daemon/sensor_runtime.h"
#include "driver/sample.h"
#include "protocol/protocol.h"

namespace acceld::daemon {

// Sees every output sample once, in order, before the watchers get it.
class SampleObserver {
public:
    virtual ~SampleObserver() = default;
    virtual void on_sample(const driver::Sample& s) = 0;
};

class Fanout {
public:
    // Every reference outlives the fan-out.
    Fanout(const Config& config, SensorRuntime& sensor, const CalibrationStore& store,
        const LevelStore& level, const HealthWatch& health, ClientTable& clients, SampleObserver& observer);

    // Starts after what the ring holds now.
    void start();

    // `watch` from `c`: the line to answer with (WATCH, or an ERROR when a native watch is refused, which
    // leaves `started` false and the client's watch as it was). A new watch replaces the one the client had.
    std::string start_watch(Client& c, const protocol::Request& r, bool& started);
    void stop_watch(Client& c);

    // The rings hold samples the watchers have not had.
    bool samples_waiting() const;
    // Sends them: each output sample to the observer, then to the watchers; the device samples to the
    // native watchers.
    void publish();

    // A sample as the wire gives it: `calibrated`, the calibration in force (if any) and the zero
    // reference (if any) applied, with the tilt relative to that reference and the device frame's;
    // else (a raw watch) the nominal scale in the device frame. Health. The one place the daemon's
    // per-sample angles are computed.
    protocol::Reading reading(const driver::Sample& s, bool calibrated, int64_t unix_offset_ns) const;
    const std::optional<driver::Sample>& last_sample() const { return last_sample_; }

    double lsb_per_g() const { return lsb_per_g_; }
    int watchers() const { return watchers_; }
    int native_watchers() const { return native_watchers_; }
    uint64_t published() const { return samples_published_; }
    uint64_t missed() const { return samples_missed_; }
    uint64_t raw_published() const { return raw_published_; }
    uint64_t raw_missed() const { return raw_missed_; }
    uint64_t dropped() const { return messages_dropped_; }

private:
    void handle_sample(const driver::Sample& s, int64_t unix_offset);
    bool publish_device_samples(int64_t unix_offset);
    void queue_stream_line(Client& c, const std::string& line);

    const Config& config_;
    SensorRuntime& sensor_;
    const CalibrationStore& store_;
    const LevelStore& level_;
    const HealthWatch& health_;
    ClientTable& clients_;
    SampleObserver& observer_;

    double lsb_per_g_ = 256;
    uint64_t cursor_ = 0;
    uint64_t device_cursor_ = 0; // next position to read in the sensor's device ring
    std::optional<driver::Sample> last_sample_;
    std::string sample_line_; // reused buffers: one formatting per sample
    std::string raw_line_;
    std::string native_line_;
    int watchers_ = 0; // SAMPLE watchers
    int native_watchers_ = 0; // RAW watchers; the sensor's device tap is on while there are any

    uint64_t messages_dropped_ = 0;
    uint64_t samples_missed_ = 0; // overwritten in the ring before the loop read them
    uint64_t samples_published_ = 0;
    uint64_t raw_missed_ = 0; // device samples overwritten in the device ring before the loop read them
    uint64_t raw_published_ = 0;
};

} // namespace acceld::daemon
