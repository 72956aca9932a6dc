#!/usr/bin/env bash
# Installs the Debian packages ehvalve needs that this machine lacks (run as root); extra package
# names given as arguments are installed too (the firmware job adds its cross toolchain).
set -euo pipefail
packages=(cmake ninja-build g++ libeigen3-dev catch2 libbenchmark-dev nlohmann-json3-dev libcli11-dev python3-numpy python3-matplotlib
  clang clang-format libclang-rt-14-dev "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
