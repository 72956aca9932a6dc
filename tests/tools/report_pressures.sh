#!/usr/bin/env bash
# `report`'s pressures: the paper's 20 and 100 bar by default, --pressure-bar alone, or the
# --valve file's own pressure drop alone; the design at each column's pressure unless the
# --design-valve file gives its own. Usage: report_pressures.sh SIM
set -euo pipefail
sim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo '{"flow": {"pressure_drop_pa": 5e6}}' >"$work/p50.json"
echo '{"flow": {"pressure_drop_pa": 1e7}}' >"$work/p100.json"
report=("$sim" report --points 2 --no-plots)
"${report[@]}" --out "$work/default" >/dev/null
"${report[@]}" --pressure-bar 30 --out "$work/option" >/dev/null
"${report[@]}" --valve "$work/p50.json" --out "$work/file" >/dev/null
"${report[@]}" --valve "$work/p50.json" --design-valve "$work/p100.json" --out "$work/design" >/dev/null
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
def pressures(k):
    return sorted({r["pressure_bar"] for r in json.load(open(f"{work}/{k}/report.json"))["rows"]})
for k, want in (("default", [20, 100]), ("option", [30]), ("file", [50]), ("design", [50])):
    assert pressures(k) == want, (k, pressures(k))
design = json.load(open(f"{work}/design/bode/digital_50bar_sweep_5.json"))
assert design["design_pressure_bar"] == 100, design["design_pressure_bar"]
plain = json.load(open(f"{work}/file/bode/digital_50bar_sweep_5.json"))
assert plain["design_pressure_bar"] == 50, plain["design_pressure_bar"]
print("5 passed, 0 failed: report at 20 and 100 bar, at --pressure-bar, at the valve file's dp; the design file's dp kept")
PY
