"""`make bench`: timings on this machine, written to runs/bench/bench.json.

The C++ benchmark (host/bench/bench.cpp) does the timing; this driver builds
its inputs from the scenario (raw parameter structs and the MJCF twin), adds
the in-process closed loop with logging (the `make run` path) and prints a
table."""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import time

from . import mujoco_model as MJ
from . import scenario as S
from .lib import ROOT, load as load_vdc
from .plant import load as load_plant
from .sim import Sim

ROWS = [("controller_cycle_ns_median", "controller cycle, both arms (float build)", "ns"),
        ("pinocchio_rnea_both_arms_ns_median", "Pinocchio RNEA, both arms (C++)", "ns"),
        ("plant_step_ns_median", "plant step (1 ms, RK4 sub-steps)", "ns"),
        ("mujoco_step_ns_median", "MuJoCo mj_step (1 ms, RK4)", "ns"),
        ("mujoco_1ms_in_4_steps_ns_median", "MuJoCo, 1 ms as 4 x 0.25 ms (oracle setting)", "ns"),
        ("closed_loop_realtime_factor", "closed loop real-time factor (no logging)", "x"),
        ("closed_loop_realtime_factor_logged", "closed loop real-time factor (LCM log)", "x")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bench", default=str(ROOT / "build" / "bench" / "dp_bench"))
    ap.add_argument("--out", default=str(ROOT / "runs" / "bench"))
    ap.add_argument("--set", dest="sets", action="append", default=[])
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
          f"plant / MuJoCo = {r['ratio_plant_to_mujoco']} (goal <= 1)")
    print(f"written: {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
