// SPDX-License-Identifier: MIT
// The CPU time a process has used, from the scheduler's own accounting (/proc/PID/task/*/schedstat,
// nanoseconds). utime and stime in /proc/PID/stat are sampled at the 100 Hz tick, and a daemon whose
// wake-ups are timer-aligned is then overcharged, by close to twice at 40 Hz.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <sys/types.h>

namespace acceld {

// The two first fields of /proc/PID/task/*/schedstat, summed over the threads alive now: time on a CPU
// (ns) and the number of times a thread was put on one (about one per wake-up for a thread that
// sleeps between events). Both -1 when the process is gone.
struct SchedFigures {
    double run_ns = -1;
    double timeslices = -1;
};

inline SchedFigures process_sched_figures(pid_t pid)
{
    std::error_code ec;
    const std::filesystem::path tasks = "/proc/" + std::to_string(pid) + "/task";
    SchedFigures total { 0, 0 };
    bool any = false;
    for (auto it = std::filesystem::directory_iterator(tasks, ec);
         !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
        std::ifstream in(it->path() / "schedstat");
        double run_ns = 0, wait_ns = 0, slices = 0;
        if (in >> run_ns >> wait_ns >> slices) {
            total.run_ns += run_ns;
            total.timeslices += slices;
            any = true;
        }
    }
    return any ? total : SchedFigures {};
}

// Seconds summed over the threads alive now; -1 when the process is gone.
inline double process_cpu_seconds(pid_t pid)
{
    const SchedFigures f = process_sched_figures(pid);
    return f.run_ns < 0 ? -1 : f.run_ns / 1e9;
}

} // namespace acceld
