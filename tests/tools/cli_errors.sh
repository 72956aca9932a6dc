#!/usr/bin/env bash
# Every bad input the tools reject (and the valve file's): exactly one line on stderr, a
# non-zero exit, nothing left under the output path. Usage: cli_errors.sh SIM DESIGN
set -u
sim=$1 design=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0 cases=0
expect_error() {  # expect_error DESCRIPTION COMMAND...
  local what=$1; shift
  cases=$((cases + 1))
  rm -rf "$work/out"
  "$@" >"$work/stdout" 2>"$work/stderr"
  local rc=$? lines
  lines=$(wc -l <"$work/stderr")
  if [[ $rc -eq 0 || $lines -ne 1 || -e $work/out ]]; then
    echo "FAIL $what: exit $rc, $lines stderr lines, out $( [[ -e $work/out ]] && echo left || echo absent )"
    sed 's/^/  | /' "$work/stderr" | head -5
    failures=$((failures + 1))
  else
    echo "ok   $what: $(cat "$work/stderr")"
  fi
}
run=("$sim" run --controller digital --reference triangle --stroke 0.5)
expect_error "tiny frequency" "${run[@]}" --frequency 1e-300 --out "$work/out"
expect_error "small frequency" "${run[@]}" --frequency 1e-6 --out "$work/out"
expect_error "0.01 Hz, 500 s" "${run[@]}" --frequency 0.01 --out "$work/out"
expect_error "at Nyquist" "${run[@]}" --frequency 5000 --out "$work/out"
expect_error "above Nyquist" "${run[@]}" --frequency 7000 --duration 0.1 --out "$work/out"
expect_error "nan stroke" "${run[@]}" --frequency 10 --stroke nan --out "$work/out"
expect_error "duration too long" "${run[@]}" --frequency 10 --duration 1e300 --out "$work/out"
expect_error "substeps not dividing the PWM period" "${run[@]}" --frequency 10 --substeps 7 --out "$work/out"
expect_error "substeps 1000 x long" "${run[@]}" --frequency 10 --substeps 0 --out "$work/out"
expect_error "frequency with step" "$sim" run --controller digital --reference step --stroke 0.4 --frequency 10 --out "$work/out"
expect_error "unknown option" "${run[@]}" --frequency 10 --frobnicate --out "$work/out"
expect_error "unknown commissioning" "${run[@]}" --frequency 10 --coil-commissioning guessed --out "$work/out"
expect_error "commissioning, ideal loop" "${run[@]}" --frequency 10 --coil-commissioning datasheet --current-loop ideal --out "$work/out"
expect_error "unknown controller" "$sim" run --controller pid --reference sine --stroke 0.1 --frequency 10 --out "$work/out"
expect_error "missing valve file" "${run[@]}" --frequency 10 --valve "$work/none.json" --out "$work/out"
echo '{"friction": {"coulomb_n": -1}}' >"$work/neg.json"
expect_error "valve value rejected" "${run[@]}" --frequency 10 --valve "$work/neg.json" --out "$work/out"
# The value is quoted as the file typed it, not as read (-1.50e0 would show as -1.5).
echo '{"friction": {"coulomb_n": -1.50e0}}' >"$work/typed.json"
expect_error "valve value as typed" "${run[@]}" --frequency 10 --valve "$work/typed.json" --out "$work/out"
if ! grep -q "friction.coulomb_n = -1.50e0 is out of range (from 0 to 1e+30)" "$work/stderr"; then
  echo "FAIL valve value as typed: $(cat "$work/stderr")" && failures=$((failures + 1))
fi
echo '{"coil": {"inductance_h": 0.02, "inductance_h": 0.001}}' >"$work/twice.json"
expect_error "valve key given twice" "${run[@]}" --frequency 10 --valve "$work/twice.json" --out "$work/out"
echo '{"friction": {"colomb_n": 1}}' >"$work/typo.json"
expect_error "valve unknown key" "${run[@]}" --frequency 10 --valve "$work/typo.json" --out "$work/out"
echo '{"friction": {"coulomb_n": "1"}}' >"$work/type.json"
expect_error "valve wrong type" "${run[@]}" --frequency 10 --design-valve "$work/type.json" --out "$work/out"
echo '{"regulator": {"resistance_ohm": 10, "inductance_h": 0.05, "supply_v": 12}}' >"$work/weak.json"
expect_error "design valve: supply below R*I_0" "${run[@]}" --frequency 10 --design-valve "$work/weak.json" --out "$work/out"
expect_error "design: supply below R*I_0" "$design" controller --controller digital --valve "$work/weak.json"
echo '{"spool": {"mass_kg": 10, "natural_frequency_hz": 5}}' >"$work/heavy.json"
expect_error "design valve: no stable loop" "${run[@]}" --frequency 10 --design-valve "$work/heavy.json" --out "$work/out"
printf '{"coil": {"bad\\nkey": 1}}' >"$work/newline.json"
expect_error "valve key with a newline" "${run[@]}" --frequency 10 --valve "$work/newline.json" --out "$work/out"
echo '{"spool": {"mass_kg": 1e400}}' >"$work/overflow.json"
expect_error "valve number beyond a double" "${run[@]}" --frequency 10 --valve "$work/overflow.json" --out "$work/out"
echo '{"sensor": {"resolution_v": 1e-320}}' >"$work/tiny_step.json"
expect_error "valve ADC step below a nanovolt" "${run[@]}" --frequency 10 --design-valve "$work/tiny_step.json" --out "$work/out"
echo '{"substeps": 0}' >"$work/nosteps.json"
expect_error "valve substeps 0" "${run[@]}" --frequency 10 --valve "$work/nosteps.json" --out "$work/out"
echo '{"friction": ' >"$work/broken.json"
expect_error "valve not JSON" "${run[@]}" --frequency 10 --valve "$work/broken.json" --out "$work/out"
expect_error "bode fmax at Nyquist" "$sim" bode --controller digital --stroke 0.05 --fmax 5000 --out "$work/out"
expect_error "bode fmin tiny" "$sim" bode --controller digital --stroke 0.05 --fmin 1e-9 --out "$work/out"
expect_error "bode too long" "$sim" bode --controller digital --stroke 0.05 --fmin 0.1 --fmax 0.2 --points 1000 --out "$work/out"
mc=("$sim" montecarlo --out "$work/out")
expect_error "corners with runs" "${mc[@]}" --corners --runs 4
expect_error "spread given twice" "${mc[@]}" --runs 1 --spread friction_scale=1:2 --spread friction_scale=1
expect_error "spread unknown" "${mc[@]}" --runs 1 --spread friction=1:2
expect_error "spread not finite" "${mc[@]}" --runs 1 --spread friction_scale=1:nan
expect_error "spread breaks the valve" "${mc[@]}" --runs 1 --spread friction.coulomb_n=0.5:1
expect_error "design per sample with design valve" "${mc[@]}" --runs 1 --design-per-sample --design-valve "$work/neg.json"
expect_error "bad shard" "${mc[@]}" --runs 4 --shard 3/2
expect_error "corners too many" "${mc[@]}" --corners --spread current.jitter_a=0:0.002 --spread sensor.bias_v=0:0.01 --spread flow.lap_m=0:1e-4 --spread sensor.bandwidth_hz=400:600 --spread spool.mass_kg=0.09:0.11 --spread flow.area_gradient_m=2e-3:3e-3
expect_error "runs too many" "${mc[@]}" --runs 1e9
expect_error "design: freq 1e308" "$design" controller --controller digital --freq 1e308
expect_error "design: pressure for analog" "$design" controller --controller analog --pressure-bar 30
expect_error "design: valve typo" "$design" valve --valve "$work/typo.json"
expect_error "design: gamma 1e-300" "$design" predictor --gamma 1e-300 0.4 0.04 0.04
expect_error "design: alpha near 1" "$design" bound --alpha 0.999999
expect_error "design: tick 1e300" "$design" predictor --gamma 0.4 0.4 0.04 0.04 --tick 1e300
expect_error "design: unknown subcommand" "$design" frobnicate --json
# A list option given twice would be one list of both (an order-4 design of two order-2 halves).
expect_error "design: gamma given twice" "$design" predictor --gamma 0.4 0.4 --gamma 0.04 0.04
if ! grep -q "ehvalve-design: --gamma is given twice: give its values once" "$work/stderr"; then
  echo "FAIL gamma given twice: $(cat "$work/stderr")" && failures=$((failures + 1))
fi
expect_error "design: gamma= given twice" "$design" bound --gamma=0.4 --gamma 0.4 0.04 0.04
expect_error "design: ld given twice" "$design" predictor --gamma 0.4 0.4 0.04 0.04 0.04 --ld 0 --ld 0
expect_error "no subcommand" "$sim"
expect_error "run: duration without a full period" "${run[@]}" --frequency 10 --duration 0.15 --out "$work/out"
echo '{"coil": {"pwm_frequency_hz": 10000}, "regulator": {"pwm_frequency_hz": 10000}}' >"$work/pwm10k.json"
expect_error "plant PWM against the drive's regulator" "${run[@]}" --frequency 10 --valve "$work/pwm10k.json" --out "$work/out"
expect_error "design pressure for analog" "$sim" run --controller analog --reference triangle --stroke 0.5 --frequency 10 --design-pressure-bar 30 --out "$work/out"
expect_error "spread a whole number" "${mc[@]}" --runs 1 --spread substeps=1:1000
expect_error "valve file not a regular file" "${run[@]}" --frequency 10 --valve /dev/zero --out "$work/out"
expect_error "run: steps beyond the bound" "${run[@]}" --frequency 10 --duration 200 --substeps 1000 --out "$work/out"
expect_error "report: steps beyond the bound" "$sim" report --no-plots --substeps 1000 --out "$work/out"
expect_error "run: duration below two ticks" "$sim" run --controller digital --reference step --stroke 0.4 --duration 5e-324 --out "$work/out"
expect_error "fault after the run" "${run[@]}" --frequency 10 --duration 0.3 --fault sensor-nan@0.6 --out "$work/out"
expect_error "fault after the last tick" "${run[@]}" --frequency 10 --duration 0.3 --fault sensor-nan@0.29995 --out "$work/out"
expect_error "fault shorter than a tick" "${run[@]}" --frequency 10 --duration 0.3 --fault sensor-stuck@0.1+5e-5 --out "$work/out"
expect_error "fault of zero duration" "${run[@]}" --frequency 10 --duration 0.3 --fault sensor-nan@0.1+0 --out "$work/out"
python3 -c "open('$work/deep.json', 'w').write('{\"coil\": ' + '[' * 80000 + ']' * 80000 + '}')"
expect_error "valve file nested 80000 deep" "${run[@]}" --frequency 10 --valve "$work/deep.json" --out "$work/out"
ln -sfn "$work" "$work/link"
expect_error "out a symbolic link" "${run[@]}" --frequency 10 --duration 0.3 --out "$work/link"
expect_error "fault with an empty duration" "${run[@]}" --frequency 10 --duration 0.3 --fault sensor-nan@0.1+ --out "$work/out"
expect_error "empty shard" "${mc[@]}" --runs 2 --shard ""
expect_error "shard in exponent form" "${mc[@]}" --runs 2 --shard 1/1e1
expect_error "empty out" "${run[@]}" --frequency 10 --duration 0.3 --out ""
expect_error "montecarlo: empty out" "$sim" montecarlo --runs 1 --points 2 --out ""
expect_error "montecarlo: steps beyond the bound" "${mc[@]}" --runs 1 --points 300 --substeps 1000
echo '{"hysteresis": {"lag_time_constant_s": 1e-300}}' >"$work/no_lag.json"
expect_error "design valve: a lag below a microsecond" "${run[@]}" --frequency 10 --design-valve "$work/no_lag.json" --out "$work/out"
# What --out would replace: only an earlier output, never the command's own input.
for what in user mixed nested input; do
  cases=$((cases + 1))
  rm -rf "$work/keep" && mkdir -p "$work/keep"
  if [[ $what == user ]]; then
    echo notes >"$work/keep/notes.txt" && in=()
  elif [[ $what == mixed ]]; then  # an earlier output the user has added a file to
    "${run[@]}" --frequency 10 --duration 0.3 --out "$work/keep" >/dev/null 2>&1
    echo notes >"$work/keep/notes.txt" && in=()
  elif [[ $what == nested ]]; then  # ... or a folder with a file of another kind
    "${run[@]}" --frequency 10 --duration 0.3 --out "$work/keep" >/dev/null 2>&1
    mkdir "$work/keep/traces" && echo notes >"$work/keep/traces/notes.txt" && in=()
  else
    "${run[@]}" --frequency 10 --duration 0.3 --out "$work/keep" >/dev/null 2>&1
    "$design" valve --json >"$work/keep/v.json" && in=(--valve "$work/keep/v.json")
  fi
  before=$(ls "$work/keep" | tr '\n' ' ')
  "${run[@]}" --frequency 10 --duration 0.3 "${in[@]}" --out "$work/keep" >/dev/null 2>"$work/stderr"
  rc=$?
  if [[ $rc -eq 0 || $(wc -l <"$work/stderr") -ne 1 || $(ls "$work/keep" | tr '\n' ' ') != "$before" ]]; then
    echo "FAIL --out over the $what's files: exit $rc, left $(ls "$work/keep" | tr '\n' ' ')"
    failures=$((failures + 1))
  else
    echo "ok   --out over the $what's files: $(cat "$work/stderr")"
  fi
done
# A standard output that cannot be written (a full disk) fails the command.
cases=$((cases + 1))
if "$design" valve --json >/dev/full 2>"$work/stderr" || [[ $(wc -l <"$work/stderr") -ne 1 ]]; then
  echo "FAIL stdout to a full disk passed" && failures=$((failures + 1))
else
  echo "ok   stdout to a full disk: $(cat "$work/stderr")"
fi
# Integers are decimal as typed: 010 is ten, not CLI11's octal eight.
cases=$((cases + 1))
if "${run[@]}" --frequency 10 --duration 0.3 --seed 010 --out "$work/octal" >/dev/null 2>&1 &&
  grep -q '"seed":10[,}]' "$work/octal/metrics.json"; then
  echo "ok   --seed 010 is ten"
else
  echo "FAIL --seed 010: $(grep -o '"seed":[0-9]*' "$work/octal/metrics.json")" && failures=$((failures + 1))
fi
# Warned, not refused: a design that misses the margins (the nearest is used) and a plant coil
# that cannot carry the bias current; one line on stderr, exit 0, the run written.
expect_warning() {  # expect_warning DESCRIPTION PATTERN COMMAND...
  local what=$1 pattern=$2; shift 2
  cases=$((cases + 1))
  rm -rf "$work/out"
  "$@" >"$work/stdout" 2>"$work/stderr"
  local rc=$? lines
  lines=$(wc -l <"$work/stderr")
  if [[ $rc -ne 0 || $lines -ne 1 || ! -e $work/out ]] || ! grep -q "$pattern" "$work/stderr"; then
    echo "FAIL $what: exit $rc, $lines stderr lines"
    sed 's/^/  | /' "$work/stderr" | head -5
    failures=$((failures + 1))
  else
    echo "ok   $what: $(cat "$work/stderr")"
  fi
}
echo '{"spool": {"mass_kg": 0.05, "natural_frequency_hz": 80}}' >"$work/fast.json"
expect_warning "design misses the margins" "the nearest, 57.4 Hz" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/fast.json" --out "$work/out"
echo '{"coil": {"resistance_ohm": 10, "inductance_h": 0.05, "supply_v": 12}}' >"$work/weak_coil.json"
expect_warning "plant coil below the bias current" "coil.supply_v = 12 V drives at most 1.2 A" "${run[@]}" --frequency 10 --duration 0.3 --valve "$work/weak_coil.json" --out "$work/out"
echo '{"sensor": {"noise_density_m_per_sqrt_hz": 2e-7}}' >"$work/noisy.json"
expect_warning "sensor noise beyond the chatter bound" "puts 14.1 mA RMS of chatter on I_ref through the design, above the 10 mA a coil can follow (its predictor at 0.817" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/noisy.json" --out "$work/out"
echo '{"sensor": {"resolution_v": 0.01953125}}' >"$work/ten_bits.json"
expect_warning "a plant file's ADC unused" "sensor.resolution_v = 0.01953125 is not used: the plant's LVDT is read through the drive's ADC" "${run[@]}" --frequency 10 --duration 0.3 --valve "$work/ten_bits.json" --out "$work/out"
expect_warning "a 10-bit ADC beyond the chatter bound" "and sensor.resolution_v = 0.01953125 put 11.5 mA RMS of chatter" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/ten_bits.json" --pressure-bar 100 --out "$work/out"
echo '{"regulator": {"bandwidth_hz": 500}}' >"$work/plant_regulator.json"
expect_warning "plant valve's regulator unused" "regulator.bandwidth_hz = 500 is not used" "${run[@]}" --frequency 10 --duration 0.3 --valve "$work/plant_regulator.json" --out "$work/out"
echo '{"regulator": {"bandwidth_hz": 500, "inductance_h": 0.03}}' >"$work/plant_regulator2.json"
expect_warning "plant valve's regulator unused, one line" "regulator.bandwidth_hz = 500, regulator.inductance_h = 0.03 are not used" "${run[@]}" --frequency 10 --duration 0.3 --valve "$work/plant_regulator2.json" --out "$work/out"
echo '{"regulator": {"back_emf_v_per_m_per_s": 35}}' >"$work/back_emf.json"
expect_warning "regulator's back-EMF feedforward unused" "regulator.back_emf_v_per_m_per_s = 35 is not used: the simulated drive feeds its regulator no spool velocity" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/back_emf.json" --out "$work/out"
echo '{"flow": {"lap_m": 0.00125}}' >"$work/no_opening.json"
expect_error "valve lap as wide as the stroke" "${run[@]}" --frequency 10 --design-valve "$work/no_opening.json" --out "$work/out"
if ! grep -q "flow.lap_m = 0.00125 is out of range (from 0 to below spool.max_position_m = 0.00125" "$work/stderr"; then
  echo "FAIL lap as wide as the stroke: $(cat "$work/stderr")" && failures=$((failures + 1))
fi
echo '{"regulator": {"max_current_a": 1.4}}' >"$work/low_limit.json"
expect_error "design valve: bias above the regulator's limit" "$design" controller --controller digital --valve "$work/low_limit.json"
if ! grep -q "spool.bias_current_a = 1.5 A is above the drive's current limit regulator.max_current_a = 1.4 A" "$work/stderr"; then
  echo "FAIL bias above the regulator's limit: $(cat "$work/stderr")" && failures=$((failures + 1))
fi
echo '{"friction": {"coulomb_n": 1.25, "stiction_n": 2.0}}' >"$work/sticky.json"
expect_warning "dither below the breakaway force" "the dither shakes the spool with 0.964 N at 500 Hz, below its breakaway force friction.stiction_n = 2.0 N" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/sticky.json" --out "$work/out"
echo '{"spool": {"force_per_current_n_per_a": 100}}' >"$work/strong.json"
expect_warning "a strong solenoid's back-EMF" "at 20 bar: the coil's back-EMF under the regulator (spool.force_per_current_n_per_a = 100 N/A) loads the spool with 66.1 % of its spring at the design's 43.4 Hz" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/strong.json" --out "$work/out"
echo '{"spool": {"bias_current_a": 2.7}}' >"$work/high_bias.json"
expect_warning "current range short of the stroke" "holding the spool at +0.00125 m takes 3.419 A (spool.bias_current_a = 2.7 A + 0.7186 A of spring, flow force and dither), above current.max_current_a = 3.0 A" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/high_bias.json" --out "$work/out"
echo '{"coil": {"supply_v": 6}, "regulator": {"supply_v": 6}}' >"$work/six_volt.json"
expect_warning "dither beyond the supply" "asks 16.7 V of regulator.supply_v = 6 V" "${run[@]}" --frequency 10 --duration 0.3 --design-valve "$work/six_volt.json" --out "$work/out"
# Plots asked for and not drawn fail the report (exit 1, one line) and leave its data written.
cases=$((cases + 1))
printf 'import sys\nsys.exit(1)\n' >"$work/failing_plot.py"
rm -rf "$work/out"
"$sim" report --points 2 --plot-script "$work/failing_plot.py" --out "$work/out" >/dev/null 2>"$work/stderr"
rc=$?
if [[ $rc -ne 1 || $(wc -l <"$work/stderr") -ne 1 || ! -f $work/out/report.json ]] ||
  ! grep -q "plots not drawn (/usr/bin/python3 $work/failing_plot.py exited with 1); the data are in" "$work/stderr"; then
  echo "FAIL failing plot script: exit $rc, $(cat "$work/stderr")" && failures=$((failures + 1))
else
  echo "ok   failing plot script: $(cat "$work/stderr")"
fi
# A killed run's staging directory (its process gone) is removed by the next run to that output;
# one of a live process is left alone.
cases=$((cases + 1))
mkdir -p "$work/st/.keep.tmp-999999999" "$work/st/.keep.tmp-$$"
"${run[@]}" --frequency 10 --duration 0.3 --out "$work/st/keep" >/dev/null 2>&1
if [[ -e $work/st/.keep.tmp-999999999 || ! -e $work/st/.keep.tmp-$$ || ! -e $work/st/keep ]]; then
  echo "FAIL stale staging directory: $(ls -a "$work/st" | tr '\n' ' ')"
  failures=$((failures + 1))
else
  echo "ok   stale staging directory removed, a live one kept"
fi
echo "$((cases - failures)) passed, $failures failed"
[[ $failures -eq 0 ]]
