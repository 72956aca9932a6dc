#!/usr/bin/python3
"""Instructions and estimated Cortex-M4F cycles of one tick (the position controller's, or the
current regulator's), from QEMU's execution log.

Usage: tick_cost.py DISASSEMBLY EXEC_LOG [--clock-hz 168e6] [--tick-s 100e-6] [--name NAME]
                    [--expect-ticks N] [--shares FILE]

--tick-s is the period at which the traced function runs (100 us for the controller, 50 us for
the regulator at 20 kHz); its budget share is per that period. --expect-ticks fails unless exactly
N calls were traced. --shares appends "NAME MEAN_PERCENT WORST_PERCENT" to FILE, for a total
over several traced functions. A call or a branch whose target lies outside the function fails: the trace of
its own address range would miss the code it runs there.

DISASSEMBLY: `arm-none-eabi-objdump -d --no-show-raw-insn --disassemble=SYMBOL IMAGE`.
EXEC_LOG: `qemu-system-arm ... -singlestep -d exec,nochain -dfilter START..END -D EXEC_LOG`,
  one line per executed instruction of the tick (one instruction per translation block), so a
  call is the run of lines from the function's entry address to the next one.
Cycles follow the Cortex-M4 TRM (r0p1, section 3.3.1 and table 7-1) with the upper value
wherever it gives a range: loads and stores 2 (no pipelining of neighbours counted), a taken
branch 1 + P with the pipeline refill P = 3, a division 14 (VDIV) or 12 (SDIV); zero flash wait
states (code running from an accelerated or cached flash, or from RAM).
"""
import argparse
import re
import statistics
import sys

REFILL = 3  # P, pipeline refill after a taken branch (1..3)

ONE_CYCLE = {
    "mov", "movs", "movw", "movt", "mvn", "mvns", "add", "adds", "addw", "sub", "subs", "subw",
    "rsb", "rsbs", "adc", "adcs", "sbc", "sbcs", "cmp", "cmn", "tst", "teq", "and", "ands", "orr",
    "orrs", "eor", "eors", "bic", "bics", "orn", "lsl", "lsls", "lsr", "lsrs", "asr", "asrs", "ror",
    "rors", "ubfx", "sbfx", "bfi", "bfc", "clz", "rbit", "rev", "uxtb", "uxth", "sxtb", "sxth",
    "nop", "mul", "muls", "smull",
    "umull", "smlal", "umlal", "ssat", "usat",
    "vabs", "vadd", "vsub", "vneg", "vmul", "vnmul", "vcmp", "vcmpe", "vcvt", "vmov", "vmrs",
    "vmsr", "vsel",
}
FIXED = {"mla": 2, "mls": 2, "sdiv": 12, "udiv": 12, "ldrd": 3, "strd": 3,
         "vmla": 3, "vmls": 3, "vnmla": 3, "vnmls": 3, "vfma": 3, "vfms": 3, "vfnma": 3,
         "vfnms": 3, "vdiv": 14, "vsqrt": 14, "vldr": 2, "vstr": 2}
BRANCHES = {"b", "bl", "blx", "bx", "cbz", "cbnz"}
# IT and its 14 variants (up to three more conditional instructions, each t or e): one cycle each.
ONE_CYCLE |= {"it" + a + b + c for a in ("", "t", "e") for b in ("", "t", "e") for c in ("", "t", "e")
              if not (a == "" and (b or c)) and not (b == "" and c)}


def base_mnemonic(mnemonic):
    """vadd.f32 -> vadd, bne.n -> b, ldr.w -> ldr, itt -> itt (conditions stripped)."""
    m = mnemonic.split(".")[0]
    if m in ONE_CYCLE or m in FIXED or m in BRANCHES:
        return m
    for cond in ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge",
                 "lt", "gt", "le", "al"):
        if m.endswith(cond) and len(m) > len(cond):
            stripped = m[: -len(cond)]
            if stripped in ONE_CYCLE or stripped in FIXED or stripped in BRANCHES or \
               stripped.startswith(("ldr", "str", "ldm", "stm", "push", "pop", "vld", "vst")):
                return stripped
    return m


def register_count(operands):
    """Registers in a list such as {r4, r5, lr} or {s16-s19}."""
    inside = re.search(r"\{([^}]*)\}", operands)
    if not inside:
        return 1
    count = 0
    for item in inside.group(1).split(","):
        item = item.strip()
        span = re.fullmatch(r"([rsd])(\d+)-[rsd](\d+)", item)
        count += int(span.group(3)) - int(span.group(2)) + 1 if span else 1
    return count


def cycles(mnemonic, operands, taken):
    m = base_mnemonic(mnemonic)
    if m in BRANCHES:
        return 1 + REFILL if taken or m in ("bl", "blx", "bx") else 1
    if m in FIXED:
        return FIXED[m]
    if m in ONE_CYCLE:
        return 1
    if m.startswith(("push", "pop", "ldm", "stm", "vpush", "vpop", "vldm", "vstm")):
        n = register_count(operands)
        return 1 + n + (REFILL if "pc" in operands else 0)
    if m.startswith(("ldr", "str")):
        return 2 + (REFILL if m.startswith("ldr") and operands.startswith("pc") else 0)
    raise SystemExit(f"tick_cost.py: no cycle count for '{mnemonic} {operands}'")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("disassembly")
    parser.add_argument("exec_log")
    parser.add_argument("--clock-hz", type=float, default=168e6)
    parser.add_argument("--tick-s", type=float, default=100e-6)
    parser.add_argument("--name", default="tick")
    parser.add_argument("--expect-ticks", type=int, default=None)
    parser.add_argument("--shares", default=None)
    args = parser.parse_args()

    code = {}  # address -> (mnemonic, operands)
    with open(args.disassembly) as f:
        for line in f:
            m = re.match(r"^\s+([0-9a-f]+):\t(\S+)\s*([^;<]*)", line)
            if m:
                code[int(m.group(1), 16)] = (m.group(2), m.group(3).strip())
    if not code:
        raise SystemExit("tick_cost.py: empty disassembly")
    if any(base_mnemonic(m) in ("bl", "blx") for m, _ in code.values()):
        raise SystemExit("tick_cost.py: the tick calls other functions, which the trace of its own"
                         " address range would miss (build Release, where it is a leaf)")
    addresses = sorted(code)
    entry = addresses[0]
    # A direct branch (b, cbz, cbnz) leaving the function: a tail call or a jump into shared code.
    for address, (mnemonic, operands) in code.items():
        if base_mnemonic(mnemonic) in ("b", "cbz", "cbnz"):
            target = re.search(r"(?:^|,\s*)([0-9a-f]+)(?:\s|$)", operands)
            if target and not addresses[0] <= int(target.group(1), 16) <= addresses[-1]:
                raise SystemExit(f"tick_cost.py: {mnemonic} {operands} at {address:#x} branches out of the"
                                 " traced function")
    following = {a: b for a, b in zip(addresses, addresses[1:] + [None])}

    pcs = []
    with open(args.exec_log) as f:
        for line in f:
            m = re.match(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/", line)
            if m:
                pcs.append(int(m.group(1), 16))
    calls = []
    for pc in pcs:
        if pc not in code:
            raise SystemExit(f"tick_cost.py: executed address {pc:#x} outside the disassembly")
        if pc == entry:
            calls.append([])
        if calls:
            calls[-1].append(pc)
    if not calls:
        raise SystemExit("tick_cost.py: the tick never ran")

    counts, costs = [], []
    for call in calls:
        total = 0
        for pc, nxt in zip(call, call[1:] + [None]):
            mnemonic, operands = code[pc]
            total += cycles(mnemonic, operands, taken=nxt is not None and nxt != following[pc])
        counts.append(len(call))
        costs.append(total)

    if args.expect_ticks is not None and len(calls) != args.expect_ticks:
        raise SystemExit(f"tick_cost.py: {len(calls)} calls of {args.name} traced, {args.expect_ticks} expected")
    budget = args.clock_hz * args.tick_s
    print(f"{args.name}: ticks traced: {len(calls)}")
    print(f"instructions per tick: min {min(counts)}, mean {statistics.mean(counts):.1f}, max {max(counts)}"
          f" (static size of the function: {len(code)} instructions)")
    print(f"estimated Cortex-M4F cycles per tick: min {min(costs)}, mean {statistics.mean(costs):.1f}, max {max(costs)}")
    print(f"share of the {args.tick_s * 1e6:.0f} us budget at {args.clock_hz / 1e6:.0f} MHz ({budget:.0f} cycles):"
          f" mean {100 * statistics.mean(costs) / budget:.2f} %, worst {100 * max(costs) / budget:.2f} %"
          f" ({max(costs) / args.clock_hz * 1e6:.2f} us)")
    if args.shares:
        with open(args.shares, "a") as f:
            f.write(f"{args.name} {100 * statistics.mean(costs) / budget:.4f} {100 * max(costs) / budget:.4f}\n")


if __name__ == "__main__":
    sys.exit(main())
