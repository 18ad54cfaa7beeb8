// SPDX-License-Identifier: MIT
// An IIO device's buffer, as Documentation/ABI/testing/sysfs-bus-iio lays it out: the three axes and the
// timestamp enabled in scan_elements/, the length and watermark set, a trigger chosen, the buffer enabled,
// and scans read from /dev/iio:deviceN and decoded with the kernel's times. Everything it changed is put
// back when it goes.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <time.h>

#include "common/clock.h"
#include "common/status.h"
#include "common/unique_fd.h"
#include "driver/iio_device.h"
#include "driver/rate_plan.h"

namespace acceld::driver {

struct IioBufferRequest {
    std::string sysfs_root = kIioSysfsRoot; // where the triggers are
    std::string dev_root = kIioDevRoot; // where the character device is
    int output_hz = 40;
    double sampling_frequency_hz = 0; // the device's rate in force
    double buffer_seconds = 1.0; // the kernel buffer's length in time
};

class IioBuffer {
public:
    // Sets the buffer of `device` up and enables it; an error says why buffered reading is not possible
    // here (no buffer, no trigger, one already enabled by another reader, a refused write), and then
    // nothing is left changed.
    static Result<std::unique_ptr<IioBuffer>> open(
        const IioDeviceInfo& device, const IioBufferRequest& request);
    ~IioBuffer(); // disables the buffer and puts the trigger back
    IioBuffer(const IioBuffer&) = delete;
    IioBuffer& operator=(const IioBuffer&) = delete;

    int fd() const { return chardev_.get(); } // readable when scans wait
    const RatePlan& plan() const { return plan_; }
    const std::string& trigger() const { return trigger_; } // "" for a buffer its hardware fills
    const std::string& timestamps() const { return timestamps_; } // "kernel (monotonic)", ...
    int length() const { return length_; }

    struct ReadResult {
        size_t scans = 0; // whole scans taken by this read
        bool drained = false; // the device had no more
    };
    // One read of the character device without blocking: each whole scan's raw axes and its time on
    // CLOCK_MONOTONIC (the kernel's, or the read time less the periods after it) go to
    // `scan(raw, t_ns)`; a partial scan waits for the next read. EIO when the buffer was closed.
    template <typename ScanFn> Result<ReadResult> read(const Clock& clock, ScanFn&& scan);

private:
    IioBuffer() = default;
    Result<ReadResult> fill(); // one read into bytes_
    Status setup(const IioDeviceInfo& device, const IioBufferRequest& request);

    std::string dir_;
    std::string chardev_path_;
    std::string buffer_dir_; // "buffer" or "buffer0"
    UniqueFd chardev_;
    bool enabled_ = false;
    bool trigger_changed_ = false;
    std::string previous_trigger_;
    std::string trigger_;
    int length_ = 0;
    RatePlan plan_;
    double period_ns_ = 0;
    IioScanLayout layout_;
    clockid_t clock_ = CLOCK_MONOTONIC;
    std::string timestamps_;
    std::array<uint8_t, 4096> bytes_ {};
    size_t fill_ = 0; // bytes held: whole scans not yet taken, then a partial one
};

// Nanoseconds to add to a time on `id` to have it on CLOCK_MONOTONIC, now.
int64_t monotonic_offset_ns(clockid_t id);

template <typename ScanFn> Result<IioBuffer::ReadResult> IioBuffer::read(const Clock& clock, ScanFn&& scan)
{
    auto got = fill();
    if (!got)
        return got.error();
    const size_t size = layout_.bytes;
    const size_t scans = fill_ / size;
    const int64_t read_ns = clock.now_ns();
    const int64_t offset_ns = clock_ == CLOCK_MONOTONIC ? 0 : monotonic_offset_ns(clock_);
    for (size_t i = 0; i < scans; ++i) {
        const std::span<const uint8_t> s(bytes_.data() + i * size, size);
        const std::array<int64_t, 3> raw = { decode_element(s, layout_.axes[0]),
            decode_element(s, layout_.axes[1]), decode_element(s, layout_.axes[2]) };
        const int64_t t = layout_.timestamp
            ? decode_element(s, *layout_.timestamp) + offset_ns
            : read_ns - static_cast<int64_t>(static_cast<double>(scans - 1 - i) * period_ns_);
        scan(raw, t);
    }
    const size_t used = scans * size;
    for (size_t i = used; i < fill_; ++i)
        bytes_[i - used] = bytes_[i];
    fill_ -= used;
    got->scans = scans;
    return got;
}

} // namespace acceld::driver
