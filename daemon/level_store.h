// SPDX-License-Identifier: MIT
// The zero reference in force and its file, state_dir/level.json, beside the calibration: the raw
// captures it was made from, tied to the sensor that made them. Loaded at start (refused for another
// sensor, set aside when corrupt), saved atomically after a session, cleared; recomputed from its
// captures whenever the calibration or the mount matrix in force changes (docs/LEVEL.md says why).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calib/coefficients_file.h"
#include "calib/reading.h"
#include "calib/tilt_reference.h"
#include "common/status.h"
#include "protocol/replies.h"

namespace acceld::daemon {

// What level.json holds: how the zero was made and from what.
struct LevelRecord {
    calib::ZeroMethod method = calib::ZeroMethod::kRelative;
    std::string created; // ISO-8601 UTC
    calib::SensorIdentity sensor;
    std::vector<calib::StillCapture> captures; // raw counts, sensor frame
    std::string made_under; // the calibration in force at the capture, in words ("auto, 2026-...Z")
};

inline constexpr std::string_view kLevelFormat = "acceld-level";
inline constexpr int kLevelVersion = 1;
inline constexpr size_t kMaxLevelBytes = 1u << 16;

// The file's text; the reference as solved at saving is written beside the captures for people to
// read, and recomputed from the captures on loading.
std::string level_json_text(const LevelRecord& record, const calib::TiltReference* solved);
// Strict: the fields with their types, finite numbers, the right number of captures for the method.
Result<LevelRecord> parse_level(std::string_view text, std::string_view source);

class LevelStore {
public:
    LevelStore(std::string state_dir, const Eigen::Matrix3d& mount, calib::ReferenceOptions options);

    const std::string& path() const { return path_; }

    // Reads the file (at start, on SIGHUP). The reference applies when made on `sensor` and it solves
    // under `calibration` (null: uncalibrated). Returns what happened in words.
    std::string load(const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration);
    // Called with what is in force now (cheap when nothing changed): a new calibration, a reset or a
    // newly read DEVID recomputes the reference from its captures, or withdraws it. Returns the words
    // for the log when something changed.
    std::optional<std::string> follow(
        const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration);
    // The same for the sensor last seen: for every sample, so that no sample goes out under a
    // reference computed for another calibration.
    std::optional<std::string> follow(const calib::CoefficientsFile* calibration);

    // Saves atomically, then applies; `solved` is the reference computed from `record` under the
    // calibration in force.
    Status save_and_apply(const LevelRecord& record, const calib::TiltReference& solved);
    // Removes the file, then applies none; when the file cannot be removed, nothing changes.
    Status clear();

    // The rotation to apply to every reading, or null when no reference applies.
    const Eigen::Matrix3d* rotation() const { return applied_ ? &applied_->rotation : nullptr; }
    const std::optional<LevelRecord>& record() const { return record_; }
    const std::optional<calib::TiltReference>& reference() const { return applied_; }
    const std::string& report() const { return report_; }

    // The LEVEL object (protocol::level_object); `saved`: at the end of a session.
    nlohmann::json to_json(std::optional<bool> saved = std::nullopt,
        std::optional<protocol::LevelSessionReport> session = std::nullopt) const;

private:
    struct CalibrationKey {
        bool calibrated = false;
        calib::Coefficients coefficients;
        bool operator==(const CalibrationKey& o) const;
    };
    static CalibrationKey key_of(const calib::CoefficientsFile* calibration);
    // Solves record_ under `calibration` for `sensor`; sets applied_ and returns why not, or "".
    std::string apply(const calib::SensorIdentity& sensor, const calib::CoefficientsFile* calibration);

    std::string state_dir_;
    std::string path_;
    Eigen::Matrix3d mount_;
    calib::ReferenceOptions options_;
    std::optional<LevelRecord> record_;
    std::optional<calib::TiltReference> applied_;
    CalibrationKey key_;
    calib::SensorIdentity sensor_; // as last seen
    int devid_seen_ = -1;
    std::string report_ = "not loaded";
};

// The calibration in force, in words, as a reference records it ("auto, 2026-01-01T00:00:00Z";
// "uncalibrated").
std::string calibration_words(const calib::CoefficientsFile* calibration);

} // namespace acceld::daemon
