#!/usr/bin/env bash
# The whole test suite: Release and sanitizer builds (warnings as errors), the firmware-flags
# translation unit (built as part of each), a consumer built through find_package(ehvalve) and the
# installed ehvalve-sim's plotting script.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
jobs=$(nproc)

# Formatting first: unformatted C++ fails the suite (fix with tools/format.sh).
bash tools/format.sh --check

cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs"

cmake --preset sanitize >/dev/null
cmake --build --preset sanitize -j "$jobs"
ctest --preset sanitize -j "$jobs"
bash tools/fuzz.sh

# Install to a throw-away prefix and build a downstream project against it.
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install build/release --prefix "$prefix/usr" >/dev/null
cmake -S tests/consumer -B "$prefix/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$prefix/usr" >/dev/null
cmake --build "$prefix/consumer"
"$prefix/consumer/consumer"
echo "consumer: find_package(ehvalve) from an install prefix works"
# The installed ehvalve-sim plots with the script installed beside it, from a moved prefix.
bash tests/tools/installed_plot_script.sh "$prefix/usr"

# The Cortex-M4F image in QEMU, its agreement with the host build, and its symbol table.
bash tools/firmware-test.sh
