// SPDX-License-Identifier: MIT
// Overlapping Allan deviation from the cumulative sum, and the slope-line readings of IEEE Std 1293.
#include "calib/allan_deviation.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace acceld::calib {
namespace {

constexpr double kStandardGravity = 9.80665;
// Readings use only points with at least this many independent clusters (about 27 % uncertainty).
constexpr size_t kMinReadingClusters = 8;

// Slope of log adev against log tau by least squares over the points i - half .. i + half.
std::vector<double> local_slopes(const std::vector<AllanPoint>& c, size_t half)
{
    std::vector<double> s(c.size(), 0.0);
    for (size_t i = 0; i < c.size(); ++i) {
        const size_t lo = i >= half ? i - half : 0;
        const size_t hi = std::min(c.size() - 1, i + half);
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        const double k = static_cast<double>(hi - lo + 1);
        for (size_t j = lo; j <= hi; ++j) {
            const double x = std::log(c[j].tau_s), y = std::log(std::max(c[j].adev, 1e-300));
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        const double d = k * sxx - sx * sx;
        s[i] = d > 0 ? (k * sxy - sx * sy) / d : 0.0;
    }
    return s;
}

// The first run of points in [from, to) whose slope comes within `enter` of `target` and stays within
// `stay` of it: [begin, end), or begin == end when there is none.
std::pair<size_t, size_t> slope_run(
    const std::vector<double>& slopes, size_t from, size_t to, double target, double enter, double stay)
{
    for (size_t i = from; i < to; ++i) {
        if (std::abs(slopes[i] - target) > enter)
            continue;
        size_t j = i;
        while (j < to && std::abs(slopes[j] - target) <= stay)
            ++j;
        return { i, j };
    }
    return { to, to };
}

// Fits log adev = log(value) + slope * log(tau / tau_ref) with the slope fixed, weighted by each
// point's clusters; `adjust` maps a point to the deviation attributed to the term read.
template <typename Adjust>
NoiseFigure fixed_slope_line(
    const std::vector<AllanPoint>& c, size_t begin, size_t end, double slope, double tau_ref, Adjust adjust)
{
    NoiseFigure f;
    double sw = 0, swy = 0, best = 1;
    for (size_t i = begin; i < end; ++i) {
        const double a = adjust(c[i]);
        if (!(a > 0))
            continue;
        const double w = 2.0 * (static_cast<double>(c[i].clusters) - 1.0);
        sw += w;
        swy += w * (std::log(a) - slope * std::log(c[i].tau_s / tau_ref));
        best = std::min(best, c[i].error_fraction);
        ++f.points;
    }
    if (f.points == 0)
        return f;
    f.value = std::exp(swy / sw);
    f.tau_lo_s = c[begin].tau_s;
    f.tau_hi_s = c[end - 1].tau_s;
    f.error_fraction = best;
    return f;
}

std::string fixed(double v, int digits)
{
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

} // namespace

Result<std::vector<AllanPoint>> overlapping_allan_deviation(
    std::span<const double> values, double rate_hz, int points_per_decade)
{
    const size_t n = values.size();
    if (n < 3)
        return Error(EINVAL, "Allan deviation: " + std::to_string(n) + " samples, at least 3 needed");
    if (!(rate_hz > 0))
        return Error(EINVAL, "Allan deviation: the sample rate must be positive");
    points_per_decade = std::clamp(points_per_decade, 1, 100);
    const double tau0 = 1.0 / rate_hz;
    // theta[k]: the integral of the series up to sample k, about its mean (conditioning).
    double mean = 0;
    for (double v : values)
        mean += v;
    mean /= static_cast<double>(n);
    std::vector<double> theta(n + 1, 0.0);
    for (size_t i = 0; i < n; ++i)
        theta[i + 1] = theta[i] + (values[i] - mean) * tau0;

    std::vector<AllanPoint> out;
    const size_t m_max = (n - 1) / 2;
    size_t last = 0;
    for (int k = 0;; ++k) {
        const double mf = std::pow(10.0, static_cast<double>(k) / points_per_decade);
        const auto m = static_cast<size_t>(std::floor(mf + 1e-9));
        if (m > m_max)
            break;
        if (m == last)
            continue;
        last = m;
        const size_t terms = n + 1 - 2 * m;
        double sum = 0;
        for (size_t j = 0; j < terms; ++j) {
            const double d = theta[j + 2 * m] - 2.0 * theta[j + m] + theta[j];
            sum += d * d;
        }
        const double tau = static_cast<double>(m) * tau0;
        AllanPoint p;
        p.tau_s = tau;
        p.adev = std::sqrt(sum / (2.0 * tau * tau * static_cast<double>(terms)));
        p.clusters = n / m;
        p.error_fraction = 1.0 / std::sqrt(2.0 * std::max(1.0, static_cast<double>(p.clusters) - 1.0));
        out.push_back(p);
    }
    return out;
}

AxisNoise read_noise_figures(std::vector<AllanPoint> curve, double sample_rms)
{
    AxisNoise a;
    a.curve = std::move(curve);
    a.sample_rms = sample_rms;
    const auto& c = a.curve;
    // Readings only where the curve is well determined.
    size_t usable = 0;
    while (usable < c.size() && c[usable].clusters >= kMinReadingClusters)
        ++usable;
    if (usable < 2)
        return a;
    const std::vector<double> slopes = local_slopes(c, 2);

    // White noise: the first stretch with slope -1/2, read at tau = 1 s.
    const auto [wb, we] = slope_run(slopes, 0, usable, -0.5, 0.1, 0.15);
    if (wb < we)
        a.noise_density = fixed_slope_line(c, wb, we, -0.5, 1.0, [](const AllanPoint& p) { return p.adev; });

    // The floor: the lowest point, and the points around it within 10 % of it.
    size_t lo = 0;
    for (size_t i = 1; i < usable; ++i)
        if (c[i].adev < c[lo].adev)
            lo = i;
    size_t fb = lo, fe = lo + 1;
    while (fb > 0 && c[fb - 1].adev <= 1.1 * c[lo].adev)
        --fb;
    while (fe < usable && c[fe].adev <= 1.1 * c[lo].adev)
        ++fe;
    a.bias_instability.value = c[lo].adev / kBiasInstabilityFactor;
    // Still falling at the longest reliable tau: the floor lies further out, below this.
    a.bias_instability.bound = lo + 1 == usable;
    a.bias_instability.tau_lo_s = c[fb].tau_s;
    a.bias_instability.tau_hi_s = c[fe - 1].tau_s;
    a.bias_instability.points = fe - fb;
    a.bias_instability.error_fraction = c[lo].error_fraction;
    a.floor_tau_s = c[lo].tau_s;

    // Random walk: a stretch with slope +1/2 after the floor, read at tau = 3 s. The white noise line,
    // when there is one, is taken out of each point first (the two add in variance).
    // The slope is looked for on that remainder too, so the bend where the lines cross does not hide it.
    const double white = a.noise_density.value.value_or(0.0);
    auto without_white = [white](const AllanPoint& p) {
        const double v = p.adev * p.adev - white * white / p.tau_s;
        return v > 0 ? std::sqrt(v) : 0.0;
    };
    std::vector<AllanPoint> remainder = c;
    for (auto& p : remainder)
        p.adev = without_white(p);
    const std::vector<double> rest_slopes = local_slopes(remainder, 2);
    const auto [rb, re] = slope_run(rest_slopes, lo, usable, 0.5, 0.15, 0.3);
    if (rb < re)
        a.random_walk = fixed_slope_line(c, rb, re, 0.5, 3.0, without_white);
    if (!a.random_walk.value) {
        // Not seen: adev(tau) >= K sqrt(tau / 3) at every tau, so the longest reliable tau bounds it.
        const AllanPoint& p = c[usable - 1];
        a.random_walk = NoiseFigure {};
        a.random_walk.value = p.adev * std::sqrt(3.0 / p.tau_s);
        a.random_walk.bound = true;
        a.random_walk.tau_lo_s = a.random_walk.tau_hi_s = p.tau_s;
        a.random_walk.points = 1;
        a.random_walk.error_fraction = p.error_fraction;
    }
    return a;
}

Result<NoiseAnalysis> analyse_noise(const Recording& rec, const NoiseOptions& options)
{
    NoiseAnalysis out;
    out.source = rec.source;
    out.samples = rec.size();
    out.units = rec.units;
    const size_t n = rec.size();
    constexpr size_t kMinSamples = 100;
    if (n < kMinSamples) {
        // Said in time at the recording's own rate: at 1 Hz output a device may sample at 3.125 Hz.
        std::string hint;
        if (rec.has_time() && n >= 2 && rec.t.back() > rec.t.front()) {
            const double rate = static_cast<double>(n - 1) / (rec.t.back() - rec.t.front());
            hint = ": record at least " + fixed(std::ceil(static_cast<double>(kMinSamples) / rate - 1e-6), 0)
                + " s at its " + fixed(rate, 3) + " Hz";
        }
        return Error(EINVAL,
            rec.source + ": " + std::to_string(n) + " samples, fewer than the " + std::to_string(kMinSamples)
                + " an Allan deviation needs" + hint);
    }

    if (rec.has_time()) {
        const double span = rec.t.back() - rec.t.front();
        if (!(span > 0))
            return Error(EINVAL, rec.source + ": the timestamps do not advance");
        out.rate_hz = static_cast<double>(n - 1) / span;
        // The Allan deviation assumes uniform sampling: count the holes.
        std::vector<double> dt;
        dt.reserve(n - 1);
        for (size_t i = 1; i < n; ++i)
            dt.push_back(rec.t[i] - rec.t[i - 1]);
        std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
        const double median = dt[dt.size() / 2];
        // The rate is the mean of the intervals that are not holes, not 1 / median: timestamps
        // written to the microsecond make 312.5 us intervals 312 or 313, and a median of those is
        // 0.16 % off at 3200 Hz.
        size_t holes = 0, regular = 0;
        double regular_s = 0;
        for (size_t i = 1; i < n; ++i) {
            const double step = rec.t[i] - rec.t[i - 1];
            if (step > 1.5 * median) {
                ++holes;
            } else {
                ++regular;
                regular_s += step;
            }
        }
        if (regular > 0 && regular_s > 0)
            out.rate_hz = static_cast<double>(regular) / regular_s;
        if (holes > 0)
            out.warnings.push_back(std::to_string(holes)
                + " gaps in the timestamps; the samples are taken as evenly spaced at "
                + fixed(out.rate_hz, 2) + " Hz");
    } else if (options.rate_hz > 0) {
        out.rate_hz = options.rate_hz;
    } else {
        return Error(EINVAL, rec.source + ": the recording has no time column; give the sample rate");
    }
    // The time covered: with timestamps, their span and one interval, so that samples lost on the way
    // do not shorten it below what was recorded.
    out.duration_s = rec.has_time() ? rec.t.back() - rec.t.front() + 1.0 / out.rate_hz
                                    : static_cast<double>(n) / out.rate_hz;
    if (out.duration_s < 10)
        return Error(
            EINVAL, rec.source + ": " + fixed(out.duration_s, 1) + " s recorded; at least 10 s are needed");

    Vec3 mean = Vec3::Zero();
    for (const Vec3& h : rec.h)
        mean += h;
    mean /= static_cast<double>(n);
    switch (rec.units) {
    case Units::kG:
        out.units_per_g = 1;
        break;
    case Units::kMetresPerS2:
        out.units_per_g = kStandardGravity;
        break;
    case Units::kCounts:
        out.units_per_g = options.lsb_per_g;
        break;
    case Units::kUnknown: {
        const double r = mean.norm();
        if (r > 0.5 && r < 1.5) {
            out.units_per_g = 1;
            out.units = Units::kG;
        } else if (r > 0.5 * kStandardGravity && r < 1.5 * kStandardGravity) {
            out.units_per_g = kStandardGravity;
            out.units = Units::kMetresPerS2;
        } else {
            out.units_per_g = options.lsb_per_g;
            out.units = Units::kCounts;
        }
        break;
    }
    }
    out.mean_g = mean / out.units_per_g;

    // An axis on which every sample reads the same has no noise to measure: its noise is below one step
    // of the output (quantised flat), or the sensor was stuck. With every axis so there is nothing at all.
    std::array<bool, 3> flat {};
    for (int k = 0; k < 3; ++k) {
        const auto [lo, hi] = std::minmax_element(
            rec.h.begin(), rec.h.end(), [k](const Vec3& a, const Vec3& b) { return a(k) < b(k); });
        flat[static_cast<size_t>(k)] = (*lo)(k) == (*hi)(k);
    }
    if (flat[0] && flat[1] && flat[2]) {
        char values[96];
        std::snprintf(
            values, sizeof values, "%g, %g, %g", rec.h.front().x(), rec.h.front().y(), rec.h.front().z());
        return Error(EINVAL,
            rec.source + ": no noise to measure: every sample reads the same on every axis (" + values + " "
                + std::string(units_name(out.units))
                + "): the recording is quantised flat (its noise is below one step of the output) or the "
                  "sensor "
                  "was stuck; record at a finer resolution (full resolution, a lower range), or check the "
                  "sensor");
    }

    // Refuse a recording that moved: the calibration's static detector must find it still throughout.
    auto still = detect_static_intervals(rec, options.detection);
    if (!still)
        return still.error();
    out.still_fraction = static_cast<double>(still->still_samples) / static_cast<double>(n);
    if (out.still_fraction < options.min_still_fraction) {
        size_t first_moving = 0;
        for (const auto& iv : still->intervals) {
            if (iv.begin > first_moving)
                break;
            first_moving = iv.end;
        }
        const double at_s = rec.has_time() ? rec.t[std::min(first_moving, n - 1)] - rec.t.front()
                                           : static_cast<double>(first_moving) / out.rate_hz;
        return Error(EINVAL,
            rec.source + ": the device moved (still " + fixed(100 * out.still_fraction, 1)
                + " % of the time, first motion near t = " + fixed(at_s, 1)
                + " s); the noise figures need a recording held still throughout");
    }
    const Vec3 first_direction = still->intervals.front().mean.normalized();
    for (const auto& iv : still->intervals) {
        const double cos_angle = std::clamp(iv.mean.normalized().dot(first_direction), -1.0, 1.0);
        const double turn_deg = std::acos(cos_angle) * 180.0 / std::numbers::pi;
        if (turn_deg > options.max_turn_deg)
            return Error(EINVAL,
                rec.source + ": the device turned by " + fixed(turn_deg, 1)
                    + " degrees during the recording; the noise figures need one still orientation");
    }

    std::vector<double> axis(n);
    for (int k = 0; k < 3; ++k) {
        if (flat[static_cast<size_t>(k)]) {
            out.axes[static_cast<size_t>(k)] = AxisNoise {};
            out.warnings.push_back(std::string(1, static_cast<char>('x' + k))
                + ": every sample reads the same: no noise to measure on this axis (quantised flat: its "
                  "noise "
                  "is below one step of the output)");
            continue;
        }
        double ss = 0;
        for (size_t i = 0; i < n; ++i) {
            axis[i] = rec.h[i](k) / out.units_per_g;
            const double d = axis[i] - out.mean_g(k);
            ss += d * d;
        }
        auto curve = overlapping_allan_deviation(axis, out.rate_hz, options.points_per_decade);
        if (!curve)
            return curve.error();
        out.axes[static_cast<size_t>(k)]
            = read_noise_figures(std::move(curve.value()), std::sqrt(ss / static_cast<double>(n)));
    }
    return out;
}

} // namespace acceld::calib
