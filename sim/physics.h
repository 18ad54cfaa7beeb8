// SPDX-License-Identifier: MIT
// Physics of a simulated accelerometer, with no registers: how the device moves (Motion), how an
// imperfect sensor turns the specific force into counts (ErrorModel, the paper's eq. 1), and recording.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

#include "common/status.h"

namespace acceld::sim {

// ---------------------------------------------------------------------------------------------------
// Motion: the specific force the sensor feels, in g, in the ideal sensor frame. At rest it is the
// reaction to gravity, |f| = 1, +z up when the device lies flat face up: f = (0, 0, +1).
// t_ns is the time since the motion started (the simulator counts it from set_motion()).
// ---------------------------------------------------------------------------------------------------
class Motion {
public:
    virtual ~Motion() = default;

    virtual Eigen::Vector3d specific_force_g(int64_t t_ns) const = 0;

    // Ground truth: true while the device is held still.
    virtual bool is_static(int64_t t_ns) const = 0;

    // A recording played back: the raw counts to output as they are, bypassing the error model and
    // the noise. Physical motions return nullopt.
    virtual std::optional<Eigen::Vector3d> raw_counts(int64_t /*t_ns*/) const { return std::nullopt; }
};

// The specific-force direction for a pose given by the project's pitch and roll (degrees):
// pitch = atan2(-x, sqrt(y^2 + z^2)), roll = atan2(y, z); f = (-sin p, cos p sin r, cos p cos r).
Eigen::Vector3d pose_attitude(double pitch_deg, double roll_deg);

// Pitch and roll (degrees) of a specific force: calib::tilt_of, the one tilt formula.
double pitch_deg_of(const Eigen::Vector3d& f);
double roll_deg_of(const Eigen::Vector3d& f);

// Calibration poses as unit specific-force vectors, the first n (at most 26) of: the six faces in the
// paper's order "gravity along -y, -z, +x, +y, -x, +z", then the 12 edges, then the 8 corners.
// Sign convention: "gravity along v" means eq. (1)'s g, i.e. the specific force the sensor reads, is
// v. So "gravity along -z" is f = (0, 0, -1): the device lies face down (its +z axis points at the
// floor). This is the convention under which the paper's six-position equations (with the GUIDE's
// corrections, e.g. h_z1 = b_z - K32) hold.
std::vector<Eigen::Vector3d> calibration_poses(int n = 26);

// Held still in one attitude (normalised; default flat, face up).
class StillMotion final : public Motion {
public:
    explicit StillMotion(Eigen::Vector3d direction = Eigen::Vector3d::UnitZ());
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;

private:
    Eigen::Vector3d direction_;
};

// A list of attitudes, each held `hold_s`, with smooth rotations of `move_s` between them: slerp of
// the specific-force direction with a smooth-step profile, plus optional hand tremor (a sum of a few
// seeded sinusoids of amplitude `tremor_g`, 4-12 Hz) while moving. Looping moves from the last pose
// back to the first; otherwise the last pose is held for ever.
class PoseSequence final : public Motion {
public:
    struct Options {
        double hold_s = 3.0;
        double move_s = 1.5;
        bool loop = true;
        double tremor_g = 0.0;
        uint64_t tremor_seed = 1;
    };

    PoseSequence(std::vector<Eigen::Vector3d> directions, Options options);
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;

    const std::vector<Eigen::Vector3d>& directions() const { return directions_; }
    const Options& options() const { return options_; }
    // The pose index held at t_ns, or nullopt while moving.
    std::optional<size_t> pose_index_at(int64_t t_ns) const;
    // Length of one pass over every pose (including the move back to the first when looping).
    double period_s() const;

private:
    struct Phase {
        size_t index; // pose held, or the pose being left
        bool moving;
        double u; // progress of the move, 0..1
    };
    Phase phase_at(int64_t t_ns) const;
    Eigen::Vector3d tremor(int64_t t_ns, double envelope) const;

    std::vector<Eigen::Vector3d> directions_;
    Options options_;
    std::array<std::array<double, 3>, 3> tremor_freq_hz_ {};
    std::array<std::array<double, 3>, 3> tremor_phase_ {};
};

// The paper's three sweeps, each step held still: theta = 0, phi = -180..165 step 15; theta = -75..75
// step 15, phi = 0; theta = -75..75 step 15, phi = -90 (theta = pitch, phi = roll, degrees).
class TiltSweep final : public Motion {
public:
    struct Pose {
        double pitch_deg;
        double roll_deg;
    };

    explicit TiltSweep(double hold_s = 2.0, double move_s = 1.0, bool loop = true);
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;

    // The 24 + 11 + 11 poses in order.
    const std::vector<Pose>& poses() const { return poses_; }
    // The pose held at t_ns, or nullopt while moving.
    std::optional<Pose> pose_at(int64_t t_ns) const;
    double period_s() const { return sequence_.period_s(); }

    static std::vector<Pose> paper_poses();

private:
    std::vector<Pose> poses_;
    PoseSequence sequence_;
};

// Continuous rotation at a constant body rate (deg/s per axis) from `start` (normalised); the
// sensor is at the centre of rotation, so |f| = 1 throughout.
class Tumble final : public Motion {
public:
    explicit Tumble(Eigen::Vector3d rate_deg_s = Eigen::Vector3d(20.0, 35.0, 10.0),
        Eigen::Vector3d start = Eigen::Vector3d::UnitZ());
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;

private:
    Eigen::Vector3d rate_rad_s_;
    Eigen::Vector3d start_;
};

// A device standing on a surface, for the zero reference (docs/LEVEL.md): the board mounted in the
// device a little off square (the pitch and roll it reads when the device stands on a level surface,
// with no turn about its z axis), the surface tilted (the pitch and roll a perfect instrument reads on
// it at yaw 0), and the device turned by yaw_deg about the surface's normal (a reversal is half a turn).
struct Placement {
    double mount_pitch_deg = 0;
    double mount_roll_deg = 0;
    double surface_pitch_deg = 0;
    double surface_roll_deg = 0;
    double yaw_deg = 0;
};
// The specific force the board feels, in its own frame.
Eigen::Vector3d placement_force(const Placement& p);
// What a perfect instrument standing square on the surface reads at p's yaw (pitch, roll in degrees):
// the truth a zero reference should recover.
Eigen::Vector2d placement_base_tilt(const Placement& p);

// Held still at `from`, or (move_s > 0) moved smoothly to `to` over move_s, every angle with a
// smooth-step profile, with hand tremor (as PoseSequence's) while moving; then held at `to`.
class PlacementMove final : public Motion {
public:
    PlacementMove(Placement from, Placement to, double move_s = 0, double tremor_g = 0, uint64_t seed = 1);
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;
    const Placement& target() const { return to_; }

private:
    Placement from_;
    Placement to_;
    double move_s_;
    PoseSequence tremor_; // a two-pose sequence of the same direction: its tremor, nothing else
};

// A slow tilt about one axis at a constant angular rate, and back: held flat for `level_s`, then the
// pitch (or the roll) runs linearly to `peak_deg` at `rate_deg_s`, is held `peak_s`, runs back to 0 at
// the same rate, and the whole repeats (without `loop`, the peak is held for ever). The angle is the
// truth a test compares a reading or an alarm with.
class SlowTilt final : public Motion {
public:
    struct Options {
        double peak_deg = 10.0;
        double rate_deg_s = 2.0;
        double level_s = 5.0;
        double peak_s = 5.0;
        bool roll = false; // tilt in roll instead of pitch
        bool loop = true;
    };

    explicit SlowTilt(Options options);
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;

    // The pitch (or roll) at t_ns, degrees.
    double angle_deg(int64_t t_ns) const;
    // When the angle first passes `deg` (0 < deg < peak_deg) on the way up, seconds from the start.
    double up_crossing_s(double deg) const;
    // The same on the way back down.
    double down_crossing_s(double deg) const;
    double period_s() const;
    const Options& options() const { return options_; }

private:
    Options options_;
};

// One recorded raw sample: time (s) and counts per axis.
struct ReplayPoint {
    double t_s = 0.0;
    Eigen::Vector3d counts = Eigen::Vector3d::Zero();
};

// Plays recorded raw counts back at their timestamps (relative to the first one), sample-and-hold:
// at time t the newest point with t_s <= t; before the first, the first; after the last, the last.
// specific_force_g() is the counts divided by `lsb_per_g` (approximate; only for display), and the
// device is never reported static (the truth is not known).
class Replay final : public Motion {
public:
    explicit Replay(std::vector<ReplayPoint> points, double lsb_per_g = 256.0);
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override;
    bool is_static(int64_t t_ns) const override;
    std::optional<Eigen::Vector3d> raw_counts(int64_t t_ns) const override;

    size_t size() const { return points_.size(); }
    // Time of the last point relative to the first.
    double duration_s() const;
    // Index of the point held at t_ns.
    size_t index_at(int64_t t_ns) const;

private:
    std::vector<ReplayPoint> points_;
    double lsb_per_g_;
};

// ---------------------------------------------------------------------------------------------------
// ErrorModel: the paper's eq. (1), h = b + M g + n, in counts (g being the specific force, in g).
// M = [[Sx, -a4 Sy, -a5 Sz], [a1 Sx, Sy, -a6 Sz], [-a2 Sx, a3 Sy, Sz]].
// ---------------------------------------------------------------------------------------------------
struct ErrorModel {
    Eigen::Vector3d scale = Eigen::Vector3d::Constant(256.0); // Sx, Sy, Sz in LSB/g
    std::array<double, 6> installation {}; // a1..a6, radians
    Eigen::Vector3d bias = Eigen::Vector3d::Zero(); // bx, by, bz in counts
    // White noise rms per axis in counts at 100 Hz ODR; scales with sqrt(ODR / 100) because the
    // device's bandwidth is ODR / 2.
    Eigen::Vector3d noise_rms_100hz = Eigen::Vector3d::Zero();

    // The datasheet's noise, 0.75, 0.75, 1.1 LSB rms at 100 Hz and 256 LSB/g.
    static Eigen::Vector3d datasheet_noise_lsb() { return Eigen::Vector3d(0.75, 0.75, 1.1); }

    // Seeded random draws of the paper's magnitudes: scale 256 LSB/g +-5 %, |a_i| <= 0.05 rad,
    // |b| <= 40 LSB, with the datasheet noise.
    static ErrorModel paper_like(uint64_t seed);
    // A perfect sensor at `lsb_per_g`: M = S I, b = 0, no noise.
    static ErrorModel ideal(double lsb_per_g = 256.0);
    // The same model with the datasheet noise (scaled to this model's mean sensitivity), or none.
    ErrorModel with_noise(bool on = true) const;

    Eigen::Matrix3d M() const;
    // The calibration that undoes this model: g = true_K (h - true_b).
    Eigen::Matrix3d true_K() const { return M().inverse(); }
    Eigen::Vector3d true_b() const { return bias; }

    // b + M g, noise-free, unquantised.
    Eigen::Vector3d apply(const Eigen::Vector3d& g) const { return bias + M() * g; }
    // Noise rms per axis (counts) at `odr_hz`.
    Eigen::Vector3d noise_rms(double odr_hz) const;
};

// Rounds counts to integers and clips them to a full-resolution range of +-range_g (2, 4, 8 or 16;
// 10 + log2(range_g / 2) bits, e.g. -4096..4095 at 16 g). Sets *saturated when any axis clipped.
Eigen::Vector3d quantize_full_res(const Eigen::Vector3d& counts, int range_g, bool* saturated = nullptr);

// A change of the sensor's offset, as temperature and mechanical stress make it: from start_s on, each
// axis' offset moves by offset_g (in g of that axis' sensitivity) linearly over ramp_s (0: at once),
// then stays there.
struct OffsetDrift {
    Eigen::Vector3d offset_g = Eigen::Vector3d::Zero();
    double start_s = 0.0;
    double ramp_s = 0.0;
    // The fraction of offset_g reached at t_s (0 before start_s, 1 once the ramp is over).
    double progress(double t_s) const;
    // The extra offset in counts at t_s for a sensor of `scale` LSB/g per axis.
    Eigen::Vector3d counts_at(double t_s, const Eigen::Vector3d& scale) const
    {
        return progress(t_s) * offset_g.cwiseProduct(scale);
    }
};

// One recorded sample: time from the start (s), counts (integers held in doubles), the true specific
// force (g) and whether the device was still.
struct RecordedSample {
    double t_s = 0.0;
    Eigen::Vector3d counts = Eigen::Vector3d::Zero();
    Eigen::Vector3d truth_g = Eigen::Vector3d::Zero();
    bool is_static = false;
    bool saturated = false;
};

// Samples `motion` through `model` at exact ticks t = k / odr_hz for k = 0 .. floor(seconds * odr)-1,
// adding noise from a std::mt19937_64 seeded with `seed`, quantising and clipping to +-range_g at full
// resolution. A Replay motion's raw counts are taken as they are (no error model, no noise). `drift`
// moves the offset during the recording.
std::vector<RecordedSample> record(const Motion& motion, const ErrorModel& model, double odr_hz,
    double seconds, uint64_t seed, int range_g = 16, const OffsetDrift& drift = {});

// ---------------------------------------------------------------------------------------------------
// Scenarios for `acceld --simulate=NAME`.
// ---------------------------------------------------------------------------------------------------
struct Scenario {
    std::string name;
    std::string description;
    std::shared_ptr<const Motion> motion;
    ErrorModel error_model;
};

// "level" (still at `placement`: flat, face up by default), "poses" (calibration_poses(26), held 3 s,
// 1.5 s moves, looping), "sweep" (the paper's sweeps, looping), "tumble" (continuous rotation), "tilt"
// (SlowTilt's defaults: to 10 degrees of pitch at 2 degrees/s and back, looping). Every scenario uses
// ErrorModel::paper_like(seed). An unknown name is an EINVAL Error listing the valid ones.
Result<Scenario> make_scenario(std::string_view name, uint64_t seed, const Placement& placement = {});
const std::vector<std::string>& scenario_names();

} // namespace acceld::sim
