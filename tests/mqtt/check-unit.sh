#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Checks the configured acceld-mqtt.service: `systemd-analyze verify` must print nothing, and
# `systemd-analyze security --offline=yes` must rate it at most 2.0.
# usage: check-unit.sh UNIT_DIR ACCELD_MQTT_BINARY
set -uo pipefail
unit_dir=$1
binary=$2
max_exposure=2.0

root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

host_unit_dir=$(pkg-config --variable=systemdsystemunitdir systemd 2>/dev/null || echo /lib/systemd/system)
mkdir -p "$root/lib/systemd/system"
cp -a "$host_unit_dir/." "$root/lib/systemd/system/"
cp "$unit_dir/acceld-mqtt.service" "$unit_dir/acceld.socket" "$root/lib/systemd/system/"
exec_path=$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$unit_dir/acceld-mqtt.service")
install -D -m 0755 "$binary" "$root$exec_path"

verify_out=$(systemd-analyze verify --man=no --root="$root" "$root/lib/systemd/system/acceld-mqtt.service" 2>&1)
verify_rc=$?
if [ -n "$verify_out" ] || [ "$verify_rc" -ne 0 ]; then
  fail "systemd-analyze verify (rc $verify_rc) said:"
  echo "$verify_out"
else
  echo "ok: systemd-analyze verify printed nothing"
fi

security_out=$(systemd-analyze security --offline=yes --root="$root" acceld-mqtt.service 2>&1)
exposure=$(sed -n 's/.*Overall exposure level for acceld-mqtt.service: \([0-9.]*\).*/\1/p' <<<"$security_out")
if [ -z "$exposure" ]; then
  fail "no exposure level in systemd-analyze security output:"
  echo "$security_out"
elif awk -v e="$exposure" -v m="$max_exposure" 'BEGIN { exit !(e > m) }'; then
  fail "exposure $exposure is above $max_exposure"
  grep '✗' <<<"$security_out"
else
  echo "ok: systemd-analyze security rates acceld-mqtt.service $exposure (at most $max_exposure)"
fi
if grep -q 'Unknown\|ignoring' <<<"$security_out"; then
  fail "systemd-analyze security warned:"
  grep 'Unknown\|ignoring' <<<"$security_out"
fi
grep -q '^RestartPreventExitStatus=.*\b78\b' "$unit_dir/acceld-mqtt.service" || fail "78 may be restarted in a loop"
grep -q '^RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6$' "$unit_dir/acceld-mqtt.service" \
  || fail "RestrictAddressFamilies= is not AF_UNIX AF_INET AF_INET6"
# The bridge copes without the network; pulling in network-online.target made each start wait for
# systemd-networkd-wait-online (2 min without a link).
grep -Eq '^(Wants|Requires)=.*network-online\.target' "$unit_dir/acceld-mqtt.service" \
  && fail "the unit pulls in network-online.target: a start waits for the network"
[ "$failures" -eq 0 ]
