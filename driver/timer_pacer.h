// SPDX-License-Identifier: MIT
// For boards with no INT pin wired: a CLOCK_MONOTONIC timerfd that paces FIFO_STATUS polls, often
// enough that the FIFO stays well below full.
#pragma once

#include <memory>
#include <string>

#include "common/status.h"
#include "common/unique_fd.h"
#include "driver/interrupt_source.h"

namespace acceld::driver {

class TimerPacer final : public InterruptSource {
public:
    // A periodic timer at `hz` (> 0), first expiring one period from now.
    static Result<std::unique_ptr<TimerPacer>> create(double hz);

    int fd() const override { return fd_.get(); }
    // Reads the expiration count; returns the time of reading (the FIFO is sampled then).
    Result<std::optional<int64_t>> consume() override;
    const std::string& name() const override { return name_; }
    double hz() const { return hz_; }
    // Expirations that came and went unserviced (more than one per consume()).
    uint64_t missed() const { return missed_; }

private:
    TimerPacer(UniqueFd fd, double hz, std::string name);

    UniqueFd fd_;
    double hz_;
    std::string name_;
    uint64_t missed_ = 0;
};

} // namespace acceld::driver
