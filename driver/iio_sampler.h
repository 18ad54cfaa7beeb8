// SPDX-License-Identifier: MIT
// The IIO sampler: keeps an accelerometer that a kernel driver owns streaming through its Industrial I/O
// device (find, configure, stream, fault, find again), in one of two modes: polling in_accel_{x,y,z}_raw
// on a timer, or reading scans from the device's buffer (/dev/iio:deviceN) with the kernel's
// timestamps where it has a buffer and a trigger. Its output samples are the ADXL345 sampler's: the
// same averaging (BlockAverager), in counts of the driver's scale, into the same ring. docs/IIO.md.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/clock.h"
#include "common/regular_file.h"
#include "common/ring_buffer.h"
#include "common/status.h"
#include "common/unique_fd.h"
#include "driver/block_averager.h"
#include "driver/iio_buffer.h"
#include "driver/iio_device.h"
#include "driver/iio_rate_plan.h"
#include "driver/rate_plan.h"
#include "driver/sample.h"
#include "driver/sampler.h"
#include "driver/timer_pacer.h"
#include "driver/wait_set.h"

namespace acceld::driver {

struct IioSamplerConfig {
    std::string device; // sensor.iio_device: an IIO name, "iio:deviceN" or a sysfs directory
    std::string sysfs_root = kIioSysfsRoot;
    std::string dev_root = kIioDevRoot; // where iio:deviceN's character device is
    int output_hz = 40;
    bool prefer_buffer = true; // false: sysfs polling even where a buffer and trigger exist
    int64_t reprobe_interval_ns = 500'000'000; // a device not found is looked for again this often
    int64_t fault_retry_ns = 100'000'000;
    int64_t verify_interval_ns = 1'000'000'000; // scale and sampling frequency read back this often
    int max_consecutive_failures = 3; // failed reads in a row before a re-init
    int64_t stuck_after_ns = 1'000'000'000; // identical samples (or none) this long force a re-init; 0: never
    double buffer_seconds = 1.0; // the kernel buffer's length, in time at the sampling frequency
};

struct IioCounters {
    uint64_t samples = 0; // output samples
    uint64_t device_samples = 0; // polls (sysfs) or scans (buffer) taken in
    uint64_t lost_device_samples = 0; // scans the timestamps say never arrived (buffer mode)
    uint64_t gaps = 0;
    uint64_t dropped_partial_blocks = 0;
    uint64_t saturated_samples = 0;
    uint64_t read_errors = 0; // failed reads of a raw attribute or the buffer
    uint64_t missed_polls = 0; // polls the timer could not make in time, made late once (sysfs mode)
    uint64_t verifies = 0;
    uint64_t probe_failures = 0; // the device was not found, or not usable
    uint64_t configure_failures = 0;
    uint64_t reinits = 0;
    std::array<uint64_t, kReinitCauses> reinits_by_cause {};
};

struct IioStatus {
    SamplerState state = SamplerState::kProbing;
    const char* state_name = "probing";
    std::string last_error;
    bool found = false; // `device` describes the device in use
    IioDeviceInfo device;
    IioMode mode = IioMode::kNone;
    std::string mode_note; // why not buffered, when sysfs polling
    RatePlan plan; // native_hz: device samples per second as read (polls or scans), averaging, watermark
    // The device's own rate: the value in force (0: the driver gives none), what acceld asked for (0:
    // nothing), the list the driver offers, and why it was not set when it was not.
    double sampling_frequency_hz = 0;
    double requested_frequency_hz = 0;
    std::vector<double> available_frequencies_hz;
    std::string frequency_note;
    std::string scale_text; // in_accel_scale as the driver prints it
    double scale = 0; // m/s^2 per count
    std::array<double, 3> offset {}; // in_accel_offset, counts
    double lsb_per_g = 0;
    int realbits = 0; // of a raw value, where scan_elements say (0: unknown)
    int64_t full_scale_counts = 0; // 2^(realbits - 1), or 0: unknown
    double range_g = 0; // full scale in g (0: unknown)
    std::vector<double> available_scales; // in_accel_scale_available: the driver's ranges
    std::string mount_matrix; // in_accel_mount_matrix, where the driver gives one
    std::string timestamps; // "kernel (monotonic)", "kernel (realtime, converted)", "read time"
    std::string trigger; // the trigger in use (buffer mode)
    int buffer_length = 0;
    double achieved_hz = 0; // output samples per second over the last seconds
    int64_t last_sample_ns = 0;
    bool data_stuck = false;
    uint64_t next_seq = 0;
    IioCounters counters;
};

class IioSampler {
public:
    // `ring` receives the output samples; `clock` is CLOCK_MONOTONIC (or a stand-in the device's
    // timestamps share, in tests). Both must outlive the sampler.
    IioSampler(IioSamplerConfig config, const Clock& clock, RingBuffer<Sample>& ring);
    ~IioSampler(); // disables the buffer it enabled
    IioSampler(const IioSampler&) = delete;
    IioSampler& operator=(const IioSampler&) = delete;

    // The configuration's own errors (a rate outside 1..3200 Hz, no device named).
    static Status validate(const IioSamplerConfig& config);

    // As driver::Sampler: an epoll descriptor readable when step(0) has an event to take (the poll
    // timer or the buffer), the time until the next timed duty, and one round without blocking.
    int poll_fd() const { return waits_.fd(); }
    int timeout_ms() const;
    void step(int timeout_ms);

    IioStatus status() const; // a consistent snapshot, safe from any thread
    const RatePlan& plan() const { return plan_; }
    // Every device sample (poll or scan), unaveraged, into `ring` (null: stops); thread-safe.
    void tap_device_samples(RingBuffer<DeviceSample>* ring) { averager_.tap(ring); }

private:
    struct Axis {
        std::optional<RegularFile> raw; // in_accel_<axis>_raw, kept open and re-read at offset 0
        std::string path; // its path, for errors (built once: nothing is allocated per poll)
        double scale = 0;
        double offset = 0;
    };

    int64_t next_deadline_ns(int64_t now) const;
    int64_t stuck_window_ns() const;
    void try_init(int64_t now);
    Status find_and_describe();
    Status read_scale_and_offset();
    void set_sampling_frequency();
    Status open_sysfs();
    Status open_buffer(); // Ok: buffer mode; an error: why not (sysfs polling then)
    void close_buffer();
    void watch(int fd);
    void unwatch() { watch(-1); }
    void enter_fault(ReinitCause cause, const Error& error, int64_t now);
    void enter_absent(const Error& error, int64_t now, bool already_absent);
    bool read_failed(const Error& error, int64_t now);
    void service_poll(int64_t now);
    void service_buffer(int64_t now);
    void add_device_sample(const std::array<double, 3>& counts, int64_t t_ns);
    void periodic(int64_t now);
    void publish();

    IioSamplerConfig config_;
    const Clock& clock_;
    BlockAverager averager_;
    WaitSet waits_;
    std::optional<Error> config_error_;

    SamplerState state_ = SamplerState::kProbing;
    IioMode mode_ = IioMode::kNone;
    std::string mode_note_;
    bool buffer_failed_ = false; // the buffer delivered nothing: poll sysfs from the next init on
    IioDeviceInfo device_;
    bool found_ = false;
    std::array<Axis, 3> axes_ {};
    std::string scale_text_;
    double lsb_per_g_ = 0;
    int realbits_ = 0;
    std::vector<double> available_frequencies_;
    std::string frequency_attribute_;
    double sampling_frequency_ = 0;
    double requested_frequency_ = 0;
    std::string frequency_note_;
    std::vector<double> available_scales_;
    std::string mount_matrix_;
    RatePlan plan_;
    std::unique_ptr<TimerPacer> pacer_;
    uint64_t pacer_missed_seen_ = 0;

    std::unique_ptr<IioBuffer> buffer_; // buffer mode

    int64_t next_attempt_ns_ = 0;
    int64_t last_verify_ns_ = 0;
    int64_t last_data_ns_ = 0;
    int consecutive_failures_ = 0;
    bool have_device_time_ = false;
    double last_device_ns_ = 0;
    double period_ns_ = 0;
    std::string last_error_;
    bool error_changed_ = false;
    IioCounters counters_;
    // Achieved rate: output samples counted over windows of a few seconds.
    int64_t rate_window_start_ns_ = 0;
    uint64_t rate_window_start_samples_ = 0;
    double achieved_hz_ = 0;

    mutable std::mutex status_mutex_;
    IioStatus published_;
};

} // namespace acceld::driver
