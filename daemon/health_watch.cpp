// SPDX-License-Identifier: MIT
// See health_watch.h.
#include "daemon/health_watch.h"

#include <algorithm>
#include <cstdio>

#include <Eigen/Core>

#include "daemon/log.h"

namespace acceld::daemon {
namespace {

calib::HealthOptions health_options(const Config& c)
{
    calib::HealthOptions o;
    o.max_rate_hz = 2.0 * std::max(1, c.sensor.rate_hz);
    o.window_s = c.calibration.health_window_s;
    return o;
}

} // namespace

HealthWatch::HealthWatch(const Config& config)
    : health_(health_options(config))
{
}

bool HealthWatch::on_sample(const driver::Sample& s, const calib::CoefficientsFile* active)
{
    const calib::CoefficientsFile* cal = active;
    const double t_s = static_cast<double>(s.mono_ns) / 1e9;
    if (cal != for_ || (cal && cal->created != for_created_)) {
        for_ = cal;
        for_created_ = cal ? cal->created : std::string();
        if (cal)
            health_.start(cal->residual_g, t_s);
        else
            health_.stop();
    }
    if (!cal)
        return false;
    // A saturated block says nothing about |g|: the monitor counts it, and a chunk mostly of them makes
    // the verdict unknown.
    const Eigen::Vector3d counts(s.counts[0], s.counts[1], s.counts[2]);
    const auto change
        = health_.add(t_s, cal->coefficients.apply(counts), (s.flags & driver::Sample::kSaturated) != 0);
    if (!change)
        return false;
    const calib::HealthReport& h = change->report;
    char buf[320];
    if (change->to == calib::HealthVerdict::kUnknown && h.saturated) {
        std::snprintf(buf, sizeof buf,
            "calibration health: unknown: the sensor is saturated (it reads at the end of its range): its "
            "samples say nothing about the calibration until it reads within it again");
        log::warning(buf);
    } else if (change->to == calib::HealthVerdict::kDrifted) {
        std::snprintf(buf, sizeof buf,
            "calibration health: drifted: |g| - 1 = %+.1f mg over the last %.0f s of still time, beyond "
            "the %.1f mg the calibration and the noise explain; run accelctl calibrate",
            1e3 * h.residual_g.value_or(0), health_.options().window_s, 1e3 * h.threshold_g);
        log::warning(buf);
    } else {
        std::snprintf(buf, sizeof buf,
            "calibration health: %s: |g| - 1 = %+.1f mg over the last %.0f s of still time, within %.1f "
            "mg",
            std::string(calib::verdict_name(change->to)).c_str(), 1e3 * h.residual_g.value_or(0),
            health_.options().window_s, 1e3 * h.threshold_g);
        log::notice(buf);
    }
    return true;
}

} // namespace acceld::daemon
