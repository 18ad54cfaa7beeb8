// SPDX-License-Identifier: MIT
// A raw accelerometer recording loaded from a file: CSV with a header, or imu_tk's whitespace columns.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "common/status.h"

namespace acceld::calib {

// What one unit of the recorded values is. Only a hint: the fit learns the scale from the data.
enum class Units { kUnknown, kCounts, kG, kMetresPerS2 };

std::string_view units_name(Units units);
// Parses "counts", "lsb", "g", "m/s^2", "m/s2", "mps2" (case-insensitive); unknown otherwise.
Units parse_units(std::string_view text);

// A stretch of samples [begin, end) that whoever recorded them knows to be still in a known orientation
// (a guided session's capture of the pose it asked for): the fit takes it as one interval and names its
// face from `direction` (ideal specific force, sensor frame) instead of guessing from the data.
struct KnownPose {
    size_t begin = 0, end = 0;
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
};

struct Recording {
    std::string source; // file name, for messages
    std::vector<double> t; // seconds; empty when the file has no time column
    std::vector<Eigen::Vector3d> h; // raw values, one per sample, in the file's units
    Units units = Units::kUnknown; // from the header ("ax (g)") or the caller
    std::vector<KnownPose> known_poses; // empty for a file: then detection finds the poses
    size_t size() const { return h.size(); }
    bool has_time() const { return !t.empty(); }
};

// Recognised layouts: a header line naming the columns (t/time/timestamp, x/ax/acc_x, y..., z...,
// separated by commas, semicolons, tabs or spaces; other columns ignored; t optional), or headerless
// numeric columns: 4 = t x y z (imu_tk), 3 = x y z. Lines starting with '#' and blank lines are skipped.
// Every value must be a finite number; errors name the line and column.
Result<Recording> parse_recording(std::string_view text, std::string_view source);

// Reads and parses a file. A missing file gives an Error with code ENOENT; files over 1 GiB are refused.
Result<Recording> load_recording(const std::string& path);

} // namespace acceld::calib
