// SPDX-License-Identifier: MIT
// What the tests of libacceld against the real daemon share: a handle that closes itself, a daemon on
// the simulated sensor (the hardening tests' harness), and reading once it has its first sample.
#ifndef ACCELD_TESTS_CLIENT_LIBACCELD_FIXTURE_H
#define ACCELD_TESTS_CLIENT_LIBACCELD_FIXTURE_H

#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "acceld/acceld.h"
#include "tests/hardening/daemon_harness.h"

namespace acceld::client_test {

using acceld::hardening::Daemon;
using acceld::hardening::DaemonOptions;
using acceld::hardening::TempDir;
using json = nlohmann::json;

struct Closer {
    void operator()(acceld_client* c) const { acceld_close(c); }
};
using Handle = std::unique_ptr<acceld_client, Closer>;

inline Handle open_client(const std::string& path, int* error = nullptr)
{
    int e = 0;
    Handle h(acceld_open(path.c_str(), &e));
    if (error)
        *error = e;
    return h;
}

// A daemon on the simulated sensor, started by the constructor; `ok` says whether it answers.
struct Simulated {
    explicit Simulated(const std::string& tag, std::string config = "")
        : dir(tag)
        , daemon(dir, options(std::move(config)))
    {
        ok = daemon.start(error);
    }
    static DaemonOptions options(std::string config)
    {
        DaemonOptions o;
        o.config_toml = std::move(config);
        o.log_level = "warning";
        return o;
    }
    TempDir dir;
    Daemon daemon;
    std::string error;
    bool ok = false;
};

inline double monotonic_s()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) / 1e9;
}

// The next sample, retried across ACCELD_E_UNAVAILABLE until the daemon has its first one.
inline int read_when_ready(acceld_client* c, acceld_sample* s)
{
    int r = 0;
    for (int i = 0; i < 100; ++i) {
        if ((r = acceld_read(c, s, 2000)) != ACCELD_E_UNAVAILABLE)
            return r;
        ::usleep(20000);
    }
    return r;
}

// Collects n samples of the watch (fails the test on an error).
inline std::vector<acceld_sample> collect(acceld_client* c, size_t n, int timeout_ms = 3000)
{
    std::vector<acceld_sample> out;
    while (out.size() < n) {
        acceld_sample s {};
        const int r = acceld_next(c, &s, timeout_ms);
        EXPECT_EQ(r, 0) << acceld_strerror(r) << " after " << out.size() << " samples";
        if (r != 0)
            break;
        out.push_back(s);
    }
    return out;
}

// A daemon on the simulated sensor and a handle on it, once the daemon has its first sample (`first`);
// `ok` says whether all went well, `error` what did not.
struct Connected {
    explicit Connected(const std::string& tag, std::string config = "")
        : sim(tag, std::move(config))
    {
        if (!sim.ok) {
            error = sim.error;
            return;
        }
        int e = 0;
        c = open_client(sim.daemon.socket_path(), &e);
        const int r = c ? read_when_ready(c.get(), &first) : e;
        ok = r == 0;
        if (!ok)
            error = acceld_strerror(r);
    }
    acceld_client* get() const { return c.get(); }
    std::string socket() const { return sim.daemon.socket_path(); }
    Simulated sim;
    Handle c;
    acceld_sample first {};
    std::string error;
    bool ok = false;
};

// The PROGRESS of a session (calibrate, level_zero), through the callback.
struct ProgressLog {
    std::vector<std::string> states;
    std::vector<double> fractions;
    int cancel_at_capture = 0; // cancel at the first "capturing" when set
};

inline int record_progress(const acceld_progress* p, void* user)
{
    auto* log = static_cast<ProgressLog*>(user);
    log->states.emplace_back(p->state);
    log->fractions.push_back(p->fraction);
    EXPECT_EQ(json::parse(p->json).value("class", ""), "PROGRESS");
    return log->cancel_at_capture && std::strcmp(p->state, "capturing") == 0;
}

} // namespace acceld::client_test

#endif
