// SPDX-License-Identifier: MIT
// The reading (counts to calibrated g in the device frame, and its tilt) and the fit-to-file conversion
// shared by the daemon and `accelctl fit --output`.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/reading.h"

namespace acceld::calib {
namespace {

TEST(Reading, TiltOfTheAxes)
{
    EXPECT_NEAR(tilt_of(Vec3(0, 0, 1)).pitch_deg, 0, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(0, 0, 1)).roll_deg, 0, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(-1, 0, 0)).pitch_deg, 90, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(0, 1, 0)).roll_deg, 90, 1e-12);
    const double s = std::sqrt(0.5);
    EXPECT_NEAR(tilt_of(Vec3(-s, 0, s)).pitch_deg, 45, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(0, -s, s)).roll_deg, -45, 1e-12);
}

// The inclination is the z axis's angle from vertical, whatever the direction of the tilt: the same for a
// pure pitch, a pure roll, or both, of the same total angle; 180 upside down.
TEST(Reading, InclinationIsTheAngleOfZFromVertical)
{
    EXPECT_NEAR(tilt_of(Vec3(0, 0, 1)).inclination_deg, 0, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(0, 0, -1)).inclination_deg, 180, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(1, 0, 0)).inclination_deg, 90, 1e-12);
    const double a = 10 * std::numbers::pi / 180;
    EXPECT_NEAR(tilt_of(Vec3(-std::sin(a), 0, std::cos(a))).inclination_deg, 10, 1e-12);
    EXPECT_NEAR(tilt_of(Vec3(0, std::sin(a), std::cos(a))).inclination_deg, 10, 1e-12);
    const double s = std::sin(a) * std::sqrt(0.5);
    const Tilt both = tilt_of(Vec3(s, -s, std::cos(a)));
    EXPECT_NEAR(both.inclination_deg, 10, 1e-12);
    // Not the sum of the two angles (14.1 here): about their root sum of squares, to 0.013 degrees at 10.
    EXPECT_NEAR(both.inclination_deg, std::hypot(both.pitch_deg, both.roll_deg), 0.02);
    // Independent of |g|.
    EXPECT_NEAR(tilt_of(Vec3(0, 2 * std::sin(a), 2 * std::cos(a))).inclination_deg, 10, 1e-12);
}

TEST(Reading, NominalScaleWithoutCoefficients)
{
    const CalibratedReading r = read_counts({ 0, 0, 256 }, nullptr, 256, Eigen::Matrix3d::Identity());
    EXPECT_FALSE(r.calibrated);
    EXPECT_DOUBLE_EQ(r.g.z(), 1.0);
    EXPECT_DOUBLE_EQ(r.tilt.pitch_deg, 0);
}

// Calibrated in the sensor frame first, then rotated by the mount matrix.
TEST(Reading, CoefficientsThenMountMatrix)
{
    Coefficients c;
    c.K = Eigen::Matrix3d::Identity() / 250.0;
    c.b = Vec3(10, 0, 0);
    Eigen::Matrix3d mount;
    mount << 0, 0, 1, 0, 1, 0, -1, 0, 0; // sensor x is the device's -z, sensor z the device's x
    const CalibratedReading r = read_counts({ 260, 0, 0 }, &c, 256, mount);
    EXPECT_TRUE(r.calibrated);
    EXPECT_NEAR(r.g.x(), 0, 1e-12);
    EXPECT_NEAR(r.g.z(), -1.0, 1e-12);
    EXPECT_NEAR(r.tilt.roll_deg, 180, 1e-9);
}

TEST(FitToFile, TakesTheFitAndTheSensor)
{
    CalibrationResult fit;
    fit.method = Method::kPso;
    fit.rms = 0.004;
    fit.static_samples = 1200;
    fit.poses = 0;
    fit.units = Units::kUnknown;
    fit.coefficients.K = Eigen::Matrix3d::Identity() / 256.0;
    SensorIdentity sensor;
    sensor.bus = "/dev/i2c-3";
    sensor.devid = -1; // never read
    sensor.range_g = 4;
    const CoefficientsFile f = to_coefficients_file(fit, sensor, 0, 9);
    EXPECT_EQ(f.sensor.bus, "/dev/i2c-3");
    EXPECT_EQ(f.sensor.devid, kAdxl345Devid);
    EXPECT_EQ(f.sensor.range_g, 4);
    EXPECT_EQ(f.created, "1970-01-01T00:00:00Z");
    EXPECT_EQ(f.method, "pso");
    EXPECT_DOUBLE_EQ(f.residual_g, 0.004);
    EXPECT_EQ(f.samples, 1200u);
    EXPECT_EQ(f.poses, 9u); // the fit found none: the caller's count
    EXPECT_EQ(f.units, "counts");
    fit.poses = 14;
    fit.units = Units::kG;
    const CoefficientsFile g = to_coefficients_file(fit, sensor, 0, 9);
    EXPECT_EQ(g.poses, 14u);
    EXPECT_EQ(g.units, "g");
    EXPECT_TRUE(g.coefficients.K.isApprox(fit.coefficients.K));
}

} // namespace
} // namespace acceld::calib
