#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The C examples as a user meets them: libacceld0 and libacceld-dev installed (staged under a scratch
# DESTDIR), examples/tilt.c built with `cc tilt.c $(pkg-config --cflags --libs acceld)`, the header
# compiled as C++ too, and tilt and level run against the real daemon on the simulated sensor.
# usage: examples_test.sh BUILD_DIR ACCELD EXAMPLE_TILT EXAMPLE_LEVEL [SANITIZERS]
# SANITIZERS: the build's (ACCELD_SANITIZE); a sanitized library needs its runtime in the program too.
set -euo pipefail
build=$1 acceld=$2 example_tilt=$3 example_level=$4 sanitize=()
[ -n "${5:-}" ] && sanitize=("-fsanitize=$5")
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
scratch=$(mktemp -d /tmp/acceld-examples.XXXXXX)
daemon_pid=""
trap '[ -n "$daemon_pid" ] && kill "$daemon_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$scratch"' EXIT
failures=0
ok() { echo "ok - $*"; }
not_ok() {
  echo "not ok - $*"
  failures=$((failures + 1))
}

stage=$scratch/root
for component in libacceld0 libacceld-dev; do
  DESTDIR=$stage cmake --install "$build" --component "$component" >/dev/null
done
pc=$(find "$stage" -name acceld.pc | head -n1)
[ -n "$pc" ] && ok "acceld.pc is installed ($pc)" || not_ok "no acceld.pc in the staged installation"
export PKG_CONFIG_PATH=$(dirname "$pc") PKG_CONFIG_SYSROOT_DIR=$stage
libdir=$(pkg-config --variable=libdir acceld) # under the sysroot, as -L is
cd "$scratch"
if cc -std=c11 -Wall -Wextra -Wpedantic -Werror "${sanitize[@]}" "$repo/examples/tilt.c" $(pkg-config --cflags --libs acceld) -o tilt; then
  ok "cc tilt.c \$(pkg-config --cflags --libs acceld) builds warning-free"
else
  not_ok "tilt.c does not build with pkg-config"
fi
printf '#include <acceld/acceld.h>\nint main() { acceld_sample s {}; return acceld_strerror(ACCELD_E_BUSY) && s.seq == 0 ? 0 : 1; }\n' >cxx.cpp
if c++ -std=c++17 -Wall -Wextra -Wpedantic -Werror "${sanitize[@]}" $(pkg-config --cflags acceld) cxx.cpp $(pkg-config --libs acceld) -o cxx &&
  LD_LIBRARY_PATH=$libdir ./cxx; then
  ok "the header compiles and links as C++"
else
  not_ok "the header does not work from C++"
fi

"$acceld" --simulate --socket "$scratch/acceld.sock" --state-dir "$scratch" --log-level warning \
  >"$scratch/acceld.log" 2>&1 &
daemon_pid=$!
for _ in $(seq 100); do [ -S "$scratch/acceld.sock" ] && break; sleep 0.1; done
export ACCELD_SOCKET=$scratch/acceld.sock
pattern='^pitch [ +-]+[0-9]+\.[0-9]{2}  roll [ +-]+[0-9]+\.[0-9]{2}  (un)?calibrated$'
if out=$(LD_LIBRARY_PATH=$libdir ./tilt 3) && [ "$(grep -cE "$pattern" <<<"$out")" = 3 ]; then
  ok "the installed build of tilt prints three samples"
else
  not_ok "tilt (pkg-config build): '$out'"
fi
# ldd's output whole first: under pipefail, grep -q leaving early can fail the pipe with ldd's SIGPIPE.
deps=$(LD_LIBRARY_PATH=$libdir ldd ./tilt)
if grep -q "$libdir/libacceld.so.0" <<<"$deps"; then
  ok "it runs on the installed libacceld.so.0"
else
  not_ok "tilt does not use the installed library: $(grep acceld <<<"$deps")"
fi
if out=$("$example_tilt" 2) && [ "$(grep -cE "$pattern" <<<"$out")" = 2 ]; then
  ok "examples/tilt (in-tree build) prints two samples"
else
  not_ok "examples/tilt: '$out'"
fi
# level quits at the end of its input: a second of drawing first.
if out=$(sleep 1.5 | "$example_level") && grep -qE '\[-*O?-*\|?-*O?-*\] pitch' <<<"$out"; then
  ok "examples/level draws the bubble"
else
  not_ok "examples/level: '$out'"
fi
if ACCELD_SOCKET=$scratch/none.sock LD_LIBRARY_PATH=$libdir ./tilt 1 2>err.txt; then
  not_ok "tilt without a daemon exits 0"
else
  rc=$?
  [ "$rc" = 69 ] && grep -q "No such file or directory" err.txt && ok "tilt without a daemon exits 69 and says why" ||
    not_ok "tilt without a daemon: exit $rc, '$(cat err.txt)'"
fi
[ "$failures" -eq 0 ] || { cat "$scratch/acceld.log"; exit 1; }
