"""`make run`: the paper's scenario for the four algorithms, in-process
lockstep, logged as LCM; metrics and figures computed from the logs.

    dualarm-vdc run [--scenario FILE] [--set key=value ...] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

from . import figures
from ..core import logs, metrics, version
from ..verify import spatial_check
from ..model import spatial_run as sr
from ..model import scenario as S
from ..core.paths import ROOT
from ..model.sim import Sim, SimError

CHUNK = 250  # cycles between progress updates


class Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled and sys.stderr.isatty() or enabled == "force"
        self.t0 = time.time()
        self.last_pct = -1

    def update(self, n: int, label: str):
        self.done += n
        pct = int(100 * self.done / max(1, self.total))
        if not self.enabled:
            return
        if pct != self.last_pct:
            bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
            sys.stderr.write(f"\r[{bar}] {pct:3d}%  {label:<28s} {time.time() - self.t0:5.1f} s")
            sys.stderr.flush()
            self.last_pct = pct

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")


def run_one(sc: dict, algorithm: int, log_path: pathlib.Path, progress: Progress, label: str) -> dict:
    sim = Sim(sc, algorithm, log_path)
    n = sim.n_cycles
    done = 0
    try:
        while done < n:
            k = sim.run(min(CHUNK, n - done))
            progress.update(k, label)
            done += k
            if k == 0:
                break
            st = sim.stats()
            if st["plant_status"] != 0:
                raise SimError(f"{label}: the plant failed at cycle {st['cycles']}: "
                               f"{sim.pl.status_str(st['plant_status'])}")
        return sim.stats()
    finally:
        sim.close()


TABLE = [  # (metrics key, header, format)
    ("contact_force_rmse_N", "F rmse [N]", "{:8.3f}"),
    ("contact_force_ripple_N", "ripple [N]", "{:8.3f}"),
    ("contact_force_steady_error_N", "steady [N]", "{:8.3f}"),
    ("internal_force_max_error_N", "F_I max [N]", "{:8.3f}"),
    ("object_position_rmse_m_free", "free rmse [mm]", "{:8.2f}"),
    ("object_y_deviation_contact_m", "Y dev [mm]", "{:8.2f}"),
    ("max_abs_joint_torque_Nm", "max tau [Nm]", "{:8.1f}"),
    ("controller_cycle_ns_median", "cycle [ns]", "{:8d}"),
]


def table(results: dict) -> str:
    head = f"{'run':<22s}" + "".join(f"{h:>15s}" for _, h, _ in TABLE)
    lines = [head, "-" * len(head)]
    for name, m in results.items():
        row = f"{name:<22s}"
        for key, _, fmt in TABLE:
            v = m[key]
            if v is None:          # a window the run is too short for (e.g. --set run.duration=1)
                row += f"{'n/a':>15s}"
                continue
            if key.endswith("_m") or key.endswith("_m_free"):
                v = 1e3 * v
            row += f"{fmt.format(v):>15s}"
        lines.append(row)
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(S.PAPER),
                    help="scenario TOML (default: the paper's; host/scenarios/dual_panda.toml: two spatial Pandas)")
    S.add_set_option(ap, help="override a scenario value, e.g. --set environment.stiffness=20000 (repeatable)",
                     metavar="KEY=VALUE")
    ap.add_argument("--out", default=None, help="output directory (default: runs/paper, or runs/dual_panda)")
    ap.add_argument("--no-figures", action="store_true", help="write no figures")
    ap.add_argument("--progress", choices=("auto", "always", "never"), default="auto",
                    help="the progress bar on stderr (auto: when it is a terminal)")
    dp = ap.add_argument_group("a dual-Panda scenario only")
    dp.add_argument("--no-robustness", action="store_true", help="skip the table's stiffness and height variants")
    dp.add_argument("--no-crosscheck", action="store_true", help="skip the comparison with Pinocchio and MuJoCo")
    args = ap.parse_args(argv)
    if sr.is_spatial(args.scenario):   # two spatial arms: its own loop and metrics
        return run_dual_panda(args)
    if args.no_robustness or args.no_crosscheck:
        ap.error("--no-robustness and --no-crosscheck apply to a dual-Panda scenario only")
    args.out = args.out or str(ROOT / "runs" / "paper")
    try:
        sc = S.load(args.scenario, args.sets)
    except S.ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    algs = sc["run"]["algorithms"]
    extra_Ko = sc["run"].get("alg3_extra_K_o", []) if 3 in algs else []
    jobs = [(f"algorithm_{a}", a, []) for a in algs]
    jobs += [(f"algorithm_3_K_o_{Ko:g}", 3, [f"controller.K_o={float(Ko)}"]) for Ko in extra_Ko]
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    prog = Progress(n * len(jobs), {"auto": True, "always": "force", "never": False}[args.progress])
    t0 = time.time()
    stats = {}
    try:
        for name, a, extra in jobs:
            sc_j = S.load(args.scenario, args.sets + extra) if extra else sc
            stats[name] = run_one(sc_j, a, out / f"{name}.lcmlog", prog, name)
    except (SimError, S.ScenarioError) as e:
        prog.close()
        print(f"error: {e}", file=sys.stderr)
        return 1
    prog.close()
    t_sim = time.time() - t0
    # everything below comes from the logs
    series, results = {}, {}
    for name, a, _ in jobs:
        L = logs.read(out / f"{name}.lcmlog")
        series[name] = metrics.series(L, grasp_r=S.grasp(sc)[2])
        results[name] = metrics.compute_series(series[name], sc["run"]["dt"])
    doc = {k: v for k, v in results.items() if not k.startswith("algorithm_3_K_o")}
    doc["algorithm_3_by_K_o"] = {k.rsplit("_", 1)[1]: v for k, v in results.items() if k.startswith("algorithm_3_K_o")}
    doc["_about"] = {
        "scenario": sc["_path"], "overrides": sc["_sets"], "controller_scalar": sc["run"]["controller_scalar"],
        "seed": sc["run"]["seed"], "source": "computed from the LCM logs in this directory (ground truth channel)",
        "sim_wall_time_s": round(t_sim, 2),
    }
    (out / "metrics.json").write_text(json.dumps(version.stamp(doc), indent=2) + "\n")
    (out / "run.json").write_text(json.dumps({"scenario": {k: v for k, v in sc.items() if not k.startswith("_")},
                                              "stats": stats}, indent=2, default=str) + "\n")
    files = []
    if not args.no_figures:
        S_alg = {a: series[f"algorithm_{a}"] for a in algs}
        extra = {float(k.rsplit("_", 1)[1]): series[k] for k in series if k.startswith("algorithm_3_K_o")}
        files = figures.paper_figures(out, S_alg, extra)
    print(table(results))
    print(f"\n{len(jobs)} runs x {n} cycles in {t_sim:.1f} s (simulation) + {time.time() - t0 - t_sim:.1f} s "
          f"(logs, metrics, figures); written to {out}/: metrics.json, run.json, "
          f"{len(jobs)} LCM logs, {len(files)} figures")
    return 0


def run_dual_panda(args) -> int:
    """A dual-Panda scenario: its own loop, metrics from the per-cycle ground truth, the cross-checks."""
    try:
        sc = sr.load(args.scenario, args.sets)
    except S.ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out or ROOT / "runs" / "dual_panda")
    out.mkdir(parents=True, exist_ok=True)
    s = sr.setup(sc)
    dt = sc["run"]["dt"]
    t0 = time.time()
    doc, recs = {}, {}
    for a in sc["run"]["algorithms"]:
        rec = sr.run(sc, a, log=out / f"algorithm_{a}.lcmlog")      # the LCM log, as the planar runs write
        np.savez_compressed(out / f"algorithm_{a}.npz", **rec)
        recs[a] = rec
        res = sr.metrics_of(rec, s, dt)
        if not args.no_robustness:
            res["robustness"] = []
            for name, key, value, how in sr.ROBUSTNESS:
                r2 = sr.metrics_of(sr.run(sr.variant(sc, key, value, how), a), s, dt)
                res["robustness"].append({"variant": name, "contact_force_steady_error_N": r2["contact_force_steady_error_N"],
                                          "contact_force_plateaus": r2["contact_force_plateaus"],
                                          "controller_faults": r2["controller_faults"]})
        doc[f"algorithm_{a}"] = res
        def f(key, scale=1.0, spec=".3f"):
            return "-" if res[key] is None else format(scale * res[key], spec)
        print(f"algorithm {a}: contact steady error {f('contact_force_steady_error_N')} N, internal force "
              f"{f('internal_force_max_error_N')} N, internal moment {f('internal_moment_max_error_Nm')} N m, "
              f"free position RMSE {f('object_position_rmse_m_free', 1e3, '.2f')} mm, orientation "
              f"{f('object_orientation_rmse_deg_free')} deg, joints at {f('max_joint_limit_fraction', 100, '.1f')} % "
              f"of their range, faults {res['controller_faults']}", flush=True)
    t_sim = time.time() - t0
    doc["_about"] = {"scenario": str(args.scenario), "overrides": args.sets,
                     "controller_scalar": sc["run"]["controller_scalar"], "seed": sc["run"]["seed"],
                     "source": "computed from the per-cycle ground truth of each run (algorithm_<n>.npz here)",
                     "sim_wall_time_s": round(t_sim, 2)}
    (out / "metrics.json").write_text(json.dumps(version.stamp(doc), indent=2) + "\n")
    if not args.no_crosscheck:
        cc = spatial_check.compare(s)
        # MuJoCo over the whole scenario, each plant under its own controller (noise and friction off)
        cc.update(spatial_check.compare_mujoco(sr.load(args.scenario, list(args.sets) + list(spatial_check.QUIET))))
        (out / "crosscheck.json").write_text(json.dumps(cc, indent=2) + "\n")
        print(f"plant against Pinocchio: qdd {cc['pinocchio_max_abs_error_qdd']:.1e}, "
              f"lambda {cc['pinocchio_max_abs_error_lambda']:.1e}; against MuJoCo over {cc['cycles']} cycles: box "
              f"{1e6 * cc['mujoco_object_position_max_diff_m']:.1f} um, contact force RMS "
              f"{cc['mujoco_contact_force_rms_diff_N']:.3f} N")
    files = []
    if not args.no_figures:
        files = figures.spatial_figures(out, recs, {a: sr.internal_wrench(r, s) for a, r in recs.items()},
                                        {a: sr.orientation_error_deg(r) for a, r in recs.items()})
    print(f"{len(recs)} algorithms in {t_sim:.1f} s; written to {out}/: metrics.json, "
          f"{'crosscheck.json, ' if not args.no_crosscheck else ''}{len(recs)} records, {len(files)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
