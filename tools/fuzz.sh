#!/bin/bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer harnesses in fuzz/ with clang and runs each for SECONDS on a scratch copy of its
# seed corpus (the repository's corpus is never written). Exits non-zero if any fuzzer finds a crash, a
# leak, a timeout or runs out of memory; prints one line per fuzzer with its executions and coverage.
#
#   tools/fuzz.sh [SECONDS] [TARGET...]     SECONDS defaults to 60; TARGETs: request config mount_matrix
#                                           coefficients recording client_line (default: all)
# Environment: FUZZ_BUILD_DIR (default build-fuzz), FUZZ_LOG_DIR (default $FUZZ_BUILD_DIR/logs),
#              FUZZ_NO_BUILD=1 to reuse an existing build, FUZZ_BUILD_ONLY=1 to build and not run,
#              CXX (default clang++-14, then clang++), CC (default clang-14, then clang),
#              FUZZ_JOBS fuzzers at once (default: the number of cores),
#              FUZZ_KEEP_GOING=1 for long runs: fork mode, a finding is saved and the run goes on (the exit
#              status still reports it).
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(request config mount_matrix coefficients recording client_line)
if ! [[ $seconds =~ ^[0-9]+$ ]] || [[ $seconds -eq 0 ]]; then
    echo "usage: $0 [SECONDS] [TARGET...]" >&2
    exit 64
fi

build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
logs=${FUZZ_LOG_DIR:-$build/logs}

# Longest input each fuzzer tries: about the size a real input of that kind has, with room to spare.
declare -A max_len=([request]=4096 [config]=4096 [mount_matrix]=256 [coefficients]=4096 [recording]=4096
    [client_line]=4096)
declare -A dict=([request]=json [config]=toml [mount_matrix]=mount_matrix [coefficients]=json
    [recording]=recording [client_line]=daemon_lines)
for t in "${targets[@]}"; do
    if [[ -z ${max_len[$t]:-} ]]; then
        echo "$0: unknown target '$t' (known: ${!max_len[*]})" >&2
        exit 64
    fi
done

if [[ ${FUZZ_NO_BUILD:-0} != 1 ]]; then
    cxx=${CXX:-$(command -v clang++-14 || command -v clang++ || true)}
    cc=${CC:-$(command -v clang-14 || command -v clang || true)}
    if [[ -z $cxx || -z $cc ]]; then
        echo "$0: clang++ not found (apt-get install clang-14 libclang-rt-14-dev)" >&2
        exit 69
    fi
    cmake -S "$root/fuzz" -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_C_COMPILER="$cc" >/dev/null
    cmake --build "$build" -j"$(nproc)" --target "${targets[@]/#/fuzz_}" >/dev/null
fi
[[ ${FUZZ_BUILD_ONLY:-0} != 1 ]] || exit 0

scratch=$(mktemp -d "${TMPDIR:-/tmp}/acceld-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
mkdir -p "$logs"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

keep_going=()
[[ ${FUZZ_KEEP_GOING:-0} != 1 ]] || keep_going=(-fork=1 -ignore_crashes=1)

# One fuzzer; its summary line goes to $scratch/result_TARGET.
fuzz_one() {
    local t=$1 corpus artifacts log status execs done_line cov ft corp result
    corpus=$scratch/corpus/$t
    artifacts=$build/artifacts/$t
    log=$logs/fuzz_$t.log
    mkdir -p "$corpus" "$artifacts"
    cp "$root/fuzz/corpus/$t/"* "$corpus/"
    status=0
    "$build/fuzz_$t" "$corpus" -max_total_time="$seconds" -max_len="${max_len[$t]}" \
        -dict="$root/fuzz/dicts/${dict[$t]}.dict" -rss_limit_mb=2048 -timeout=10 \
        -artifact_prefix="$artifacts/" -print_final_stats=1 "${keep_going[@]}" >"$log" 2>&1 || status=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    # Progress lines: "#N DONE cov: ..." in-process, "#N: cov: ..." in fork mode.
    done_line=$(grep -E '^#[0-9]+(:|[[:space:]]+(DONE|pulse|NEW|REDUCE|INITED))' "$log" | tail -1 || true)
    [[ -n $execs ]] || execs=$(sed -n 's/^#\([0-9]*\):.*/\1/p' <<<"$done_line")
    cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$done_line")
    ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$done_line")
    corp=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$done_line")
    if [[ $status -eq 0 ]]; then
        result=ok
    else
        result="FAILED (exit $status; log $log; inputs in $artifacts)"
    fi
    printf 'fuzz_%-13s %4ss  execs %10s  cov %5s  ft %6s  corpus %5s  %s\n' "$t" "$seconds" \
        "${execs:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$result" >"$scratch/result_$t"
    return "$status"
}

# FUZZ_JOBS fuzzers at once (default: one per core); each is single-threaded.
parallel=${FUZZ_JOBS:-$(nproc)}
for t in "${targets[@]}"; do
    while [[ $(jobs -rp | wc -l) -ge $parallel ]]; do
        wait -n || true
    done
    fuzz_one "$t" &
done
wait || true
failed=0
for t in "${targets[@]}"; do
    if [[ -f $scratch/result_$t ]]; then
        cat "$scratch/result_$t"
        grep -q ' ok$' "$scratch/result_$t" || failed=1
    else
        echo "fuzz_$t: no result" >&2
        failed=1
    fi
done
exit $failed
