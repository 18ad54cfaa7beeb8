// SPDX-License-Identifier: MIT
// Fuzzes the request parser (protocol/protocol.h parse_request) with the bytes of one client line.
// Properties: nothing escapes as an exception, accepted requests respect the documented ranges, and the
// ERROR line answering a refused request is one valid JSON object (the message may quote client bytes).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "fuzz/fuzz_check.h"
#include "protocol/protocol.h"

using acceld::protocol::Request;
using acceld::protocol::RequestError;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view line(reinterpret_cast<const char*>(data), size);
    const auto parsed = acceld::protocol::parse_request(line);

    if (const auto* r = std::get_if<Request>(&parsed)) {
        FUZZ_CHECK(r->rate_hz >= 0 && r->rate_hz <= 3200, line);
        FUZZ_CHECK(r->poses == 0 || (r->poses >= 6 && r->poses <= 26), line);
        FUZZ_CHECK(r->duration_s == 0 || (r->duration_s >= 1 && r->duration_s <= 3600), line);
        FUZZ_CHECK(r->duration_s == 0 || r->free, line);
        if (r->cmd != Request::Cmd::kWatch)
            FUZZ_CHECK(r->rate_hz == 0 && !r->raw && !r->native, line);
        if (r->native) // device samples are neither decimated nor calibrated
            FUZZ_CHECK(r->rate_hz == 0 && !r->raw, line);
        if (r->cmd != Request::Cmd::kCalibrate)
            FUZZ_CHECK(r->method.empty() && !r->free && !r->dry_run && r->poses == 0, line);
        return 0;
    }

    const auto& e = std::get<RequestError>(parsed);
    FUZZ_CHECK(!e.message.empty(), line);
    const std::string reply = acceld::protocol::error_line(e.code, e.message);
    FUZZ_CHECK(!reply.empty() && reply.back() == '\n', reply);
    FUZZ_CHECK(reply.find('\n') == reply.size() - 1, reply);
    const auto back = nlohmann::json::parse(reply, nullptr, false);
    FUZZ_CHECK(back.is_object(), reply);
    FUZZ_CHECK(back.value("class", "") == "ERROR", reply);
    FUZZ_CHECK(back.value("code", "") == acceld::protocol::error_code_name(e.code), reply);
    return 0;
}
