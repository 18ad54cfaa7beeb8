// SPDX-License-Identifier: MIT
// See iio_device.h.
#include "driver/iio_device.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "common/regular_file.h"

namespace acceld::driver {
namespace {

namespace fs = std::filesystem;

// An attribute is at most a page (sysfs's show() fills one).
constexpr size_t kMaxAttributeBytes = 4096;

std::string_view trimmed(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\n' || s.front() == '\r'))
        s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\n' || s.back() == '\r'))
        s.remove_suffix(1);
    return s;
}

std::string basename_of(const std::string& path)
{
    const size_t slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The name a symbolic link points to, last component only ("adxl345_i2c" for .../drivers/adxl345_i2c).
std::string link_target_name(const std::string& link)
{
    std::error_code ec;
    const fs::path target = fs::read_symlink(link, ec);
    return ec ? std::string() : target.filename().string();
}

// "iio:device12" -> 12, for ordering; -1 for anything else.
int device_number(std::string_view id)
{
    constexpr std::string_view kPrefix = "iio:device";
    if (id.substr(0, kPrefix.size()) != kPrefix || id.size() == kPrefix.size())
        return -1;
    int n = 0;
    const auto [end, ec] = std::from_chars(id.data() + kPrefix.size(), id.data() + id.size(), n);
    return ec == std::errc() && end == id.data() + id.size() ? n : -1;
}

// "1-0053" (an I2C client's name: adapter number, four hex digits of address).
bool parse_i2c_client_name(std::string_view name, int& adapter, int& address)
{
    const size_t dash = name.find('-');
    if (dash == std::string_view::npos || dash == 0 || name.size() != dash + 5)
        return false;
    const auto [e1, c1] = std::from_chars(name.data(), name.data() + dash, adapter);
    const auto [e2, c2] = std::from_chars(name.data() + dash + 1, name.data() + name.size(), address, 16);
    return c1 == std::errc() && e1 == name.data() + dash && c2 == std::errc()
        && e2 == name.data() + name.size();
}

std::string where_text(const IioDeviceInfo& d)
{
    std::string s = d.name + " (" + d.id;
    if (!d.bus.empty())
        s += ", " + d.bus;
    if (d.address >= 0) {
        char a[16];
        std::snprintf(a, sizeof a, " 0x%02x", static_cast<unsigned>(d.address) & 0x7fu);
        s += a;
    }
    return s + ")";
}

std::string found_text(const std::vector<IioDeviceInfo>& found)
{
    if (found.empty())
        return "no accelerometer is there";
    std::string s = "accelerometers found: ";
    for (size_t i = 0; i < found.size(); ++i)
        s += (i ? ", " : "") + where_text(found[i]);
    return s;
}

} // namespace

IioDeviceInfo describe_iio_device(const std::string& dir)
{
    IioDeviceInfo d;
    d.dir = dir;
    while (d.dir.size() > 1 && d.dir.back() == '/')
        d.dir.pop_back();
    d.id = basename_of(d.dir);
    if (auto name = read_attribute(d.dir, "name"))
        d.name = *name;
    // The device's real place: .../i2c-1/1-0053/iio:device0, or .../i2c-0/i2c-ADS0345:00/iio:device0 for
    // a client the firmware (ACPI) named, or .../spi0.0/iio:device0.
    std::error_code ec;
    const fs::path real = fs::canonical(d.dir, ec);
    if (ec)
        return d;
    const fs::path parent = real.parent_path();
    const std::string parent_name = parent.filename().string();
    d.driver = link_target_name((parent / "driver").string());
    int adapter = -1, address = -1;
    if (parse_i2c_client_name(parent_name, adapter, address)) {
        d.bus = "i2c-" + std::to_string(adapter);
        d.address = address;
    } else if (link_target_name((parent / "subsystem").string()) == "i2c") {
        d.bus = parent.parent_path().filename().string(); // the adapter, "i2c-0"
    } else {
        d.bus = parent_name;
    }
    return d;
}

std::vector<IioDeviceInfo> list_iio_accelerometers(const std::string& root)
{
    std::vector<IioDeviceInfo> found;
    std::error_code ec;
    for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string id = it->path().filename().string();
        if (device_number(id) < 0 || !has_attribute(it->path().string(), "in_accel_x_raw"))
            continue;
        found.push_back(describe_iio_device(it->path().string()));
    }
    std::sort(found.begin(), found.end(), [](const IioDeviceInfo& a, const IioDeviceInfo& b) {
        return device_number(a.id) < device_number(b.id);
    });
    return found;
}

Result<IioDeviceInfo> find_iio_device(const std::string& spec, const std::string& root)
{
    if (spec.empty())
        return Error(EINVAL, "no IIO device named (sensor.iio_device is empty)");
    if (spec.front() == '/' || device_number(spec) >= 0) {
        const std::string dir = spec.front() == '/' ? spec : root + "/" + spec;
        std::error_code ec;
        if (!fs::is_directory(dir, ec))
            return Error(ENOENT,
                "no IIO device at " + dir + " (" + found_text(list_iio_accelerometers(root)) + " under "
                    + root + ")");
        if (!has_attribute(dir, "in_accel_x_raw"))
            return Error(ENODEV, dir + " is no accelerometer: it has no in_accel_x_raw");
        return describe_iio_device(dir);
    }
    const std::vector<IioDeviceInfo> found = list_iio_accelerometers(root);
    std::vector<IioDeviceInfo> named;
    for (const IioDeviceInfo& d : found)
        if (d.name == spec)
            named.push_back(d);
    if (named.size() == 1)
        return named.front();
    if (named.empty())
        return Error(ENOENT,
            "no IIO accelerometer named " + quoted_excerpt(spec) + " under " + root + " (" + found_text(found)
                + "); is its driver loaded and bound to the part?");
    std::string which;
    for (size_t i = 0; i < named.size(); ++i)
        which += (i ? ", " : "") + where_text(named[i]);
    return Error(EINVAL,
        std::to_string(named.size()) + " IIO devices are named " + quoted_excerpt(spec) + ": " + which
            + "; name one as iio:deviceN or by its sysfs directory");
}

std::string kernel_driver_hint(const std::string& bus_path, int address, const std::string& i2c_root)
{
    // "/dev/i2c-1" -> adapter 1.
    const std::string bus = basename_of(bus_path);
    int adapter = -1;
    if (bus.rfind("i2c-", 0) != 0
        || std::from_chars(bus.data() + 4, bus.data() + bus.size(), adapter).ec != std::errc() || adapter < 0)
        return "";
    // The IIO device a client directory holds ("" none).
    auto iio_name_in = [](const std::string& client_dir) {
        std::error_code ec;
        for (fs::directory_iterator it(client_dir, ec), end; !ec && it != end; it.increment(ec))
            if (device_number(it->path().filename().string()) >= 0)
                if (auto name = read_attribute(it->path().string(), "name"))
                    return *name;
        return std::string();
    };
    char client[32];
    std::snprintf(client, sizeof client, "/%d-%04x", adapter, address & 0xffff);
    std::string dir = i2c_root + client;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
        // A client the firmware named ("i2c-ADS0345:00") does not carry its address: the one such
        // client on the adapter with an IIO device is the likely owner.
        dir.clear();
        int candidates = 0;
        const std::string adapter_dir = i2c_root + "/" + bus;
        for (fs::directory_iterator it(adapter_dir, ec), end; !ec && it != end; it.increment(ec)) {
            const std::string name = it->path().filename().string();
            int a = -1, b = -1;
            if (name.rfind("i2c-", 0) == 0 && !parse_i2c_client_name(name, a, b)
                && fs::exists(it->path() / "driver") && !iio_name_in(it->path().string()).empty()) {
                dir = it->path().string();
                ++candidates;
            }
        }
        if (candidates != 1)
            return "";
    }
    const std::string driver = link_target_name(dir + "/driver");
    const std::string iio_name = iio_name_in(dir);
    const std::string owner = driver.empty() ? "a kernel driver" : "the kernel's " + driver + " driver";
    if (iio_name.empty())
        return owner
            + " owns this address and made no IIO device of it: unbind it to use the i2c-dev backend";
    return owner
        + " owns this address; acceld reads the part through that driver with [sensor] backend = \"iio\""
          " and iio_device = \""
        + iio_name + "\" (docs/IIO.md)";
}

Result<std::string> read_attribute(const std::string& dir, const std::string& name)
{
    auto text = read_regular_file(dir + "/" + name, kMaxAttributeBytes);
    if (!text)
        return text.error();
    return std::string(trimmed(*text));
}

Status write_attribute(const std::string& dir, const std::string& name, std::string_view value)
{
    const std::string path = dir + "/" + name;
    const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0)
        return Error::from_errno(errno, "opening " + path + " to write " + quoted_excerpt(value));
    // The driver parses the whole value at once: one write, and its refusal comes back as the write's errno.
    const ssize_t n = ::write(fd, value.data(), value.size());
    const int write_errno = errno;
    ::close(fd);
    if (n < 0)
        return Error::from_errno(write_errno, "writing " + quoted_excerpt(value) + " to " + path);
    if (static_cast<size_t>(n) != value.size())
        return Error(EIO, "writing " + quoted_excerpt(value) + " to " + path + ": short write");
    return {};
}

std::string attribute_write_hint(int code)
{
    if (code == EACCES || code == EPERM)
        return " (acceld's user may not write it: the package's udev rule gives group acceld the "
               "accelerometer's attributes; docs/IIO.md)";
    if (code == EROFS)
        return " (/sys is read-only to this process)";
    return "";
}

bool has_attribute(const std::string& dir, const std::string& name)
{
    return ::access((dir + "/" + name).c_str(), F_OK) == 0;
}

std::string first_attribute(const std::string& dir, std::initializer_list<const char*> names)
{
    for (const char* name : names)
        if (has_attribute(dir, name))
            return name;
    return "";
}

Result<double> parse_number(std::string_view text)
{
    const std::string_view t = trimmed(text);
    double v = 0;
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || end != t.data() + t.size() || !std::isfinite(v))
        return Error(EINVAL, quoted_excerpt(t) + " is not a number");
    return v;
}

Result<std::vector<double>> parse_number_list(std::string_view text)
{
    const std::string_view t = trimmed(text);
    if (!t.empty() && t.front() == '[')
        return Error(EINVAL, quoted_excerpt(t) + " is a range, not a list of values");
    std::vector<double> values;
    size_t pos = 0;
    while (pos < t.size()) {
        while (pos < t.size() && (t[pos] == ' ' || t[pos] == '\t' || t[pos] == '\n'))
            ++pos;
        size_t end = pos;
        while (end < t.size() && t[end] != ' ' && t[end] != '\t' && t[end] != '\n')
            ++end;
        if (end > pos) {
            auto v = parse_number(t.substr(pos, end - pos));
            if (!v)
                return v.error();
            values.push_back(*v);
        }
        pos = end;
    }
    if (values.empty())
        return Error(EINVAL, "an empty list");
    std::sort(values.begin(), values.end());
    return values;
}

Result<IioChannelType> parse_channel_type(std::string_view text)
{
    const std::string_view t = trimmed(text);
    auto bad = [&] {
        return Error(
            EINVAL, quoted_excerpt(t) + " is not a scan element type ([be|le]:[s|u]bits/storage>>shift)");
    };
    IioChannelType type;
    if (t.size() < 8 || t[2] != ':' || (t.substr(0, 2) != "le" && t.substr(0, 2) != "be"))
        return bad();
    type.big_endian = t.substr(0, 2) == "be";
    if (t[3] != 's' && t[3] != 'u' && t[3] != 'S' && t[3] != 'U')
        return bad();
    type.is_signed = t[3] == 's' || t[3] == 'S';
    const char* p = t.data() + 4;
    const char* end = t.data() + t.size();
    auto number = [&](int& out) {
        const auto [next, ec] = std::from_chars(p, end, out);
        if (ec != std::errc())
            return false;
        p = next;
        return true;
    };
    if (!number(type.realbits) || p == end || *p++ != '/' || !number(type.storagebits))
        return bad();
    if (p != end && *p == 'X') {
        ++p;
        if (!number(type.repeat))
            return bad();
    }
    if (end - p < 2 || p[0] != '>' || p[1] != '>')
        return bad();
    p += 2;
    if (!number(type.shift) || p != end)
        return bad();
    const bool storage_ok
        = type.storagebits == 8 || type.storagebits == 16 || type.storagebits == 32 || type.storagebits == 64;
    if (!storage_ok || type.realbits < 1 || type.shift < 0 || type.realbits + type.shift > type.storagebits
        || type.repeat < 1 || type.repeat > 16)
        return bad();
    return type;
}

Result<IioScanLayout> scan_layout(const std::vector<std::pair<int, IioChannelType>>& elements,
    const std::array<int, 3>& axes, int timestamp_index)
{
    std::vector<std::pair<int, IioChannelType>> ordered = elements;
    // The kernel lays the enabled elements out by index, the timestamp last.
    std::sort(ordered.begin(), ordered.end(), [&](const auto& a, const auto& b) {
        const bool ta = a.first == timestamp_index, tb = b.first == timestamp_index;
        return ta != tb ? tb : a.first < b.first;
    });
    IioScanLayout layout;
    std::array<bool, 3> placed {};
    size_t bytes = 0, largest = 1;
    for (const auto& [index, type] : ordered) {
        const size_t length = static_cast<size_t>(type.bytes());
        bytes = (bytes + length - 1) / length * length;
        const IioScanLayout::Element element { bytes, type };
        for (size_t a = 0; a < 3; ++a)
            if (axes[a] == index) {
                if (type.repeat != 1)
                    return Error(EINVAL, "axis element " + std::to_string(index) + " repeats; not an axis");
                layout.axes[a] = element;
                placed[a] = true;
            }
        if (index == timestamp_index) {
            if (type.storagebits != 64 || !type.is_signed)
                return Error(EINVAL, "the timestamp element is not a signed 64-bit value");
            layout.timestamp = element;
        }
        bytes += length;
        largest = std::max(largest, length);
    }
    for (size_t a = 0; a < 3; ++a)
        if (!placed[a])
            return Error(EINVAL, std::string("the ") + "xyz"[a] + " axis is not an enabled scan element");
    layout.bytes = (bytes + largest - 1) / largest * largest;
    return layout;
}

int64_t decode_element(std::span<const uint8_t> scan, const IioScanLayout::Element& element)
{
    const IioChannelType& t = element.type;
    const size_t n = static_cast<size_t>(t.storagebits / 8);
    uint64_t raw = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint64_t byte = scan[element.offset + (t.big_endian ? i : n - 1 - i)];
        raw = (raw << 8) | byte;
    }
    raw >>= t.shift;
    if (t.realbits < 64) {
        const uint64_t mask = (uint64_t { 1 } << t.realbits) - 1;
        raw &= mask;
        if (t.is_signed && (raw >> (t.realbits - 1)) != 0)
            return static_cast<int64_t>(raw) - static_cast<int64_t>(uint64_t { 1 } << t.realbits);
    }
    return static_cast<int64_t>(raw);
}

} // namespace acceld::driver
