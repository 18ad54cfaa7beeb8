// SPDX-License-Identifier: MIT
// `accelctl fit --json` of a recording side by side with another calibration program on the same
// machine, alternating run by run so that both see the same load: wall and CPU time of each process
// (wait4), their medians and the ratio. Figures only; docs/PERFORMANCE.md says how to build imu_tk's
// calibration as the reference.
//
//   fit_reference_bench [--runs N] [--input FILE] [--method M] [-- REFERENCE ARGS...]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace {

struct Times {
    std::vector<double> wall, cpu;
};

double now_s()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double seconds(const timeval& tv)
{
    return static_cast<double>(tv.tv_sec) + static_cast<double>(tv.tv_usec) * 1e-6;
}

// Runs argv with its output to /dev/null; false when it cannot start or does not exit 0.
bool run(const std::vector<std::string>& args, Times& t)
{
    std::vector<char*> argv;
    for (const std::string& a : args)
        argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
    const double start = now_s();
    pid_t pid = 0;
    const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0)
        return false;
    int status = 0;
    rusage ru {};
    if (wait4(pid, &status, 0, &ru) != pid)
        return false;
    t.wall.push_back(now_s() - start);
    t.cpu.push_back(seconds(ru.ru_utime) + seconds(ru.ru_stime));
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

double least(const std::vector<double>& v)
{
    return v.empty() ? 0 : *std::min_element(v.begin(), v.end());
}

void print(const char* name, const Times& t)
{
    std::printf("%-10s wall median %.4f s, min %.4f s; CPU median %.4f s, min %.4f s (%zu runs)\n", name,
        median(t.wall), least(t.wall), median(t.cpu), least(t.cpu), t.wall.size());
}

} // namespace

int main(int argc, char** argv)
{
    int runs = 20;
    std::string input = ACCELD_TEST_DATA_DIR "/xsens_acc.mat";
    std::string method = "auto";
    std::vector<std::string> reference;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--runs" && i + 1 < argc)
            runs = std::max(1, std::atoi(argv[++i]));
        else if (a == "--input" && i + 1 < argc)
            input = argv[++i];
        else if (a == "--method" && i + 1 < argc)
            method = argv[++i];
        else if (a == "--") {
            reference.assign(argv + i + 1, argv + argc);
            break;
        } else {
            std::fprintf(
                stderr, "usage: %s [--runs N] [--input FILE] [--method M] [-- REFERENCE ARGS...]\n", argv[0]);
            return 64;
        }
    }
    const std::vector<std::string> fit
        = { ACCELD_ACCELCTL_PATH, "fit", "--input", input, "--method", method, "--json" };
    Times ours, theirs;
    for (int i = 0; i < runs; ++i) {
        if (!run(fit, ours)) {
            std::fprintf(stderr, "accelctl fit failed\n");
            return 1;
        }
        if (!reference.empty() && !run(reference, theirs)) {
            std::fprintf(stderr, "%s failed\n", reference.front().c_str());
            return 1;
        }
    }
    std::printf("accelctl fit --input %s --method %s --json, alternating with %s\n", input.c_str(),
        method.c_str(), reference.empty() ? "nothing" : reference.front().c_str());
    print("accelctl", ours);
    if (reference.empty())
        return 0;
    print("reference", theirs);
    std::printf("ratio accelctl / reference: wall %.3f (medians), %.3f (minima); CPU %.3f (medians), %.3f "
                "(minima)\n",
        median(ours.wall) / median(theirs.wall), least(ours.wall) / least(theirs.wall),
        median(ours.cpu) / median(theirs.cpu), least(ours.cpu) / least(theirs.cpu));
    return 0;
}
