// SPDX-License-Identifier: MIT
// The ADXL345's INT pin through libgpiod 1.6: rising-edge events on one GPIO line, with the kernel's
// CLOCK_MONOTONIC event timestamp. Chips are found by path, name or label and lines by offset or name,
// because boards number them differently (the Raspberry Pi 5 header is gpiochip4, "pinctrl-rp1").
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gpiod.hpp>

#include "common/status.h"
#include "driver/interrupt_source.h"

namespace acceld::driver {

class GpioInterrupt final : public InterruptSource {
public:
    // `chip`: "/dev/gpiochip4", "gpiochip4", "4" or a label such as "pinctrl-rp1". `line`: an offset
    // ("17") or a line name ("GPIO17"). Failures (ENODEV, ENOENT, EACCES, EBUSY, ...) name what exists.
    // Chips are looked for in `dev_dir`; one that cannot be opened is skipped, and named in the error.
    static Result<std::unique_ptr<GpioInterrupt>> open(const std::string& chip, const std::string& line,
        const std::string& consumer = "acceld", const std::string& dev_dir = "/dev");

    int fd() const override { return fd_; }
    Result<std::optional<int64_t>> consume() override;
    const std::string& name() const override { return name_; }

private:
    GpioInterrupt(gpiod::chip chip, gpiod::line line, int fd, std::string name);

    gpiod::chip chip_;
    gpiod::line line_;
    int fd_;
    std::string name_;
};

// One gpiochip device as a lookup met it. The label and line count are known only when it opened.
struct GpioChipEntry {
    std::string path; // "/dev/gpiochip4"
    std::string name; // "gpiochip4"
    std::string label; // "pinctrl-rp1"
    unsigned lines = 0;
    int open_error = 0; // errno of the failed open; 0 when it opened
};

// The gpiochipN devices in `dev_dir`, by number (gpiochip2 before gpiochip10). libgpiod 1.6's own
// chip iterator fails as a whole when any one chip cannot be opened, so lookups walk this instead.
std::vector<std::string> gpio_chip_paths(const std::string& dev_dir = "/dev");

// Which of `chips` `spec` names: "gpiochip4" or "4" by name (opened or not), otherwise a label (only
// chips that opened have one). Paths are opened directly and never come here.
std::optional<size_t> match_gpio_chip(const std::string& spec, const std::vector<GpioChipEntry>& chips);

// "GPIO chips present: gpiochip0 [pinctrl-bcm2711] (58 lines), gpiochip1 (cannot open: Permission
// denied)" or a note that there are none; for error messages.
std::string describe_gpio_chips(const std::vector<GpioChipEntry>& chips);
std::string describe_gpio_chips(const std::string& dev_dir = "/dev");

} // namespace acceld::driver
