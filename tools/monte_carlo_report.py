#!/usr/bin/env python3
"""The Monte Carlo study's report: a sweep's Parquet whose samples were each run with the four
algorithms (host/sweeps/monte_carlo.toml) to each metric's distribution per algorithm and the fraction of
samples in which each of the paper's findings holds (docs/findings.md), as markdown and JSON.

    tools/monte_carlo_report.py runs/sweeps/monte_carlo.parquet [--json OUT]

The findings are judged per sample, on its four runs, with the bounds of the repository's own tests of them
(tests/python/test_paper_findings.py and docs/findings.md):
  F1  algorithm 1's contact-force ripple below half of algorithm 2's (dynamic damping reduces vibration)
  F2  algorithm 3's steady contact-force error above algorithm 1's by at least 0.3 N (adaptive psi)
  F3  algorithm 4's internal-force RMS error in contact at least 1.2 times algorithm 1's (VDC adaptation)
  F4  algorithm 1's internal-force error within 0.5 N after the first second
  F5  algorithm 1 deviates visibly in Y in contact (mean Y deviation below -2 mm, the test's bound) and tracks
      precisely in free motion (object_position_rmse_m_free below 5 mm: ours; the metric's window [0.5, 2] s
      holds 0.4 s of contact, 2.9 mm at the paper's values, so the test's 2 mm on its own window does not apply)
A sample whose four runs are not all present, or one of them was refused, is counted apart. Unstable runs
(dualarm_vdc.sweeps.batch's verdict) stay in: algorithm 2 without d(t) is the paper's vibrating case, which F1 is
about. They are counted per algorithm.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

from dualarm_vdc.sweeps.tables import FINDINGS, MC_METRICS as METRICS, findings_md, monte_carlo as report  # noqa: F401


def main(argv=None) -> int:
    import pandas as pd
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    r = report(pd.read_parquet(a.results))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(r, indent=1) + "\n")
    print(f"{r['runs']} runs; {r['samples_judged']} samples judged on their four runs, "
          f"{r['samples_apart']} apart; unstable runs by algorithm: {r['unstable_runs_by_algorithm']}\n")
    print(findings_md(r), end="")
    print("\n| metric | algorithm | 5 % | median | 95 % | max |")
    print("| --- | --- | --- | --- | --- | --- |")
    for m in METRICS:
        for alg in (1, 2, 3, 4):
            d = r["distributions"][alg].get(m)
            if d:
                print(f"| {m} | {alg} | {d['p5']:.4g} | {d['median']:.4g} | {d['p95']:.4g} | {d['max']:.4g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
