#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The README's first command: installs what is missing, builds, starts acceld on the simulated ADXL345
# with a temporary socket and state directory, calibrates it unattended with `accelctl calibrate`, shows
# the calibrated pitch and roll for a few seconds, then stops the daemon and removes what it made.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
build=${BUILD_DIR:-build}
cmake -S . -B "$build" >/dev/null
cmake --build "$build" -j"$(nproc)" --target acceld accelctl

work=$(mktemp -d /tmp/acceld-demo.XXXXXX)
sock=$work/acceld.sock
daemon_pid=""
cleanup() {
  if [ -n "$daemon_pid" ]; then
    kill "$daemon_pid" 2>/dev/null || true
    wait "$daemon_pid" 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

echo "== starting acceld --simulate (socket $sock)"
"$build/daemon/acceld" --simulate --socket "$sock" --state-dir "$work/state" --log-level notice \
  2>"$work/acceld.log" &
daemon_pid=$!
for _ in $(seq 100); do
  [ -S "$sock" ] && break
  sleep 0.1
done
ctl() { "$build/cli/accelctl" --socket "$sock" "$@"; }
ctl read >/dev/null 2>&1 || sleep 1

echo "== accelctl status"
ctl status
echo
echo "== accelctl calibrate (the simulated device turns to each pose by itself)"
ctl calibrate
echo
echo "== accelctl calibration"
ctl calibration
echo
echo "== accelctl watch: calibrated pitch and roll for 4 seconds"
ctl watch --rate 10 -n 40
echo
echo "== daemon log"
sed 's/^<[0-9]>//' "$work/acceld.log"
