// SPDX-License-Identifier: MIT
// The calibration's health in service: every published sample under the calibration in force goes to
// calib::CalibrationHealth (its chunk buffer sized here, for twice the output rate, so that feeding it
// allocates nothing); a new calibration starts it afresh, none stops it, and each verdict change is
// logged once.
#pragma once

#include <string>

#include "calib/calibration_health.h"
#include "calib/coefficients_file.h"
#include "daemon/config.h"
#include "driver/sample.h"

namespace acceld::daemon {

class HealthWatch {
public:
    explicit HealthWatch(const Config& config);

    // Feeds one sample under `active` (null: uncalibrated); true when the verdict changed.
    bool on_sample(const driver::Sample& s, const calib::CoefficientsFile* active);

    calib::HealthReport report() const { return health_.report(); }

private:
    calib::CalibrationHealth health_;
    const calib::CoefficientsFile* for_ = nullptr; // the calibration watched
    std::string for_created_;
};

} // namespace acceld::daemon
