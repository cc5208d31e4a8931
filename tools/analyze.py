#!/usr/bin/env python3
"""Static analysis of firmware/: cppcheck (warning, style, performance,
portability), cppcheck's MISRA C:2012 addon, and clang-tidy (clang-analyzer,
bugprone, performance, portability). Writes build/analysis/ and compares the
findings per check with firmware/analysis_baseline.json, whose every entry
has a rationale in docs/static-analysis.md: a check that is not in the
baseline, or more findings of one than it allows, fails.

  tools/analyze.py            run, compare, exit 1 on a regression
  tools/analyze.py --update   write the current counts as the new baseline
"""
import collections
import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "analysis"
BASELINE = ROOT / "firmware" / "analysis_baseline.json"
SRC = sorted(str(p) for p in (ROOT / "firmware" / "src").glob("*.c"))
# the C builds only: the fixed-point build (VDC_REAL_Q) compiles these sources as C++ (docs/fixed-point.md), where
# vdc_real is a class; in C that configuration is a struct no C code does arithmetic on, so cppcheck's C view of it
# would be false findings. It is checked by the compilers' warnings, the fuzzer and the sanitizers instead.
INC = ["-I" + str(ROOT / "firmware" / "include"), "-I" + str(ROOT / "firmware" / "src"), "-UVDC_REAL_Q"]


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)


def findings() -> dict:
    OUT.mkdir(parents=True, exist_ok=True)
    out = collections.OrderedDict()
    r = run(["cppcheck", "--enable=warning,style,performance,portability", "--std=c99", "-q", "--inline-suppr",
             "--suppress=missingIncludeSystem", *INC, *SRC])
    (OUT / "cppcheck.txt").write_text(r.stderr)
    r2 = run(["cppcheck", "--addon=misra", "--std=c99", "-q", "--suppress=missingIncludeSystem", *INC, *SRC])
    (OUT / "misra.txt").write_text(r2.stderr)
    r3 = run(["clang-tidy", "-quiet", "--checks=-*,clang-analyzer-*,bugprone-*,-bugprone-easily-swappable-parameters,"
              "-bugprone-narrowing-conversions,performance-*,portability-*", *SRC, "--", "-std=c99", *INC])
    (OUT / "clang-tidy.txt").write_text(r3.stdout)
    for tool, text, pat in (("cppcheck", r.stderr, r"\[([A-Za-z]+)\]$"),
                            ("cppcheck-misra", r2.stderr, r"\[(misra-c2012-[0-9.]+)\]$"),
                            ("clang-tidy", r3.stdout, r"warning: .*\[([a-z0-9.,-]+)\]$")):
        c = collections.Counter()
        for line in text.splitlines():
            if ": error:" in line or ": warning:" in line or ": style:" in line or ": portability:" in line \
                    or ": performance:" in line:
                m = re.search(pat, line.strip())
                if m:
                    c[m.group(1)] += 1
        out[tool] = dict(sorted(c.items()))
    return out


def main(argv):
    now = findings()
    (OUT / "summary.json").write_text(json.dumps(now, indent=2) + "\n")
    if "--update" in argv:
        BASELINE.write_text(json.dumps(now, indent=2) + "\n")
        print(f"baseline written: {BASELINE}")
        return 0
    base = json.loads(BASELINE.read_text())
    bad = []
    for tool, checks in now.items():
        for check, n in checks.items():
            allowed = base.get(tool, {}).get(check, 0)
            if n > allowed:
                bad.append(f"{tool} {check}: {n} findings, {allowed} with a rationale (docs/static-analysis.md)")
    total = sum(sum(c.values()) for c in now.values())
    print(f"static analysis: {total} findings, each of a check with a written rationale" if not bad else
          "static analysis: new findings:\n  " + "\n  ".join(bad))
    for tool, checks in now.items():
        print(f"  {tool}: " + (", ".join(f"{k} {v}" for k, v in checks.items()) or "none"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
