#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Checks the configured acceld units: `systemd-analyze verify` must print nothing at all (it exits 0 on
# bad values, so any output is a failure), `systemd-analyze security --offline=yes` must rate the
# service at most 1.5, and the sysusers.d file must create the user and the groups it names.
# usage: check-units.sh UNIT_DIR SYSUSERS_FILE [ACCELD_BINARY]
# Without ACCELD_BINARY (the daemon not built) everything else is checked and the exit is 77 (skip).
set -uo pipefail
unit_dir=$1
sysusers_file=$2
binary=${3:-}
max_exposure=1.5

root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# verify resolves dependencies (sysinit.target, ...) and ExecStart= inside --root, so stage the
# host's units, ours, and the daemon at the path ExecStart= names.
host_unit_dir=$(pkg-config --variable=systemdsystemunitdir systemd 2>/dev/null || echo /lib/systemd/system)
mkdir -p "$root/lib/systemd/system"
cp -a "$host_unit_dir/." "$root/lib/systemd/system/"
cp "$unit_dir/acceld.service" "$unit_dir/acceld.socket" "$root/lib/systemd/system/"
exec_path=$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$unit_dir/acceld.service")
if [ -n "$binary" ]; then
  install -D -m 0755 "$binary" "$root$exec_path"
fi

verify_out=$(systemd-analyze verify --man=no --root="$root" \
  "$root/lib/systemd/system/acceld.service" "$root/lib/systemd/system/acceld.socket" 2>&1)
verify_rc=$?
if [ -z "$binary" ]; then
  # The one complaint expected while the daemon is not built.
  verify_out=$(grep -v "Command $exec_path is not executable" <<<"$verify_out")
  [ "$verify_rc" -ne 0 ] && [ -z "$verify_out" ] && verify_rc=0
fi
if [ -n "$verify_out" ] || [ "$verify_rc" -ne 0 ]; then
  fail "systemd-analyze verify (rc $verify_rc) said:"
  echo "$verify_out"
else
  echo "ok: systemd-analyze verify printed nothing"
fi

security_out=$(systemd-analyze security --offline=yes --root="$root" acceld.service 2>&1)
exposure=$(sed -n 's/.*Overall exposure level for acceld.service: \([0-9.]*\).*/\1/p' <<<"$security_out")
if [ -z "$exposure" ]; then
  fail "no exposure level in systemd-analyze security output:"
  echo "$security_out"
elif awk -v e="$exposure" -v m="$max_exposure" 'BEGIN { exit !(e > m) }'; then
  fail "exposure $exposure is above $max_exposure"
  grep '✗' <<<"$security_out"
else
  echo "ok: systemd-analyze security rates acceld.service $exposure (at most $max_exposure)"
fi
if grep -q 'Unknown\|ignoring' <<<"$security_out"; then
  fail "systemd-analyze security warned:"
  grep 'Unknown\|ignoring' <<<"$security_out"
fi

sysroot="$root/sysusers"
mkdir -p "$sysroot/etc"
sysusers_out=$(systemd-sysusers --root="$sysroot" "$sysusers_file" 2>&1)
if [ $? -ne 0 ] || grep -qi 'warn\|ignor\|fail' <<<"$sysusers_out"; then
  fail "systemd-sysusers said: $sysusers_out"
fi
for group in acceld acceld-admin i2c gpio; do
  grep -q "^$group:" "$sysroot/etc/group" || fail "sysusers created no group $group"
done
user_line=$(grep '^acceld:' "$sysroot/etc/passwd")
if [ -z "$user_line" ]; then
  fail "sysusers created no user acceld"
else
  uid=$(cut -d: -f3 <<<"$user_line")
  home=$(cut -d: -f6 <<<"$user_line")
  shell=$(cut -d: -f7 <<<"$user_line")
  [ "$uid" -lt 1000 ] || fail "acceld uid $uid is not a system uid"
  [ "$home" = /var/lib/acceld ] || fail "acceld home is $home"
  case "$shell" in */nologin | */false) ;; *) fail "acceld has the login shell $shell" ;; esac
  echo "ok: sysusers creates $user_line and the groups acceld, acceld-admin, i2c, gpio"
fi

if [ "$failures" -ne 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
if [ -z "$binary" ]; then
  echo "skip: acceld is not built, so ExecStart=$exec_path was not checked"
  exit 77
fi
echo "all unit checks passed"
