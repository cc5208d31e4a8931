"""The Franka link: the controller library (host build) driving two Franka arms through libfranka
(pylibfranka) in torque control, with a Net F/T at each wrist and one under the table.

    rec = link.run(sc, algorithm, hosts=("127.0.0.1", "127.0.0.2"), table_host="127.0.0.3", cycles=10000)

Before the loop, from the robots themselves:
- each arm's end effector (mass, centre, inertia, flange-to-EE) from its state, the arm model from the
  FR3's URDF with it (fr3.arm), mounted where the scenario says (robot.separation);
- the grasp from the measured joints: the box's centre is the middle of the two TCPs, its axes the
  world's, each grasp the TCP in the box frame;
- collision thresholds from the scenario ([franka]), set with `set_collision_behavior`.
Each cycle k, one thread:
  1. `readOnce` of arm a, then of arm b (libfranka: the next state each arm sent);
  2. the newest record of each Net F/T; a wrist reading (the box's wrench on the hand, TCP axes) becomes
     the hand's wrench on the box in world axes at the TCP (the controller's input), by the state's O_T_EE.
     A sensor that sent no new record leaves its last measurement as it was (not turned by the new pose): a
     stalled stream is a channel stuck at one value, which the controller's stuck-at monitor stops on
     (safety.stuck_cycles, safety.stop_sensor);
  3. `vdc_ctrl_step` on the joints, the robot's joint velocities `dq`, the two wrenches and the table's
     force;
  4. the command without gravity: the controller's torques minus libfranka's `Model::gravity(state)`,
     which the robot adds itself; `writeOnce` to arm a, then to arm b.
The bridge latency is 1-4: from the return of the second `readOnce` to the return of the second
`writeOnce`; the last cycle's is not counted (its `writeOnce` ends the motion and waits for the robot to
confirm it). The pairing skew is how far the two arms' message ids (and each Net F/T's sample counter)
have moved apart from the first cycle's: 0 while every cycle pairs states of one step.
"""
from __future__ import annotations

import time

import numpy as np

from . import fr3, netft
from ..core import lib as vdclib
from ..model import spatial_plant as sp
from ..model import spatial_run

DEFAULT_HOSTS = ("127.0.0.1", "127.0.0.2")
DEFAULT_TABLE = "127.0.0.3"


class FrankaError(RuntimeError):
    """libfranka raised: the reason is the exception's class and message."""


def libfranka_errors() -> tuple:
    """The exceptions pylibfranka raises (in its bindings each derives from RuntimeError, not from
    FrankaException)."""
    import pylibfranka as pf
    return (pf.FrankaException, pf.NetworkException, pf.ControlException, pf.CommandException,
            pf.InvalidOperationException, pf.RealtimeException)


def stop_of(e: Exception) -> str:
    """The stop a libfranka error is, in our categories (docs/safety.md): the robot no longer takes torques
    after any of them, so none is a stop of ours; this says whose it is.
    - "robot": a reflex or an aborted motion (ControlException: a collision, a limit, communication
      constraints, or the motion preempted): the robot stopped and holds (its brakes on a Franka);
    - "link": the connection (NetworkException: a UDP or TCP timeout, the robot gone);
    - "command": a command the robot refused (CommandException, InvalidOperationException);
    - "realtime": the process lacks real-time scheduling (RealtimeException);
    - "other": any other FrankaException."""
    import pylibfranka as pf
    for kind, stop in ((pf.ControlException, "robot"), (pf.NetworkException, "link"),
                       (pf.CommandException, "command"), (pf.InvalidOperationException, "command"),
                       (pf.RealtimeException, "realtime")):
        if isinstance(e, kind):
            return stop
    return "other"


def collision_thresholds(sc: dict):
    """set_collision_behavior's four arguments from the scenario's [franka] section: the same lower and
    upper thresholds in acceleration and nominal phases (joint torques [N m] x 7, Cartesian forces and
    moments [N, N m] x 6)."""
    f = sc.get("franka", {})
    tj = [float(f.get("joint_torque_threshold", 100.0))] * 7
    tc = [float(f.get("cartesian_force_threshold", 100.0))] * 3 + [float(f.get("cartesian_moment_threshold", 100.0))] * 3
    return tj, tj, tc, tc


def grasp_setup(sc: dict, arms, q) -> sp.DualSetup:
    """The controller's view of the grasp from the measured joints q (2, 7)."""
    import pinocchio as pin
    tcp = []
    for arm, qk in zip(arms, q):
        m = arm.pinocchio(sc["plant"]["gravity"])
        d = m.createData()
        pin.framesForwardKinematics(m, d, np.asarray(qk, float))
        tcp.append(d.oMf[m.getFrameId("ee")])
    centre = 0.5 * (tcp[0].translation + tcp[1].translation)
    box_R = np.eye(3)
    size, mass = np.asarray(sc["object"]["size"], float), float(sc["object"]["mass"])
    gp = np.array([box_R.T @ (P.translation - centre) for P in tcp])
    gR = np.array([box_R.T @ P.rotation for P in tcp])
    return sp.DualSetup(arms[0], arms[1], np.asarray(q[0], float), np.asarray(q[1], float), centre, box_R, mass,
                        sp.box_inertia(mass, size), gp, gR, size)


def start_both(robots) -> list:
    """start_torque_control of the two arms at once (a thread each): each start waits for its robot's state
    to show the motion, so one after the other would leave the first arm unanswered meanwhile."""
    import threading
    out, errs = [None, None], []

    def go(i):
        try:
            out[i] = robots[i].start_torque_control()
        except Exception as e:      # re-raised below, in this thread
            errs.append(e)
    ts = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    if errs:
        raise errs[0]
    return out


def run(sc: dict, algorithm: int = 1, hosts=DEFAULT_HOSTS, table_host: str = DEFAULT_TABLE,
        cycles: int | None = None, variant: str | None = None, on_start=None, ft_hosts=None) -> dict:
    """The closed loop through libfranka for `cycles` periods (default the scenario's duration): per-cycle
    records of what the link saw and did, and its counts; libfranka's errors end the run and are recorded.
    ft_hosts: the wrist sensors' addresses (default the robots': the cell's)."""
    import pylibfranka as pf
    variant = variant or ("f" if sc["run"]["controller_scalar"] == "float" else "d")
    vdc = vdclib.load(variant)
    dt = sc["run"]["dt"]
    n = cycles if cycles is not None else int(round(sc["run"]["duration"] / dt))
    sep = float(sc["robot"]["separation"])
    bases = (((-sep / 2, 0.0, 0.0), np.eye(3)), ((sep / 2, 0.0, 0.0), np.diag([-1.0, -1.0, 1.0])))
    fts = [netft.Client(h) for h in (*(ft_hosts or hosts), table_host)]
    for f in fts:
        f.start()
    rec = {"ids": np.zeros((n, 2), np.int64), "ft_seq": np.zeros((n, 3), np.int64), "q": np.zeros((n, 2, 7)),
           "dq": np.zeros((n, 2, 7)), "wrench": np.zeros((n, 2, 6)), "f_contact_meas": np.zeros(n),
           "tau": np.zeros((n, 2, 7)), "tau_cmd": np.zeros((n, 2, 7)), "status": np.zeros(n, np.int32),
           "flags": np.zeros(n, np.uint32), "f_contact_d": np.zeros(n), "box_p_d": np.zeros((n, 3)),
           "f_int_d": np.zeros((n, 2, 6)), "psi": np.zeros(n), "latency_ns": np.zeros(n, np.int64),
           # the latency's parts [ns]: the measurements (Net F/T, wrench), the law and the command, the two writeOnce
           "phase_ns": np.zeros((n, 3), np.int64),
           "cycle_ns": np.zeros(n, np.int64), "ft_stale": np.zeros(n, np.int32)}
    errors, done, s, t0 = [], 0, None, None
    try:
        robots = [pf.Robot(h, pf.RealtimeConfig.kIgnore) for h in hosts]
        for r in robots:
            r.set_collision_behavior(*collision_thresholds(sc))
        models = [r.load_model() for r in robots]
        st0 = [r.read_once() for r in robots]
        ees = [fr3.EndEffector.of_state(s) for s in st0]
        arms = [fr3.arm(ee, base_p=b[0], base_R=b[1]) for ee, b in zip(ees, bases)]
        s = grasp_setup(sc, arms, [np.array(x.q) for x in st0])
        p = spatial_run.ctrl_params(vdc, sc, algorithm, s, robot=fr3.model(ees[0]))
        ctl = spatial_run.Controller(vdc, p)
        out, diag, spt = ctl.out, ctl.diag, vdc.new("vdc_setpoint_t")
        x_d = vdc.arr(diag.x_obj_d)
        R_base = [b[1] for b in bases]
        last = [f.newest() for f in fts]               # the records of the time before the loop
        ctrls = start_both(robots)
        if on_start is not None:
            on_start()
        t0 = time.perf_counter()
        wrench = np.zeros((2, 6))
        for k in range(n):
            sts = [c.readOnce()[0] for c in ctrls]
            t_in = time.perf_counter_ns()
            stale = 0
            for j, f in enumerate(fts):
                got = f.newest()
                if got is None:
                    stale |= 1 << j
                else:
                    last[j] = got
            if any(v is None for v in last):
                raise FrankaError("a Net F/T sent no record")
            q = np.array([x.q for x in sts])
            dq = np.array([x.dq for x in sts])
            for a in range(2):
                if stale & (1 << a) and k > 0:
                    continue              # no new record: the last measurement as it was (the stuck-at monitor's)
                R = R_base[a] @ np.array(sts[a].O_T_EE).reshape(4, 4, order="F")[:3, :3]
                r = last[a][3]
                wrench[a, :3], wrench[a, 3:] = -(R @ r[:3]), -(R @ r[3:])
            fc = float(last[2][3][2])
            t_meas = time.perf_counter_ns()
            st = ctl.step(k, {"q": q, "qd": dq, "wrench": wrench, "f_contact": fc}, dt)
            tau = ctl.tau.astype(float)
            cmd = tau - np.array([models[a].gravity(sts[a]) for a in range(2)])
            last_cycle = k == n - 1
            t_law = time.perf_counter_ns()
            for a, c in enumerate(ctrls):
                t = pf.Torques(cmd[a].tolist())
                t.motion_finished = last_cycle
                c.writeOnce(t)
            t_out = time.perf_counter_ns()
            rec["phase_ns"][k] = (t_meas - t_in, t_law - t_meas, t_out - t_law)
            vdc.lib.vdc_ctrl_internal_setpoint(p, diag.t, spt)
            rec["ids"][k] = [round(x.time.to_sec() * 1000) for x in sts]
            rec["ft_seq"][k] = [v[1] for v in last]
            rec["q"][k], rec["dq"][k], rec["wrench"][k], rec["f_contact_meas"][k] = q, dq, wrench, fc
            rec["tau"][k], rec["tau_cmd"][k] = tau, cmd
            rec["status"][k], rec["flags"][k] = st, out.flags
            rec["f_contact_d"][k], rec["box_p_d"][k] = spt.f_env_d, x_d
            rec["f_int_d"][k] = vdc.arr(spt.f_int_d, (2, vdc.TASK_MAX))[:, :6]
            rec["psi"][k] = diag.psi
            rec["latency_ns"][k], rec["cycle_ns"][k] = t_out - t_in, ctl.step_ns
            rec["ft_stale"][k] = stale
            done = k + 1
    except libfranka_errors() as e:
        errors.append({"cycle": done, "kind": type(e).__name__, "message": str(e), "stop": stop_of(e)})
    finally:
        for f in fts:
            f.close()
    rec = {k: v[:done] for k, v in rec.items()}
    rec["cycles"] = done
    rec["wall_s"] = time.perf_counter() - t0 if t0 is not None else 0.0
    rec["libfranka_errors"] = errors
    rec["ft_records"] = [f.records for f in fts]
    rec["ft_skipped"] = [f.skipped for f in fts]
    rec["box_R_d"] = np.eye(3)
    rec["grasp_p"] = None if s is None else s.grasp_p.tolist()
    return rec


def skew_cycles(rec: dict, ft: bool = False) -> int:
    """The pairing skew [cycles]: how far, at worst, arm b's message id strays from its usual offset to arm
    a's (the most common one over the run): 0 while every cycle pairs the two arms' states of one step.
    ft=True: the same of each Net F/T's sample counter against arm a's message id (the F/T records are the
    newest, the states the next queued: they part while states queued before the control drain)."""
    if rec["cycles"] == 0:
        return 0
    ids = rec["ids"]
    d = (rec["ft_seq"] - ids[:, :1]) if ft else (ids[:, 1:] - ids[:, :1])
    worst = 0
    for col in d.T:
        vals, counts = np.unique(col, return_counts=True)
        worst = max(worst, int(np.abs(col - vals[np.argmax(counts)]).max()))
    return worst


def save(path, rec: dict) -> None:
    """The records (.npz) and, beside them (.json), the counts and libfranka's errors."""
    import json
    import pathlib
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{k: v for k, v in rec.items() if isinstance(v, np.ndarray)})
    meta = {k: v for k, v in rec.items() if not isinstance(v, np.ndarray)}
    path.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=float) + "\n")


def load(path) -> dict:
    import json
    import pathlib
    path = pathlib.Path(path)
    rec = dict(np.load(path))
    rec.update(json.loads(path.with_suffix(".json").read_text()))
    if rec.get("grasp_p") is not None:
        rec["grasp_p"] = np.asarray(rec["grasp_p"], float)
    rec["box_R_d"] = np.asarray(rec.get("box_R_d", np.eye(3)), float)
    return rec


def main(argv=None) -> int:
    """The controller process of `dualarm-vdc franka`: one algorithm's run through libfranka, its records
    written to --out (.npz, and .json beside it)."""
    import argparse
    from ..model import scenario
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", required=True)
    scenario.add_set_option(ap)
    ap.add_argument("--algorithm", type=int, default=1)
    ap.add_argument("--cycles", type=int, default=None)
    ap.add_argument("--hosts", nargs=2, default=list(DEFAULT_HOSTS), metavar=("ARM_A", "ARM_B"))
    ap.add_argument("--table-host", default=DEFAULT_TABLE)
    ap.add_argument("--ft-hosts", nargs=2, default=None, metavar=("FT_A", "FT_B"),
                    help="the wrists' Net F/T addresses (default the robots')")
    ap.add_argument("--out", required=True, help="the records (.npz; the counts in .json beside it)")
    a = ap.parse_args(argv)
    sc = spatial_run.load(a.scenario, a.sets)
    rec = run(sc, a.algorithm, tuple(a.hosts), a.table_host, a.cycles, on_start=lambda: print("control", flush=True),
              ft_hosts=a.ft_hosts)
    save(a.out, rec)
    print(f"{rec['cycles']} cycles, libfranka errors {rec['libfranka_errors']}", flush=True)
    return 0 if not rec["libfranka_errors"] else 3


if __name__ == "__main__":
    import sys
    sys.exit(main())
