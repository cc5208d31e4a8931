"""One run of a scenario without a log. The in-process loop records the values the metrics read
in memory (dp_sim_sample_t, the same casts as the log's messages) and the metrics are computed from them by
the same code as from a log (metrics.compute), so a batch run's metrics equal those of the logged run.

    dualarm-vdc batch [--scenario FILE] [--set KEY=VALUE ...] [--algorithm N]

Stable, the stated criterion (docs/sweeps.md): every cycle's controller status was 0 (no fault, no safety
trip, no refused input), the plant never failed, and on the tail of each contact plateau (its last 0.5 s)
the contact force's oscillation envelope (its peak-to-peak spread about its straight-line trend) stayed
below 50 % of the demand.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ..core import metrics
from ..model import scenario as S
from ..model.sim import Sim

ENVELOPE = 0.5   # the largest oscillation envelope on a plateau's tail, a fraction of its demand


def channels(r: np.ndarray) -> dict:
    """The recorded cycles as the channels metrics.series reads from a log."""
    cyc = r["cycle"]
    return {
        "TRUTH": {"cycle": cyc, "t": r["t"], "f_contact": r["f_contact"], "obj_p": r["obj_p"],
                  "tau_disturbance": r["tau_dis"], "constraint_violation": r["violation"]},
        "SETPOINT": {"cycle": cyc, "f_env_d": r["f_env_d"], "p": r["p_d"]},
        "DIAG": {"cycle": cyc, "f_int": r["f_int"], "f_int_d": r["f_int_d"], "cycle_ns": r["cycle_ns"],
                 "psi": r["psi"], "d": r["d"], "q_sat": r["q_sat"]},
        "COMMAND": {"cycle": cyc, "tau": r["tau"], "status": r["status"]},
    }


def stability(r: np.ndarray, plant_status: int, dt: float) -> tuple[bool, list[str]]:
    why = []
    bad = np.count_nonzero(r["status"])
    if bad:
        why.append(f"controller status nonzero in {bad} cycles (first {int(r['cycle'][np.argmax(r['status'] != 0)])})")
    if plant_status != 0:
        why.append(f"plant failed (status {plant_status})")
    for a, b, v in metrics.plateaus(r["t"], r["f_env_d"].astype(float)):
        m = metrics._mask(r["t"], max(a, b - metrics.PLATEAU_TAIL), b)
        t, f = r["t"][m], r["f_contact"][m]
        if len(t) < 3:
            continue
        # the oscillation envelope: the force's spread about its straight-line trend on the tail (a slow
        # settling is a trend, not an oscillation)
        resid = f - np.polyval(np.polyfit(t - t[0], f, 1), t - t[0])
        env = float(resid.max() - resid.min())
        if env > ENVELOPE * v:
            why.append(f"contact force on the plateau F_d = {v:g} N ({b - metrics.PLATEAU_TAIL:g}-{b:g} s) "
                       f"oscillates: envelope {env:.3g} N about its trend > {ENVELOPE:.0%} of F_d")
    return not why, why


def run(sc: dict, algorithm: int = 1, cycles: int | None = None) -> dict:
    """One run: the metrics of metrics.json, the controller's status counts, stable or not and why."""
    n = cycles or int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    t0 = time.perf_counter()
    sim = Sim(sc, algorithm, None, samples=n)
    done = sim.run(n)
    st = sim.stats()
    r = sim.samples(done).copy()
    sim.close()
    wall = time.perf_counter() - t0
    m = metrics.compute(channels(r), sc["run"]["dt"])
    codes, counts = np.unique(r["status"], return_counts=True)
    stable, why = stability(r, int(st["plant_status"]), sc["run"]["dt"])
    return {"metrics": m, "status_counts": {int(c): int(k) for c, k in zip(codes, counts)},
            "stable": stable, "unstable_because": why, "cycles": int(done),
            "wall_s": wall, "real_time_factor": done * sc["run"]["dt"] / wall}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(S.PAPER), help="scenario TOML (default: the paper's)")
    S.add_set_option(ap)
    ap.add_argument("--algorithm", type=int, default=1, help="the algorithm (1-4)")
    ap.add_argument("--cycles", type=int, default=None, help="cycles to run (default: the scenario's duration)")
    a = ap.parse_args(argv)
    res = run(S.load(a.scenario, sets=a.sets), a.algorithm, a.cycles)
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
