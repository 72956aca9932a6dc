#!/usr/bin/env python3
"""Turns a Google Benchmark JSON report into the markdown table the README quotes.

Each case's ratio is to the flat hand-written reference of its own block and scalar type:
BM_<Block>Tick<float> -> BM_<Block>FlatReference<float>. A block without one gets no ratio.
"""
import json
import os
import re
import sys

BUDGET_NS = 100e3  # one control tick, 100 us


def scalar(name):
    m = re.search(r"<([^>]*)>", name)
    return m.group(1) if m else ""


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
        # Exactly BM_<Block>Tick beside BM_<Block>FlatReference: a variant (say TickOrder6) runs
        # other arithmetic than the reference, so it gets no ratio.
        same = [r for r in refs if scalar(r) == scalar(name)
                and name.split("<")[0] == r.split("<")[0].replace("FlatReference", "Tick")]
        ratio = "—"
        if same:
            ref = same[0]
            ratio = f"{ns / rows[ref]:.2f}× ({ref.split('<')[0].removeprefix('BM_')})"
        per_tick = any(k in name for k in ("Tick", "FlatReference", "Substep"))
        share = f"{100 * ns / BUDGET_NS:.4f} %" if per_tick else "—"
        lines.append(f"| `{name}` | {ns:.1f} | {ratio} | {share} |")
    ctx = report.get("context", {})
    header = (f"Benchmarks: {ctx.get('date', '')}, {ctx.get('num_cpus', '?')} CPUs at "
              f"{ctx.get('mhz_per_cpu', '?')} MHz; ehvalve in Release; median of the repetitions.\n\n")
    text = header + "\n".join(lines) + "\n"
    with open(out, "w") as f:
        f.write(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: bench_table.py BENCH.json OUT.md")
    main(sys.argv[1], sys.argv[2])
