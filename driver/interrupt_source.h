// SPDX-License-Identifier: MIT
// Whatever tells the sampler that the ADXL345 has data: its INT pin through libgpiod, a timerfd that
// paces FIFO polls when no pin is wired, or the simulated ADXL345's own interrupt line.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/status.h"

namespace acceld::driver {

class InterruptSource {
public:
    virtual ~InterruptSource() = default;

    // A descriptor that becomes readable when an event is pending, for poll/epoll.
    virtual int fd() const = 0;

    // Consumes every pending event. Returns the CLOCK_MONOTONIC time (ns) of the latest one (the
    // kernel's event timestamp for a GPIO edge), or nullopt when nothing was pending.
    virtual Result<std::optional<int64_t>> consume() = 0;

    // "gpiochip4 line 17 (GPIO17) rising", "timer 10 Hz", "simulated INT1".
    virtual const std::string& name() const = 0;
};

} // namespace acceld::driver
