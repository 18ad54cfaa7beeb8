// The CPU time a process has used, from the scheduler's own accounting (/proc/PID/task/*/schedstat,
// nanoseconds). utime and stime in /proc/PID/stat are sampled at the 100 Hz tick, and a daemon whose
// wake-ups are timer-aligned is then overcharged, by close to twice at 40 Hz.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include <sys/types.h>

namespace acceld {

// Seconds summed over the threads alive now; -1 when the process is gone.
inline double process_cpu_seconds(pid_t pid)
{
    std::error_code ec;
    const std::filesystem::path tasks = "/proc/" + std::to_string(pid) + "/task";
    double total_ns = 0;
    bool any = false;
    for (auto it = std::filesystem::directory_iterator(tasks, ec);
         !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
        std::ifstream in(it->path() / "schedstat");
        double run_ns = 0;
        if (in >> run_ns) {
            total_ns += run_ns;
            any = true;
        }
    }
    return any ? total_ns / 1e9 : -1;
}

} // namespace acceld
