#!/usr/bin/env bash
# --coil-commissioning: on a coil 20 % above the drive's datasheet L, the regulator that measures
# its L at power-up and the one left at the datasheet's run different loops, the default is the
# measured one, and metrics.json says which ran and where a commissioning test failed.
# Usage: coil_commissioning.sh SIM
set -euo pipefail
sim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo '{"coil": {"inductance_h": 0.024}}' >"$work/coil.json"
run=("$sim" run --controller digital --reference sine --stroke 0.05 --frequency 40 --duration 0.2
  --valve "$work/coil.json")
"${run[@]}" --out "$work/default" >/dev/null
"${run[@]}" --coil-commissioning measured --out "$work/measured" >/dev/null
"${run[@]}" --coil-commissioning datasheet --out "$work/datasheet" >/dev/null
# A 300 ohm coil: the test's 1.4 V drives 5 mA, a tenth of what it asks: it fails, and says where.
echo '{"coil": {"resistance_ohm": 300}}' >"$work/open.json"
"$sim" run --controller digital --reference sine --stroke 0.05 --frequency 40 --duration 0.05 \
  --valve "$work/open.json" --out "$work/open" >/dev/null
python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
m = {k: json.load(open(f"{work}/{k}/metrics.json")) for k in ("default", "measured", "datasheet")}
for k, want in (("default", "measured"), ("measured", "measured"), ("datasheet", "datasheet")):
    assert m[k]["coil_commissioning"] == want, (k, m[k]["coil_commissioning"])
for k in ("default", "measured", "datasheet"):
    assert m[k]["coil_commissioning_failed_at"] is None, (k, m[k]["coil_commissioning_failed_at"])
failed = json.load(open(f"{work}/open/metrics.json"))["coil_commissioning_failed_at"]
assert failed == "resistance_ohm", failed
strip = lambda j: {k: v for k, v in j.items() if k not in ("wall_time_s",)}
assert strip(m["default"]) == strip(m["measured"]), "the default is not the measured L"
a, b = open(f"{work}/measured/trace.csv").read(), open(f"{work}/datasheet/trace.csv").read()
assert a != b, "the datasheet's L ran the same loop as the measured one"
print("4 passed, 0 failed: --coil-commissioning measured (default) and datasheet, a failed test named, in metrics.json")
PY
