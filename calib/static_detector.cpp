// SPDX-License-Identifier: MIT
// Static detection with prefix sums: O(n) for any window size.
#include "calib/static_detector.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

namespace acceld::calib {
namespace {

// Reorders `values` (a scratch buffer).
double quantile(std::vector<double>& values, double q)
{
    if (values.empty())
        return 0;
    const auto k = static_cast<size_t>(q * static_cast<double>(values.size() - 1));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return values[k];
}

// Saturation from the data: an axis' extreme value that occurs far more often than the value next to
// it is a clipped plateau (a Gaussian tail thins out towards the extreme, a clip piles up), unless the
// other two axes stand still with it: a clip holds one axis at the range's end while the others keep
// moving or scattering, a pose whose noise is below the data's resolution (noise-free, or far below one
// count) holds all three.
void mark_pileups(const Recording& rec, std::vector<bool>& mask)
{
    const size_t n = rec.size();
    for (int axis = 0; axis < 3; ++axis) {
        // Quantised data whose noise is below one step repeats its values, at a quiet pose on an axis'
        // extreme as much as anywhere: a repeated extreme says nothing there.
        size_t repeats = 0;
        double lo = rec.h[0](axis), hi = lo;
        for (size_t i = 0; i < n; ++i) {
            const double v = rec.h[i](axis);
            repeats += i > 0 && v == rec.h[i - 1](axis) ? 1 : 0;
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        if (2 * repeats > n)
            continue;
        // How often each extreme occurs, and the next distinct value inside each with its count.
        size_t at_lo = 0, at_hi = 0, inside_lo = 0, inside_hi = 0;
        double next_lo = hi, next_hi = lo;
        for (const Vec3& h : rec.h) {
            const double v = h(axis);
            at_lo += v == lo ? 1 : 0;
            at_hi += v == hi ? 1 : 0;
            if (v < hi && v > next_hi) {
                next_hi = v;
                inside_hi = 1;
            } else if (v == next_hi) {
                ++inside_hi;
            }
            if (v > lo && v < next_lo) {
                next_lo = v;
                inside_lo = 1;
            } else if (v == next_lo) {
                ++inside_lo;
            }
        }
        for (const bool upper : { false, true }) {
            const double extreme = upper ? hi : lo;
            const size_t at = upper ? at_hi : at_lo;
            const size_t inside = upper ? inside_hi : inside_lo;
            if (!(at >= 5 && at > 3 * inside && at > n / 1000))
                continue;
            size_t frozen = 0;
            for (size_t i = 1; i < n; ++i)
                if (rec.h[i](axis) == extreme && rec.h[i - 1](axis) == extreme
                    && rec.h[i]((axis + 1) % 3) == rec.h[i - 1]((axis + 1) % 3)
                    && rec.h[i]((axis + 2) % 3) == rec.h[i - 1]((axis + 2) % 3))
                    ++frozen;
            if (2 * frozen > at)
                continue;
            for (size_t i = 0; i < n; ++i)
                if (rec.h[i](axis) == extreme)
                    mask[i] = true;
        }
    }
}

// Sums of h - origin over [a, b) from one prefix sum per 64 samples and the samples after it: a 64th of
// the memory of a prefix sum per sample (24 bytes a sample, once the detector's largest buffer, and at the
// cost of a page fault per 4 KiB touched), and the same sums in the same order, so the same roundings.
class RangeSums {
public:
    RangeSums(const std::vector<Vec3>& h, const Vec3& origin)
        : h_(h)
        , origin_(origin)
    {
        blocks_.reserve(h.size() / kBlock + 1);
        Vec3 running = Vec3::Zero();
        for (size_t i = 0; i < h.size(); ++i) {
            if (i % kBlock == 0)
                blocks_.push_back(running);
            running = running + (h[i] - origin);
        }
        if (h.size() % kBlock == 0)
            blocks_.push_back(running);
    }
    Vec3 sum(size_t a, size_t b) const { return prefix(b) - prefix(a); }

private:
    static constexpr size_t kBlock = 64;
    Vec3 prefix(size_t i) const
    {
        Vec3 s = blocks_[i / kBlock];
        for (size_t k = i - i % kBlock; k < i; ++k)
            s = s + (h_[k] - origin_);
        return s;
    }
    const std::vector<Vec3>& h_;
    Vec3 origin_;
    std::vector<Vec3> blocks_;
};

// Wilson-Hilferty: the quantile of chi^2 with k degrees of freedom at the standard normal quantile z.
double chi_square_quantile(double k, double z)
{
    const double a = 2.0 / (9.0 * k);
    const double c = 1.0 - a + z * std::sqrt(a);
    return k * c * c * c;
}

} // namespace

Result<StaticAnalysis> detect_static_intervals(const Recording& rec, const StaticDetectionOptions& options)
{
    StaticAnalysis out;
    const size_t n = rec.size();
    if (rec.has_time() && n >= 2) {
        const double span = rec.t.back() - rec.t.front();
        if (span > 0)
            out.rate_hz = static_cast<double>(n - 1) / span;
    }
    auto samples_for = [&](double seconds, size_t fallback) {
        if (out.rate_hz > 0)
            return std::max<size_t>(3, static_cast<size_t>(std::lround(seconds * out.rate_hz)));
        return fallback;
    };
    out.window = options.window_samples ? options.window_samples : samples_for(options.window_s, 100);
    // Without timestamps nothing says how long a window lasts: an interval must then span two windows
    // (a quiet stretch of 200 samples by default), so that one quiet window of a slow motion is not a pose.
    out.min_length = options.min_interval_samples ? options.min_interval_samples
                                                  : samples_for(options.min_interval_s, 2 * out.window);
    if (n < out.window + 2)
        return Error(EINVAL,
            rec.source + ": " + std::to_string(n) + " samples, fewer than one detection window ("
                + std::to_string(out.window) + "); record longer");

    out.saturated_mask.assign(n, false);
    if (options.saturation_low || options.saturation_high) {
        for (size_t i = 0; i < n; ++i)
            for (int a = 0; a < 3; ++a)
                if ((options.saturation_low && rec.h[i](a) <= *options.saturation_low)
                    || (options.saturation_high && rec.h[i](a) >= *options.saturation_high))
                    out.saturated_mask[i] = true;
    } else {
        mark_pileups(rec, out.saturated_mask);
    }
    out.saturated
        = static_cast<size_t>(std::count(out.saturated_mask.begin(), out.saturated_mask.end(), true));

    // Sums of values relative to the first sample (keeps 32768-offset counts well conditioned), for the
    // means of windows and intervals; prefix sums of saturated samples, when there are any, so that a
    // window holding one is never still.
    const Vec3 origin = rec.h[0];
    const RangeSums sums(rec.h, origin);
    std::vector<uint32_t> sat(out.saturated > 0 ? n + 1 : 0, 0);
    for (size_t i = 0; i + 1 < sat.size(); ++i)
        sat[i + 1] = sat[i] + (out.saturated_mask[i] ? 1 : 0);
    // Sum over axes of the variance of samples [a, b), about their own mean (exact zero when still).
    auto variance = [&](size_t a, size_t b) {
        const double m = static_cast<double>(b - a);
        const Vec3 mean = origin + sums.sum(a, b) / m;
        double sum = 0;
        for (size_t i = a; i < b; ++i)
            sum += (rec.h[i] - mean).squaredNorm();
        return sum / m;
    };

    // White noise from first differences: var(h[i+1] - h[i]) = 2 var(noise); the median makes it blind to
    // the few large steps of motion. median(chi^2_1) = 0.4549.
    // The data's resolution: on each axis the smallest change between samples (the quantisation step of
    // counts: values that toggle by one step are still, however small the step), and never less than
    // kMinResolution of the largest axis' range (2 ug of a +-1 g span: what doubles written by a program,
    // or counts averaged far below one count, can resolve). Every threshold below stays at or above it, so
    // noise-free recordings keep their poses.
    constexpr double kMinResolution = 1e-6;
    Vec3 lo = rec.h[0], hi = lo;
    for (const Vec3& h : rec.h) {
        lo = lo.cwiseMin(h);
        hi = hi.cwiseMax(h);
    }
    const double range = (hi - lo).maxCoeff();
    std::vector<double> diffs;
    diffs.reserve(n);
    double resolution_sq = 0;
    for (int axis = 0; axis < 3; ++axis) {
        diffs.clear(); // filled by push_back: no pass zeroing it first
        double step = std::numeric_limits<double>::infinity();
        for (size_t i = 1; i < n; ++i) {
            const double d = rec.h[i](axis) - rec.h[i - 1](axis);
            diffs.push_back(d * d);
            if (d != 0)
                step = std::min(step, std::abs(d));
        }
        out.noise_variance += quantile(diffs, 0.5) / (2 * 0.4549);
        const double r = std::max(std::isfinite(step) ? step : 0.0, kMinResolution * range);
        resolution_sq += r * r;
    }

    // Slow motion shows as a trend more than as variance: the means of a still window's two halves differ
    // by noise alone, |d|^2 ~ (2 sigma^2 / half) chi^2_3, here held under chi^2_3 = 50 (p ~ 1e-10: a long
    // recording has millions of overlapping windows).
    const size_t w = out.window;
    const size_t half = w / 2;
    const double noise_total = std::max(out.noise_variance, resolution_sq);
    const double max_trend_sq = 50.0 * 2.0 * (noise_total / 3.0) / static_cast<double>(half);

    // Variance of every window [s, s + window), from sums over the window slid along (a prefix sum of
    // squares would carry the whole recording's magnitude into every window: its rounding, not the data,
    // would then set the variance of a noise-free hold), and whether the window passes the trend and
    // saturation tests, from the sums of its two halves slid along with it. The sums start again from the
    // samples every 256 windows, so that rounding does not accumulate.
    const size_t starts = n - w + 1;
    std::vector<double> wv;
    std::vector<char> still;
    wv.reserve(starts);
    still.reserve(starts);
    {
        Vec3 sum = Vec3::Zero(), sq = Vec3::Zero(), first = Vec3::Zero(), last = Vec3::Zero();
        const double m = static_cast<double>(w);
        const double halves = static_cast<double>(half * half);
        for (size_t s = 0; s < starts; ++s) {
            if (s % 256 == 0) {
                sum.setZero();
                sq.setZero();
                first.setZero();
                last.setZero();
                for (size_t i = s; i < s + w; ++i) {
                    const Vec3 d = rec.h[i] - origin;
                    sum += d;
                    sq += d.cwiseProduct(d);
                    if (i < s + half)
                        first += d;
                    if (i >= s + w - half)
                        last += d;
                }
            } else {
                const Vec3 in = rec.h[s + w - 1] - origin, gone = rec.h[s - 1] - origin;
                sum += in - gone;
                sq += in.cwiseProduct(in) - gone.cwiseProduct(gone);
                first += (rec.h[s + half - 1] - origin) - gone;
                last += in - (rec.h[s + w - half - 1] - origin);
            }
            const Vec3 mean = sum / m;
            wv.push_back(std::max(0.0, (sq / m - mean.cwiseProduct(mean)).sum()));
            still.push_back((sat.empty() || sat[s + w] == sat[s])
                && (noise_total == 0 || (last - first).squaredNorm() / halves <= max_trend_sq));
        }
    }

    double base = 0;
    if (options.init_still_s > 0 && rec.has_time()) {
        size_t end = 0;
        while (end < n && rec.t[end] - rec.t.front() < options.init_still_s)
            ++end;
        if (end < out.window)
            return Error(EINVAL, rec.source + ": the initial still period is shorter than one window");
        base = variance(0, end);
    } else {
        diffs.assign(wv.begin(), wv.end()); // wv is needed in order below
        base = quantile(diffs, options.quantile);
    }
    // A window of w samples has 3 (w - 1) degrees of freedom: with few samples (low rates) its variance
    // scatters widely, and a multiple of a low quantile must reach the high tail of still windows.
    const double dof = 3.0 * static_cast<double>(w - 1);
    const double spread_ratio = chi_square_quantile(dof, 3.719) / chi_square_quantile(dof, -1.2816);
    out.threshold = std::max(options.multiplier, 1.5 * spread_ratio) * base;
    // A window of pure noise has about the noise variance; more than max_noise_ratio^2 times it is motion,
    // however slow. Quantised data (noise below one step) has a zero difference median: then the quantile
    // rule alone decides.
    if (out.noise_variance > 0)
        out.threshold
            = std::min(out.threshold, options.max_noise_ratio * options.max_noise_ratio * out.noise_variance);
    // Noise below the resolution: a still window toggles between neighbouring values, or not at all.
    out.threshold = std::max(out.threshold, resolution_sq);

    // An interval is a chain of overlapping still windows, and covers every sample of them: a hold of
    // three samples at 1 Hz is one window, and a sample near a hold's end is still even though the window
    // centred on it reaches into the motion. Adjacent chains are separate poses.
    std::vector<double>& still_variances = diffs; // its room is free again
    still_variances.clear();
    for (size_t k = 0; k < starts; ++k) {
        still[k] = still[k] && wv[k] <= out.threshold;
        if (still[k])
            still_variances.push_back(wv[k]);
    }
    // Samples at an interval's ends that stand out from it by more than about 4 sigma are the start of a
    // move. Sigma comes from the still windows themselves (first differences overstate it at low rates,
    // where most differences span a move), and is at least the resolution.
    const double still_noise
        = quantile(still_variances, 0.5) * static_cast<double>(w) / static_cast<double>(w - 1);
    const double trim_sq = 6.0 * std::max(still_noise, resolution_sq);
    auto add_interval = [&](size_t i, size_t j) {
        // Two chains that overlap but disagree leave a gap between them, and a third chain may start
        // inside it: nothing is left for that interval.
        if (j <= i)
            return;
        auto mean_of
            = [&](size_t a, size_t b) { return Vec3(origin + sums.sum(a, b) / static_cast<double>(b - a)); };
        // A hold that does not scatter at all (noise-free data, or noise far below the resolution) repeats
        // one value exactly (in three quarters of its samples or more), and an end sample off it, by however
        // little, is already the move: kept, it would bias the mean (a smooth move leaves its hold by less
        // than the resolution floor at 3200 Hz).
        const Vec3 held = rec.h[i + (j - i) / 2];
        const auto repeats = std::count_if(rec.h.begin() + static_cast<std::ptrdiff_t>(i),
            rec.h.begin() + static_cast<std::ptrdiff_t>(j), [&](const Vec3& h) { return h == held; });
        const bool exact = 4 * static_cast<size_t>(repeats) >= 3 * (j - i);
        while (j - i > out.min_length && trim_sq > 0) {
            const Vec3 mean = mean_of(i, j);
            const bool head = exact ? rec.h[i] != held : (rec.h[i] - mean).squaredNorm() > trim_sq;
            const bool tail = exact ? rec.h[j - 1] != held : (rec.h[j - 1] - mean).squaredNorm() > trim_sq;
            if (!head && !tail)
                break;
            i += head ? 1 : 0;
            j -= tail ? 1 : 0;
        }
        if (j - i < out.min_length)
            return;
        StaticInterval iv;
        iv.begin = i;
        iv.end = j;
        iv.count = j - i;
        const double m = static_cast<double>(iv.count);
        // Summed afresh about one of its samples: the running sums carry the rounding of every sample
        // before the interval (1e-11 of a noise-free hold's mean at 3200 Hz), deviations only their own.
        const Vec3 ref = rec.h[i + (j - i) / 2];
        Vec3 deviation = Vec3::Zero();
        for (size_t k = i; k < j; ++k)
            deviation += rec.h[k] - ref;
        iv.mean = ref + deviation / m;
        Vec3 sq = Vec3::Zero();
        for (size_t k = i; k < j; ++k) {
            const Vec3 e = rec.h[k] - iv.mean;
            sq += e.cwiseProduct(e);
        }
        iv.spread = (sq / m).cwiseSqrt();
        out.still_samples += iv.count;
        out.intervals.push_back(iv);
    };
    // Chains whose windows share samples and agree in their mean are one pose (a window at a hold's edge
    // may pass by chance, with failing ones between it and the rest of the hold); other chains are two,
    // sharing no sample.
    size_t s = 0;
    std::optional<std::pair<size_t, size_t>> pending;
    while (s < starts) {
        if (!still[s]) {
            ++s;
            continue;
        }
        size_t e = s;
        while (e + 1 < starts && still[e + 1])
            ++e;
        auto mean_of = [&](size_t a, size_t b) { return Vec3(sums.sum(a, b) / static_cast<double>(b - a)); };
        if (pending && s < pending->second
            && (mean_of(pending->first, pending->second) - mean_of(s, e + w)).squaredNorm() <= trim_sq) {
            pending->second = e + w;
        } else if (pending && s < pending->second) {
            add_interval(pending->first, s);
            pending = std::make_pair(pending->second, e + w);
        } else {
            if (pending)
                add_interval(pending->first, pending->second);
            pending = std::make_pair(s, e + w);
        }
        s = e + 1;
    }
    if (pending)
        add_interval(pending->first, pending->second);
    return out;
}

} // namespace acceld::calib
