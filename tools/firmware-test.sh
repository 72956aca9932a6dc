#!/usr/bin/env bash
# Firmware readiness: builds the Cortex-M4F image of firmware/ and the host build of the
# same scenario, runs their CTest tests (the image in qemu-system-arm, the comparison with the
# host, the symbol check) and prints the size figures. Run as root on Debian to install what lacks.
#   tools/firmware-test.sh            the CI job (well under 3 minutes once installed)
#   tools/firmware-test.sh --report   also traces the tick in QEMU: instructions, cycles, budget
set -euo pipefail
cd "$(dirname "$0")/.."
report=false
case "${1:-}" in
  "") ;;
  --report) report=true ;;
  *) echo "usage: $0 [--report]" >&2; exit 2 ;;
esac

bash tools/install-deps.sh gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi \
  qemu-system-arm

build=build/firmware
image=$build/ehvalve-fw.elf
tick=_ZN2fw15controller_tickEff
cmake -S firmware --preset firmware >/dev/null
cmake --build "$build" -j "$(nproc)" >/dev/null
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"

# Sizes: the whole image, then the controller alone (the functions of its translation unit and
# the statically allocated controller object, whose size is sizeof(DigitalController<float>)),
# and the innovation monitor's translation unit the same way.
echo
echo "image ($image):"
arm-none-eabi-size "$image"
sizes() {  # object-library label
  local object symbols
  object=$(find "$build/CMakeFiles/$1.dir" -name '*.cpp.obj')
  symbols=$(arm-none-eabi-nm --defined-only "$object" | awk '$2 ~ /[TtDdBb]/ {print $3}')
  echo "$2, as linked (arm-none-eabi-nm -S -t d -C $image):"
  arm-none-eabi-nm -S -t d "$image" | awk -v list="$symbols" -v label="$2" '
    BEGIN { n = split(list, names, "\n"); for (i = 1; i <= n; i++) wanted[names[i]] = 1 }
    ($4 in wanted) { section[$3] += $2; printf "%6d B  %s %s\n", $2, $3, $4 }
    END {
      text = section["T"] + section["t"]; data = section["D"] + section["d"]; bss = section["B"] + section["b"]
      printf "%s: .text %d B, .data %d B, .bss %d B\n", label, text, data, bss
    }' | arm-none-eabi-c++filt
}
code() {  # symbol label
  echo "$2: $(arm-none-eabi-nm -S -t d "$image" | awk -v s="$1" '$4 == s {print $2 + 0}') B of code," \
    "$(arm-none-eabi-objdump -d --no-show-raw-insn --disassemble="$1" "$image" | grep -cE '^ +[0-9a-f]+:') instructions"
}
sizes fw_tick controller
echo "sizeof(fw::Controller) = sizeof(ehvalve::DigitalController<float>) =" \
  "$(arm-none-eabi-nm -S -t d "$image" | awk '$4 == "_ZN2fw12_GLOBAL__N_110controllerE" {print $2 + 0}') B"
code $tick tick
innovation=_ZN2fw15innovation_tickEff
sizes fw_innovation "innovation monitor"
code $innovation "innovation tick"
drift=_ZN2fw10drift_tickEff
sizes fw_drift "drift monitor"
code $drift "drift tick"
supervised=_ZN2fw15supervisor_tickEff
sizes fw_supervisor "supervisor"
code $supervised "supervised tick"
commissioning=_ZN2fw18commissioning_tickEf
sizes fw_commissioning "commissioning test"
code $commissioning "commissioning step"

if $report; then
  # Every executed instruction of a tick, one per translation block (-singlestep), filtered to the
  # function's address range; the scenario's 3000 ticks take a few seconds.
  trace() {  # image symbol name expected-calls period-s (each share appended to $dir/shares.txt)
    local image=$1 symbol=$2 start size end dir
    dir=$(dirname "$image")
    read -r start size < <(arm-none-eabi-nm -S "$image" | awk -v s="$symbol" '$4 == s {print $1, $2}')
    end=$(printf '0x%x' $((16#$start + 16#$size - 1)))
    arm-none-eabi-objdump -d --no-show-raw-insn --disassemble="$symbol" "$image" > "$dir/$3.dis"
    qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none -chardev stdio,id=semihosting \
      -semihosting-config enable=on,target=native,chardev=semihosting \
      -singlestep -d exec,nochain -dfilter "0x$start..$end" -D "$dir/$3-exec.log" -kernel "$image" >/dev/null
    echo
    /usr/bin/python3 firmware/scripts/tick_cost.py "$dir/$3.dis" "$dir/$3-exec.log" --name "$3" \
      --expect-ticks "$4" --tick-s "$5" --shares "$dir/shares.txt"
  }
  # The CPU share of all the traced ticks together: the sum of their mean shares, and of their
  # worst ones (an upper bound: the worst ticks need not coincide).
  total() {  # image
    local shares
    shares="$(dirname "$1")/shares.txt"
    echo
    awk '{ names = names (NR > 1 ? " + " : "") $1; mean += $2; worst += $3 }
      END { printf "CPU share of %s at 168 MHz: mean %.2f %%, sum of the worst ticks %.2f %%\n",
            names, mean, worst }' "$shares"
  }
  rm -f "$build/shares.txt"
  trace "$image" $tick controller_tick 3000 100e-6
  trace "$image" $innovation innovation_tick 3000 100e-6
  trace "$image" $drift drift_tick 3000 100e-6
  # Both runs' regulator (2 x 6000 PWM periods).
  trace "$image" _ZN2fw14regulator_tickEfff regulator_tick 12000 50e-6
  total "$image"
  # The coil's commissioning test, one step per PWM period before the loops start (one try on the
  # nominal valve: 4401 periods, at each run's power-up), in the regulator's place: not part of
  # the loops' share.
  trace "$image" $commissioning commissioning_tick 8802 50e-6
  # The second run: the whole supervised tick (measurement monitor, state machine, innovation
  # monitor, controller, deviation and drift monitors), with the regulator, as a drive runs them.
  grep '^regulator_tick ' "$build/shares.txt" >"$build/regulator-share.txt"
  rm -f "$build/shares.txt"
  trace "$image" $supervised supervisor_tick 3000 100e-6
  cat "$build/regulator-share.txt" >>"$build/shares.txt"
  total "$image"
  # The same scenario with the paper's ideal inner loop (eq. 1): the controller's tick alone.
  ideal=build/firmware-ideal
  cmake -S firmware --preset firmware -B "$ideal" -DEHVALVE_FW_INNER_LOOP=ideal >/dev/null
  cmake --build "$ideal" -j "$(nproc)" >/dev/null
  ctest --test-dir "$ideal" --output-on-failure -j "$(nproc)"
  echo
  echo "scenario with the ideal inner loop ($ideal/ehvalve-fw.elf):"
  rm -f "$ideal/shares.txt"
  trace "$ideal/ehvalve-fw.elf" $tick controller_tick 3000 100e-6
  trace "$ideal/ehvalve-fw.elf" $innovation innovation_tick 3000 100e-6
  trace "$ideal/ehvalve-fw.elf" $drift drift_tick 3000 100e-6
  total "$ideal/ehvalve-fw.elf"
fi
