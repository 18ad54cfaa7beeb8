// SPDX-License-Identifier: MIT
// The tilt alarms' room in acceld's event loop: every output sample's angles, as the fan-out reads them
// for SAMPLE (the calibration and the frame applied once, in one place), go to the pure state machine
// (calib/tilt_alarm.h); each raise and clear is logged once and sent as an ALARM to the clients that
// watch alarms; a client that starts watching them is told every limit's state first. STATUS and the
// systemd status line read the states here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/tilt_alarm.h"
#include "daemon/calibration_store.h"
#include "daemon/client_table.h"
#include "daemon/config.h"
#include "daemon/fanout.h"
#include "driver/sample.h"
#include "protocol/replies.h"

namespace acceld::daemon {

// The state machine's options from [alarm] and the output rate.
calib::TiltAlarmOptions tilt_alarm_options(const Config& config);

class TiltAlarms {
public:
    // Every reference outlives the room.
    TiltAlarms(
        const Config& config, const CalibrationStore& store, const Fanout& fanout, ClientTable& clients);

    bool configured() const { return !alarm_.limits().empty(); }
    // The configured limits' names ("pitch_max", ...), in the file's order.
    std::vector<std::string> limit_names() const;

    // One output sample, in order (the loop's SampleObserver); true when a limit was raised or cleared.
    bool on_sample(const driver::Sample& s);
    // `c` has just started a watch with alarms: every limit's state, so that it never starts blind.
    void send_states(Client& c);
    // The frame of the angles changed other than by the calibration (which the room sees itself): the
    // holds in progress start again.
    void frame_changed();

    protocol::AlarmsStatus report() const;
    // The limits raised now, "pitch_max, roll_min"; empty when none is.
    std::string raised() const;

private:
    protocol::AlarmReport report_of(size_t index, bool change, int64_t unix_offset) const;
    void announce(const calib::AlarmChange& change);

    const CalibrationStore& store_;
    const Fanout& fanout_;
    ClientTable& clients_;
    calib::TiltAlarm alarm_;
    // The calibration the angles were last read under (a new one changes their frame).
    bool frame_known_ = false;
    const calib::CoefficientsFile* frame_file_ = nullptr;
    std::string frame_created_;
};

} // namespace acceld::daemon
