// SPDX-License-Identifier: MIT
// The whole `accelctl fit --input xsens_acc.mat --json` as a user runs it: a new accelctl process each
// time (start-up, argument parsing, reading and parsing the file, detection, PSO, LM, alignment, JSON to
// /dev/null), timed by wall clock. Figures only.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace {

void BM_AccelctlFitXsensProcess(benchmark::State& state)
{
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    char program[] = ACCELD_ACCELCTL_PATH;
    char fit[] = "fit";
    char input_flag[] = "--input";
    char input[] = ACCELD_TEST_DATA_DIR "/xsens_acc.mat";
    char json[] = "--json";
    char* argv[] = { program, fit, input_flag, input, json, nullptr };
    for (auto _ : state) {
        pid_t pid = 0;
        if (posix_spawn(&pid, program, &actions, nullptr, argv, environ) != 0) {
            state.SkipWithError("cannot start accelctl");
            break;
        }
        int status = 0;
        ::waitpid(pid, &status, 0);
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
            state.SkipWithError("accelctl fit failed");
            break;
        }
    }
    posix_spawn_file_actions_destroy(&actions);
}
BENCHMARK(BM_AccelctlFitXsensProcess)->Unit(benchmark::kMillisecond)->UseRealTime();

} // namespace

BENCHMARK_MAIN();
