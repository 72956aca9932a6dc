#!/usr/bin/env bash
# The main job: builds ehvalve-sim (Release) and runs the paper's experiments in closed loop for
# the analogue, Tustin and EMC digital controllers at 20 and 100 bar. Prints the requirements
# table (Table 3) and writes report.json, traces, spectra and plots to out/report (or $1).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
out=${1:-out/report}
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target ehvalve-sim ehvalve-design
build/release/examples/ehvalve-sim report --out "$out"
echo "plots: $out/plots/*.png"
