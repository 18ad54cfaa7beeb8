#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Cross-builds acceld for arm64 with Debian's crossbuild-essential-arm64 and the :arm64 development
# packages, runs the tests but the hardening suite under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR) and builds
# acceld_VERSION_arm64.deb, the package for a Raspberry Pi with a 64-bit OS, without building on the board,
# with the client libraries' packages beside it (libacceld0, libacceld-dev, python3-acceld).
# BUILD_DIR defaults to build-arm64; the acceld package's path is the last line.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$repo/build-arm64}
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive

# Architecture-independent headers come from the host's packages; libraries from :arm64 ones.
host_packages=(crossbuild-essential-arm64 qemu-user-static cmake pkg-config dpkg-dev fakeroot
               libeigen3-dev nlohmann-json3-dev libcli11-dev libsystemd-dev systemd scdoc man-db)
target_packages=(libgpiod-dev libsystemd-dev libtomlplusplus-dev libgtest-dev libgmock-dev libbenchmark-dev
                 libmosquitto-dev)
wanted=("${host_packages[@]}")
for p in "${target_packages[@]}"; do wanted+=("$p:arm64"); done
missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -ne 0 ]; then
  dpkg --print-foreign-architectures | grep -qx arm64 || $sudo dpkg --add-architecture arm64
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq -o DPkg::Lock::Timeout=300 --no-install-recommends "${missing[@]}" >/dev/null
fi

# ctest runs test binaries through CMAKE_CROSSCOMPILING_EMULATOR, but tests that start accelctl
# as a child process need the kernel to run arm64 binaries itself: register qemu with binfmt_misc.
if [ ! -e /proc/sys/fs/binfmt_misc/qemu-aarch64 ]; then
  mountpoint -q /proc/sys/fs/binfmt_misc || $sudo mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc
  $sudo /lib/systemd/systemd-binfmt /usr/lib/binfmt.d/qemu-aarch64.conf
fi

cmake -S "$repo" -B "$build" -DCMAKE_TOOLCHAIN_FILE="$repo/cmake/toolchain-arm64.cmake" \
  -DCMAKE_INSTALL_PREFIX=/usr -DCMAKE_BUILD_TYPE=RelWithDebInfo -DACCELD_WERROR=ON \
  -DACCELD_BUILD_BENCHMARKS=OFF -DACCELD_BUILD_HARDENING_TESTS=OFF "$@" >&2
cmake --build "$build" -j"$(nproc)" >&2
# The hardening suite is left out, and not even compiled: under qemu-user the daemon's RSS is the
# emulator's, and qemu does not pass SO_PEERGROUPS through, which the admin-group checks rely on. So are
# the client libraries' end-to-end tests (label client: a daemon each, emulated, minutes of it); their
# line reader's unit tests run here. Both run natively in CI.
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" -LE '^(hardening|client)$' >&2

# dpkg-shlibdeps reads the arm64 binaries with the cross objdump and looks the libraries up in
# the :arm64 packages.
(cd "$build" && DEB_HOST_ARCH=arm64 cpack -G DEB >&2)
deb=$(ls -t "$build"/acceld_*_arm64.deb | head -n1)
for package in "$deb" "$(dirname "$deb")"/libacceld0_*_arm64.deb; do
  dpkg-deb -f "$package" Package Architecture Depends >&2
done
echo "$deb"
