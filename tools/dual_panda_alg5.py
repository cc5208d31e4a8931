#!/usr/bin/env python3
"""The dual-Panda scenario (host/scenarios/dual_panda.toml) with algorithms 1 and 5 (docs/algorithm5.md), the
table at several multiples of its stiffness: each run's metrics from the ground truth of every cycle
(spatial_run.metrics_of), written as JSON.

    .venv/bin/python tools/dual_panda_alg5.py [--factors 0.5 1 5 20] [--algorithms 1 5] [--out FILE]

The kept result is docs/results/dual_panda_alg5.json; docs/algorithm5.md's table is generated from it
(tools/doc_figures.py, block dual-panda-alg5).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from dualarm_vdc.core import version
from dualarm_vdc.model import spatial_run as sr

KEYS = ("contact_force_steady_error_N", "contact_force_overshoot_N", "contact_losses", "contact_force_ripple_N",
        "internal_force_max_error_N", "object_position_rmse_m_free", "max_joint_limit_fraction", "controller_faults")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--factors", type=float, nargs="+", default=[0.5, 1.0, 5.0, 20.0],
                    help="multiples of the scenario's environment.stiffness")
    ap.add_argument("--algorithms", type=int, nargs="+", default=[1, 5])
    ap.add_argument("--cycles", type=int, default=None, help="cycles per run (default: the scenario's duration)")
    ap.add_argument("--out", default="runs/dual_panda_alg5.json")
    a = ap.parse_args(argv)
    sc0 = sr.load()
    k0 = sc0["environment"]["stiffness"]
    s = sr.setup(sc0)
    runs = []
    t0 = time.perf_counter()
    for f in a.factors:
        sc = sr.variant(sc0, "environment.stiffness", f, "scale")
        for alg in a.algorithms:
            rec = sr.run(sc, alg, cycles=a.cycles)
            m = sr.metrics_of(rec, s, sc["run"]["dt"])
            runs.append({"factor": f, "stiffness_N_per_m": k0 * f, "algorithm": alg, **{k: m.get(k) for k in KEYS}})
            print(f"x{f:g} ({k0 * f:,.0f} N/m) algorithm {alg}: " +
                  ", ".join(f"{k} {m.get(k):.4g}" for k in KEYS if m.get(k) is not None), flush=True)
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(version.stamp({"scenario": "host/scenarios/dual_panda.toml", "runs": runs,
                                              "wall_s": round(time.perf_counter() - t0, 1)}), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
