#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs the Debian 12 packages acceld needs to build and test, skipping what is already there.
set -euo pipefail
packages=(build-essential cmake pkg-config git scdoc man-db
          libgpiod-dev libeigen3-dev libsystemd-dev nlohmann-json3-dev libtomlplusplus-dev libcli11-dev
          libgtest-dev libgmock-dev libbenchmark-dev
          libmosquitto-dev mosquitto
          systemd socat python3 python3-pytest python3-pip "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "installing: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
