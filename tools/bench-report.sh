#!/usr/bin/env bash
# Runs every benchmark (Release) and writes out/benchmarks.json and the table out/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target ehvalve-bench
mkdir -p out
build/release/benchmarks/ehvalve-bench --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_out=out/benchmarks.json \
  --benchmark_out_format=json "$@" >/dev/null
python3 tools/bench_table.py out/benchmarks.json out/benchmarks.md
