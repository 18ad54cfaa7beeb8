// SPDX-License-Identifier: MIT
// A self-contained SVG report: the distribution of |g| before and after each method (the paper's
// Figure 1) and the residual of each still pose.
#pragma once

#include <string>
#include <vector>

#include "calib/calibrator.h"

namespace acceld::calib {

struct ReportSeries {
    std::string label; // "raw", "six-position", ...
    std::vector<double> magnitudes; // |g| of every static sample, g
    std::vector<double> pose_residuals; // mean |g| - 1 per interval, g (empty for the raw series)
};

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
