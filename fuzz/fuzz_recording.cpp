// SPDX-License-Identifier: MIT
// Fuzzes the recording loader (calib/recording.h parse_recording) with file contents.
// Properties: nothing escapes as an exception, an accepted recording has at least one sample, finite
// values, a time column that is absent or one entry per sample and never goes backwards, and the same
// samples come back when it is written out as CSV and read again.
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "calib/recording.h"
#include "fuzz/fuzz_check.h"

namespace {

constexpr std::string_view kSource = "fuzz.csv";

std::string as_csv(const acceld::calib::Recording& rec)
{
    std::string out = rec.has_time() ? "t,x,y,z\n" : "x,y,z\n";
    char buf[128];
    for (size_t i = 0; i < rec.size(); ++i) {
        if (rec.has_time()) {
            std::snprintf(buf, sizeof buf, "%.17g,", rec.t[i]);
            out += buf;
        }
        std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g\n", rec.h[i].x(), rec.h[i].y(), rec.h[i].z());
        out += buf;
    }
    return out;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto parsed = acceld::calib::parse_recording(text, kSource);
    if (!parsed) {
        const std::string& message = parsed.error().message();
        FUZZ_CHECK(message.starts_with(kSource), message);
        FUZZ_CHECK(parsed.error().code() == EINVAL, message);
        return 0;
    }
    const acceld::calib::Recording& rec = *parsed;
    FUZZ_CHECK(rec.size() > 0, text);
    FUZZ_CHECK(!rec.has_time() || rec.t.size() == rec.h.size(), text);
    for (size_t i = 0; i < rec.size(); ++i) {
        FUZZ_CHECK(rec.h[i].allFinite(), text);
        if (rec.has_time()) {
            FUZZ_CHECK(std::isfinite(rec.t[i]), text);
            FUZZ_CHECK(i == 0 || rec.t[i] >= rec.t[i - 1], text);
        }
    }

    const std::string csv = as_csv(rec);
    const auto again = acceld::calib::parse_recording(csv, kSource);
    FUZZ_CHECK(again.ok(), again.ok() ? std::string_view(csv) : again.error().message());
    FUZZ_CHECK(again->t == rec.t, csv);
    FUZZ_CHECK(again->h == rec.h, csv);
    return 0;
}
