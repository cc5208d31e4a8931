"""Two FR3s through libfranka, algorithms 1-4: the cell in a process of its own, the controller and its
Franka link in this one, the verdicts from the cell's ground truth.

    dualarm-vdc franka [--scenario FILE] [--set KEY=VALUE] [--algorithms 1,2,3,4] [--seconds S] [--out DIR]
                       [--hosts A B --ft-hosts FA FB --table-host T]

For each algorithm: a fresh cell (`franka-cell`, with its trace and ground truth), the link's run
(franka/link.py), then the join: each cycle's state is mapped, by its message id and the cell's trace, to
the physics step it is of, and the metrics are computed from the ground truth of those steps. Writes, in
DIR (default runs/dual_fr3): metrics.json (per algorithm, the planar runs' metric names and the cell's),
link.json (the cell's real-time factor, the bridge latency, the pairing skew, libfranka's errors), the
figures (fig_fr3_*.png, from the ground truth), and per algorithm the link's records and the cell's truth
(.npz).

With --hosts, the link drives the robots at those addresses and no cell is started: there is no ground
truth then, and metrics.json holds what the link measured only (docs/franka.md, "Real arms").
"""
from __future__ import annotations

import argparse
import json
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np

from . import cell as C, link as L
from ..core import metrics as M
from ..core import paths, version
from ..model import scenario, spatial_run


def start_cell(sc_path, sets, work: pathlib.Path, tag: str, timeout_s: float = 120.0, ft_stall=None):
    args = [sys.executable, "-m", "dualarm_vdc.franka.cell", "--seconds", "100000", "--scenario", str(sc_path),
            "--report", str(work / f"cell_{tag}.json"), "--trace", str(work / f"trace_{tag}.npz"),
            "--truth", str(work / f"truth_{tag}.npz")]
    for s in sets:
        args += ["--set", s]
    if ft_stall:
        args += ["--ft-stall", ft_stall]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    line = proc.stdout.readline()
    if not line.startswith("hosts "):
        proc.kill()
        raise RuntimeError(f"the cell did not start: {line!r}")
    if time.monotonic() - t0 > timeout_s:
        raise RuntimeError("the cell took too long to start")
    h = line.split()[1:]
    return proc, (h[0], h[1]), h[2]


def stop_process(proc, sig=signal.SIGTERM, timeout_s: float = 60.0) -> None:
    """Ask a process to end (sig), and kill it if it has not within timeout_s."""
    proc.send_signal(sig)
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def steps_of(rec: dict, trace) -> np.ndarray:
    """(cycles, 2): the physics step of each cycle's state of each arm, from the cell's trace."""
    out = np.zeros((rec["cycles"], 2), np.int64)
    for a in range(2):
        ids, steps = trace[f"arm{a}"].T
        out[:, a] = steps[rec["ids"][:, a] - ids[0]]
    return out


def figure_record(rec: dict, truth, steps: np.ndarray, dt: float) -> dict:
    """The cycles' ground truth and the controller's demands in the spatial runs' record form
    (jobs.figures.spatial_figures)."""
    s = steps[:, 0]
    return {"t": np.arange(rec["cycles"]) * dt, "f_contact": truth["f_contact"][s], "f_contact_d": rec["f_contact_d"],
            "f_int_d": rec["f_int_d"], "box_p": truth["box_p"][s], "box_p_d": rec["box_p_d"],
            "box_R": truth["box_R"][s], "box_R_d": np.eye(3), "tau": rec["tau"], "wrench": truth["wrench"][s]}


def metrics(rec: dict, truth, steps: np.ndarray, dt: float) -> dict:
    """The planar runs' metrics (metrics.compute_series) and the cell's, from the ground truth of the steps
    the cycles' states were of (arm a's), on the controller's clock."""
    n = rec["cycles"]
    s = steps[:, 0]
    t = np.arange(n) * dt
    R = truth["box_R"][s]
    fi = M.internal_part(truth["wrench"][s], R, np.asarray(rec["grasp_p"], float))
    ser = {"t": t, "f": truth["f_contact"][s], "f_d": rec["f_contact_d"], "p": truth["box_p"][s],
           "p_d": rec["box_p_d"], "f_int": fi, "f_int_d": rec["f_int_d"], "tau": rec["tau"],
           "status": rec["status"], "cycle_ns": rec["cycle_ns"], "violation": truth["weld_err"][s]}
    out = M.compute_series(ser, dt, force_rows=3, normal_axis=2)
    lo, hi = truth["q_min"], truth["q_max"]
    q = truth["q"][s]
    out["max_joint_limit_fraction"] = float((np.abs(q - 0.5 * (lo + hi)) / (0.5 * (hi - lo))).max()) if n else None
    mi = M._mask(t, *M.INTERNAL)
    ei = np.abs(fi - rec["f_int_d"])[:, :, :3].max(axis=(1, 2))
    out["internal_force_rms_error_N"] = (float(np.sqrt(np.mean((fi - rec["f_int_d"])[mi][:, :, :3] ** 2)))
                                         if mi.any() else None)
    # when the largest error after the first second is, and what (81) alone does at its edges (the cell's
    # passive jump: the weld wrenches at the edge's step less those with (81) as before it, same state and
    # torques), its internal part by the same grasp matrix
    out["internal_force_max_error_t_s"] = float(t[mi][np.argmax(ei[mi])]) if mi.any() else None
    jw = np.asarray(truth["jump"], float) if "jump" in truth else np.zeros((0, 2, 6))
    if len(jw):
        ji = M.internal_part(jw, np.asarray(truth["jump_R"], float), np.asarray(rec["grasp_p"], float))
        out["internal_force_passive_jump_N"] = float(np.abs(ji[:, :, :3]).max())
        out["internal_force_passive_jump_t_s"] = [float(v) for v in truth["jump_t"]]
    else:
        out["internal_force_passive_jump_N"] = None
    out["cycles"] = int(n)
    bad = np.nonzero(rec["status"])[0]
    out["first_fault"] = ({"cycle": int(bad[0]), "t": float(t[bad[0]]), "status": int(rec["status"][bad[0]]),
                           "flags": int(rec["flags"][bad[0]])} if bad.size else None)
    out["flags_seen"] = int(np.bitwise_or.reduce(rec["flags"])) if n else 0
    out["grasp_error_max_m"] = float(truth["weld_err"][s].max()) if n else None
    out["box_drop_max_mm"] = float(1e3 * max(0.0, (rec["box_p_d"][:, 2] - truth["box_p"][s][:, 2]).max())) if n else None
    return out


AFTER_FAULT_S = 3.0     # [s] of the cell's own time after a controller's fault, before it is stopped


def parse_fault(text: str | None):
    """--controller-fault: "kill@S" (SIGKILL S seconds into the control) or "stop@S:D" (SIGSTOP, then
    SIGCONT D seconds later)."""
    if not text:
        return None
    kind, _, when = text.partition("@")
    if kind == "kill":
        return {"kind": "kill", "at_s": float(when)}
    if kind == "stop":
        at, _, dur = when.partition(":")
        return {"kind": "stop", "at_s": float(at), "for_s": float(dur)}
    raise SystemExit(f"--controller-fault: kill@S or stop@S:D, not {text!r}")


def run_link(sc_path, sets, alg: int, n: int, hosts, table: str, out: pathlib.Path, fault=None, ft_hosts=None):
    """The controller process (franka/link.py) for one run; with `fault`, the real signal to it. Returns
    (its records or None if it left none, the CLOCK_MONOTONIC time of the fault or None)."""
    args = [sys.executable, "-m", "dualarm_vdc.franka.link", "--scenario", str(sc_path), "--algorithm", str(alg),
            "--cycles", str(n), "--hosts", *hosts, "--table-host", table, "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    if ft_hosts:
        args += ["--ft-hosts", *ft_hosts]
    out.unlink(missing_ok=True)
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
    t_fault = None
    line = proc.stdout.readline()
    if line.strip() == "control" and fault is not None:
        time.sleep(fault["at_s"])
        t_fault = time.monotonic()
        if fault["kind"] == "kill":
            proc.kill()
        else:
            proc.send_signal(signal.SIGSTOP)
            time.sleep(fault["for_s"])
            proc.send_signal(signal.SIGCONT)
    proc.communicate(timeout=3600)
    if t_fault is not None:
        time.sleep(AFTER_FAULT_S)        # the cell goes on without the controller: what it does to the box
    return (L.load(out) if out.exists() else None), t_fault


def after_fault(truth, t_fault: float, fault: dict, cell: dict, sc: dict, window_s: float = AFTER_FAULT_S) -> dict:
    """What the cell did to the box after the controller's fault, from the ground truth of the steps from
    the fault on (window_s of physics): the box's largest displacement from where it was, the internal
    force's and the contact force's largest values, the grasp's largest error, and the robots' reflexes."""
    i0 = int(np.searchsorted(truth["wall"], t_fault))
    i1 = min(len(truth["t"]), i0 + int(round(window_s / sc["run"]["dt"])))
    sl = slice(i0, i1)
    p0 = truth["box_p"][i0] if i0 < len(truth["t"]) else truth["box_p"][-1]
    half = float(sc["object"]["size"][0]) / 2              # the TCPs on the box's faces (franka/scene.py)
    gp = np.array([[-half, 0.0, 0.0], [half, 0.0, 0.0]])
    fi = M.internal_part(truth["wrench"][sl], truth["box_R"][sl], gp) if i1 > i0 else np.zeros((0, 2, 6))
    return {"kind": fault["kind"], "at_s": fault["at_s"], "for_s": fault.get("for_s"), "step": i0,
            "physics_s_after": round((i1 - i0) * sc["run"]["dt"], 3),
            "box_displacement_max_mm": float(1e3 * np.linalg.norm(truth["box_p"][sl] - p0, axis=1).max()) if i1 > i0 else None,
            "internal_force_max_N": float(np.abs(fi[:, 0, 0]).max()) if len(fi) else None,
            "contact_force_max_N": float(truth["f_contact"][sl].max()) if i1 > i0 else None,
            "grasp_error_max_m": float(truth["weld_err"][sl].max()) if i1 > i0 else None,
            "reflexes": cell.get("reflexes", [])}


def parts_doc(recs: dict) -> dict:
    """The bridge latency's parts (p50, p99 [us]): the measurements (Net F/T records, wrenches), the law
    and the command, the two writeOnce."""
    ph = [r["phase_ns"][:-1] for r in recs.values() if "phase_ns" in r and len(r["phase_ns"]) > 1]
    if not ph:
        return {}
    x = np.concatenate(ph) / 1e3
    return {name: {"p50": float(np.percentile(x[:, i], 50)), "p99": float(np.percentile(x[:, i], 99))}
            for i, name in enumerate(("measurements", "law_and_command", "writes"))}


def link_doc(recs: dict, cells: dict, dt: float) -> dict:
    # the last cycle's writeOnce ends the motion and waits for the robot: not a cycle's latency
    lat = np.concatenate([r["latency_ns"][:-1] for r in recs.values()] + [np.zeros(0)]) / 1e3
    pct = (lambda v: float(np.percentile(lat, v))) if lat.size else (lambda v: None)
    rtf = [c["realtime_factor_control"] for c in cells.values() if c.get("realtime_factor_control")]
    return {"realtime_factor": float(min(rtf)) if rtf else None,
            "realtime_factor_per_algorithm": {a: c.get("realtime_factor_control") for a, c in cells.items()},
            "bridge_latency_us": {"p50": pct(50), "p99": pct(99), "p999": pct(99.9),
                                  "max": float(lat.max()) if lat.size else None, "samples": int(lat.size)},
            "bridge_latency_parts_us": parts_doc(recs),
            "pairing_skew_cycles_max": max((L.skew_cycles(r) for r in recs.values()), default=0),
            "ft_skew_cycles_max": max((L.skew_cycles(r, ft=True) for r in recs.values()), default=0),
            "libfranka_errors": {a: r["libfranka_errors"] for a, r in recs.items()},
            "cycles": {a: r["cycles"] for a, r in recs.items()},
            "ft_records": {a: r["ft_records"] for a, r in recs.items()},
            "ft_stale_cycles": {a: int(np.count_nonzero(r["ft_stale"])) for a, r in recs.items()},
            "cell": cells}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(C.DUAL_FR3), help="the scenario (default host/scenarios/dual_fr3.toml)")
    scenario.add_set_option(ap)
    ap.add_argument("--algorithms", default=None, help="comma-separated (default the scenario's run.algorithms)")
    ap.add_argument("--seconds", type=float, default=None, help="the run's length [s] (default the scenario's)")
    ap.add_argument("--out", default=None, help="the output directory (default runs/dual_fr3)")
    ap.add_argument("--no-figures", action="store_true", help="no figures")
    ap.add_argument("--hosts", nargs=2, default=None, metavar=("ARM_A", "ARM_B"),
                    help="drive the robots at these addresses; no cell is started")
    ap.add_argument("--table-host", default=L.DEFAULT_TABLE, help="the table's Net F/T (with --hosts)")
    ap.add_argument("--ft-hosts", nargs=2, default=None, metavar=("FT_A", "FT_B"),
                    help="the wrists' Net F/T addresses (with --hosts; default the robots')")
    ap.add_argument("--ft-stall", default=None, metavar="K@T:D",
                    help="the cell's Net F/T K (0, 1: the wrists, 2: the table) sends nothing from T s of control on, "
                         "for D s")
    ap.add_argument("--controller-fault", default=None, metavar="kill@S|stop@S:D",
                    help="a real fault of the controller process: SIGKILL S seconds into the control, or SIGSTOP "
                         "then SIGCONT D seconds later; what the cell then does to the box is in metrics.json")
    a = ap.parse_args(argv)
    sc = spatial_run.load(a.scenario, a.sets)
    dt = sc["run"]["dt"]
    algs = [int(v) for v in a.algorithms.split(",")] if a.algorithms else list(sc["run"]["algorithms"])
    n = int(round((a.seconds if a.seconds is not None else sc["run"]["duration"]) / dt))
    out = pathlib.Path(a.out) if a.out else paths.RUNS / "dual_fr3"
    out.mkdir(parents=True, exist_ok=True)
    recs, cells, mets, figrecs = {}, {}, {}, {}
    fault = parse_fault(a.controller_fault)
    for alg in algs:
        tag = f"algorithm_{alg}"
        if a.hosts:
            rec, _ = run_link(a.scenario, a.sets, alg, n, tuple(a.hosts), a.table_host, out / f"link_{tag}.npz",
                              ft_hosts=a.ft_hosts)
            recs[tag] = rec
            mets[tag] = {"cycles": rec["cycles"], "status_nonzero_cycles": int(np.count_nonzero(rec["status"]))}
            continue
        proc, hosts, table = start_cell(a.scenario, a.sets, out, tag, ft_stall=a.ft_stall)
        try:
            rec, t_fault = run_link(a.scenario, a.sets, alg, n, hosts, table, out / f"link_{tag}.npz", fault)
        finally:
            stop_process(proc)
        cell = json.loads((out / f"cell_{tag}.json").read_text())
        truth, trace = np.load(out / f"truth_{tag}.npz"), np.load(out / f"trace_{tag}.npz")
        mets[tag] = {}
        if rec is not None:
            recs[tag] = rec
            wall = rec["wall_s"]
            cell["realtime_factor_control"] = round(rec["cycles"] * dt / wall, 3) if wall > 0 else None
            st = steps_of(rec, trace)
            mets[tag] = metrics(rec, truth, st, dt) if rec["cycles"] else {"cycles": 0}
            mets[tag]["paired_same_step_cycles"] = int(np.count_nonzero(st[:, 0] == st[:, 1]))
            if rec["cycles"]:
                figrecs[alg] = figure_record(rec, truth, st, dt)
        if t_fault is not None:
            mets[tag]["after_controller_fault"] = after_fault(truth, t_fault, fault, cell, sc)
        cells[tag] = cell
        print(f"{tag}: {rec['cycles'] if rec else 0} cycles, " + ", ".join(
            f"{k} {mets[tag].get(k)}" for k in ("object_position_rmse_m_free", "contact_force_steady_error_N",
                                                "internal_force_max_error_N", "max_joint_limit_fraction",
                                                "after_controller_fault") if k in mets[tag]), flush=True)
    (out / "metrics.json").write_text(json.dumps(version.stamp(mets), indent=1, default=float) + "\n")
    (out / "link.json").write_text(json.dumps(version.stamp({"scenario": {"path": paths.relative(a.scenario), "sets": list(a.sets)}, **link_doc(recs, cells, dt)}), indent=1, default=float) + "\n")
    files = []
    if figrecs and not a.no_figures:
        from ..jobs import figures
        grasp = {alg: np.asarray(recs[f"algorithm_{alg}"]["grasp_p"], float) for alg in figrecs}
        files = figures.spatial_figures(
            out, figrecs, {k: M.internal_part(r["wrench"], r["box_R"], grasp[k]) for k, r in figrecs.items()},
            {k: spatial_run.orientation_error_deg(r) for k, r in figrecs.items()}, name="dual FR3 (the cell)",
            prefix="fig_fr3")
    print(f"wrote {out}/metrics.json, link.json" + (f", {len(files)} figures" if files else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
