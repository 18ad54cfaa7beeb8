// SPDX-License-Identifier: MIT
// An accelerometer the kernel drives, seen through its Industrial I/O device: finding it in sysfs, its
// attributes (Documentation/ABI/testing/sysfs-bus-iio) and the layout of its buffer's scans. The sysfs and
// /dev roots are parameters, so that tests run on a tree of their own.
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace acceld::driver {

inline constexpr const char* kIioSysfsRoot = "/sys/bus/iio/devices";
inline constexpr const char* kIioDevRoot = "/dev";
inline constexpr const char* kI2cSysfsRoot = "/sys/bus/i2c/devices";
// Standard gravity: IIO gives acceleration in m/s^2 (in_accel_scale is m/s^2 per count).
inline constexpr double kStandardGravity = 9.80665;

// One IIO device directory and where it sits.
struct IioDeviceInfo {
    std::string dir; // "/sys/bus/iio/devices/iio:device0"
    std::string id; // "iio:device0"
    std::string name; // the driver's name for the part, "adxl345"
    std::string bus; // the I2C adapter ("i2c-1") or the parent device ("spi0.0"); "" unknown
    int address = -1; // the I2C address where the parent's name carries it ("1-0053"), else -1
    std::string driver; // the bound driver, "adxl345_i2c" ("" unknown)
};

// The IIO devices under `root` that have an accelerometer (in_accel_x_raw), in id order.
std::vector<IioDeviceInfo> list_iio_accelerometers(const std::string& root = kIioSysfsRoot);

// The device `spec` names: an IIO name ("adxl345"; more than one such device is an error naming them),
// "iio:deviceN", or a path to its sysfs directory. ENOENT, naming the accelerometers found, when none.
Result<IioDeviceInfo> find_iio_device(const std::string& spec, const std::string& root = kIioSysfsRoot);

// Where a device directory sits: name, bus, address and driver read from sysfs.
IioDeviceInfo describe_iio_device(const std::string& dir);

// For the i2c-dev backend's EBUSY: the driver that owns `address` on `bus_path` ("/dev/i2c-1") and, when it
// made an IIO device, the two configuration lines that read the part through it. Empty when sysfs says
// nothing (no such client).
std::string kernel_driver_hint(
    const std::string& bus_path, int address, const std::string& i2c_root = kI2cSysfsRoot);

// sysfs attributes: read whole and trimmed (at most a page), written in place.
Result<std::string> read_attribute(const std::string& dir, const std::string& name);
Status write_attribute(const std::string& dir, const std::string& name, std::string_view value);
bool has_attribute(const std::string& dir, const std::string& name);

// Why acceld.service could not write a device attribute, where the reason is the service's own (its
// rights): " (...)" to append to the error, or "".
std::string attribute_write_hint(int errno_code);

// The first of `names` the device has ("sampling_frequency" or "in_accel_sampling_frequency"); "" none.
std::string first_attribute(const std::string& dir, std::initializer_list<const char*> names);

// A number as sysfs prints it ("0.038300", "-12", "1.5625"): EINVAL otherwise.
Result<double> parse_number(std::string_view text);
// A list of numbers separated by spaces ("0.09765625 0.1953125 ..."), sorted ascending; a range
// "[min step max]" is EINVAL (not a list).
Result<std::vector<double>> parse_number_list(std::string_view text);

// A scan element's type (scan_elements/in_accel_x_type), "[be|le]:[s|u]bits/storagebits[Xrepeat][>>shift]".
struct IioChannelType {
    bool big_endian = false;
    bool is_signed = true;
    int realbits = 0;
    int storagebits = 0;
    int repeat = 1;
    int shift = 0;

    int bytes() const { return storagebits / 8 * repeat; }
};
Result<IioChannelType> parse_channel_type(std::string_view text);

// Where the accelerometer's axes and the timestamp sit in one scan of the buffer, from the enabled
// elements' indices and types: each element aligned to its own storage size, the scan padded to the
// largest (the kernel's iio_compute_scan_bytes).
struct IioScanLayout {
    struct Element {
        size_t offset = 0;
        IioChannelType type;
    };
    std::array<Element, 3> axes {};
    std::optional<Element> timestamp;
    size_t bytes = 0; // one scan
};

// `elements`: every enabled element as (index, type); axes names which index holds x, y and z;
// timestamp_index < 0 when there is none.
Result<IioScanLayout> scan_layout(const std::vector<std::pair<int, IioChannelType>>& elements,
    const std::array<int, 3>& axes, int timestamp_index);

// The counts of one element of a scan: sign-extended realbits after the shift, as read_raw gives them.
int64_t decode_element(std::span<const uint8_t> scan, const IioScanLayout::Element& element);

} // namespace acceld::driver
