// SPDX-License-Identifier: MIT
// A self-contained SVG report: the distribution of |g| before and after each method (the paper's
// Figure 1) on the raw data's scale and, for each calibrated method, on its own scale around 1 g; the
// residual of each still pose; and the poses' directions on the sphere (which orientations were covered).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "calib/calibrator.h"

namespace acceld::calib {

struct ReportSeries {
    std::string label; // "raw", "six-position", ...
    std::vector<double> magnitudes; // |g| of every static sample, g
    std::vector<double> pose_residuals; // mean |g| - 1 per interval, g (empty for the raw series)
    std::vector<Vec3> pose_directions; // calibrated unit direction per interval (empty for the raw series)
};

// A histogram of `values` over [lo, hi) in `bins` bins, as fractions of all values (those outside count
// in the total but in no bin).
std::vector<double> histogram(const std::vector<double>& values, double lo, double hi, int bins);
// The range a calibrated series is drawn on, so that its shape shows: symmetric about 1 g, out to the
// 0.5 % and 99.5 % points of `values`, at least +-0.5 mg.
std::pair<double, double> zoom_range(const std::vector<double>& values);
// The range of the raw-scale panel: the 0.5 % .. 99.5 % span of every series together, at least
// +-10 mg around 1 g.
std::pair<double, double> shared_range(const std::vector<ReportSeries>& series);

// |g| of every static sample under `c`.
std::vector<double> magnitudes(const FitPoints& points, const Coefficients& c);
// The series of one result (its label is the method's name).
ReportSeries report_series(const PreparedData& data, const CalibrationResult& result);
// The raw data with only the nominal scale, as in the paper's "before" histogram.
ReportSeries raw_series(const PreparedData& data);

// Text made safe for an SVG (XML) element or attribute.
std::string svg_escape(const std::string& s);

std::string render_svg_report(const std::string& title, const std::vector<ReportSeries>& series);

} // namespace acceld::calib
