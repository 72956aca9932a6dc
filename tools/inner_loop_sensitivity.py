#!/usr/bin/env python3
"""How far Table 3 moves when the coil is not the one the drive was designed for.

Runs `ehvalve-sim report` on the nominal valve and on valves whose coil has R +25 % (hot) and
L -20 % / +20 %, alone and together, the controller and the current regulator always designed
from the nominal valve (what the drive knows; the regulator takes the L it measures at power-up,
docs/MODEL.md §2.1, and keeps the datasheet's R). Prints, for the digital controller at each
pressure, every numeric Table-3 figure on the nominal valve and its largest relative change
over those coils, against a +-10 % bound (docs/MODEL.md §9).

    tools/inner_loop_sensitivity.py [--build build/release] [--out out/sensitivity] [--limit 10]
"""
import argparse
import json
import os
import subprocess
import sys

CASES = [  # (name, resistance factor, inductance factor)
    ("R +25 %", 1.25, 1.0),
    ("L -20 %", 1.0, 0.8),
    ("L +20 %", 1.0, 1.2),
    ("R +25 %, L -20 %", 1.25, 0.8),
    ("R +25 %, L +20 %", 1.25, 1.2),
]


def run(cmd):
    done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        sys.exit(f"inner_loop_sensitivity: {' '.join(cmd)} failed: {done.stderr.strip()}")
    return done.stdout


def report(sim, out, valve_file=None):
    cmd = [sim, "report", "--no-plots", "--out", out]
    if valve_file:
        cmd += ["--valve", valve_file]
    run(cmd)
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


# Display unit of each metric: (name, factor from SI); a yes/no metric has none.
UNITS = {"delay_s": ("ms", 1e3), "residual_max_m": ("um", 1e6), "residual_rms_m": ("um", 1e6),
         "slew_rate_m_per_s": ("m/s", 1.0), "max_magnitude_deviation_db": ("dB", 1.0),
         "current_chatter_a": ("mA", 1e3)}


def figures(rep):
    """{(requirement id, pressure): (label, unit, factor, value)}, the digital controller's."""
    out = {}
    for req in rep["requirements"]:
        if req["metric"] not in UNITS or req["id"].endswith("_paper"):
            continue  # yes/no rows, and the second bound of a figure already listed
        unit, factor = UNITS[req["metric"]]
        for r in req["results"]:
            if r["controller"] == "digital" and r["value"] is not None:
                out[(req["id"], r["pressure_bar"])] = (req["label"], unit, factor, float(r["value"]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build/release", help="the build tree with examples/")
    ap.add_argument("--out", default="out/sensitivity", help="where the reports are written")
    ap.add_argument("--limit", type=float, default=10.0, help="the allowed change, percent")
    a = ap.parse_args()
    sim = os.path.join(a.build, "examples", "ehvalve-sim")
    design = os.path.join(a.build, "examples", "ehvalve-design")
    os.makedirs(a.out, exist_ok=True)
    nominal_valve = json.loads(run([design, "valve", "--json"]))
    nominal = figures(report(sim, os.path.join(a.out, "nominal")))
    changes = {key: [] for key in nominal}
    for k, (name, r_factor, l_factor) in enumerate(CASES):
        valve = json.loads(json.dumps(nominal_valve))
        valve["coil"]["resistance_ohm"] *= r_factor
        valve["coil"]["inductance_h"] *= l_factor
        path = os.path.join(a.out, f"valve_{k}.json")
        with open(path, "w") as f:
            json.dump(valve, f, indent=1)
        case = figures(report(sim, os.path.join(a.out, f"case_{k}"), path))
        for key, (_, _, _, value) in case.items():
            base = nominal[key][3] if key in nominal else 0.0
            if base != 0:
                changes[key].append((100.0 * (value - base) / abs(base), value - base, name))

    print(f"digital controller; coil R and L off the design's, the controller nominal, the regulator"
          f" at the datasheet's R with the L it measures;"
          f" limit +-{a.limit:g} %")
    print(f"{'figure (Table 3)':48}{'bar':>5}{'nominal':>9} {'unit':5}{'lowest':>9}{'highest':>9}"
          f"{'worst':>10}  verdict  worst case")
    failed = judged = 0
    for key, (label, unit, factor, value) in nominal.items():
        moved = changes[key]
        row = f"{label:48}{key[1]:>5g}{value * factor:>9.4g} {unit:5}"
        if not moved:
            print(f"{row}{'':>28}  n/a (nominal 0)")
            continue
        low, high = min(moved), max(moved)
        worst = max(moved, key=lambda c: abs(c[0]))
        ok = abs(worst[0]) <= a.limit
        judged += 1
        failed += not ok
        print(f"{row}{low[0]:>+8.1f}%{high[0]:>+8.1f}%{worst[1] * factor:>+10.3g}  "
              f"{'met    ' if ok else 'NOT met'}  {worst[2]}")
    print(f"{failed} of {judged} figures move by more than {a.limit:g} % (worst: the change in the"
          f" figure's unit)")


if __name__ == "__main__":
    main()
