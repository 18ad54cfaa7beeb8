// SPDX-License-Identifier: MIT
// See iio_buffer.h.
#include "driver/iio_buffer.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#include "driver/iio_rate_plan.h"

namespace acceld::driver {
namespace {

constexpr const char* kAxisNames[3] = { "x", "y", "z" };
constexpr int kMaxBufferLength = 65536;

// current_timestamp_clock's names (Documentation/ABI/testing/sysfs-bus-iio).
std::optional<clockid_t> clock_named(const std::string& name)
{
    static const std::pair<const char*, clockid_t> kClocks[] = { { "realtime", CLOCK_REALTIME },
        { "monotonic", CLOCK_MONOTONIC }, { "monotonic_raw", CLOCK_MONOTONIC_RAW },
        { "realtime_coarse", CLOCK_REALTIME_COARSE }, { "monotonic_coarse", CLOCK_MONOTONIC_COARSE },
        { "boottime", CLOCK_BOOTTIME }, { "tai", CLOCK_TAI } };
    for (const auto& [n, id] : kClocks)
        if (name == n)
            return id;
    return std::nullopt;
}

int64_t clock_ns(clockid_t id)
{
    timespec ts {};
    clock_gettime(id, &ts);
    return static_cast<int64_t>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

// An element of the scan: (index, type) from scan_elements/<base>_index and _type.
Result<std::pair<int, IioChannelType>> scan_element(const std::string& dir, const std::string& base)
{
    auto index_text = read_attribute(dir, "scan_elements/" + base + "_index");
    if (!index_text)
        return index_text.error();
    auto index = parse_number(*index_text);
    if (!index)
        return index.error().with_context(base + "_index");
    auto type_text = read_attribute(dir, "scan_elements/" + base + "_type");
    if (!type_text)
        return type_text.error();
    auto type = parse_channel_type(*type_text);
    if (!type)
        return type.error().with_context(base + "_type");
    return std::make_pair(static_cast<int>(*index), *type);
}

// The device's own data-ready trigger: "<name>-dev<N>" by the drivers' convention, else the first
// trigger named after the device; "" none.
std::string own_trigger(const IioDeviceInfo& device, const std::string& sysfs_root)
{
    const std::string own = device.name + "-dev" + device.id.substr(std::string("iio:device").size());
    std::string found;
    for (int i = 0; i < 64; ++i) {
        auto name = read_attribute(sysfs_root + "/trigger" + std::to_string(i), "name");
        if (!name)
            continue;
        if (*name == own)
            return *name;
        if (found.empty() && name->rfind(device.name + "-", 0) == 0)
            found = *name;
    }
    return found;
}

Status written(const std::string& dir, const std::string& attribute, std::string_view value)
{
    if (auto w = write_attribute(dir, attribute, value); !w)
        return Error(w.error().code(), w.error().message() + attribute_write_hint(w.error().code()));
    return {};
}

} // namespace

int64_t monotonic_offset_ns(clockid_t id)
{
    return clock_ns(CLOCK_MONOTONIC) - clock_ns(id);
}

Result<std::unique_ptr<IioBuffer>> IioBuffer::open(
    const IioDeviceInfo& device, const IioBufferRequest& request)
{
    std::unique_ptr<IioBuffer> buffer(new IioBuffer());
    if (auto s = buffer->setup(device, request); !s)
        return s.error(); // the destructor undoes what setup did
    return buffer;
}

Status IioBuffer::setup(const IioDeviceInfo& device, const IioBufferRequest& request)
{
    dir_ = device.dir;
    const std::string& dir = dir_;
    buffer_dir_ = has_attribute(dir, "buffer0/enable") ? "buffer0"
        : has_attribute(dir, "buffer/enable")          ? "buffer"
                                                       : "";
    if (buffer_dir_.empty())
        return Error(ENOTSUP, "the driver gives the device no buffer");
    for (const char* axis : kAxisNames)
        if (!has_attribute(dir, std::string("scan_elements/in_accel_") + axis + "_en"))
            return Error(ENOTSUP, std::string("the buffer has no scan element for the ") + axis + " axis");
    const double hz = request.sampling_frequency_hz;
    if (hz <= 0)
        return Error(
            ENOTSUP, "the device's rate is unknown (no sampling_frequency), which averaging scans needs");
    if (hz < request.output_hz) {
        char text[96];
        std::snprintf(
            text, sizeof text, "the device's %.6g Hz is slower than rate_hz %d", hz, request.output_hz);
        return Error(ENOTSUP, text);
    }
    if (auto enabled = read_attribute(dir, buffer_dir_ + "/enable"); enabled && *enabled == "1")
        return Error(EBUSY, "the buffer is already enabled: another program reads this device");

    // The trigger: the one set, else the device's own; none for a buffer without a trigger directory,
    // which its hardware FIFO fills.
    std::string wanted_trigger;
    if (has_attribute(dir, "trigger/current_trigger")) {
        auto current = read_attribute(dir, "trigger/current_trigger");
        if (!current)
            return current.error();
        previous_trigger_ = *current;
        if (current->empty()) {
            wanted_trigger = own_trigger(device, request.sysfs_root);
            if (wanted_trigger.empty())
                return Error(ENOTSUP,
                    "no trigger: none is set in trigger/current_trigger and " + device.name
                        + " registered none (its drivers do so only with an interrupt line)");
        }
        trigger_ = wanted_trigger.empty() ? *current : wanted_trigger;
    }

    // The elements: the three axes and the timestamp, nothing else.
    std::vector<std::pair<int, IioChannelType>> elements;
    std::array<int, 3> axis_index {};
    for (size_t a = 0; a < 3; ++a) {
        auto e = scan_element(dir, std::string("in_accel_") + kAxisNames[a]);
        if (!e)
            return e.error();
        axis_index[a] = e->first;
        elements.push_back(*e);
    }
    int timestamp_index = -1;
    if (has_attribute(dir, "scan_elements/in_timestamp_en")) {
        auto e = scan_element(dir, "in_timestamp");
        if (!e)
            return e.error();
        timestamp_index = e->first;
        elements.push_back(*e);
    }
    auto layout = scan_layout(elements, axis_index, timestamp_index);
    if (!layout)
        return layout.error();
    if (layout->bytes == 0 || layout->bytes * 2 > bytes_.size())
        return Error(
            ENOTSUP, "a scan of " + std::to_string(layout->bytes) + " bytes is larger than acceld reads");
    layout_ = *layout;

    // The kernel buffer holds buffer_seconds of scans, and at least two wake-ups' worth.
    const RatePlan first = plan_iio_rate(request.output_hz, hz, IioMode::kBuffer, kMaxBufferLength);
    length_ = std::clamp(
        static_cast<int>(std::ceil(hz * request.buffer_seconds)), 2 * first.watermark, kMaxBufferLength);
    plan_ = plan_iio_rate(request.output_hz, hz, IioMode::kBuffer, length_);
    period_ns_ = 1e9 / hz;

    // The character device before any change: it has one reader at a time (EBUSY when it is taken).
    chardev_path_ = request.dev_root + "/" + device.id;
    chardev_ = UniqueFd(::open(chardev_path_.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC));
    if (!chardev_.valid())
        return Error::from_errno(errno, "opening " + chardev_path_);

    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(dir + "/scan_elements", ec)) {
        const std::string file = entry.path().filename().string();
        if (file.size() < 3 || file.compare(file.size() - 3, 3, "_en") != 0)
            continue;
        const std::string base = file.substr(0, file.size() - 3);
        const bool ours
            = base == "in_accel_x" || base == "in_accel_y" || base == "in_accel_z" || base == "in_timestamp";
        auto now_on = read_attribute(dir, "scan_elements/" + file);
        if (!ours && (!now_on || *now_on == "0"))
            continue;
        if (auto s = written(dir, "scan_elements/" + file, ours ? "1" : "0"); !s)
            return s;
    }
    // Kernel times on CLOCK_MONOTONIC where the device lets it be chosen; moved onto it otherwise.
    std::string clock_name = "realtime"; // the IIO core's default
    if (has_attribute(dir, "current_timestamp_clock")) {
        (void)write_attribute(dir, "current_timestamp_clock", "monotonic");
        if (auto name = read_attribute(dir, "current_timestamp_clock"); name && clock_named(*name))
            clock_name = *name;
    }
    clock_ = clock_named(clock_name).value_or(CLOCK_REALTIME);
    timestamps_ = !layout_.timestamp ? "read time"
        : clock_ == CLOCK_MONOTONIC  ? "kernel (monotonic)"
                                     : "kernel (" + clock_name + ", converted)";
    if (auto s = written(dir, buffer_dir_ + "/length", std::to_string(length_)); !s)
        return s;
    if (has_attribute(dir, buffer_dir_ + "/watermark"))
        if (auto s = written(dir, buffer_dir_ + "/watermark", std::to_string(plan_.watermark)); !s)
            return s;
    if (!wanted_trigger.empty()) {
        if (auto s = written(dir, "trigger/current_trigger", wanted_trigger); !s)
            return s;
        trigger_changed_ = true;
    }
    if (auto s = written(dir, buffer_dir_ + "/enable", "1"); !s)
        return s;
    enabled_ = true;
    fill_ = 0;
    return {};
}

IioBuffer::~IioBuffer()
{
    if (enabled_)
        (void)write_attribute(dir_, buffer_dir_ + "/enable", "0");
    if (trigger_changed_)
        (void)write_attribute(dir_, "trigger/current_trigger", previous_trigger_);
}

Result<IioBuffer::ReadResult> IioBuffer::fill()
{
    ReadResult r;
    const size_t room = bytes_.size() - fill_;
    ssize_t n;
    do {
        n = ::read(chardev_.get(), bytes_.data() + fill_, room);
    } while (n < 0 && errno == EINTR);
    if (n < 0 && errno == EAGAIN) {
        r.drained = true;
        return r;
    }
    if (n < 0)
        return Error::from_errno(errno, "reading " + chardev_path_);
    if (n == 0)
        return Error(EIO, chardev_path_ + ": the buffer was closed");
    fill_ += static_cast<size_t>(n);
    r.drained = static_cast<size_t>(n) < room;
    return r;
}

} // namespace acceld::driver
