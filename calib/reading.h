// SPDX-License-Identifier: MIT
// The reading: raw counts from the sensor to calibrated g in the device frame, and the tilt of that
// vector. The daemon, the simulator and the tests all go through these functions, so there is one tilt
// formula and one definition of the sensor a calibration belongs to.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

#include "calib/model.h"

namespace acceld::calib {

// The ADXL345's DEVID register value: the part a calibration is made on when the daemon never read it.
inline constexpr int kAdxl345Devid = 0xE5;

// Which sensor made the counts, so that a coefficient file is never applied to another part or range.
struct SensorIdentity {
    std::string bus = "/dev/i2c-1"; // through a kernel driver (iio): the adapter ("i2c-1") or parent device
    int address = 0x53; // -1: through a kernel driver, where sysfs does not say
    int devid = kAdxl345Devid; // -1 while the daemon has not read it (never probed successfully), or iio
    int range_g = 2; // through a kernel driver: 0 where the driver does not say
    bool full_resolution = true;
    double lsb_per_g = 256;
    // Through a kernel driver (the iio backend): the device's IIO name ("adxl345") and the scale in force
    // as the driver prints it (in_accel_scale, "0.038300"); both empty for the daemon's own ADXL345
    // driver. A calibration is tied to them as to the bus and address.
    std::string iio_name;
    std::string iio_scale;
    // Counts at which an axis clips (+-this): not part of a file, it follows from the range. Past any
    // count the device can give where the driver does not say.
    int full_scale_counts = 512;
};

// Pitch theta = atan2(-x, sqrt(y^2 + z^2)) and roll phi = atan2(y, z), in degrees (the paper's angles),
// and the inclination: the angle of the z axis from vertical, atan2(sqrt(x^2 + y^2), z), 0 to 180 degrees
// (one angle, whatever the direction of the tilt: what structural and tip-over monitoring use).
struct Tilt {
    double pitch_deg = 0;
    double roll_deg = 0;
    double inclination_deg = 0;
};
Tilt tilt_of(const Vec3& g);

// One sample in g: in the reference frame when a zero reference applies, else in the device frame.
struct CalibratedReading {
    Vec3 g = Vec3::Zero();
    Tilt tilt; // of g: relative to the reference when one applies
    Tilt frame_tilt; // in the device frame (after the mount matrix), whatever the reference
    bool calibrated = false; // false: the nominal scale 1/lsb_per_g, no bias
    bool referenced = false; // a zero reference applies (calib/tilt_reference.h)
};

// Calibrates in the sensor frame (g = K (h - b), or h / lsb_per_g without coefficients), rotates into
// the device frame with `mount` (iio's mount matrix), then into the reference frame with `reference`
// (a zero reference's rotation; null: none), and takes the tilt there. In that order: the mount matrix
// says which way the board sits, the reference measures what is left.
CalibratedReading read_counts(const std::array<double, 3>& counts, const Coefficients* coefficients,
    double lsb_per_g, const Eigen::Matrix3d& mount, const Eigen::Matrix3d* reference = nullptr);

} // namespace acceld::calib
