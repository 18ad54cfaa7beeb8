// SPDX-License-Identifier: MIT
// The bridge's <prefix>/alarm payload: the state of every tilt limit acceld watches, kept from its ALARM
// objects (docs/PROTOCOL.md) and published retained, so that a subscriber (Home Assistant's binary_sensor
// among them) knows at once whether any limit is raised. Pure, no I/O.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace acceld::mqtt {

class AlarmBoard {
public:
    // The limits the WATCH reply names (its "alarms" list): each unknown until its ALARM comes. False
    // (and nothing changed) when the list is not an array of limit names.
    bool set_limits(const nlohmann::json& names);
    // One ALARM object; false (and nothing kept) when a member is missing, of the wrong type or out
    // of range, or the limit is not one the WATCH named.
    bool add(const nlohmann::json& alarm);
    // acceld is gone: nothing is known until the next WATCH.
    void clear();
    // Whether a WATCH has said which limits there are.
    bool known() const { return known_; }
    // {"state":"raised"|"clear"|"unknown","raised":[names],"limits":{name:{angle,threshold,state,
    // value,time}}}: raised while any limit is, unknown while none is and one is not known yet, clear
    // otherwise (and with no limit configured).
    nlohmann::json payload() const;

private:
    struct Limit {
        std::string angle;
        double threshold = 0;
        std::string state = "unknown";
        bool has_value = false;
        double value = 0;
        double time = 0;
    };
    std::map<std::string, Limit> limits_;
    bool known_ = false;
};

} // namespace acceld::mqtt
