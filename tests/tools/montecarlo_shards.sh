#!/usr/bin/env bash
# A Monte Carlo study run whole and in three shards merged afterwards gives the same summary and
# the same runs; the default spread follows the inner loop (the coil's R, L, U_s on the regulated
# coil, eq. 1's delay on the ideal loop). Usage: montecarlo_shards.sh SIM
set -euo pipefail
sim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
study=(montecarlo --runs 5 --points 2 --seed 3 --jobs 2 --spread friction_scale=0.5:2)
"$sim" "${study[@]}" --out "$work/whole" >/dev/null 2>&1
for k in 1 2 3; do "$sim" "${study[@]}" --shard "$k/3" --out "$work/shard$k" >/dev/null 2>&1; done
"$sim" merge "$work/shard1" "$work/shard2" "$work/shard3" --out "$work/merged" >/dev/null
python3 - "$work/whole/montecarlo.json" "$work/merged/montecarlo.json" <<'PY'
import json, sys
whole, merged = (json.load(open(p)) for p in sys.argv[1:3])
for j in (whole, merged):
    for k in ("workers", "wall_time_s", "shard"):
        j.pop(k)
assert whole.keys() == merged.keys(), (whole.keys(), merged.keys())
for k in whole:
    assert whole[k] == merged[k], k
print("1 passed, 0 failed: whole and merged montecarlo.json agree (%d runs)" % len(whole["runs"]))
PY
# A shard of another study is refused.
"$sim" montecarlo --runs 5 --points 2 --seed 4 --jobs 2 --shard 1/3 --out "$work/other" >/dev/null 2>&1
if "$sim" merge "$work/other" "$work/shard2" "$work/shard3" --out "$work/bad" 2>/dev/null; then
  echo "merge accepted a shard of another study"; exit 1
fi
[[ ! -e $work/bad ]]
# A malformed shard is refused in one line naming it, never an exception's text.
for mutation in 'r["runs"][0]["index"] = 1.5' 'r["runs"][0]["results"][0]["met"] = 3' 'del r["runs"][0]["results"]'; do
  rm -rf "$work/mangled" && cp -r "$work/shard1" "$work/mangled"
  python3 -c "import json, sys; p = sys.argv[1]; r = json.load(open(p)); $mutation; json.dump(r, open(p, 'w'))" \
    "$work/mangled/montecarlo.json"
  if "$sim" merge "$work/mangled" "$work/shard2" "$work/shard3" --out "$work/bad" 2>"$work/err" ||
    [[ -e $work/bad || $(wc -l <"$work/err") -ne 1 ]] || ! grep -q "mangled" "$work/err" ||
    grep -q "internal error" "$work/err"; then
    echo "merge of a shard with $mutation: $(cat "$work/err")"; exit 1
  fi
done
# The default spread of each inner loop, as montecarlo.json states it.
"$sim" montecarlo --runs 1 --points 2 --seed 3 --jobs 2 --current-loop ideal --out "$work/ideal" >/dev/null 2>&1
python3 - "$work/whole/montecarlo.json" "$work/ideal/montecarlo.json" <<'PY'
import json, sys
coil, ideal = (json.load(open(p))["spread"] for p in sys.argv[1:3])
assert list(coil)[:6] == list(ideal)[:6] == ["lag_time_constant_s", "dead_band_width_a",
    "sensor_gain_error", "friction_scale", "mass_scale", "pressure_bar"], (list(coil), list(ideal))
assert coil["coil.temperature_c"] == [-20, 100], coil
assert coil["coil.inductance_h"] == [0.016, 0.024] and coil["coil.supply_v"] == [20, 30], coil
assert "current.delay_s" not in coil, coil
assert ideal["current.delay_s"] == [0.0001, 0.0003], ideal
assert not any(k.startswith("coil.") for k in ideal), ideal
print("1 passed, 0 failed: the default spread draws the coil on the regulated coil, the delay on the ideal loop")
PY
