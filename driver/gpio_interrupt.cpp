// SPDX-License-Identifier: MIT
// libgpiod 1.6 C++ binding behind InterruptSource. The binding throws; nothing escapes this file.
#include "driver/gpio_interrupt.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace acceld::driver {
namespace {

std::optional<unsigned> parse_unsigned(const std::string& text)
{
    unsigned value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size() || text.empty())
        return std::nullopt;
    return value;
}

int error_code_of(const std::exception& e, int fallback)
{
    if (const auto* system = dynamic_cast<const std::system_error*>(&e))
        return system->code().value();
    return fallback;
}

// Opens one chip by its path; the errno of a failure instead of an exception.
Result<gpiod::chip> open_chip_at(const std::string& path)
{
    try {
        gpiod::chip chip(path, gpiod::chip::OPEN_BY_PATH);
        if (chip)
            return chip;
        return Error(ENODEV, path + " is not a GPIO chip");
    } catch (const std::exception& e) {
        return Error(error_code_of(e, ENODEV), e.what());
    }
}

// Every gpiochip in `dev_dir` opened, or its errno noted: the same index in both vectors.
struct ChipScan {
    std::vector<GpioChipEntry> entries;
    std::vector<std::optional<gpiod::chip>> opened;
};

ChipScan scan_chips(const std::string& dev_dir)
{
    ChipScan scan;
    for (const std::string& path : gpio_chip_paths(dev_dir)) {
        GpioChipEntry entry;
        entry.path = path;
        entry.name = path.substr(path.rfind('/') + 1);
        auto chip = open_chip_at(path);
        if (chip) {
            entry.label = chip->label();
            entry.lines = chip->num_lines();
            scan.opened.emplace_back(std::move(*chip));
        } else {
            entry.open_error = chip.error().code();
            scan.opened.emplace_back(std::nullopt);
        }
        scan.entries.push_back(std::move(entry));
    }
    return scan;
}

std::optional<unsigned> chip_number(const std::string& name)
{
    constexpr std::string_view prefix = "gpiochip";
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0)
        return std::nullopt;
    return parse_unsigned(name.substr(prefix.size()));
}

std::string describe_lines(const gpiod::chip& chip)
{
    std::string names;
    unsigned listed = 0;
    const unsigned count = chip.num_lines();
    for (unsigned offset = 0; offset < count && listed < 40; ++offset) {
        try {
            const std::string line_name = chip.get_line(offset).name();
            if (line_name.empty())
                continue;
            names += (listed++ ? ", " : "") + std::to_string(offset) + "=" + line_name;
        } catch (const std::exception&) {
        }
    }
    std::string text = "offsets 0.." + std::to_string(count == 0 ? 0 : count - 1);
    if (!names.empty())
        text += "; named lines: " + names + (listed == 40 ? ", ..." : "");
    return text;
}

} // namespace

std::vector<std::string> gpio_chip_paths(const std::string& dev_dir)
{
    std::vector<std::pair<unsigned, std::string>> found;
    std::error_code ec;
    for (std::filesystem::directory_iterator it(dev_dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (const auto number = chip_number(name))
            found.emplace_back(*number, it->path().string());
    }
    std::sort(found.begin(), found.end());
    std::vector<std::string> paths;
    for (auto& [number, path] : found)
        paths.push_back(std::move(path));
    return paths;
}

std::optional<size_t> match_gpio_chip(const std::string& spec, const std::vector<GpioChipEntry>& chips)
{
    const std::string name = parse_unsigned(spec) ? "gpiochip" + spec : spec;
    for (size_t i = 0; i < chips.size(); ++i)
        if (chips[i].name == name)
            return i;
    if (spec.empty())
        return std::nullopt;
    for (size_t i = 0; i < chips.size(); ++i)
        if (chips[i].open_error == 0 && chips[i].label == spec)
            return i;
    return std::nullopt;
}

std::string describe_gpio_chips(const std::vector<GpioChipEntry>& chips)
{
    if (chips.empty())
        return "this machine has no GPIO chips (no /dev/gpiochip*)";
    std::string text = "GPIO chips present: ";
    for (size_t i = 0; i < chips.size(); ++i) {
        const GpioChipEntry& chip = chips[i];
        text += (i ? ", " : "") + chip.name;
        if (chip.open_error)
            text += std::string(" (cannot open: ") + std::strerror(chip.open_error) + ")";
        else
            text += " [" + chip.label + "] (" + std::to_string(chip.lines) + " lines)";
    }
    return text;
}

std::string describe_gpio_chips(const std::string& dev_dir)
{
    return describe_gpio_chips(scan_chips(dev_dir).entries);
}

namespace {

std::string not_found(const std::string& spec, const std::vector<GpioChipEntry>& chips)
{
    return "GPIO chip \"" + spec + "\" not found by path, name or label; " + describe_gpio_chips(chips);
}

// The chip `spec` names: a path is opened as it is; anything else is looked up among dev_dir's chips.
Result<gpiod::chip> find_chip(const std::string& spec, const std::string& dev_dir)
{
    if (!spec.empty() && spec.front() == '/') {
        auto chip = open_chip_at(spec);
        if (chip)
            return chip;
        const int code = chip.error().code();
        const auto chips = scan_chips(dev_dir).entries;
        if (code == ENOENT)
            return Error(ENODEV, not_found(spec, chips));
        return Error(code,
            "GPIO chip \"" + spec + "\" cannot be opened: " + std::strerror(code) + "; "
                + describe_gpio_chips(chips));
    }
    ChipScan scan = scan_chips(dev_dir);
    const auto index = match_gpio_chip(spec, scan.entries);
    if (!index)
        return Error(ENODEV, not_found(spec, scan.entries));
    if (!scan.opened[*index]) {
        const GpioChipEntry& entry = scan.entries[*index];
        return Error(entry.open_error,
            "GPIO chip \"" + spec + "\" (" + entry.path + ") cannot be opened: "
                + std::strerror(entry.open_error) + "; " + describe_gpio_chips(scan.entries));
    }
    return std::move(*scan.opened[*index]);
}

} // namespace

Result<std::unique_ptr<GpioInterrupt>> GpioInterrupt::open(const std::string& chip_spec,
    const std::string& line_spec, const std::string& consumer, const std::string& dev_dir)
{
    auto chip = find_chip(chip_spec, dev_dir);
    if (!chip)
        return chip.error();
    try {
        gpiod::line line;
        if (const auto offset = parse_unsigned(line_spec)) {
            if (*offset >= chip->num_lines())
                return Error(ENOENT,
                    "GPIO line " + line_spec + " is not on " + chip->name() + " (" + describe_lines(*chip)
                        + ")");
            line = chip->get_line(*offset);
        } else {
            line = chip->find_line(line_spec);
            if (!line)
                return Error(ENOENT,
                    "no GPIO line named \"" + line_spec + "\" on " + chip->name() + " ("
                        + describe_lines(*chip) + ")");
        }
        line.request({ consumer, gpiod::line_request::EVENT_RISING_EDGE, 0 });
        const int fd = line.event_get_fd();
        std::string label = line.name();
        std::string name = chip->name() + " line " + std::to_string(line.offset())
            + (label.empty() ? "" : " (" + label + ")") + " rising";
        return std::unique_ptr<GpioInterrupt>(new GpioInterrupt(*chip, line, fd, std::move(name)));
    } catch (const std::exception& e) {
        const int code = error_code_of(e, EIO);
        return Error(code,
            "requesting GPIO line " + line_spec + " on " + chip->name() + " for rising edges: " + e.what()
                + (code == EBUSY ? " (another program holds the line)" : ""));
    }
}

GpioInterrupt::GpioInterrupt(gpiod::chip chip, gpiod::line line, int fd, std::string name)
    : chip_(std::move(chip))
    , line_(std::move(line))
    , fd_(fd)
    , name_(std::move(name))
{
}

Result<std::optional<int64_t>> GpioInterrupt::consume()
{
    std::optional<int64_t> latest;
    try {
        // event_wait(0) only checks; event_read() then takes one queued edge without allocating.
        while (line_.event_wait(std::chrono::nanoseconds(0))) {
            const gpiod::line_event event = line_.event_read();
            if (event.event_type == gpiod::line_event::RISING_EDGE)
                latest = event.timestamp.count();
        }
    } catch (const std::exception& e) {
        return Error(error_code_of(e, EIO), "reading events of " + name_ + ": " + e.what());
    }
    return latest;
}

} // namespace acceld::driver
