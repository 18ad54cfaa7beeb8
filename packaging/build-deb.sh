#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the Debian packages from a checkout: acceld_VERSION_ARCH.deb and, beside it, the client
# libraries' libacceld0_VERSION_ARCH.deb, libacceld-dev_VERSION_ARCH.deb and python3-acceld_VERSION_all.deb.
# Configures BUILD_DIR (default build-pkg) for /usr without tests or benchmarks, builds (programs,
# library and manual pages), runs CPack, and prints the acceld package's path on the last line (the
# others are in the same directory). Extra arguments go to CMake (cross builds pass their toolchain
# file this way; -DACCELD_PACKAGE_CONTACT="NAME <ADDRESS>" sets the Maintainer field).
# lintian (Debian 12's) finds no error and no warning in any of them; CI checks that.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$repo/build-pkg}
cmake -S "$repo" -B "$build" -DCMAKE_INSTALL_PREFIX=/usr -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DACCELD_WERROR=ON -DACCELD_BUILD_TESTS=OFF -DACCELD_BUILD_BENCHMARKS=OFF "$@" >&2
cmake --build "$build" -j"$(nproc)" >&2
(cd "$build" && cpack -G DEB >&2)
ls -t "$build"/acceld_*.deb | head -n1
