"""`make run`: the paper's scenario for the four algorithms, in-process
lockstep, logged as LCM; metrics and figures computed from the logs.

    python -m dualarm_vdc.run [--scenario FILE] [--set key=value ...] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from . import figures, logs, metrics
from . import scenario as S
from .lib import ROOT
from .sim import Sim, SimError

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
    ap.add_argument("--scenario", default=str(S.PAPER), help="scenario TOML (default: the paper's)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value, e.g. --set environment.stiffness=20000 (repeatable)")
    ap.add_argument("--out", default=str(ROOT / "runs" / "paper"), help="output directory")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--progress", choices=("auto", "always", "never"), default="auto")
    args, rest = ap.parse_known_args(argv)
    from . import spatial_run
    if spatial_run.is_spatial(args.scenario):   # two spatial arms: its own loop and metrics
        fwd = ["--scenario", args.scenario, *sum((["--set", s] for s in args.sets), [])] + rest
        if args.out != str(ROOT / "runs" / "paper"):
            fwd += ["--out", args.out]
        if args.no_figures:
            fwd.append("--no-figures")
        return spatial_run.main(fwd)
    if rest:
        ap.error(f"unrecognized arguments: {' '.join(rest)}")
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
    (out / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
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


if __name__ == "__main__":
    sys.exit(main())
