// SPDX-License-Identifier: MIT
// Method dispatch, the checks behind each refusal, and the statistics of a result.
#include "calib/calibrator.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <Eigen/Dense>

#include "calib/least_squares.h"
#include "calib/procrustes.h"
#include "calib/six_position.h"

namespace acceld::calib {
namespace {

constexpr double kStandardGravity = 9.80665;
constexpr std::array<const char*, 6> kFaceNames = { "-y", "-z", "+x", "+y", "-x", "+z" };
constexpr const char* kPoseAdvice
    = "hold the device still for about 3 s in each of at least 12 different orientations, including the six "
      "faces, moving it between them";

Error refuse(const std::string& message)
{
    return Error(kRefused, message);
}

std::string fmt(double v, int precision = 3)
{
    std::ostringstream os;
    os.precision(precision);
    os << v;
    return os.str();
}

// Greedy clustering of unit directions: a direction further than `deg` from every cluster starts one.
std::vector<Vec3> distinct_directions(const std::vector<Vec3>& dirs, double deg)
{
    const double min_cos = std::cos(deg * std::numbers::pi / 180.0);
    std::vector<Vec3> clusters;
    for (const Vec3& d : dirs) {
        const bool known = std::any_of(
            clusters.begin(), clusters.end(), [&](const Vec3& c) { return c.dot(d) >= min_cos; });
        if (!known)
            clusters.push_back(d);
    }
    return clusters;
}

// How badly the pose directions cover the sphere: the condition number of their covariance (large for a
// band or a plane), or infinity when their mean points clearly to one side (a cap or an octant, which
// leaves the centre undetermined even when the covariance looks round).
double coverage_condition(const std::vector<Vec3>& dirs)
{
    if (dirs.size() < 2)
        return std::numeric_limits<double>::infinity();
    Vec3 mean = Vec3::Zero();
    for (const Vec3& d : dirs)
        mean += d;
    mean /= static_cast<double>(dirs.size());
    if (mean.norm() > 0.5)
        return std::numeric_limits<double>::infinity();
    Mat3 cov = Mat3::Zero();
    for (const Vec3& d : dirs)
        cov += (d - mean) * (d - mean).transpose();
    cov /= static_cast<double>(dirs.size());
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
    const double lo = eig.eigenvalues().minCoeff();
    return lo > 0 ? eig.eigenvalues().maxCoeff() / lo : std::numeric_limits<double>::infinity();
}

std::string face_list(const std::array<std::optional<size_t>, 6>& faces, bool present)
{
    std::string out;
    for (size_t f = 0; f < 6; ++f)
        if (faces[f].has_value() == present)
            out += (out.empty() ? "" : ", ") + std::string(kFaceNames[f]);
    return out.empty() ? "none" : out;
}

StaticInterval interval_of(const Recording& rec, size_t begin, size_t end)
{
    StaticInterval iv;
    iv.begin = begin;
    iv.end = end;
    iv.count = end - begin;
    const Vec3 origin = rec.h[begin];
    Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
    for (size_t i = begin; i < end; ++i) {
        const Vec3 d = rec.h[i] - origin;
        sum += d;
        sq += d.cwiseProduct(d);
    }
    const double n = static_cast<double>(iv.count);
    iv.mean = origin + sum / n;
    iv.spread = (sq / n - (sum / n).cwiseProduct(sum / n)).cwiseMax(0.0).cwiseSqrt();
    return iv;
}

std::vector<Vec3> calibrated_directions(const PreparedData& data, const Coefficients& c)
{
    std::vector<Vec3> dirs;
    for (const StaticInterval& iv : data.analysis.intervals)
        dirs.push_back(c.apply(iv.mean).normalized());
    return dirs;
}

} // namespace

std::string_view method_name(Method method)
{
    switch (method) {
    case Method::kSixPosition:
        return "six-position";
    case Method::kPso:
        return "pso";
    case Method::kPso12:
        return "pso12";
    case Method::kAutomatic:
        break;
    }
    return "auto";
}

std::string_view parameter_state_name(ParameterState state)
{
    switch (state) {
    case ParameterState::kHeld:
        return "held";
    case ParameterState::kUndetermined:
        return "undetermined";
    case ParameterState::kFitted:
        break;
    }
    return "fitted";
}

std::optional<Method> parse_method(std::string_view name)
{
    for (Method m : { Method::kSixPosition, Method::kPso, Method::kPso12, Method::kAutomatic })
        if (name == method_name(m))
            return m;
    if (name == "six" || name == "sixpos" || name == "six_position")
        return Method::kSixPosition;
    return std::nullopt;
}

size_t minimum_poses(Method method, const CalibrationOptions& options)
{
    switch (method) {
    case Method::kSixPosition:
        return 6;
    case Method::kAutomatic:
        return options.min_poses_auto;
    case Method::kPso:
    case Method::kPso12:
        break;
    }
    return options.min_poses;
}

MagnitudeStats magnitude_stats(const FitPoints& points, const Coefficients& c)
{
    MagnitudeStats s;
    const size_t n = points.size();
    if (n == 0)
        return s;
    // |K (h - b)| computed twice rather than kept: two passes over the points cost less than a buffer of
    // their size, whose pages would each be a fault.
    auto magnitude = [&](size_t i) {
        const double dx = points.x[i] - c.b(0), dy = points.y[i] - c.b(1), dz = points.z[i] - c.b(2);
        const double gx = c.K(0, 0) * dx + c.K(0, 1) * dy + c.K(0, 2) * dz;
        const double gy = c.K(1, 0) * dx + c.K(1, 1) * dy + c.K(1, 2) * dz;
        const double gz = c.K(2, 0) * dx + c.K(2, 1) * dy + c.K(2, 2) * dz;
        return std::sqrt(gx * gx + gy * gy + gz * gz);
    };
    double sum = 0, sum_sq_err = 0;
    for (size_t i = 0; i < n; ++i) {
        const double m = magnitude(i);
        sum += m;
        sum_sq_err += (m - 1) * (m - 1);
    }
    s.mean = sum / static_cast<double>(n);
    double var = 0;
    for (size_t i = 0; i < n; ++i) {
        const double m = magnitude(i);
        var += (m - s.mean) * (m - s.mean);
    }
    s.std = std::sqrt(var / static_cast<double>(n));
    s.rms_error = std::sqrt(sum_sq_err / static_cast<double>(n));
    return s;
}

Result<PreparedData> prepare(const Recording& rec, const CalibrationOptions& options)
{
    PreparedData data;
    data.source = rec.source;
    data.samples = rec.size();
    auto analysis = detect_static_intervals(rec, options.detection);
    if (!analysis)
        return analysis.error();
    data.analysis = std::move(analysis.value());
    const StaticAnalysis& a = data.analysis;

    const double saturated_fraction = static_cast<double>(a.saturated) / static_cast<double>(rec.size());
    if (saturated_fraction > options.max_saturated_fraction)
        return refuse(rec.source + ": " + std::to_string(a.saturated) + " of " + std::to_string(rec.size())
            + " samples (" + fmt(100 * saturated_fraction, 2)
            + " %) sit at the ends of the range: set a larger range (e.g. +-4 g) and record again");
    if (a.saturated > 0)
        data.warnings.push_back(std::to_string(a.saturated) + " saturated samples excluded");

    if (a.intervals.empty() && rec.known_poses.empty())
        return refuse(rec.source + ": no still interval of at least " + std::to_string(a.min_length)
            + " samples found in " + std::to_string(rec.size())
            + " (the data moves throughout, e.g. a continuous rotation): " + kPoseAdvice);

    // Known poses (a guided session's captures) are the intervals, each named by the pose asked for; a
    // capture holding a saturated sample keeps the detected intervals inside it instead.
    std::vector<std::optional<Vec3>> asked(a.intervals.size());
    if (!rec.known_poses.empty()) {
        std::vector<StaticInterval> intervals;
        asked.clear();
        for (const KnownPose& k : rec.known_poses) {
            const size_t end = std::min(k.end, rec.size());
            if (k.begin >= end)
                continue;
            const bool clean
                = std::none_of(data.analysis.saturated_mask.begin() + static_cast<std::ptrdiff_t>(k.begin),
                    data.analysis.saturated_mask.begin() + static_cast<std::ptrdiff_t>(end),
                    [](bool b) { return b; });
            if (clean) {
                intervals.push_back(interval_of(rec, k.begin, end));
                asked.emplace_back(k.direction);
                continue;
            }
            for (const StaticInterval& iv : a.intervals)
                if (iv.begin >= k.begin && iv.end <= end) {
                    intervals.push_back(iv);
                    asked.emplace_back(k.direction);
                }
        }
        data.analysis.intervals = std::move(intervals);
        data.analysis.still_samples = 0;
        for (const StaticInterval& iv : data.analysis.intervals)
            data.analysis.still_samples += iv.count;
    }
    size_t still = 0;
    for (const StaticInterval& iv : a.intervals)
        still += iv.end - iv.begin;
    data.static_samples.reserve(still);
    data.means.reserve(a.intervals.size());
    for (const StaticInterval& iv : a.intervals) {
        data.means.add(iv.mean, static_cast<double>(iv.count));
        for (size_t i = iv.begin; i < iv.end; ++i)
            data.static_samples.add(rec.h[i], 1.0);
        data.static_samples.end_run();
    }
    if (a.intervals.empty())
        return refuse(rec.source + ": none of the captured poses is usable (saturated): " + kPoseAdvice);

    // A first look that needs no calibration: the sphere through the interval means (|h - c|^2 = r^2,
    // linear in c and r^2 - |c|^2), robust to the bias, to a missing face and to a pose held twice, gives
    // directions good enough to tell poses apart and to name faces (the scale factors differ by a few
    // percent, a few degrees at most). The ellipsoid fit of the means is the better start, but only where
    // nine or more distinct poses determine it: on six faces it is degenerate and names faces wrongly.
    Vec3 centre = Vec3::Zero();
    double sphere_radius = 0;
    {
        const auto m = static_cast<Eigen::Index>(a.intervals.size());
        Vec3 mean = Vec3::Zero();
        for (const StaticInterval& iv : a.intervals)
            mean += iv.mean;
        mean /= static_cast<double>(m);
        double spread = 0;
        for (const StaticInterval& iv : a.intervals)
            spread = std::max(spread, (iv.mean - mean).norm());
        spread = spread > 0 ? spread : 1.0;
        Eigen::MatrixXd A(m, 4);
        Eigen::VectorXd y(m);
        for (Eigen::Index i = 0; i < m; ++i) {
            const Vec3 q = (a.intervals[static_cast<size_t>(i)].mean - mean) / spread;
            A.row(i) << 2 * q.x(), 2 * q.y(), 2 * q.z(), 1;
            y(i) = q.squaredNorm();
        }
        const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
        const Eigen::Vector4d x = svd.solve(y);
        const double r2 = x(3) + x.head<3>().squaredNorm();
        if (m >= 4 && svd.singularValues()(3) > 1e-6 * svd.singularValues()(0) && r2 > 0) {
            centre = mean + spread * x.head<3>();
            sphere_radius = spread * std::sqrt(r2);
        } else {
            centre = mean;
            sphere_radius = spread;
        }
    }
    const Vec3 half_range = Vec3::Constant(sphere_radius);
    std::vector<Vec3> first_look;
    for (const StaticInterval& iv : a.intervals)
        first_look.push_back((iv.mean - centre).cwiseQuotient(half_range).normalized());
    const size_t first_poses = distinct_directions(first_look, options.distinct_pose_deg).size();
    if (first_poses >= options.min_poses)
        data.estimate = estimate_from_data(data.means);
    if (!data.estimate.from_ellipsoid) {
        data.estimate = InitialEstimate {};
        data.estimate.centre = centre;
        data.estimate.coefficients.b = centre;
        data.estimate.coefficients.K = half_range.cwiseInverse().asDiagonal();
        double r = 0;
        for (size_t i = 0; i < data.means.size(); ++i)
            r += data.means.w[i] * (data.means.point(i) - centre).norm();
        data.estimate.radius = r / data.means.total_weight();
    }
    for (const StaticInterval& iv : a.intervals)
        data.directions.push_back(data.estimate.coefficients.apply(iv.mean).normalized());
    data.poses = distinct_directions(data.directions, options.distinct_pose_deg).size();

    // Faces: those asked for when the recording says which pose each interval is (the longest capture of
    // each face), else the interval closest to each face axis.
    data.faces_known = std::all_of(asked.begin(), asked.end(), [](const auto& d) { return d.has_value(); })
        && !asked.empty();
    if (data.faces_known) {
        for (size_t i = 0; i < asked.size(); ++i)
            for (size_t f = 0; f < 6; ++f)
                if (asked[i]->normalized().dot(kSixFaceDirections[f]) > 0.9998
                    && (!data.faces[f] || a.intervals[i].count > a.intervals[*data.faces[f]].count))
                    data.faces[f] = i;
    } else {
        data.faces = find_six_faces(data.directions, options.face_tolerance_deg);
    }

    // Units: as given, else from the radius (1 g, 9.8 m/s^2, or counts).
    data.units = rec.units;
    const double r = data.estimate.radius;
    if (data.units == Units::kUnknown) {
        if (r > 0.5 && r < 2.0)
            data.units = Units::kG;
        else if (r > 5 && r < 20)
            data.units = Units::kMetresPerS2;
        else
            data.units = Units::kCounts;
    }
    // The "before" view: the raw values with only a nominal scale, as a user would read them.
    if (options.raw_offset) {
        data.raw_offset = *options.raw_offset;
    } else if (data.units == Units::kCounts) {
        Vec3 lo = rec.h[0], hi = rec.h[0];
        for (const Vec3& h : rec.h) {
            lo = lo.cwiseMin(h);
            hi = hi.cwiseMax(h);
        }
        // Unsigned 16-bit counts centred on 32768 (imu_tk's Xsens); signed counts centre on 0.
        const bool unsigned16 = lo.minCoeff() >= 0 && hi.maxCoeff() <= 65535
            && (data.estimate.centre.array() - 32768).abs().maxCoeff() < 16384;
        data.raw_offset = unsigned16 ? Vec3::Constant(32768) : Vec3::Zero();
    }
    if (options.nominal_per_g) {
        data.nominal_per_g = *options.nominal_per_g;
    } else if (data.units == Units::kG) {
        data.nominal_per_g = 1;
    } else if (data.units == Units::kMetresPerS2) {
        data.nominal_per_g = kStandardGravity;
    } else {
        double sum = 0;
        for (size_t i = 0; i < data.static_samples.size(); ++i)
            sum += (data.static_samples.point(i) - data.raw_offset).norm();
        data.nominal_per_g = sum / static_cast<double>(data.static_samples.size());
    }
    return data;
}

Result<CalibrationResult> fit(const PreparedData& data, const CalibrationOptions& options)
{
    const MonotonicClock fallback_clock;
    const Clock& clock = options.clock ? *options.clock : fallback_clock;
    const int64_t start_ns = clock.now_ns();

    CalibrationResult res;
    res.method = options.method;
    res.seed = options.seed;
    res.samples = data.samples;
    res.static_samples = data.static_samples.size();
    res.saturated = data.analysis.saturated;
    res.poses = data.poses;
    res.units = data.units;
    res.detection_threshold = data.analysis.threshold;
    res.detection_window = data.analysis.window;
    res.warnings = data.warnings;
    const Gauge gauge = options.method == Method::kPso12 || options.method == Method::kSixPosition
        ? Gauge::kFull
        : Gauge::kSymmetric;
    std::vector<bool> free_parameters; // empty: every parameter of the gauge is fitted
    const auto& faces = data.faces;
    res.faces_found = static_cast<int>(
        std::count_if(faces.begin(), faces.end(), [](const auto& f) { return f.has_value(); }));

    if (options.method == Method::kSixPosition) {
        if (res.faces_found < 6)
            return refuse(data.source
                + ": six-position needs a still interval on each of the six faces; found "
                + face_list(faces, true) + ", missing " + face_list(faces, false)
                + ": rest the device on each of its six faces in turn, about 3 s each");
        std::array<Vec3, 6> h;
        for (size_t f = 0; f < 6; ++f)
            h[f] = data.analysis.intervals[*faces[f]].mean;
        res.coefficients = six_position_closed_form(h);
        res.rotation_aligned = true;
        if (data.poses > 6)
            res.warnings.push_back("six-position uses 6 of the " + std::to_string(data.poses)
                + " poses; six poses overfit, prefer auto");
    } else {
        const bool automatic = options.method == Method::kAutomatic;
        const size_t needed = minimum_poses(options.method, options);
        if (data.poses < needed)
            return refuse(data.source + ": only " + std::to_string(data.poses)
                + " distinct still orientations (" + std::string(method_name(options.method))
                + " needs at least " + std::to_string(needed)
                + (automatic ? ", the six faces at the least" : "; auto fits from six")
                + "): " + kPoseAdvice);
        const std::vector<Vec3> distinct = distinct_directions(data.directions, options.distinct_pose_deg);
        const double cond = coverage_condition(distinct);
        if (!(cond <= options.max_pose_condition))
            return refuse(data.source + ": the poses cover only part of the sphere (condition number "
                + fmt(cond)
                + "): turn the device so that each axis points up and down as well as in between; "
                + kPoseAdvice);
        if (data.poses < options.recommended_poses)
            res.warnings.push_back("only " + std::to_string(data.poses) + " distinct poses; "
                + std::to_string(options.recommended_poses) + " or more generalise better");

        if (data.poses >= options.min_poses || !automatic) {
            const FitPoints& points
                = options.pso_fit_data == FitData::kIntervalMeans ? data.means : data.static_samples;
            const Bounds bounds = search_bounds(gauge, data.estimate);
            const PsoResult pso = minimize_pso(
                [&](std::span<const double> p) { return fitness(points, from_parameters(gauge, p)); }, bounds,
                options.pso, options.seed);
            res.coefficients = from_parameters(gauge, pso.best);
            res.iterations = pso.iterations;
            res.evaluations = pso.evaluations;
            if (!pso.stagnated)
                res.warnings.push_back("PSO stopped at its iteration limit before stagnating");
        } else {
            // Fewer poses than parameters: fit bias and scale, and of the cross terms only those the poses
            // determine; hold the rest. The start is the closed form when the six faces are there.
            Coefficients start = data.estimate.coefficients;
            const bool six
                = std::all_of(faces.begin(), faces.end(), [](const auto& f) { return f.has_value(); });
            const bool at_six_position = six && options.hold_cross_terms_at_six_position;
            if (six) {
                std::array<Vec3, 6> h;
                for (size_t f = 0; f < 6; ++f)
                    h[f] = data.analysis.intervals[*faces[f]].mean;
                start = six_position_closed_form(h);
            }
            std::vector<double> p = to_parameters(Gauge::kSymmetric, start);
            if (!at_six_position)
                p[6] = p[7] = p[8] = 0;
            start = from_parameters(Gauge::kSymmetric, p);
            free_parameters.assign(9, true);
            free_parameters[6] = free_parameters[7] = free_parameters[8] = false;
            // Greedily free the cross term that keeps the normal equations best conditioned, while the
            // poses outnumber the free parameters and the conditioning stays good.
            for (size_t added = 0; 6 + added < data.poses && added < 3; ++added) {
                size_t best = 0;
                double best_cond = std::numeric_limits<double>::infinity();
                for (size_t k = 6; k < 9; ++k) {
                    if (free_parameters[k])
                        continue;
                    std::vector<bool> trial = free_parameters;
                    trial[k] = true;
                    const double c = standard_errors(data.means, Gauge::kSymmetric, start, trial).condition;
                    if (c < best_cond) {
                        best_cond = c;
                        best = k;
                    }
                }
                if (!(best_cond <= options.warn_parameter_condition))
                    break;
                free_parameters[best] = true;
            }
            const std::vector<const char*> names = parameter_names(Gauge::kSymmetric);
            std::string held;
            for (size_t k = 6; k < 9; ++k)
                if (!free_parameters[k])
                    held += (held.empty() ? "" : ", ") + std::string(names[k]);
            res.held_reason = held + " held at "
                + (at_six_position ? "six-position's values (the six faces taken as square to gravity)"
                                   : "zero (no cross-axis coupling)")
                + ": " + std::to_string(data.poses)
                + " distinct poses determine only the bias, the scale factors and the cross terms freed; add "
                  "poses between the axes (edges and corners of a box) to fit all nine";
            res.warnings.push_back(res.held_reason);
            res.coefficients = start;
        }
        if (options.method == Method::kPso12)
            res.warnings.push_back(
                "pso12: the rotation of K is undetermined (the fitness sees only |K (h - b)|, its "
                "Jacobian has rank 9 of 12); magnitude is fitted, tilt is not");

        if (automatic) {
            const PolishResult lm = polish_levenberg_marquardt(
                data.static_samples, Gauge::kSymmetric, res.coefficients, 100, free_parameters);
            res.coefficients = lm.coefficients;
            res.iterations += lm.iterations;
            // Rotation onto the box frame: the six faces, else a known level pose.
            const std::vector<Vec3> dirs = calibrated_directions(data, res.coefficients);
            const auto box_faces
                = data.faces_known ? data.faces : find_six_faces(dirs, options.face_tolerance_deg);
            const bool all_faces = std::all_of(
                box_faces.begin(), box_faces.end(), [](const auto& f) { return f.has_value(); });
            std::vector<Vec3> from, to;
            std::vector<double> w;
            if (all_faces) {
                for (size_t f = 0; f < 6; ++f) {
                    from.push_back(dirs[*box_faces[f]]);
                    to.push_back(kSixFaceDirections[f]);
                    w.push_back(static_cast<double>(data.analysis.intervals[*box_faces[f]].count));
                }
            } else if (options.level_interval && *options.level_interval < dirs.size()) {
                from.push_back(dirs[*options.level_interval]);
                to.push_back(Vec3(0, 0, 1));
                w.push_back(1);
            }
            if (!from.empty()) {
                const Mat3 R = rotation_aligning(from, to, w);
                res.coefficients.K = R * res.coefficients.K;
                res.rotation_aligned = true;
                for (size_t i = 0; i < from.size() && all_faces; ++i) {
                    const double off
                        = std::acos(std::clamp((R * from[i]).dot(to[i]), -1.0, 1.0)) * 180 / std::numbers::pi;
                    if (off > 2.0)
                        res.warnings.push_back(std::string("face ") + kFaceNames[i] + " lies " + fmt(off, 2)
                            + " deg from its axis after alignment: the faces may not be square, or the table "
                              "not level");
                }
            } else {
                res.warnings.push_back(
                    "no six faces and no level pose: |g| is calibrated, the frame's rotation is the "
                    "sensor's own (symmetric K), tilt may be off by the sensor's misalignment");
            }
        }
        // The fit must not have folded the poses into part of the sphere either.
        const double cond_after = coverage_condition(
            distinct_directions(calibrated_directions(data, res.coefficients), options.distinct_pose_deg));
        if (!(cond_after <= options.max_pose_condition))
            return refuse(data.source
                + ": after fitting, the poses cover only part of the sphere (condition number "
                + fmt(cond_after) + "): " + kPoseAdvice);
    }

    // Statistics over every static sample: what the paper's fitness means.
    const MagnitudeStats after = magnitude_stats(data.static_samples, res.coefficients);
    Coefficients nominal;
    nominal.K = Mat3::Identity() / data.nominal_per_g;
    nominal.b = data.raw_offset;
    res.mag_std_before = magnitude_stats(data.static_samples, nominal).std;
    res.mag_std_after = after.std;
    res.mag_mean_after = after.mean;
    res.fitness = fitness(data.static_samples, res.coefficients);
    res.rms = std::sqrt(res.fitness);
    res.raw_per_g = 3.0 / res.coefficients.K.jacobiSvd().singularValues().sum();

    const Gauge se_gauge = options.method == Method::kPso12 || options.method == Method::kSixPosition
        ? Gauge::kFull
        : Gauge::kSymmetric;
    Coefficients se_at = res.coefficients;
    if (options.method == Method::kAutomatic) {
        // The standard errors are those of the symmetric parameters, before the rotation onto the box.
        const std::vector<double> p = to_parameters(Gauge::kSymmetric, res.coefficients);
        se_at = from_parameters(Gauge::kSymmetric, p);
    }
    const ParameterErrors se = standard_errors(data.static_samples, se_gauge, se_at, free_parameters);
    if (options.method != Method::kSixPosition && !(se.condition <= options.max_parameter_condition))
        return refuse(data.source + ": the poses leave part of K undetermined (condition number "
            + fmt(se.condition)
            + " of the fit's normal equations): add poses between the axes, e.g. resting on the "
            + "edges and corners of a box; " + kPoseAdvice);
    if (options.method != Method::kSixPosition && se.condition > options.warn_parameter_condition)
        res.warnings.push_back("some parameters are poorly determined by these poses (condition number "
            + fmt(se.condition)
            + "): poses between the axes (edges and corners of a box) make the fit generalise");
    res.parameter_condition = se.condition;
    res.standard_errors = se.standard_error;
    res.jacobian_rank = se.rank;
    res.parameters = parameter_count(se_gauge);
    res.parameter_names = parameter_names(se_gauge);
    for (size_t i = 0; i < res.parameter_names.size(); ++i)
        res.parameter_states.push_back(
            free_parameters.empty() || free_parameters[i] ? ParameterState::kFitted : ParameterState::kHeld);

    for (const StaticInterval& iv : data.analysis.intervals) {
        IntervalResidual r;
        r.begin = iv.begin;
        r.end = iv.end;
        r.count = iv.count;
        r.mean_raw = iv.mean;
        r.direction = res.coefficients.apply(iv.mean).normalized();
        res.intervals.push_back(r);
    }
    // Samples of each interval sit contiguously in static_samples, in interval order.
    size_t offset = 0;
    for (IntervalResidual& r : res.intervals) {
        double sum = 0, sq = 0;
        for (size_t i = 0; i < r.count; ++i) {
            const double m = res.coefficients.apply(data.static_samples.point(offset + i)).norm();
            sum += m;
            sq += m * m;
        }
        offset += r.count;
        const auto n = static_cast<double>(r.count);
        r.mean_magnitude = sum / n;
        r.residual = r.mean_magnitude - 1;
        r.std_magnitude = std::sqrt(std::max(0.0, sq / n - r.mean_magnitude * r.mean_magnitude));
    }
    res.elapsed_s = static_cast<double>(clock.now_ns() - start_ns) / 1e9;
    return res;
}

Result<CalibrationResult> calibrate(const Recording& recording, const CalibrationOptions& options)
{
    auto data = prepare(recording, options);
    if (!data)
        return data.error();
    return fit(data.value(), options);
}

std::vector<PhysicalError> physical_standard_errors(const CalibrationResult& fit)
{
    std::vector<bool> fitted;
    for (const ParameterState state : fit.parameter_states)
        fitted.push_back(state == ParameterState::kFitted);
    return physical_errors(fit.parameter_names, fit.standard_errors, fitted, fit.raw_per_g);
}

CoefficientsFile to_coefficients_file(const CalibrationResult& fit, const SensorIdentity& sensor,
    int64_t created_unix_s, size_t poses_if_unknown)
{
    CoefficientsFile file;
    file.sensor = sensor;
    if (file.sensor.devid < 0 && file.sensor.iio_name.empty()) // a kernel driver's device has no DEVID read
        file.sensor.devid = kAdxl345Devid;
    file.created = iso8601_utc(created_unix_s);
    file.method = std::string(method_name(fit.method));
    file.residual_g = fit.rms;
    file.samples = fit.static_samples;
    file.poses = fit.poses > 0 ? fit.poses : poses_if_unknown;
    file.units = std::string(units_name(fit.units == Units::kUnknown ? Units::kCounts : fit.units));
    file.coefficients = fit.coefficients;
    file.standard_errors = physical_standard_errors(fit);
    return file;
}

} // namespace acceld::calib
