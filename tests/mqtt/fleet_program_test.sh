#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `accelctl fleet` is accelctl-fleet run in accelctl's place: only accelctl-fleet links libmosquitto
# (and through it OpenSSL), accelctl runs it with its arguments, and says so when it cannot.
# usage: fleet_program_test.sh ACCELCTL ACCELCTL_FLEET LIBEXEC_FLEET
set -euo pipefail
accelctl=$1 fleet=$2 installed=$3
failed=0
check() { # description, then the command that must succeed
  local what=$1
  shift
  if "$@"; then echo "ok - $what"; else echo "not ok - $what"; failed=1; fi
}
needed() { readelf -d "$1" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'; }
accelctl_needs=$(needed "$accelctl")
fleet_needs=$(needed "$fleet")
check "accelctl links no libmosquitto (it needs: $(echo $accelctl_needs))" \
  bash -c '! grep -q libmosquitto <<<"$1"' _ "$accelctl_needs"
check "accelctl-fleet links libmosquitto" grep -q libmosquitto <<<"$fleet_needs"

help=$("$accelctl" fleet --help)
check "accelctl fleet --help is the fleet view's" grep -q "Usage: accelctl fleet" <<<"$help"
rc=0
out=$("$accelctl" fleet 2>&1) || rc=$?
check "accelctl fleet without --broker is refused by the fleet view (exit 64, got $rc)" \
  bash -c '[ "$1" = 64 ] && grep -q -- "--broker" <<<"$2"' _ "$rc" "$out"

# A copy of accelctl with no accelctl-fleet beside it and none installed.
if [ ! -e "$installed" ]; then
  dir=$(mktemp -d)
  trap 'rm -rf "$dir"' EXIT
  cp "$accelctl" "$dir/accelctl"
  rc=0
  out=$("$dir/accelctl" fleet --broker mqtt://127.0.0.1:1 2>&1) || rc=$?
  check "without accelctl-fleet, accelctl fleet says what it cannot run and exits 69 (got $rc: $out)" \
    bash -c '[ "$1" = 69 ] && grep -q "cannot run $2" <<<"$3"' _ "$rc" "$installed" "$out"
else
  echo "ok - # SKIP $installed is installed on this machine"
fi
exit $failed
