// SPDX-License-Identifier: MIT
// The calibration in force and its file, state_dir/calibration.json: loaded at start (refused when it
// was made on another sensor, set aside when corrupt), replaced atomically after a session, reset.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "calib/coefficients_file.h"
#include "calib/reading.h"
#include "common/status.h"

namespace acceld::daemon {

class CalibrationStore {
public:
    explicit CalibrationStore(std::string state_dir);

    const std::string& path() const { return path_; }

    // Reads the file. Returns what happened in words (for the log and `status`); the coefficients
    // apply only when they were made on `sensor` (bus, address, range, resolution, and DEVID once known).
    // Only a file that was read and is not a coefficient file is corrupt (set aside under a new name,
    // "calibration.json.corrupt-<UTC time>[-n]"); one that could not be read (EMFILE, EACCES, a FIFO in
    // its place) stays where it is, and the calibration in force stays in force.
    std::string load(const calib::SensorIdentity& sensor);

    // Checks the applied calibration again now that the sensor's DEVID is known; false if it was
    // withdrawn.
    bool recheck(const calib::SensorIdentity& sensor);

    const calib::CoefficientsFile* active() const { return active_ ? &*active_ : nullptr; }

    // Saves atomically, then applies.
    Status save_and_apply(const calib::CoefficientsFile& file);
    // Removes the file, then runs uncalibrated; when the file cannot be removed, nothing changes.
    Status reset();

    // The CALIBRATION object (protocol::calibration_object): coefficients in force with their
    // provenance, or "calibrated": false.
    nlohmann::json to_json() const;
    const std::string& load_report() const { return load_report_; }

private:
    bool set_aside(std::string& aside) const; // false: `aside` says why

    std::string state_dir_;
    std::string path_;
    std::optional<calib::CoefficientsFile> active_;
    std::string load_report_ = "not loaded";
};

// Why `file` does not belong to `sensor`, or an empty string when it does.
std::string identity_mismatch(const calib::SensorIdentity& file, const calib::SensorIdentity& sensor);

} // namespace acceld::daemon
