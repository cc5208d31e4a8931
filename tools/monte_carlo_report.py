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
(dualarm_vdc.batch's verdict) stay in: algorithm 2 without d(t) is the paper's vibrating case, which F1 is
about. They are counted per algorithm.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

FINDINGS = {
    "F1": ("algorithm 1's ripple < 0.5 x algorithm 2's",
           lambda m: m[1]["contact_force_ripple_N"] < 0.5 * m[2]["contact_force_ripple_N"]),
    "F2": ("algorithm 3's steady error >= algorithm 1's + 0.3 N",
           lambda m: m[3]["contact_force_steady_error_N"] >= m[1]["contact_force_steady_error_N"] + 0.3),
    "F3": ("algorithm 4's internal-force RMS error >= 1.2 x algorithm 1's",
           lambda m: m[4]["internal_force_rms_error_contact_N"] >= 1.2 * m[1]["internal_force_rms_error_contact_N"]),
    "F4": ("algorithm 1's internal-force error <= 0.5 N after 1 s",
           lambda m: m[1]["internal_force_max_error_N"] <= 0.5),
    "F5": ("algorithm 1: free-motion RMS < 5 mm and contact Y deviation < -2 mm",
           lambda m: m[1]["object_position_rmse_m_free"] < 5e-3 and m[1]["object_y_deviation_contact_m"] < -2e-3),
}
METRICS = ["contact_force_rmse_N", "contact_force_ripple_N", "contact_force_steady_error_N",
           "contact_force_overshoot_N", "contact_losses", "internal_force_max_error_N",
           "internal_force_rms_error_contact_N", "object_position_rmse_m_free", "object_y_deviation_contact_m",
           "max_abs_joint_torque_Nm"]


def report(df) -> dict:
    sets = sorted(c for c in df.columns if c.startswith("set."))
    per_sample, apart = [], 0
    for key, g in df.groupby(sets, sort=True):
        if sorted(g["algorithm"]) != [1, 2, 3, 4] or g["error"].notna().any():
            apart += 1
            continue
        per_sample.append({int(r["algorithm"]): {m: r[m] for m in METRICS} for _, r in g.iterrows()})
    frac = {}
    for f, (text, test) in FINDINGS.items():
        held = sum(1 for m in per_sample if test(m))
        frac[f] = {"finding": text, "held": held, "samples": len(per_sample),
                   "fraction": held / len(per_sample) if per_sample else None}
    dist = {}
    for alg in (1, 2, 3, 4):
        d = df[df["algorithm"] == alg]
        dist[alg] = {}
        for m in METRICS:
            x = d[m].dropna().to_numpy(dtype=float)
            if x.size:
                q = np.percentile(x, [5, 50, 95])
                dist[alg][m] = {"p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
                                "min": float(x.min()), "max": float(x.max()), "n": int(x.size)}
    unstable = {int(a): int((~g["stable"].astype(bool)).sum()) for a, g in df.groupby("algorithm")}
    return {"runs": int(len(df)), "samples_judged": len(per_sample), "samples_apart": apart,
            "unstable_runs_by_algorithm": unstable, "findings": frac, "distributions": dist}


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
    print("| finding | held in | fraction |")
    print("| --- | --- | --- |")
    for f, v in r["findings"].items():
        frac = "-" if v["fraction"] is None else f"{v['fraction']:.1%}"
        print(f"| {f}: {v['finding']} | {v['held']} of {v['samples']} | {frac} |")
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
