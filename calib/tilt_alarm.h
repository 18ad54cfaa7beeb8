// SPDX-License-Identifier: MIT
// Tilt alarms: limits on pitch, roll and inclination, each raised after its angle has been beyond it
// for a hold time and cleared after it has been back inside by a hysteresis for a clear time. Pure and
// deterministic: fed each sample's angles and its own timestamp, no clock of its own (docs/LEVEL.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/reading.h"

namespace acceld::calib {

enum class TiltAngle { kPitch, kRoll, kInclination };
std::string_view tilt_angle_name(TiltAngle angle);
double angle_of(const Tilt& tilt, TiltAngle angle);

// kMax is beyond above its threshold, kMin below it.
enum class LimitBound { kMin, kMax };

struct TiltLimit {
    TiltAngle angle = TiltAngle::kInclination;
    LimitBound bound = LimitBound::kMax;
    double threshold_deg = 0;
};
// "pitch_max", "roll_min", "inclination_max": the limit's key in acceld.toml and its name on the wire.
std::string limit_name(const TiltLimit& limit);

enum class AlarmState { kUnknown, kClear, kRaised };
std::string_view alarm_state_name(AlarmState state);

struct TiltAlarmOptions {
    std::vector<TiltLimit> limits;
    double hysteresis_deg = 0.5; // a raised limit clears only once this far back inside
    double hold_s = 2; // beyond the limit this long, continuously, before it is raised
    double clear_hold_s = 2; // back inside by the hysteresis this long before it clears
    // The samples' nominal period: a hold ends at the first sample within a quarter of it of the hold
    // time (as a watch's rate is kept), so that a hold of whole periods ends on the same sample whatever
    // the jitter of the timeline. 0: exactly.
    double sample_period_s = 0;
    // A longer step between two samples (the sensor stopped, samples were lost) breaks every hold.
    double max_gap_s = 0.1;
};

// Where a raised limit clears: the threshold moved back inside by the hysteresis.
double clear_level_deg(const TiltLimit& limit, double hysteresis_deg);

// One sample as the alarms see it: its time on the sample timeline, its number and its angles.
struct AlarmSample {
    int64_t t_ns = 0;
    uint64_t seq = 0;
    Tilt tilt;
    bool saturated = false; // its angles are no evidence either way
    bool after_gap = false; // samples were lost just before it
};

// One limit's state and the sample that decided it.
struct LimitState {
    TiltLimit limit;
    AlarmState state = AlarmState::kUnknown;
    int64_t since_ns = 0; // the deciding sample's time (unset while unknown)
    uint64_t seq = 0;
    double value_deg = 0; // the angle at that sample
    // A hold towards the other state in progress: the time of its first sample.
    std::optional<int64_t> holding_since_ns;
    uint64_t raises = 0;
    uint64_t clears = 0;
};

struct AlarmChange {
    size_t index = 0; // into TiltAlarm::limits()
    AlarmState from = AlarmState::kUnknown;
    AlarmState to = AlarmState::kUnknown;
};

// Every limit starts unknown; the first sample that is evidence makes it clear at once (nothing was
// raised, so nothing clears: from unknown to clear is the state becoming known, not an event), or
// raised when hold_s is 0 and it is beyond. From then on:
//   clear  -> raised  when every sample for hold_s has been beyond the threshold;
//   raised -> clear   when every sample for clear_hold_s has been inside clear_level_deg.
// A sample that does not continue the run starts it again. A saturated sample, a gap (after_gap, a
// step longer than max_gap_s or backwards) and restart_holds() end every hold in progress but keep the
// states decided: missing evidence neither raises nor clears.
class TiltAlarm {
public:
    explicit TiltAlarm(TiltAlarmOptions options);

    // Takes one sample; returns the limits whose state changed at it (valid until the next call).
    // Allocates nothing.
    const std::vector<AlarmChange>& add(const AlarmSample& sample);

    // The frame of the angles changed (a new calibration or zero reference): a hold that began in the
    // old frame does not count in the new one.
    void restart_holds();

    const std::vector<LimitState>& limits() const { return limits_; }
    const TiltAlarmOptions& options() const { return options_; }
    // The time of the latest sample taken (0 before the first).
    int64_t last_ns() const { return last_ns_; }

private:
    void step(size_t index, const AlarmSample& sample, double value);

    TiltAlarmOptions options_;
    int64_t hold_ns_ = 0;
    int64_t clear_hold_ns_ = 0;
    int64_t max_gap_ns_ = 0;
    std::vector<LimitState> limits_;
    std::vector<AlarmChange> changes_;
    std::optional<int64_t> previous_ns_;
    int64_t last_ns_ = 0;
};

} // namespace acceld::calib
