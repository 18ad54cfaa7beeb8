// SPDX-License-Identifier: MIT
// Static detection with prefix sums: O(n) for any window size.
#include "calib/static_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <utility>

namespace acceld::calib {
namespace {

double quantile(std::vector<double> values, double q)
{
    if (values.empty())
        return 0;
    const auto k = static_cast<size_t>(q * static_cast<double>(values.size() - 1));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return values[k];
}

// Saturation from the data: an axis' extreme value that occurs far more often than the value next to
// it is a clipped plateau (a Gaussian tail thins out towards the extreme, a clip piles up).
void mark_pileups(const Recording& rec, std::vector<bool>& mask)
{
    const size_t n = rec.size();
    for (int axis = 0; axis < 3; ++axis) {
        // Quantised data whose noise is below one step repeats its values, at a quiet pose on an axis'
        // extreme as much as anywhere: a repeated extreme says nothing there.
        size_t repeats = 0;
        for (size_t i = 1; i < n; ++i)
            repeats += rec.h[i](axis) == rec.h[i - 1](axis) ? 1 : 0;
        if (2 * repeats > n)
            continue;
        std::map<double, size_t> counts;
        double lo = rec.h[0](axis), hi = lo;
        for (const Vec3& h : rec.h) {
            lo = std::min(lo, h(axis));
            hi = std::max(hi, h(axis));
        }
        for (const Vec3& h : rec.h)
            if (h(axis) <= lo || h(axis) >= hi)
                ++counts[h(axis)];
        // Count of the next distinct value inside each extreme.
        auto next_inside = [&](double extreme, bool upper) {
            double best = upper ? lo : hi;
            size_t c = 0;
            for (const Vec3& h : rec.h) {
                const double v = h(axis);
                if (upper ? (v < extreme && v > best) : (v > extreme && v < best)) {
                    best = v;
                    c = 1;
                } else if (v == best) {
                    ++c;
                }
            }
            return c;
        };
        for (const bool upper : { false, true }) {
            const double extreme = upper ? hi : lo;
            const size_t at = counts[extreme];
            const size_t inside = next_inside(extreme, upper);
            if (at >= 5 && at > 3 * inside && at > n / 1000)
                for (size_t i = 0; i < n; ++i)
                    if (rec.h[i](axis) == extreme)
                        mask[i] = true;
        }
    }
}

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

    // Prefix sums of values relative to the first sample (keeps 32768-offset counts well conditioned), and
    // of saturated samples, so that a window holding one is never still.
    const Vec3 origin = rec.h[0];
    std::vector<Vec3> s1(n + 1, Vec3::Zero()), s2(n + 1, Vec3::Zero());
    std::vector<size_t> sat(n + 1, 0);
    for (size_t i = 0; i < n; ++i) {
        const Vec3 d = rec.h[i] - origin;
        s1[i + 1] = s1[i] + d;
        s2[i + 1] = s2[i] + d.cwiseProduct(d);
        sat[i + 1] = sat[i] + (out.saturated_mask[i] ? 1 : 0);
    }
    auto variance = [&](size_t a, size_t b) { // sum over axes of the variance of samples [a, b)
        const double m = static_cast<double>(b - a);
        const Vec3 mean = (s1[b] - s1[a]) / m;
        return std::max(0.0, ((s2[b] - s2[a]) / m - mean.cwiseProduct(mean)).sum());
    };

    // Variance of every window [s, s + window).
    const size_t w = out.window;
    const size_t starts = n - w + 1;
    std::vector<double> wv(starts);
    for (size_t s = 0; s < starts; ++s)
        wv[s] = variance(s, s + w);

    // White noise from first differences: var(h[i+1] - h[i]) = 2 var(noise); the median makes it blind to
    // the few large steps of motion. median(chi^2_1) = 0.4549. The quantisation step is the smallest
    // change between samples: values that toggle by one step are still, however small the step.
    std::vector<double> diffs;
    diffs.reserve(n);
    double step_sq = 0;
    for (int axis = 0; axis < 3; ++axis) {
        diffs.clear();
        double step = std::numeric_limits<double>::infinity();
        for (size_t i = 1; i < n; ++i) {
            const double d = rec.h[i](axis) - rec.h[i - 1](axis);
            diffs.push_back(d * d);
            if (d != 0)
                step = std::min(step, std::abs(d));
        }
        out.noise_variance += quantile(diffs, 0.5) / (2 * 0.4549);
        if (std::isfinite(step))
            step_sq += step * step;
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
        base = quantile(wv, options.quantile);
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
    // Quantised data whose noise is below one step: a still window toggles between neighbouring values.
    out.threshold = std::max(out.threshold, step_sq);

    // Exactly still data has a zero variance that rounding in the prefix sums turns into a few ulps.
    double extent = 0;
    for (size_t k = 1; k <= n; ++k)
        extent = std::max(extent, (s1[k] - s1[k - 1]).squaredNorm());
    out.threshold = std::max(out.threshold, 1e-12 * std::max(extent, 1.0));

    // An interval is a chain of overlapping still windows, and covers every sample of them: a hold of
    // three samples at 1 Hz is one window, and a sample near a hold's end is still even though the window
    // centred on it reaches into the motion. Adjacent chains are separate poses.
    // Slow motion shows as a trend more than as variance: the means of a still window's two halves differ
    // by noise alone, |d|^2 ~ (2 sigma^2 / half) chi^2_3, here held under chi^2_3 = 50 (p ~ 1e-10: a long
    // recording has millions of overlapping windows).
    const size_t half = w / 2;
    const double noise_total = std::max(out.noise_variance, step_sq);
    const double max_trend_sq = 50.0 * 2.0 * (noise_total / 3.0) / static_cast<double>(half);
    auto trend_sq = [&](size_t k) {
        return ((s1[k + w] - s1[k + w - half]) - (s1[k + half] - s1[k])).squaredNorm()
            / static_cast<double>(half * half);
    };
    std::vector<char> still(starts);
    std::vector<double> still_variances;
    for (size_t k = 0; k < starts; ++k) {
        still[k] = wv[k] <= out.threshold && sat[k + w] == sat[k]
            && (noise_total == 0 || trend_sq(k) <= max_trend_sq);
        if (still[k])
            still_variances.push_back(wv[k]);
    }
    // Samples at an interval's ends that stand out from it by more than about 4 sigma are the start of a
    // move. Sigma comes from the still windows themselves (first differences overstate it at low rates,
    // where most differences span a move).
    const double still_noise
        = quantile(still_variances, 0.5) * static_cast<double>(w) / static_cast<double>(w - 1);
    const double trim_sq = 6.0 * std::max(still_noise, step_sq);
    auto add_interval = [&](size_t i, size_t j) {
        auto mean_of
            = [&](size_t a, size_t b) { return Vec3(origin + (s1[b] - s1[a]) / static_cast<double>(b - a)); };
        while (j - i > out.min_length && trim_sq > 0) {
            const Vec3 mean = mean_of(i, j);
            const bool head = (rec.h[i] - mean).squaredNorm() > trim_sq;
            const bool tail = (rec.h[j - 1] - mean).squaredNorm() > trim_sq;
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
        const Vec3 mean = (s1[j] - s1[i]) / m;
        iv.mean = origin + mean;
        iv.spread = ((s2[j] - s2[i]) / m - mean.cwiseProduct(mean)).cwiseMax(0.0).cwiseSqrt();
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
        auto mean_of = [&](size_t a, size_t b) { return Vec3((s1[b] - s1[a]) / static_cast<double>(b - a)); };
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
