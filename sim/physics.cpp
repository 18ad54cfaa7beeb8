// SPDX-License-Identifier: MIT
// Motions, the paper's error model, recording and the demo scenarios of the simulated ADXL345.
#include "sim/physics.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <numbers>
#include <random>

#include "calib/reading.h"

namespace acceld::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

double seconds_of(int64_t t_ns)
{
    return static_cast<double>(t_ns) * 1e-9;
}

double smooth_step(double u)
{
    u = std::clamp(u, 0.0, 1.0);
    return u * u * (3.0 - 2.0 * u);
}

// Spherical interpolation between unit vectors; antipodal ends turn about any perpendicular axis.
Eigen::Vector3d slerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s)
{
    const double cos_angle = std::clamp(a.dot(b), -1.0, 1.0);
    const double angle = std::acos(cos_angle);
    if (angle < 1e-9)
        return a;
    Eigen::Vector3d axis = a.cross(b);
    if (axis.norm() < 1e-9) {
        axis = a.cross(Eigen::Vector3d::UnitX());
        if (axis.norm() < 1e-6)
            axis = a.cross(Eigen::Vector3d::UnitY());
    }
    return Eigen::AngleAxisd(angle * s, axis.normalized()) * a;
}

Eigen::Vector3d normalized_or_up(const Eigen::Vector3d& v)
{
    return v.norm() > 1e-12 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d::UnitZ();
}

int64_t ns_of(double s)
{
    return static_cast<int64_t>(std::llround(s * 1e9));
}

} // namespace

Eigen::Vector3d pose_attitude(double pitch_deg, double roll_deg)
{
    const double p = pitch_deg * kDegToRad;
    const double r = roll_deg * kDegToRad;
    return { -std::sin(p), std::cos(p) * std::sin(r), std::cos(p) * std::cos(r) };
}

double pitch_deg_of(const Eigen::Vector3d& f)
{
    return calib::tilt_of(f).pitch_deg;
}

double roll_deg_of(const Eigen::Vector3d& f)
{
    return calib::tilt_of(f).roll_deg;
}

std::vector<Eigen::Vector3d> calibration_poses(int n)
{
    std::vector<Eigen::Vector3d> poses = {
        -Eigen::Vector3d::UnitY(),
        -Eigen::Vector3d::UnitZ(),
        Eigen::Vector3d::UnitX(),
        Eigen::Vector3d::UnitY(),
        -Eigen::Vector3d::UnitX(),
        Eigen::Vector3d::UnitZ(),
    };
    // Edges: two axes non-zero.
    for (int zero_axis = 0; zero_axis < 3; ++zero_axis) {
        for (int sa : { 1, -1 }) {
            for (int sb : { 1, -1 }) {
                Eigen::Vector3d v = Eigen::Vector3d::Zero();
                const int a = (zero_axis + 1) % 3;
                const int b = (zero_axis + 2) % 3;
                v[a] = sa;
                v[b] = sb;
                poses.push_back(v.normalized());
            }
        }
    }
    for (int sx : { 1, -1 })
        for (int sy : { 1, -1 })
            for (int sz : { 1, -1 })
                poses.push_back(Eigen::Vector3d(sx, sy, sz).normalized());
    poses.resize(static_cast<size_t>(std::clamp(n, 0, 26)));
    return poses;
}

// --- StillMotion --------------------------------------------------------------------------------

StillMotion::StillMotion(Eigen::Vector3d direction)
    : direction_(normalized_or_up(direction))
{
}

Eigen::Vector3d StillMotion::specific_force_g(int64_t) const
{
    return direction_;
}
bool StillMotion::is_static(int64_t) const
{
    return true;
}

// --- PoseSequence -------------------------------------------------------------------------------

PoseSequence::PoseSequence(std::vector<Eigen::Vector3d> directions, Options options)
    : directions_(std::move(directions))
    , options_(options)
{
    if (directions_.empty())
        directions_.push_back(Eigen::Vector3d::UnitZ());
    for (auto& d : directions_)
        d = normalized_or_up(d);
    options_.hold_s = std::max(0.0, options_.hold_s);
    options_.move_s = std::max(0.0, options_.move_s);
    std::mt19937_64 rng(options_.tremor_seed);
    std::uniform_real_distribution<double> freq(4.0, 12.0);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
    for (auto& axis : tremor_freq_hz_)
        for (double& f : axis)
            f = freq(rng);
    for (auto& axis : tremor_phase_)
        for (double& p : axis)
            p = phase(rng);
}

double PoseSequence::period_s() const
{
    const double n = static_cast<double>(directions_.size());
    const double moves = options_.loop ? n : n - 1.0;
    return n * options_.hold_s + moves * options_.move_s;
}

PoseSequence::Phase PoseSequence::phase_at(int64_t t_ns) const
{
    const size_t n = directions_.size();
    const double step = options_.hold_s + options_.move_s;
    double t = std::max(0.0, seconds_of(t_ns));
    if (options_.loop) {
        const double period = period_s();
        if (period <= 0.0)
            return { 0, false, 0.0 };
        t = std::fmod(t, period);
    }
    if (step <= 0.0)
        return { options_.loop ? 0 : n - 1, false, 0.0 };
    size_t index = static_cast<size_t>(std::floor(t / step));
    if (!options_.loop && index >= n - 1)
        return { n - 1, false, 0.0 };
    index = std::min(index, n - 1);
    const double in_step = t - static_cast<double>(index) * step;
    if (in_step < options_.hold_s)
        return { index, false, 0.0 };
    return { index, true, options_.move_s > 0.0 ? (in_step - options_.hold_s) / options_.move_s : 1.0 };
}

Eigen::Vector3d PoseSequence::tremor(int64_t t_ns, double envelope) const
{
    if (options_.tremor_g <= 0.0 || envelope <= 0.0)
        return Eigen::Vector3d::Zero();
    const double t = seconds_of(t_ns);
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    for (int axis = 0; axis < 3; ++axis) {
        double sum = 0.0;
        for (int k = 0; k < 3; ++k) {
            const size_t a = static_cast<size_t>(axis);
            const size_t kk = static_cast<size_t>(k);
            sum += std::sin(2.0 * std::numbers::pi * tremor_freq_hz_[a][kk] * t + tremor_phase_[a][kk]);
        }
        out[axis] = options_.tremor_g * envelope * sum / 3.0;
    }
    return out;
}

Eigen::Vector3d PoseSequence::specific_force_g(int64_t t_ns) const
{
    const Phase phase = phase_at(t_ns);
    const Eigen::Vector3d& from = directions_[phase.index];
    if (!phase.moving)
        return from;
    const Eigen::Vector3d& to = directions_[(phase.index + 1) % directions_.size()];
    const Eigen::Vector3d attitude = slerp(from, to, smooth_step(phase.u));
    // The tremor fades in and out so that the force is continuous at both ends of the move.
    return attitude + tremor(t_ns, std::sin(std::numbers::pi * phase.u));
}

bool PoseSequence::is_static(int64_t t_ns) const
{
    return !phase_at(t_ns).moving;
}

std::optional<size_t> PoseSequence::pose_index_at(int64_t t_ns) const
{
    const Phase phase = phase_at(t_ns);
    if (phase.moving)
        return std::nullopt;
    return phase.index;
}

// --- TiltSweep ----------------------------------------------------------------------------------

std::vector<TiltSweep::Pose> TiltSweep::paper_poses()
{
    std::vector<Pose> poses;
    for (int phi = -180; phi <= 165; phi += 15)
        poses.push_back({ 0.0, static_cast<double>(phi) });
    for (int theta = -75; theta <= 75; theta += 15)
        poses.push_back({ static_cast<double>(theta), 0.0 });
    for (int theta = -75; theta <= 75; theta += 15)
        poses.push_back({ static_cast<double>(theta), -90.0 });
    return poses;
}

namespace {
std::vector<Eigen::Vector3d> directions_of(const std::vector<TiltSweep::Pose>& poses)
{
    std::vector<Eigen::Vector3d> out;
    out.reserve(poses.size());
    for (const auto& p : poses)
        out.push_back(pose_attitude(p.pitch_deg, p.roll_deg));
    return out;
}
} // namespace

TiltSweep::TiltSweep(double hold_s, double move_s, bool loop)
    : poses_(paper_poses())
    , sequence_(directions_of(poses_), PoseSequence::Options { hold_s, move_s, loop, 0.0, 1 })
{
}

Eigen::Vector3d TiltSweep::specific_force_g(int64_t t_ns) const
{
    return sequence_.specific_force_g(t_ns);
}
bool TiltSweep::is_static(int64_t t_ns) const
{
    return sequence_.is_static(t_ns);
}

std::optional<TiltSweep::Pose> TiltSweep::pose_at(int64_t t_ns) const
{
    const auto index = sequence_.pose_index_at(t_ns);
    if (!index)
        return std::nullopt;
    return poses_[*index];
}

// --- Tumble -------------------------------------------------------------------------------------

Tumble::Tumble(Eigen::Vector3d rate_deg_s, Eigen::Vector3d start)
    : rate_rad_s_(rate_deg_s * kDegToRad)
    , start_(normalized_or_up(start))
{
}

Eigen::Vector3d Tumble::specific_force_g(int64_t t_ns) const
{
    // The body turns at omega; the world's "up", seen from the body, turns at -omega.
    const double rate = rate_rad_s_.norm();
    if (rate < 1e-12)
        return start_;
    return Eigen::AngleAxisd(-rate * seconds_of(t_ns), rate_rad_s_ / rate) * start_;
}

bool Tumble::is_static(int64_t) const
{
    return rate_rad_s_.norm() < 1e-12;
}

// --- Placement ----------------------------------------------------------------------------------

Eigen::Vector3d placement_force(const Placement& p)
{
    // The vertical in the base's frame: the surface's tilt, turned by -yaw as the base turns by +yaw.
    const Eigen::Vector3d base_up = Eigen::AngleAxisd(-p.yaw_deg * kDegToRad, Eigen::Vector3d::UnitZ())
        * pose_attitude(p.surface_pitch_deg, p.surface_roll_deg);
    // The board: tilted from the base by the rotation about a horizontal axis that takes the base's
    // normal to what the board reads on a level surface.
    const Eigen::Vector3d mount_up = pose_attitude(p.mount_pitch_deg, p.mount_roll_deg);
    const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(mount_up);
    // Square (no rotation), or upside down (half a turn about y, as pose_attitude's pitch of 180).
    const Eigen::Matrix3d base_to_board = axis.norm() < 1e-15
        ? (mount_up.z() > 0
                ? Eigen::Matrix3d::Identity()
                : Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitY()).toRotationMatrix())
        : Eigen::AngleAxisd(std::atan2(axis.norm(), mount_up.z()), axis.normalized()).toRotationMatrix();
    return base_to_board * base_up;
}

Eigen::Vector2d placement_base_tilt(const Placement& p)
{
    Placement square = p;
    square.mount_pitch_deg = 0;
    square.mount_roll_deg = 0;
    const calib::Tilt t = calib::tilt_of(placement_force(square));
    return { t.pitch_deg, t.roll_deg };
}

PlacementMove::PlacementMove(Placement from, Placement to, double move_s, double tremor_g, uint64_t seed)
    : from_(from)
    , to_(to)
    , move_s_(std::max(0.0, move_s))
    , tremor_({ Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ() },
          PoseSequence::Options { 0.0, std::max(move_s_, 1e-9), false, tremor_g, seed })
{
}

Eigen::Vector3d PlacementMove::specific_force_g(int64_t t_ns) const
{
    const double t = seconds_of(t_ns);
    if (move_s_ <= 0.0 || t >= move_s_)
        return placement_force(to_);
    const double u = smooth_step(t / move_s_);
    const auto mix = [u](double a, double b) { return a + (b - a) * u; };
    const Placement now { mix(from_.mount_pitch_deg, to_.mount_pitch_deg),
        mix(from_.mount_roll_deg, to_.mount_roll_deg), mix(from_.surface_pitch_deg, to_.surface_pitch_deg),
        mix(from_.surface_roll_deg, to_.surface_roll_deg), mix(from_.yaw_deg, to_.yaw_deg) };
    return placement_force(now) + (tremor_.specific_force_g(t_ns) - Eigen::Vector3d::UnitZ());
}

bool PlacementMove::is_static(int64_t t_ns) const
{
    return move_s_ <= 0.0 || seconds_of(t_ns) >= move_s_;
}

// --- SlowTilt -----------------------------------------------------------------------------------

SlowTilt::SlowTilt(Options options)
    : options_(options)
{
    options_.peak_deg = std::clamp(options_.peak_deg, -90.0, 90.0);
    options_.rate_deg_s = std::max(std::abs(options_.rate_deg_s), 1e-6);
    options_.level_s = std::max(0.0, options_.level_s);
    options_.peak_s = std::max(0.0, options_.peak_s);
}

double SlowTilt::period_s() const
{
    return options_.level_s + options_.peak_s + 2 * std::abs(options_.peak_deg) / options_.rate_deg_s;
}

double SlowTilt::angle_deg(int64_t t_ns) const
{
    const double ramp_s = std::abs(options_.peak_deg) / options_.rate_deg_s;
    double t = seconds_of(t_ns);
    if (options_.loop)
        t = std::fmod(std::max(t, 0.0), period_s());
    const double sign = options_.peak_deg < 0 ? -1.0 : 1.0;
    if (t < options_.level_s)
        return 0.0;
    t -= options_.level_s;
    if (t < ramp_s)
        return sign * options_.rate_deg_s * t;
    t -= ramp_s;
    if (t < options_.peak_s || !options_.loop)
        return options_.peak_deg;
    t -= options_.peak_s;
    if (t < ramp_s)
        return options_.peak_deg - sign * options_.rate_deg_s * t;
    return 0.0;
}

double SlowTilt::up_crossing_s(double deg) const
{
    return options_.level_s + std::abs(deg) / options_.rate_deg_s;
}

double SlowTilt::down_crossing_s(double deg) const
{
    const double ramp_s = std::abs(options_.peak_deg) / options_.rate_deg_s;
    return options_.level_s + ramp_s + options_.peak_s
        + (std::abs(options_.peak_deg) - std::abs(deg)) / options_.rate_deg_s;
}

Eigen::Vector3d SlowTilt::specific_force_g(int64_t t_ns) const
{
    const double a = angle_deg(t_ns);
    return options_.roll ? pose_attitude(0.0, a) : pose_attitude(a, 0.0);
}

bool SlowTilt::is_static(int64_t t_ns) const
{
    const double ramp_s = std::abs(options_.peak_deg) / options_.rate_deg_s;
    double t = seconds_of(t_ns);
    if (options_.loop)
        t = std::fmod(std::max(t, 0.0), period_s());
    const double up_end = options_.level_s + ramp_s;
    const double down_start = up_end + options_.peak_s;
    return t < options_.level_s || (t >= up_end && (t < down_start || !options_.loop))
        || t >= down_start + ramp_s;
}

// --- Replay -------------------------------------------------------------------------------------

Replay::Replay(std::vector<ReplayPoint> points, double lsb_per_g)
    : points_(std::move(points))
    , lsb_per_g_(lsb_per_g > 0.0 ? lsb_per_g : 256.0)
{
    std::stable_sort(points_.begin(), points_.end(),
        [](const ReplayPoint& a, const ReplayPoint& b) { return a.t_s < b.t_s; });
    if (!points_.empty()) {
        const double t0 = points_.front().t_s;
        for (auto& p : points_)
            p.t_s -= t0;
    }
}

double Replay::duration_s() const
{
    return points_.empty() ? 0.0 : points_.back().t_s;
}

size_t Replay::index_at(int64_t t_ns) const
{
    if (points_.empty())
        return 0;
    const double t = seconds_of(t_ns);
    // First point later than t; the one before it is held (with a nanosecond of slack for rounding).
    const auto later = std::upper_bound(points_.begin(), points_.end(), t + 1e-10,
        [](double value, const ReplayPoint& p) { return value < p.t_s; });
    if (later == points_.begin())
        return 0;
    return static_cast<size_t>(later - points_.begin()) - 1;
}

std::optional<Eigen::Vector3d> Replay::raw_counts(int64_t t_ns) const
{
    if (points_.empty())
        return Eigen::Vector3d::Zero();
    return points_[index_at(t_ns)].counts;
}

Eigen::Vector3d Replay::specific_force_g(int64_t t_ns) const
{
    return *raw_counts(t_ns) / lsb_per_g_;
}
bool Replay::is_static(int64_t) const
{
    return false;
}

// --- ErrorModel ---------------------------------------------------------------------------------

ErrorModel ErrorModel::paper_like(uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> scale(256.0 * 0.95, 256.0 * 1.05);
    std::uniform_real_distribution<double> angle(-0.05, 0.05);
    std::uniform_real_distribution<double> bias(-40.0, 40.0);
    ErrorModel m;
    for (int i = 0; i < 3; ++i)
        m.scale[i] = scale(rng);
    for (double& a : m.installation)
        a = angle(rng);
    for (int i = 0; i < 3; ++i)
        m.bias[i] = bias(rng);
    m.noise_rms_100hz = datasheet_noise_lsb();
    return m;
}

ErrorModel ErrorModel::ideal(double lsb_per_g)
{
    ErrorModel m;
    m.scale = Eigen::Vector3d::Constant(lsb_per_g);
    return m;
}

ErrorModel ErrorModel::with_noise(bool on) const
{
    ErrorModel m = *this;
    m.noise_rms_100hz = on ? Eigen::Vector3d(datasheet_noise_lsb() * (scale.mean() / 256.0))
                           : Eigen::Vector3d(Eigen::Vector3d::Zero());
    return m;
}

Eigen::Matrix3d ErrorModel::M() const
{
    const double sx = scale.x(), sy = scale.y(), sz = scale.z();
    const auto& a = installation;
    Eigen::Matrix3d m;
    m << sx, -a[3] * sy, -a[4] * sz, //
        a[0] * sx, sy, -a[5] * sz, //
        -a[1] * sx, a[2] * sy, sz;
    return m;
}

Eigen::Vector3d ErrorModel::noise_rms(double odr_hz) const
{
    return noise_rms_100hz * std::sqrt(std::max(odr_hz, 0.0) / 100.0);
}

Eigen::Vector3d quantize_full_res(const Eigen::Vector3d& counts, int range_g, bool* saturated)
{
    int range_code = 3;
    if (range_g <= 2)
        range_code = 0;
    else if (range_g <= 4)
        range_code = 1;
    else if (range_g <= 8)
        range_code = 2;
    const double hi = static_cast<double>((1 << (9 + range_code)) - 1);
    const double lo = -static_cast<double>(1 << (9 + range_code));
    bool clipped = false;
    Eigen::Vector3d out;
    for (int i = 0; i < 3; ++i) {
        const double r = std::round(counts[i]);
        out[i] = std::clamp(r, lo, hi);
        clipped = clipped || out[i] != r;
    }
    if (saturated)
        *saturated = clipped;
    return out;
}

double OffsetDrift::progress(double t_s) const
{
    if (t_s < start_s)
        return 0.0;
    if (ramp_s <= 0.0)
        return 1.0;
    return std::min(1.0, (t_s - start_s) / ramp_s);
}

std::vector<RecordedSample> record(const Motion& motion, const ErrorModel& model, double odr_hz,
    double seconds, uint64_t seed, int range_g, const OffsetDrift& drift)
{
    std::vector<RecordedSample> out;
    if (odr_hz <= 0.0 || seconds <= 0.0)
        return out;
    const auto n = static_cast<size_t>(std::floor(seconds * odr_hz + 1e-9));
    out.reserve(n);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    const Eigen::Vector3d sigma = model.noise_rms(odr_hz);
    const Eigen::Matrix3d m = model.M();
    for (size_t k = 0; k < n; ++k) {
        RecordedSample s;
        s.t_s = static_cast<double>(k) / odr_hz;
        const int64_t t_ns = ns_of(s.t_s);
        s.truth_g = motion.specific_force_g(t_ns);
        s.is_static = motion.is_static(t_ns);
        Eigen::Vector3d h;
        if (const auto raw = motion.raw_counts(t_ns)) {
            h = *raw;
        } else {
            h = model.bias + m * s.truth_g + drift.counts_at(s.t_s, model.scale);
            for (int i = 0; i < 3; ++i)
                h[i] += sigma[i] * normal(rng);
        }
        s.counts = quantize_full_res(h, range_g, &s.saturated);
        out.push_back(s);
    }
    return out;
}

// --- Scenarios ----------------------------------------------------------------------------------

const std::vector<std::string>& scenario_names()
{
    static const std::vector<std::string> names = { "level", "poses", "sweep", "tumble", "tilt" };
    return names;
}

Result<Scenario> make_scenario(std::string_view name, uint64_t seed, const Placement& placement)
{
    Scenario s;
    s.name = std::string(name);
    s.error_model = ErrorModel::paper_like(seed);
    if (name == "level") {
        s.description = "held still, flat and face up (or as [simulation] places it)";
        s.motion = std::make_shared<PlacementMove>(placement, placement);
    } else if (name == "poses") {
        s.description
            = "the 26 calibration poses (faces, edges, corners), 3 s each with 1.5 s moves, looping";
        s.motion = std::make_shared<PoseSequence>(
            calibration_poses(26), PoseSequence::Options { 3.0, 1.5, true, 0.02, seed });
    } else if (name == "sweep") {
        s.description = "the paper's three pitch/roll sweeps, 2 s per step, looping";
        s.motion = std::make_shared<TiltSweep>(2.0, 1.0, true);
    } else if (name == "tumble") {
        s.description = "continuous rotation about a skew axis";
        s.motion = std::make_shared<Tumble>();
    } else if (name == "tilt") {
        s.description
            = "a slow tilt to 10 degrees of pitch at 2 degrees/s and back, 5 s at each end, looping";
        s.motion = std::make_shared<SlowTilt>(SlowTilt::Options {});
    } else {
        std::string valid;
        for (const auto& n : scenario_names())
            valid += (valid.empty() ? "" : ", ") + n;
        return Error(
            EINVAL, "unknown simulation scenario '" + std::string(name) + "' (valid: " + valid + ")");
    }
    return s;
}

} // namespace acceld::sim
