#!/usr/bin/env bash
# `report`'s pressures: the paper's 20 and 100 bar by default, or --pressure-bar alone, the design
# at each column's pressure unless --design-pressure-bar; a valve file's own pressure drop that no
# column runs at is warned of (one line, the run written), one that a column runs at is not.
# Usage: report_pressures.sh SIM
set -euo pipefail
sim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo '{"flow": {"pressure_drop_pa": 5e6}}' >"$work/p50.json"
echo '{"flow": {"pressure_drop_pa": 1e7}}' >"$work/p100.json"
report=("$sim" report --points 2 --no-plots)
"${report[@]}" --out "$work/default" >/dev/null 2>"$work/default.err"
"${report[@]}" --pressure-bar 30 --out "$work/option" >/dev/null 2>"$work/option.err"
"${report[@]}" --valve "$work/p50.json" --out "$work/file" >/dev/null 2>"$work/file.err"
"${report[@]}" --valve "$work/p50.json" --pressure-bar 50 --out "$work/file50" >/dev/null 2>"$work/file50.err"
"${report[@]}" --design-valve "$work/p100.json" --out "$work/design" >/dev/null 2>"$work/design.err"
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
def pressures(k):
    return sorted({r["pressure_bar"] for r in json.load(open(f"{work}/{k}/report.json"))["rows"]})
def err(k):
    return open(f"{work}/{k}.err").read().splitlines()
for k, want in (("default", [20, 100]), ("option", [30]), ("file", [20, 100]), ("file50", [50]),
                ("design", [20, 100])):
    assert pressures(k) == want, (k, pressures(k))
for k in ("default", "option", "file50", "design"):
    assert err(k) == [], (k, err(k))
assert len(err("file")) == 1 and "--pressure-bar 50" in err("file")[0], err("file")
for p in (20, 100):  # each column designed at its own pressure
    b = json.load(open(f"{work}/design/bode/digital_{p}bar_sweep_5.json"))
    assert b["design_pressure_bar"] == p, (p, b["design_pressure_bar"])
print("6 passed, 0 failed: report at 20 and 100 bar or --pressure-bar, a valve file's unused pressure warned of")
PY
