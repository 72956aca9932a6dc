#!/usr/bin/env bash
# Fuzzing (tests/fuzz/README.md): builds the libFuzzer harnesses with Debian's
# clang under ASan and UBSan, replays the kept regression inputs and the seed corpus, then fuzzes
# each harness for SECONDS (default 25: both together stay under a minute) on a private copy of
# its corpus. A crash fails the run and is copied into tests/fuzz/regressions/<harness>/.
#   tools/fuzz.sh [SECONDS_PER_HARNESS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-25}
out=build/fuzz
harnesses=(fuzz_supervisor_tick fuzz_params)
mkdir -p "$out"

# The project's warnings as errors (CMake's ehvalve_warnings), for clang.
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
  -Wfloat-equal -Wold-style-cast -Werror -I include -isystem /usr/include/eigen3)
pids=()
for h in "${harnesses[@]}"; do
  clang++ "${flags[@]}" "tests/fuzz/$h.cpp" -o "$out/$h" &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done

export UBSAN_OPTIONS=print_stacktrace=1
status=0
for h in "${harnesses[@]}"; do
  regressions=tests/fuzz/regressions/$h
  seeds=tests/fuzz/corpus/$h
  mkdir -p "$regressions" "$seeds"
  rm -f "$out/$h.log" "$out/$h"-replay-*
  # Replay: -runs=0 executes every kept input once and fuzzes nothing (it stops at a failure,
  # saved under its SHA-1, which names the kept file).
  if ! "$out/$h" -runs=0 -artifact_prefix="$out/$h-replay-" "$regressions" "$seeds" \
      >"$out/$h.replay.log" 2>&1; then
    grep -E "ERROR|runtime error|#[0-9]+ 0x" "$out/$h.replay.log" | head -n 20 || true
    for artifact in "$out/$h"-replay-*; do
      for f in "$regressions"/* "$seeds"/*; do
        if [[ $(sha1sum <"$f") == "${artifact##*-}"* ]]; then echo "FUZZ $h: $f fails" >&2; fi
      done
    done
    echo "FUZZ $h: a kept regression or seed input fails (log: $out/$h.replay.log)" >&2
    status=1
    continue
  fi
  work=$out/corpus/$h
  mkdir -p "$work"
  cp -n "$seeds"/* "$regressions"/* "$work"/ 2>/dev/null || true
  rm -f "$out/$h"-crash-* "$out/$h"-leak-* "$out/$h"-timeout-* "$out/$h"-oom-*
  # A fixed seed (FUZZ_SEED, default 1) makes CI explore the same inputs on every run, so a landing
  # never depends on luck; FUZZ_SEED=0 (libFuzzer's random seed) and a longer time search further.
  if ! "$out/$h" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 -max_len=4096 -len_control=0 -print_final_stats=1 \
      -artifact_prefix="$out/$h-" "$work" >"$out/$h.log" 2>&1; then
    grep -E "ERROR|runtime error|#[0-9]+ 0x" "$out/$h.log" | head -n 20 || true
    for artifact in "$out/$h"-crash-* "$out/$h"-leak-* "$out/$h"-timeout-* "$out/$h"-oom-*; do
      [[ -e $artifact ]] || continue
      kept=$regressions/$(basename "${artifact#"$out/$h"-}")
      cp "$artifact" "$kept"
      echo "FUZZ $h: new failing input kept as $kept; fix the bug, then commit the input" \
        "(it is replayed on every run; reproduce: $out/$h $kept)" >&2
    done
    status=1
  fi
done

# Execs, rate and coverage of each harness's fuzzing run.
for h in "${harnesses[@]}"; do
  [[ -f $out/$h.log ]] || continue
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$out/$h.log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$out/$h.log")
  coverage=$(grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9]+[a-zA-Z]*' "$out/$h.log" | tail -n 1)
  echo "fuzz $h: ${execs:-?} execs in ${seconds} s, ${rate:-?} exec/s, $coverage"
done
exit "$status"
