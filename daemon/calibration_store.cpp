// SPDX-License-Identifier: MIT
// See calibration_store.h.
#include "daemon/calibration_store.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/regular_file.h"
#include "daemon/log.h"
#include "protocol/replies.h"

namespace acceld::daemon {
namespace {

std::string hex(int v)
{
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02X", v & 0xFF);
    return buf;
}

} // namespace

// A device read through its kernel driver (the iio backend): the same IIO name, bus and address where
// sysfs gives them, and the same scale. Compared once the device was found (its scale read).
std::string iio_identity_mismatch(const calib::SensorIdentity& file, const calib::SensorIdentity& sensor)
{
    auto where = [](const calib::SensorIdentity& s) {
        return s.bus + (s.address >= 0 ? " " + hex(s.address) : std::string());
    };
    if (file.iio_name.empty() != sensor.iio_name.empty())
        return file.iio_name.empty() ? "it was made through /dev/i2c-N (backend i2c-dev) on " + file.bus
                + ", this sensor is read through " + "its kernel driver (backend iio)"
                                     : "it was made on " + file.iio_name
                + " through its kernel driver (backend iio), this sensor is read " + "through " + sensor.bus
                + " (backend i2c-dev)";
    // Not found yet: known by its name only when it was configured by name (not iio:deviceN or a path).
    const bool by_name = sensor.iio_name.front() != '/' && sensor.iio_name.rfind("iio:device", 0) != 0;
    if (sensor.iio_scale.empty() && !by_name)
        return "";
    if (file.iio_name != sensor.iio_name)
        return "it was made on " + file.iio_name + ", this device is " + sensor.iio_name;
    if (sensor.iio_scale.empty())
        return ""; // the rest once it is found
    if (file.bus != sensor.bus || file.address != sensor.address)
        return "it was made on the " + file.iio_name + " at " + where(file) + ", this one is at "
            + where(sensor);
    if (file.iio_scale != sensor.iio_scale)
        return "it was made at in_accel_scale " + file.iio_scale + ", the driver now gives "
            + sensor.iio_scale;
    return "";
}

std::string identity_mismatch(const calib::SensorIdentity& file, const calib::SensorIdentity& sensor)
{
    if (!file.iio_name.empty() || !sensor.iio_name.empty())
        return iio_identity_mismatch(file, sensor);
    if (file.bus != sensor.bus)
        return "it was made on bus " + file.bus + ", this sensor is on " + sensor.bus;
    if (file.address != sensor.address)
        return "it was made on the sensor at " + hex(file.address) + ", this one is at "
            + hex(sensor.address);
    if (sensor.devid >= 0 && file.devid != sensor.devid)
        return "it was made on a part with DEVID " + hex(file.devid) + ", this one reads "
            + hex(sensor.devid);
    if (file.range_g != sensor.range_g || file.full_resolution != sensor.full_resolution) {
        return "it was made at +-" + std::to_string(file.range_g) + " g"
            + (file.full_resolution ? " full resolution" : " 10-bit") + ", the sensor now runs at +-"
            + std::to_string(sensor.range_g) + " g"
            + (sensor.full_resolution ? " full resolution" : " 10-bit");
    }
    return "";
}

CalibrationStore::CalibrationStore(std::string state_dir)
    : state_dir_(std::move(state_dir))
    , path_(state_dir_ + "/calibration.json")
{
}

std::string CalibrationStore::load(const calib::SensorIdentity& sensor)
{
    // Loads happen at start and on SIGHUP, never during a save: what a killed save left is garbage.
    if (const int removed = calib::remove_interrupted_saves(path_); removed > 0)
        log::notice("removed " + std::to_string(removed) + " temporary file" + (removed == 1 ? "" : "s")
            + " left beside " + path_ + " by an interrupted save");
    auto text = read_regular_file(path_, calib::kMaxCoefficientsBytes);
    if (!text && text.error().code() == ENOENT) {
        active_.reset();
        load_report_ = "no calibration file (" + path_ + "): running uncalibrated";
        return load_report_;
    }
    if (!text && text.error().code() != EFBIG) {
        // Not read (out of descriptors, permissions, an I/O error, a FIFO or a directory in its place):
        // nothing says the file is bad, so it stays where it is and what is in force stays in force.
        load_report_ = "cannot read " + path_ + ": " + text.error().message()
            + "; the file is left in place; "
            + (active_
                    ? "the calibration in force (" + active_->method + ", " + active_->created + ") is kept"
                    : std::string("running uncalibrated"));
        return load_report_;
    }
    auto loaded
        = text ? calib::parse_coefficients(*text, path_) : Result<calib::CoefficientsFile>(text.error());
    if (!loaded) {
        // Read and not a coefficient file: kept for inspection, out of the way of the next save.
        active_.reset();
        std::string aside;
        const bool moved = set_aside(aside);
        load_report_ = "corrupt calibration file: " + loaded.error().message() + "; "
            + (moved ? "kept as " + aside : "could not move it aside (" + aside + ")")
            + "; running uncalibrated";
        return load_report_;
    }
    const std::string why = identity_mismatch(loaded->sensor, sensor);
    if (!why.empty()) {
        active_.reset();
        load_report_ = "calibration " + path_ + " not applied: " + why + "; running uncalibrated";
        return load_report_;
    }
    active_ = std::move(*loaded);
    load_report_
        = "calibration loaded from " + path_ + " (" + active_->method + ", " + active_->created + ")";
    return load_report_;
}

bool CalibrationStore::set_aside(std::string& aside) const
{
    auto moved = acceld::set_aside(path_);
    aside = moved ? *moved : moved.error().message();
    return moved.ok();
}

bool CalibrationStore::recheck(const calib::SensorIdentity& sensor)
{
    if (!active_)
        return true;
    const std::string why = identity_mismatch(active_->sensor, sensor);
    if (why.empty())
        return true;
    load_report_ = "calibration withdrawn: " + why + "; running uncalibrated";
    active_.reset();
    return false;
}

Status CalibrationStore::save_and_apply(const calib::CoefficientsFile& file)
{
    if (::mkdir(state_dir_.c_str(), 0755) != 0 && errno != EEXIST)
        return Error::from_errno(errno, "creating the state directory " + state_dir_);
    if (auto s = calib::save_coefficients(path_, file, calib::SaveTarget::kRegularFileOnly); !s)
        return s.error().with_context("saving " + path_);
    active_ = file;
    load_report_ = "calibration saved to " + path_ + " (" + file.method + ", " + file.created + ")";
    return {};
}

Status CalibrationStore::reset()
{
    // The file first: were memory changed and the file kept, the next start would bring it back.
    std::string warning;
    if (auto s = remove_file(path_, &warning); !s)
        return Error(s.error().code(), s.error().message() + " (the calibration in force is unchanged)");
    if (!warning.empty())
        log::warning(warning);
    active_.reset();
    load_report_ = "calibration reset: running uncalibrated";
    return {};
}

nlohmann::json CalibrationStore::to_json() const
{
    protocol::CalibrationReply reply;
    reply.calibrated = active_.has_value();
    reply.path = path_;
    reply.file = active();
    reply.report = load_report_;
    return protocol::calibration_object(reply);
}

} // namespace acceld::daemon
