#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs what is missing, builds warning-free and runs every test. BUILD_DIR and extra CMake
# arguments (e.g. -DACCELD_SANITIZE=thread) may be given: tools/test.sh -DACCELD_SANITIZE=thread
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
build=${BUILD_DIR:-build}
cmake -S . -B "$build" -DACCELD_WERROR=ON "$@"
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)"
