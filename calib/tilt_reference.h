// SPDX-License-Identifier: MIT
// The zero reference of a level (docs/LEVEL.md): from one or two still captures of raw counts, the
// rotation R that takes the device frame to the reference frame (g_ref = R g_dev, applied after the
// calibration and the mount matrix), the mounting offset and, by the reversal, the surface's tilt, each
// with its standard error. Pure: no I/O, no clock.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "calib/model.h"
#include "common/status.h"

namespace acceld::calib {

// How the zero was made.
enum class ZeroMethod {
    kRelative, // the present orientation becomes pitch = roll = 0
    kLevelSurface, // the same, on a surface known to be level: the offset is the mounting offset
    kReversal, // two placements half a turn apart on the same spot: mounting offset and surface tilt
};
std::string_view zero_method_name(ZeroMethod method); // "relative", "level_surface", "reversal"
std::optional<ZeroMethod> parse_zero_method(std::string_view name);

// One still capture: the mean of the raw counts (sensor frame, as the part gives them) and the standard
// error of each axis' mean. Kept raw so that the reference can be recomputed exactly under another
// calibration or mount matrix.
struct StillCapture {
    Vec3 mean_counts = Vec3::Zero();
    Vec3 se_counts = Vec3::Zero();
    size_t samples = 0;
    double duration_s = 0;
};

// Two angles of a direction (the project's pitch and roll, calib::tilt_of) with standard errors.
struct TiltAngles {
    double pitch_deg = 0;
    double roll_deg = 0;
    double pitch_se_deg = 0;
    double roll_se_deg = 0;
};

struct ReferenceOptions {
    // Reversal: the greatest surface tilt accepted. Two placements of a half turn on the same spot are
    // twice the surface's tilt apart; further apart, the device was flipped, moved to another surface,
    // or turned about something other than the vertical.
    double max_surface_tilt_deg = 5;
};

struct TiltReference {
    ZeroMethod method = ZeroMethod::kRelative;
    std::vector<StillCapture> captures; // one, or two (reversal: placement A, then B)
    // g_ref = rotation * g_dev: the smallest rotation (no turn about the vertical) taking the zero
    // direction in the device frame to +z.
    Mat3 rotation = Mat3::Identity();
    // The zero direction's tilt in the device frame: what the device read there. Level surface and
    // reversal: the mounting offset; relative: the orientation that now reads zero.
    TiltAngles offset;
    // Reversal: the surface's tilt seen from placement A in the reference frame (placement B reads
    // the opposite), and how far apart the two placements were.
    std::optional<TiltAngles> surface;
    double placements_apart_deg = 0;
};

// The reference from `captures` (one for kRelative and kLevelSurface, two for kReversal) under the
// calibration `coefficients` (null: the nominal 1 / lsb_per_g) and the mount matrix. Fails with EINVAL,
// in words that say what to do, when the captures are the wrong number, read no gravity, or (reversal)
// lie further apart than twice options.max_surface_tilt_deg.
Result<TiltReference> solve_reference(ZeroMethod method, std::vector<StillCapture> captures,
    const Coefficients* coefficients, double lsb_per_g, const Mat3& mount,
    const ReferenceOptions& options = {});

// The smallest rotation taking the direction `from` to the direction `to` (about their cross product);
// opposite directions turn about an axis perpendicular to both.
Mat3 smallest_rotation(const Vec3& from, const Vec3& to);

// The error a reversal whose turn was 180 + d degrees (not 180) puts on the mounting offset and on each
// surface angle, to first order: surface_tilt * sin(d / 2), in the same unit as surface_tilt.
double reversal_turn_error(double surface_tilt, double turn_error_deg);

} // namespace acceld::calib
