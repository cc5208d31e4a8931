#!/usr/bin/env python3
"""Where a Cortex-M replay image's instructions go, by function.

    tools/trace_functions.py IMAGE.elf [--board mps2-an386 --cpu cortex-m4] [--cycles 2500] [--lines 40]

Runs the image under QEMU with `-d in_asm,exec,nochain` (every translation block's instructions once,
every execution of a block logged), counts the executions of each instruction address, and attributes
each address to its innermost function with `arm-none-eabi-addr2line -i` (inlined static functions
count as themselves). Prints instructions per cycle (total / --cycles) by function and, with --lines,
the hottest source lines. The image needs debug information for lines and inlined functions: build it
with `OPT="-Os -g"` (or "-O2 -g"; -g does not change the code), e.g.

    make -C firmware/targets/cortex-m BOARD=mps2-an386 OUT=/tmp/p3g PRESET=planar3 OPT="-Os -g" \\
        DATA=$PWD/build/timing/planar3/replay_data.c /tmp/p3g/replay.elf

The counts include the harness (main_replay.c: run_form, put_hex, the state store's self-test crc_run,
plat_*), which the image's own SysTick count leaves out; the library's functions are the cycle's.
"""
from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
import tempfile
from pathlib import Path


def run_trace(image: Path, board: str, cpu: str, log: Path) -> None:
    subprocess.run(["qemu-system-arm", "-M", board, "-cpu", cpu, "-nographic", "-monitor", "none", "-serial", "none",
                    "-semihosting-config", "enable=on,target=native", "-icount", "shift=0,align=off",
                    "-d", "in_asm,exec,nochain", "-D", str(log), "-kernel", str(image)],
                   check=True, capture_output=True, timeout=1800)


def count(log: Path) -> collections.Counter:
    blocks: dict[int, list[int]] = {}
    cur: list[int] | None = None
    counts: collections.Counter = collections.Counter()
    with log.open() as f:
        for ln in f:
            if ln.startswith("IN:"):
                cur = []
                continue
            m = re.match(r"^0x([0-9a-f]+):", ln)
            if m and cur is not None:
                cur.append(int(m.group(1), 16))
                continue
            if ln.startswith("Trace"):
                pc = int(ln.split("[")[1].split("/")[1], 16)
                if cur is not None:
                    blocks[pc] = cur
                    cur = None
                for a in blocks.get(pc, ()):
                    counts[a] += 1
    return counts


def innermost(image: Path, addrs: list[int]) -> dict[int, tuple[str, str]]:
    out = subprocess.run(["arm-none-eabi-addr2line", "-a", "-f", "-i", "-e", str(image)] + [hex(a) for a in addrs],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    res: dict[int, tuple[str, str]] = {}
    a, state, fn = None, 0, ""
    for ln in out:
        if re.fullmatch(r"0x[0-9a-f]{8}", ln):
            a, state = int(ln, 16), 0
            continue
        if a is None:
            continue
        if state == 0:
            fn, state = ln, 1
        elif state == 1:   # the innermost frame's file:line; the inlined-by frames follow
            res[a] = (fn, ln.split("/")[-1].split(" ")[0])
            state = 2
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("image", type=Path)
    ap.add_argument("--board", default="mps2-an386")
    ap.add_argument("--cpu", default="cortex-m4")
    ap.add_argument("--cycles", type=int, default=2500, help="the cycles the image replays (the divisor)")
    ap.add_argument("--top", type=int, default=40)
    ap.add_argument("--lines", type=int, default=0, help="also the N hottest source lines")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as td:
        log = Path(td) / "qemu.log"
        run_trace(a.image, a.board, a.cpu, log)
        counts = count(log)
    where = innermost(a.image, sorted(counts))
    per_fn: collections.Counter = collections.Counter()
    per_line: collections.Counter = collections.Counter()
    for ad, c in counts.items():
        fn, line = where.get(ad, ("?", "?"))
        per_fn[fn] += c
        per_line[(fn, line)] += c
    total = sum(counts.values())
    print(f"{total / a.cycles:,.1f} instructions per cycle in all (harness included)")
    print("| function | instructions per cycle |\n| --- | --- |")
    for fn, c in per_fn.most_common(a.top):
        print(f"| `{fn}` | {c / a.cycles:,.1f} |")
    if a.lines:
        print("\n| function | line | instructions per cycle |\n| --- | --- | --- |")
        for (fn, line), c in per_line.most_common(a.lines):
            print(f"| `{fn}` | {line} | {c / a.cycles:,.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
