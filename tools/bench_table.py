#!/usr/bin/env python3
"""Turns a Google Benchmark JSON report into the markdown table the README quotes.

Each case's ratio is to the flat hand-written reference of the same scalar type whose name
shares the longest prefix with it (BM_PredictorTick<float> -> BM_PredictorFlatReference<float>).
"""
import json
import os
import re
import sys

BUDGET_NS = 100e3  # one control tick, 100 us


def scalar(name):
    m = re.search(r"<([^>]*)>", name)
    return m.group(1) if m else ""


def common_prefix(a, b):
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return n


def main(path, out):
    with open(path) as f:
        report = json.load(f)
    rows = {}
    for b in report["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        name = b.get("run_name", b["name"])
        scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
        rows[name] = b["real_time"] * scale
    refs = [n for n in rows if "FlatReference" in n]
    lines = [
        "| case | ns per call | ratio to flat reference | share of the 100 µs tick |",
        "| --- | ---: | ---: | ---: |",
    ]
    for name, ns in rows.items():
        same = [r for r in refs if scalar(r) == scalar(name) and r != name]
        ratio = "—"
        if same and "FlatReference" not in name:
            ref = max(same, key=lambda r: common_prefix(r, name))
            ratio = f"{ns / rows[ref]:.2f}× ({ref.split('<')[0].removeprefix('BM_')})"
        lines.append(f"| `{name}` | {ns:.1f} | {ratio} | {100 * ns / BUDGET_NS:.4f} % |")
    ctx = report.get("context", {})
    header = (f"Benchmarks: {ctx.get('date', '')}, {ctx.get('num_cpus', '?')} CPUs at "
              f"{ctx.get('mhz_per_cpu', '?')} MHz, library build type "
              f"{ctx.get('library_build_type', '?')}; median of the repetitions.\n\n")
    text = header + "\n".join(lines) + "\n"
    with open(out, "w") as f:
        f.write(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: bench_table.py BENCH.json OUT.md")
    main(sys.argv[1], sys.argv[2])
