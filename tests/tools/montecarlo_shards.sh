#!/usr/bin/env bash
# A Monte Carlo study run whole and in three shards merged afterwards gives the same summary and
# the same runs. Usage: montecarlo_shards.sh SIM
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
