"""`make bench`: timings on this machine, written to runs/bench/bench.json.

The C++ benchmark (host/bench/bench.cpp) does the block timings; this driver
builds its inputs from the scenario (raw parameter structs and the MJCF
twin), adds the closed loop as the sweeps run it (the batch path of
dualarm_vdc.sweeps.batch: in-process lockstep, in-memory records, no log) and with
logging (the `make run` path), measures the plant's accuracy against the
16-sub-step reference, and prints a table.

closed_loop_realtime_factor: the batch path, simulated time over wall time of
the loop (the sim's C++ loop, not Python's set-up), the best of REPEATS runs
of the whole scenario (the least disturbed by the rest of the machine); the
median of the same runs is closed_loop_realtime_factor_median. The issue-15
goal is >= 200 on one core."""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import time

import numpy as np

from ..model import mujoco_model as MJ
from ..model import scenario as S
from ..core.lib import load as load_vdc
from ..core.paths import ROOT
from ..model.plant import load as load_plant
from ..model.sim import Sim

REPEATS = 7
ROWS = [("controller_cycle_ns_median", "controller cycle, both arms (float build)", "ns"),
        ("pinocchio_rnea_both_arms_ns_median", "Pinocchio RNEA, both arms (C++)", "ns"),
        ("plant_step_ns_median", "plant step (1 ms, RK4 sub-steps)", "ns"),
        ("mujoco_step_ns_median", "MuJoCo mj_step (1 ms, RK4)", "ns"),
        ("mujoco_1ms_in_4_steps_ns_median", "MuJoCo, 1 ms as 4 x 0.25 ms (oracle setting)", "ns"),
        ("closed_loop_realtime_factor", f"closed loop real-time factor (batch path, best of {REPEATS})", "x"),
        ("closed_loop_realtime_factor_median", "closed loop real-time factor (batch path, median)", "x"),
        ("closed_loop_realtime_factor_cpp", "closed loop real-time factor (bench.cpp's loop)", "x"),
        ("closed_loop_realtime_factor_logged", "closed loop real-time factor (LCM log)", "x")]


REFERENCE_SUBSTEPS = 16


def batch_realtime_factor(sc: dict, n: int) -> float:
    """One run of the batch path; the loop's own wall time (dp_sim_run)."""
    sim = Sim(sc, 1, None, samples=n)
    t0 = time.perf_counter()
    done = sim.run(n)
    wall = time.perf_counter() - t0
    sim.close()
    return done * sc["run"]["dt"] / wall


def closed_loop_records(sets: list[str], substeps: int | None):
    """The whole scenario in closed loop (double controller, noise off), its per-cycle records."""
    sc = S.load(sets=list(S.QUIET) + list(sets) + ([f"plant.substeps={substeps}"] if substeps else []))
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    sim = Sim(sc, 1, None, variant="d", samples=n)
    done = sim.run(n)
    r = sim.samples(done).copy()
    sim.close()
    return sc, r


def plant_accuracy(sets: list[str]) -> dict:
    """The plant at its configured sub-steps against 16 sub-steps over the whole closed loop
    (docs/plant.md, Accuracy): the largest differences of the object's centre and the contact force,
    and the largest constraint violation."""
    sc, r = closed_loop_records(sets, None)
    _, ref = closed_loop_records(sets, REFERENCE_SUBSTEPS)
    m = min(len(r), len(ref))
    return {"substeps": int(sc["plant"]["substeps"]), "reference_substeps": REFERENCE_SUBSTEPS, "cycles": int(m),
            "object_centre_max_error_m": float(np.max(np.abs(r["obj_p"][:m] - ref["obj_p"][:m]))),
            "contact_force_max_error_N": float(np.max(np.abs(r["f_contact"][:m] - ref["f_contact"][:m]))),
            "constraint_violation_max_m": float(np.max(r["violation"][:m]))}


def plant_accuracy_by_substeps(sets: list[str] = (), substeps=(1, 2, 4)) -> dict:
    """plant_accuracy at each of `substeps` (docs/plant.md's table), and the scenario's own sub-steps."""
    sc = S.load(sets=list(sets))
    return {"default_substeps": int(sc["plant"]["substeps"]), "reference_substeps": REFERENCE_SUBSTEPS,
            "rows": [plant_accuracy(list(sets) + [f"plant.substeps={n}"]) for n in substeps]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bench", default=str(ROOT / "build" / "bench" / "dp_bench"),
                    help="the benchmark program (make bench builds it)")
    ap.add_argument("--out", default=str(ROOT / "runs" / "bench"), help="output directory")
    S.add_set_option(ap)
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sc = S.load(sets=args.sets)
    vdc, pl = load_vdc("f"), load_plant()
    pp, cp = S.plant_params(pl, sc), S.ctrl_params(vdc, sc, 1)
    (out / "plant_params.bin").write_bytes(bytes(pl.ffi.buffer(pp)))
    (out / "ctrl_params_f.bin").write_bytes(bytes(vdc.ffi.buffer(cp)))
    (out / "model.xml").write_text(MJ.mjcf(sc, 1e-3))
    res = subprocess.run([args.bench, str(out / "plant_params.bin"), str(out / "ctrl_params_f.bin"),
                          str(out / "model.xml"), "10000"], capture_output=True, text=True)
    if res.returncode != 0:
        print(res.stderr, file=sys.stderr)
        return 1
    r = json.loads(res.stdout)
    r.pop("_sink", None)
    r["closed_loop_realtime_factor_cpp"] = r.pop("closed_loop_realtime_factor")
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    rtf = sorted(batch_realtime_factor(sc, n) for _ in range(REPEATS))
    r["closed_loop_realtime_factor"] = round(rtf[-1], 1)
    r["closed_loop_realtime_factor_median"] = round(rtf[len(rtf) // 2], 1)
    r["closed_loop_runs"] = REPEATS
    r["plant_accuracy"] = plant_accuracy(args.sets)
    r["plant_accuracy_by_substeps"] = plant_accuracy_by_substeps(args.sets)
    sim = Sim(sc, 1, out / "algorithm_1.lcmlog")
    t0 = time.perf_counter()
    sim.run(sim.n_cycles)
    wall = time.perf_counter() - t0
    sim.close()
    r["closed_loop_realtime_factor_logged"] = round(sc["run"]["duration"] / wall, 1)
    r["ratio_controller_to_rnea"] = round(r["controller_cycle_ns_median"] / r["pinocchio_rnea_both_arms_ns_median"], 2)
    r["ratio_plant_to_mujoco"] = round(r["plant_step_ns_median"] / r["mujoco_step_ns_median"], 2)
    r["machine"] = subprocess.run(["uname", "-srm"], capture_output=True, text=True).stdout.strip()
    (out / "bench.json").write_text(json.dumps(r, indent=2) + "\n")
    w = max(len(t) for _, t, _ in ROWS)
    print(f"{'quantity':<{w}}  {'median':>12}")
    for k, t, unit in ROWS:
        v = r[k]
        print(f"{t:<{w}}  {v:>10,.1f} {unit}" if unit == "x" else f"{t:<{w}}  {v:>10,.0f} {unit}")
    print(f"controller / RNEA = {r['ratio_controller_to_rnea']} (goal <= 2); "
          f"plant / MuJoCo = {r['ratio_plant_to_mujoco']} (goal <= 1); "
          f"closed loop {r['closed_loop_realtime_factor']} x real time (goal >= 200)")
    a = r["plant_accuracy"]
    print(f"plant, {a['substeps']} sub-steps against {a['reference_substeps']}: object centre "
          f"{a['object_centre_max_error_m'] * 1e6:.2f} um, contact force {a['contact_force_max_error_N'] * 1e3:.2f} mN, "
          f"constraint violation {a['constraint_violation_max_m']:.2g} m (max over {a['cycles']} cycles)")
    print(f"written: {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
