// SPDX-License-Identifier: MIT
// A sysfs and /dev tree laid out as Documentation/ABI/testing/sysfs-bus-iio describes, in a temporary
// directory: IIO devices with their attributes, scan elements, buffer and trigger directories, their I2C
// parents (driver and subsystem links), and a FIFO standing for /dev/iio:deviceN that the test writes
// scans into. The IIO code runs on it unchanged: only its roots differ.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace acceld::driver::testing {

class FakeIio {
public:
    FakeIio()
    {
        char tmpl[] = "/tmp/acceld-fake-iio-XXXXXX";
        const char* made = ::mkdtemp(tmpl);
        root_ = made ? made : "/tmp/acceld-fake-iio";
        std::filesystem::create_directories(iio_root());
        std::filesystem::create_directories(i2c_root());
        std::filesystem::create_directories(dev_root());
        std::filesystem::create_directories(root_ + "/sys/bus/i2c/drivers");
    }
    ~FakeIio()
    {
        for (int fd : writers_)
            ::close(fd);
        std::error_code ec;
        std::filesystem::remove_all(root_, ec);
    }
    FakeIio(const FakeIio&) = delete;
    FakeIio& operator=(const FakeIio&) = delete;

    std::string iio_root() const { return root_ + "/sys/bus/iio/devices"; }
    std::string i2c_root() const { return root_ + "/sys/bus/i2c/devices"; }
    std::string dev_root() const { return root_ + "/dev"; }

    // iio:device<n> named `name` under the I2C client `client` ("1-0053", or "i2c-ADS0345:00" on adapter
    // `adapter`) bound to `driver`, with raw, scale and (shared) sampling frequency attributes.
    std::string add_device(int n, const std::string& name, const std::string& client = "1-0053",
        const std::string& driver = "adxl345_i2c", const std::string& adapter = "i2c-1")
    {
        const std::string client_dir = root_ + "/sys/devices/" + adapter + "/" + client;
        const std::string id = "iio:device" + std::to_string(n);
        const std::string dir = client_dir + "/" + id;
        std::filesystem::create_directories(dir);
        std::filesystem::create_directories(root_ + "/sys/bus/i2c/drivers/" + driver);
        link(root_ + "/sys/bus/i2c/drivers/" + driver, client_dir + "/driver");
        link(root_ + "/sys/bus/i2c", client_dir + "/subsystem");
        link(client_dir, i2c_root() + "/" + client);
        link(root_ + "/sys/devices/" + adapter, i2c_root() + "/" + adapter);
        link(dir, iio_root() + "/" + id);
        set(dir, "name", name);
        set(dir, "in_accel_scale", "0.038300");
        set_raw(dir, 0, 0, 256);
        set(dir, "sampling_frequency", "100.000000000");
        set(dir, "sampling_frequency_available",
            "0.09765625 0.1953125 0.390625 0.78125 1.5625 3.125 6.25 12.5 25 50 100 200 400 800 1600 3200");
        return dir;
    }

    // A buffer with three axes of `axis_type` at indices 0..2, a timestamp at 3, and a trigger directory
    // (current_trigger empty) unless `triggerless`.
    void add_buffer(
        const std::string& dir, const std::string& axis_type = "be:s12/16>>4", bool triggerless = false)
    {
        std::filesystem::create_directories(dir + "/buffer");
        std::filesystem::create_directories(dir + "/scan_elements");
        set(dir, "buffer/enable", "0");
        set(dir, "buffer/length", "2");
        set(dir, "buffer/watermark", "1");
        const char* axes[3] = { "x", "y", "z" };
        for (int i = 0; i < 3; ++i) {
            const std::string base = std::string("scan_elements/in_accel_") + axes[i];
            set(dir, base + "_en", "0");
            set(dir, base + "_index", std::to_string(i));
            set(dir, base + "_type", axis_type);
        }
        set(dir, "scan_elements/in_timestamp_en", "0");
        set(dir, "scan_elements/in_timestamp_index", "3");
        set(dir, "scan_elements/in_timestamp_type", "le:s64/64>>0");
        set(dir, "current_timestamp_clock", "realtime");
        if (!triggerless) {
            std::filesystem::create_directories(dir + "/trigger");
            set(dir, "trigger/current_trigger", "");
        }
        const std::string node = dev_root() + "/" + std::filesystem::path(dir).filename().string();
        ::mkfifo(node.c_str(), 0600);
    }

    void add_trigger(int n, const std::string& name)
    {
        const std::string dir = iio_root() + "/trigger" + std::to_string(n);
        std::filesystem::create_directories(dir);
        set(dir, "name", name);
    }

    // The FIFO standing for the device's character device, opened for writing (O_RDWR: it neither
    // blocks nor fails while nobody reads). Closed with the fixture.
    int open_chardev_writer(const std::string& dir)
    {
        const std::string node = dev_root() + "/" + std::filesystem::path(dir).filename().string();
        const int fd = ::open(node.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (fd >= 0)
            writers_.push_back(fd);
        return fd;
    }

    static void set(const std::string& dir, const std::string& attribute, const std::string& value)
    {
        std::ofstream(dir + "/" + attribute, std::ios::trunc) << value << "\n";
    }
    static std::string get(const std::string& dir, const std::string& attribute)
    {
        std::ifstream in(dir + "/" + attribute);
        std::string s;
        std::getline(in, s);
        return s;
    }
    static void set_raw(const std::string& dir, int x, int y, int z)
    {
        set(dir, "in_accel_x_raw", std::to_string(x));
        set(dir, "in_accel_y_raw", std::to_string(y));
        set(dir, "in_accel_z_raw", std::to_string(z));
    }

private:
    static void link(const std::string& target, const std::string& at)
    {
        std::error_code ec;
        std::filesystem::create_directories(std::filesystem::path(at).parent_path(), ec);
        std::filesystem::create_directory_symlink(target, at, ec);
    }

    std::string root_;
    std::vector<int> writers_;
};

// One scan as a big-endian, left-justified 12-bit driver (mma8452: "be:s12/16>>4") lays it out, with a
// little-endian s64 timestamp at offset 8: 16 bytes.
inline std::vector<uint8_t> be12_scan(int x, int y, int z, int64_t timestamp_ns)
{
    std::vector<uint8_t> scan(16, 0);
    const int v[3] = { x, y, z };
    for (int a = 0; a < 3; ++a) {
        const auto word = static_cast<uint16_t>(static_cast<uint16_t>(v[a]) << 4);
        scan[static_cast<size_t>(2 * a)] = static_cast<uint8_t>(word >> 8);
        scan[static_cast<size_t>(2 * a + 1)] = static_cast<uint8_t>(word & 0xff);
    }
    for (int i = 0; i < 8; ++i)
        scan[static_cast<size_t>(8 + i)]
            = static_cast<uint8_t>(static_cast<uint64_t>(timestamp_ns) >> (8 * i));
    return scan;
}

} // namespace acceld::driver::testing
