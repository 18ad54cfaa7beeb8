// SPDX-License-Identifier: MIT
// See tilt_reference.h. The angles' standard errors are the captures' count errors carried through the
// whole computation by its Jacobian (central differences), so that every step, the normalisations and
// the bisector included, is accounted for without a hand-derived formula for each method.
#include "calib/tilt_reference.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <Eigen/Geometry>

#include "calib/reading.h"

namespace acceld::calib {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double angle_between_deg(const Vec3& a, const Vec3& b)
{
    return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg;
}

// The angles a solution reports, for one set of count means: offset pitch, roll, then (reversal)
// surface pitch, roll.
struct Solution {
    Mat3 rotation = Mat3::Identity();
    Eigen::Vector4d angles = Eigen::Vector4d::Zero();
    double apart_deg = 0;
    bool valid = false;
};

Solution solve(ZeroMethod method, const std::vector<Vec3>& counts, const Coefficients* coefficients,
    double lsb_per_g, const Mat3& mount)
{
    Solution s;
    std::vector<Vec3> dirs;
    for (const auto& h : counts) {
        const Vec3 g = mount * (coefficients ? coefficients->apply(h) : Vec3(h / lsb_per_g));
        if (!(g.norm() > 0) || !g.allFinite())
            return s;
        dirs.push_back(g.normalized());
    }
    Vec3 zero = dirs[0];
    if (method == ZeroMethod::kReversal) {
        // The base's normal in the device frame: a half turn about it maps one reading onto the
        // other, so it bisects them.
        // More than 135 degrees apart is upside down: no bisector worth the name, whatever the limit.
        const Vec3 sum = dirs[0] + dirs[1];
        if (!(sum.norm() > 1e-9) || dirs[0].dot(dirs[1]) < -std::sqrt(0.5))
            return s;
        zero = sum.normalized();
        s.apart_deg = angle_between_deg(dirs[0], dirs[1]);
    }
    s.rotation = smallest_rotation(zero, Vec3::UnitZ());
    const Tilt offset = tilt_of(zero);
    s.angles[0] = offset.pitch_deg;
    s.angles[1] = offset.roll_deg;
    if (method == ZeroMethod::kReversal) {
        const Tilt surface = tilt_of(s.rotation * dirs[0]);
        s.angles[2] = surface.pitch_deg;
        s.angles[3] = surface.roll_deg;
    }
    s.valid = true;
    return s;
}

// An angle difference taken the short way round (roll is +-180 upside down).
double wrapped(double d)
{
    return std::remainder(d, 360.0);
}

} // namespace

std::string_view zero_method_name(ZeroMethod method)
{
    switch (method) {
    case ZeroMethod::kRelative:
        return "relative";
    case ZeroMethod::kLevelSurface:
        return "level_surface";
    case ZeroMethod::kReversal:
        return "reversal";
    }
    return "relative";
}

std::optional<ZeroMethod> parse_zero_method(std::string_view name)
{
    for (ZeroMethod m : { ZeroMethod::kRelative, ZeroMethod::kLevelSurface, ZeroMethod::kReversal }) {
        if (zero_method_name(m) == name)
            return m;
    }
    return std::nullopt;
}

Mat3 smallest_rotation(const Vec3& from, const Vec3& to)
{
    const Vec3 a = from.normalized();
    const Vec3 b = to.normalized();
    const Vec3 axis = a.cross(b);
    const double angle = std::atan2(axis.norm(), a.dot(b));
    if (axis.norm() > 1e-12)
        return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    if (a.dot(b) > 0)
        return Mat3::Identity();
    // Opposite: any perpendicular axis gives a smallest rotation (half a turn).
    Vec3 perpendicular = a.cross(Vec3::UnitX());
    if (perpendicular.norm() < 1e-6)
        perpendicular = a.cross(Vec3::UnitY());
    return Eigen::AngleAxisd(std::numbers::pi, perpendicular.normalized()).toRotationMatrix();
}

double reversal_turn_error(double surface_tilt, double turn_error_deg)
{
    return surface_tilt * std::abs(std::sin(turn_error_deg / 2 / kRadToDeg));
}

Result<TiltReference> solve_reference(ZeroMethod method, std::vector<StillCapture> captures,
    const Coefficients* coefficients, double lsb_per_g, const Mat3& mount, const ReferenceOptions& options)
{
    const size_t wanted = method == ZeroMethod::kReversal ? 2 : 1;
    if (captures.size() != wanted)
        return Error(EINVAL,
            std::string(zero_method_name(method)) + " takes " + std::to_string(wanted) + " capture"
                + (wanted == 1 ? "" : "s") + ", not " + std::to_string(captures.size()));
    std::vector<Vec3> counts;
    for (const auto& c : captures)
        counts.push_back(c.mean_counts);
    const Solution s = solve(method, counts, coefficients, lsb_per_g, mount);
    if (!s.valid)
        return Error(EINVAL,
            method == ZeroMethod::kReversal && counts[0].norm() > 0 && counts[1].norm() > 0
                ? "the two placements read nearly opposite directions: the device was turned upside down; "
                  "place it the same way up both times"
                : "a capture read no gravity (its counts are zero): check the sensor and capture again");
    if (method == ZeroMethod::kReversal && s.apart_deg > 2 * options.max_surface_tilt_deg) {
        char buf[400];
        std::snprintf(buf, sizeof buf,
            "the two placements are %.2f degrees apart, more than twice the greatest surface tilt accepted "
            "(%.3g degrees): the device was not turned about the vertical on the same spot (flipped, "
            "tipped onto another face, or put on another surface). Put it back on the spot of the first "
            "placement, the same face down, turned half a turn",
            s.apart_deg, options.max_surface_tilt_deg);
        return Error(EINVAL, buf);
    }

    // Standard errors: the count errors through the Jacobian of the whole solution.
    const size_t inputs = 3 * counts.size();
    Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4, static_cast<Eigen::Index>(inputs));
    Eigen::VectorXd variance = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(inputs));
    for (size_t i = 0; i < inputs; ++i) {
        const size_t c = i / 3;
        const int axis = static_cast<int>(i % 3);
        const double step = 1e-4 * std::max(1.0, counts[c].norm());
        std::vector<Vec3> up = counts, down = counts;
        up[c][axis] += step;
        down[c][axis] -= step;
        const Solution a = solve(method, up, coefficients, lsb_per_g, mount);
        const Solution b = solve(method, down, coefficients, lsb_per_g, mount);
        if (!a.valid || !b.valid)
            continue;
        for (int k = 0; k < 4; ++k)
            jac(k, static_cast<Eigen::Index>(i)) = wrapped(a.angles[k] - b.angles[k]) / (2 * step);
        const double se = captures[c].se_counts[axis];
        variance[static_cast<Eigen::Index>(i)] = se * se;
    }
    const Eigen::Vector4d angle_var = (jac.array().square().matrix() * variance);

    TiltReference r;
    r.method = method;
    r.captures = std::move(captures);
    r.rotation = s.rotation;
    r.offset = { s.angles[0], s.angles[1], std::sqrt(angle_var[0]), std::sqrt(angle_var[1]) };
    if (method == ZeroMethod::kReversal) {
        r.surface = TiltAngles { s.angles[2], s.angles[3], std::sqrt(angle_var[2]), std::sqrt(angle_var[3]) };
        r.placements_apart_deg = s.apart_deg;
    }
    return r;
}

} // namespace acceld::calib
