#!/usr/bin/env bash
# The main job: builds ehvalve and runs the design report of the paper's predictor.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
build/release/examples/ehvalve-design predictor --gamma 0.4 0.4 0.04 0.04
