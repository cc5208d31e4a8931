"""The safety cases for `make robustness` (runs/robustness/report.json,
`safety_cases` and `stall_cases`): a host-in-the-loop run per case on the C++
plant host, judged from the ground truth of every cycle (truth.py) and the
commands the controller sent. Each case reports name, pass, detected,
detection_cycles, stop (controlled, ramp, zero, none) and object_held.

    dualarm-vdc safety [--only bias,freeze] [--stall] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from ..core import logs
from ..verify import truth
from ..jobs.hil_setup import APP_ERR_TIMEOUT
from ..core.lib import load
from ..core.paths import ROOT

OUT = ROOT / "runs" / "robustness"
CONTACT_TOL_N = 1.0          # degraded mode keeps the contact force within 1 N of the schedule
SPIKE_ERROR_N = 1.0          # [N] a gated spike: the true internal-force error (20 ms average) after it stays under this
STALL_RECOVERY_N = 1.0       # [N] the 20 ms average internal-force error back under this ... (truth.py: a fault-free run peaks at 0.72 N)
STALL_RECOVERY_S = 0.5       # ... within this time after the gap
STALL_SETTLED_CYCLES = 100   # ... and stays there this long (settled)

_V = None


def lib():
    global _V
    if _V is None:
        _V = load("f").lib
    return _V


def cases() -> dict:
    """name -> (fault or None, cycles, scenario overrides, expectation). Limits run with
    recover_cycles = 0, so the stop holds to the end and the hold itself is judged."""
    v = lib()
    hold = ["safety.recover_cycles=0"]
    return {
        "bias": ("bias@3000:30", 8000, [], dict(flag=truth.FLAG_DEGRADED, within=50, stop="none", contact=True)),
        "drift": ("drift@3000:10", 8000, [], dict(flag=truth.FLAG_DEGRADED, stop="none", contact=True)),
        "freeze": ("freeze@2500:200", 5000, [], dict(statuses=[v.VDC_ERR_SENSOR_STUCK, v.VDC_ERR_SENSOR_ENCODER],
                                                     within=20, stop="controlled")),
        "spike": ("spike@1500:400", 3000, ["controller.kf_gate=100.0"],
                  dict(flag=truth.FLAG_GATED, within=0, stop="none", internal_error_max=SPIKE_ERROR_N)),
        "limit_q": (None, 6000, hold + ["safety.q_limit=2.55"], dict(statuses=[v.VDC_ERR_SAFETY_Q], stop="controlled")),
        "limit_qd": (None, 6000, hold + ["safety.qd_limit=0.4"], dict(statuses=[v.VDC_ERR_SAFETY_QD], stop="controlled")),
        "limit_f_int": (None, 6000, hold + ["safety.f_int_max=26.0"],
                        dict(statuses=[v.VDC_ERR_SAFETY_F_INT], stop="controlled")),
        "limit_f_contact": (None, 6000, hold + ["safety.f_contact_limit=12.0"],
                            dict(statuses=[v.VDC_ERR_SAFETY_F_CONTACT], stop="controlled")),
    }


def hil(out: pathlib.Path, cycles: int, faults, sets, extra=(), transport="lcm"):
    from ..jobs.hil_setup import hil_process as run
    args = ["--quiet", "--no-metrics", *extra, *sum((["--set", s] for s in sets), [])]
    return run(transport, out, cycles, list(faults), extra=args)


def contact_tracking(s: dict, after_t: float) -> dict:
    """Mean |F - F_d| of the true contact force over the last 0.5 s of each plateau of the schedule
    that starts 0.3 s after `after_t` or later."""
    from ..core.metrics import plateaus
    res = []
    for a, b, fd in plateaus(s["t"], s["f_contact_d"]):
        lo = max(a, b - 0.5)
        if lo < after_t + 0.3:
            continue
        m = (s["t"] >= lo) & (s["t"] <= b)
        res.append({"t": [round(lo, 3), round(b, 3)], "f_d": fd,
                    "mean_abs_error_N": float(np.mean(np.abs(s["f_contact"][m] - fd)))})
    return {"plateaus": res, "max_mean_abs_error_N": max((p["mean_abs_error_N"] for p in res), default=None)}


def judge(name: str, s: dict, k_fault: int, exp: dict) -> dict:
    statuses, flag = exp.get("statuses", []), exp.get("flag", 0)
    det_cycle, det = truth.detection(s, k_fault, statuses, flag) if (statuses or flag) else (None, None)
    stop = truth.stop_taken(s, k_fault)
    h = truth.held(s, float(s["t"][np.searchsorted(s["cycle"], k_fault)]))
    r = {"name": name, "detected": det is not None, "detection_cycles": det, "stop": stop,
         "object_held": h["object_held"], "held": h}
    ok = h["object_held"] and stop == exp["stop"]
    if statuses or flag:
        ok &= det is not None and (("within" not in exp) or det <= exp["within"])
    if exp.get("contact") and det is not None:
        ct = contact_tracking(s, float(s["t"][np.searchsorted(s["cycle"], det_cycle)]))
        r["contact_tracking"] = ct
        ok &= ct["max_mean_abs_error_N"] is not None and ct["max_mean_abs_error_N"] <= CONTACT_TOL_N
    if "internal_error_max" in exp:
        e = truth.internal_error(s)[s["cycle"] >= k_fault]
        r["internal_force_error_peak_N"] = float(e.max())
        ok &= r["internal_force_error_peak_N"] <= exp["internal_error_max"]
    r["pass"] = bool(ok)
    return r


def timeline(name: str, s: dict, k_event: int, r: dict, fault: str | None, path: pathlib.Path) -> dict:
    """A case's timeline from its per-cycle truth (truth.series) and verdict: the true internal force (arm a,
    along the grasp axis) with its setpoint, the box's position towards the surface (y), the contact force,
    and the command's status, with the fault's window (or the limit's trip), the detection and the onset of
    the stop marked. Returns the marked times [s] (None: not in the run)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, cyc = s["t"], s["cycle"]

    def t_of(c):
        return None if c is None else float(t[min(np.searchsorted(cyc, c), len(t) - 1)])
    n = int(fault.split("@")[1].split(":")[1]) if fault and ":" in fault.split("@")[1] else 0
    det = None if r.get("detection_cycles") is None else k_event + int(r["detection_cycles"])
    stopping = (cyc >= k_event) & (s["status"] != 0) & ((s["flags"] & (truth.FLAG_CONTROLLED_STOP | truth.FLAG_SAFE_STATE)) != 0)
    marks = {"event_s": t_of(k_event), "event_end_s": t_of(k_event + n) if n else None, "detected_s": t_of(det),
             "stop_s": t_of(truth.first(stopping, cyc))}
    fig, ax = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(t, s["f_int"][:, 0, 0], lw=0.8, label="true internal force, arm a, x")
    ax[0].plot(t, s["f_int_d"][:, 0, 0], lw=0.8, ls="--", label="setpoint")
    ax[0].set_ylabel("[N]")
    ax[1].plot(t, 1e3 * s["obj_p"][:, 1], lw=0.8, color="C2", label="box y (towards the surface)")
    ax[1].set_ylabel("[mm]")
    ax[2].plot(t, s["f_contact"], lw=0.8, color="C3", label="true contact force")
    ax[2].plot(t, s["f_contact_d"], lw=0.8, ls="--", color="C7", label="desired")
    ax[2].set_ylabel("[N]")
    ax[3].step(t, s["status"], where="post", lw=0.8, color="k", label="command status")
    ax[3].set_ylabel("status")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        if marks["event_s"] is not None:
            a.axvspan(marks["event_s"], marks["event_end_s"] or marks["event_s"], color="C1", alpha=0.25,
                      label="fault" if fault else "limit tripped")
            a.axvline(marks["event_s"], color="C1", lw=1.0)
        if marks["detected_s"] is not None:
            a.axvline(marks["detected_s"], color="C4", lw=1.0, ls=":", label="detected")
        if marks["stop_s"] is not None:
            a.axvline(marks["stop_s"], color="C5", lw=1.0, ls="-.", label="stop")
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{name}: {fault or 'a limit'}; {'pass' if r.get('pass') else 'FAIL'}, stop {r.get('stop')}, "
                 f"object held {r.get('object_held')}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return marks


def run_case(name: str, out_root: pathlib.Path = OUT, transport: str = "lcm", realtime: bool = False) -> dict:
    fault, cycles, sets, exp = cases()[name]
    out = out_root / f"safety-{name}{cell_suffix(transport, realtime)}"
    rc, _, err = hil(out, cycles, [fault] if fault else [], sets, extra=["--realtime"] if realtime else [],
                     transport=transport)
    if rc != 0:
        return {"name": name, "pass": False, "detected": False, "detection_cycles": None, "stop": "none",
                "object_held": False, "reported": err[-500:]}
    L = logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "COMMAND"])
    s = truth.series(L)
    if not np.array_equal(s["cycle"], np.arange(cycles)):
        return {"name": name, "pass": False, "reported": "ground truth not contiguous"}
    if fault:
        k = int(fault.split("@")[1].split(":")[0])
    else:           # a limit: the event is the trip
        k = truth.detection(s, 0, exp["statuses"])[0]
        if k is None:
            return {"name": name, "pass": False, "detected": False, "detection_cycles": None, "stop": "none",
                    "object_held": None, "reported": "the limit never tripped", "sets": sets}
    r = judge(name, s, k, exp)
    r["fault"] = fault
    r["sets"] = sets
    if not fault:
        r["tripped_at_cycle"] = k
        r["detection_cycles"] = 0   # a limit is its own detection: the cycle it is crossed
    r["timeline"] = timeline(name, s, k, r, fault, out / "timeline.png")
    return r


PIL_SAFETY_TARGETS = ("cortex-m4", "stm32f405")


def run_case_pil(name: str, target: str, out_root: pathlib.Path = OUT) -> dict:
    """A safety case on the PIL image (QEMU, lockstep over the slcan UARTs): the same fault, scenario and
    judge as run_case, the controller being the image."""
    from ..target import pil
    fault, cycles, sets, exp = cases()[name]
    out = out_root / f"pil-safety-{name}-{target}"
    try:
        r0 = pil.closed_loop(target, cycles, out, sets=sets, faults=[fault] if fault else [])
    except pil.PilError as e:
        return {"name": name, "target": target, "pass": False, "reported": str(e)[-500:]}
    L = logs.read(r0["log"], channels=["TRUTH", "SETPOINT", "COMMAND"])
    s = truth.series(L)
    if not np.array_equal(s["cycle"], np.arange(cycles)):
        return {"name": name, "target": target, "pass": False, "reported": "ground truth not contiguous"}
    if fault:
        k = int(fault.split("@")[1].split(":")[0])
    else:
        k = truth.detection(s, 0, exp["statuses"])[0]
        if k is None:
            return {"name": name, "target": target, "pass": False, "reported": "the limit never tripped"}
    r = judge(name, s, k, exp)
    r.update({"target": target, "fault": fault, "sets": sets})
    if not fault:
        r["tripped_at_cycle"] = k
        r["detection_cycles"] = 0
    return r


def pil_safety_cases(out_root: pathlib.Path = OUT, targets=PIL_SAFETY_TARGETS, names=None) -> dict:
    return {f"{n}@{t}": run_case_pil(n, t, out_root) for t in targets for n in (names or cases())}


def settling(cycles: np.ndarray, e: np.ndarray, k0: int, hold: int = STALL_SETTLED_CYCLES):
    """Seconds from cycle k0 until the error is under STALL_RECOVERY_N for `hold` cycles in a row
    (None if it never is): a settling time, which later real-time misses of the run do not move."""
    i0 = int(np.searchsorted(cycles, k0))
    under = e[i0:] <= STALL_RECOVERY_N
    run = 0
    for j, u in enumerate(under):
        run = run + 1 if u else 0
        if run >= hold:
            return (j - hold + 1) * 1e-3
    return None


def cell_suffix(transport: str, realtime: bool) -> str:
    """The run directory's suffix of a cell of the matrix ("" for LCM in lockstep, the first column)."""
    return "" if (transport, realtime) == ("lcm", False) else f"-{transport}-{'rt' if realtime else 'lockstep'}"


def restart_persisted(out_root: pathlib.Path = OUT, k: int = 5500, cycles: int = 6500, transport: str = "lcm",
                      realtime: bool = False) -> dict:
    """The controller is killed at cycle k and started again after 300 ms, once with its A/B store
    (--ctrl-persist) and once cold. Pass: the restarted process restored the newest slot, and its first 100
    cycles have a smaller true internal-force error (20 ms average, mean) than the cold start's;
    the object held in both. The store is offered the state once per second (cycles 999, 1999, ...), so the
    kill comes 500 cycles after an offer: a kill at 5000 raced the writer, and on a loaded machine the
    restart restored the state of a second earlier, worse than a cold start (a CI run: 0.692 against 0.503
    N, as test_persist.py once saw). In real time the plant runs on while the controller restarts, both
    restarts return through the gap's controlled stop, and the verdict is the real stalls': the newest slot
    restored, the object held, the true internal-force error within REAL_STALL_ERROR_N once it is back (the
    comparison with the cold start is reported, persisted_better_than_cold)."""
    res = {"name": "restart_persisted", "stop": "none"}
    errs = {}
    for mode in ("persisted", "cold"):
        sfx = cell_suffix(transport, realtime)
        out = out_root / f"safety-restart-{mode}{sfx}"
        store = out_root / f"safety-restart-state{sfx}.bin"
        if mode == "persisted" and store.exists():
            store.unlink()
        extra = (["--ctrl-persist", str(store)] if mode == "persisted" else []) + (["--realtime"] if realtime else [])
        rc, _, err = hil(out, cycles, [f"restart@{k}:300"], [], extra=extra, transport=transport)
        if rc != 0:
            return {**res, "pass": False, "detected": False, "detection_cycles": None, "object_held": False,
                    "reported": err[-500:]}
        L = logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "COMMAND"])
        s = truth.series(L)
        # the restarted controller's first 100 cycles: from its first answer after the kill (in lockstep the
        # plant waits for it, so that is cycle k; in real time the plant ran on without it meanwhile)
        cc, cs = np.asarray(L["COMMAND"]["cycle"]), np.asarray(L["COMMAND"]["status"])
        back = cc[(cc >= k) & (cs != APP_ERR_TIMEOUT)]
        k1 = int(back.min()) if back.size else k
        m = (s["cycle"] >= k1) & (s["cycle"] < k1 + 100)
        e = truth.internal_error(s)
        fc = np.abs(s["f_contact"] - s["f_contact_d"])
        h = truth.held(s, k * 1e-3)
        errs[mode] = {"first_answer_cycle": k1,
                      "internal_force_error_max_N_after_return": float(e[s["cycle"] >= k1 + truth.WINDOW].max()),
                      "internal_force_error_mean_N_first_100": float(e[m].mean()),
                      "internal_force_error_max_N_first_100": float(e[m].max()),
                      "contact_force_error_mean_N_first_100": float(fc[m].mean()), "object_held": h["object_held"]}
        if mode == "persisted":
            log = (out / "controller.log").read_text()
            res["restored"] = "restored slot" in log
            res["restored_newest"] = f"stored at t = {(k // 1000):d}.000 s" in log  # the last offer before the kill
            res["controller_said"] = [ln for ln in log.splitlines() if "state" in ln and "persist" not in ln
                                      and ("restored" in ln or "cold start" in ln)][-2:]
    res.update(errs)
    res["detected"] = bool(res.get("restored") and res.get("restored_newest"))  # the newest stored state restored
    res["detection_cycles"] = 0 if res["detected"] else None
    res["object_held"] = errs["persisted"]["object_held"] and errs["cold"]["object_held"]
    better = errs["persisted"]["internal_force_error_mean_N_first_100"] < errs["cold"]["internal_force_error_mean_N_first_100"]
    res["persisted_better_than_cold"] = bool(better)
    if realtime:
        # the plant ran on without a controller while it restarted, and both restarts come back through the gap's
        # controlled stop: the first 100 cycles measure that stop more than the estimates, so the comparison is
        # reported, and the verdict is the real stalls' (the error over 20 ms windows wholly after the return)
        res["pass"] = bool(res["detected"] and res["object_held"] and max(
            errs[m]["internal_force_error_max_N_after_return"] for m in errs) <= REAL_STALL_ERROR_N)
    else:
        res["pass"] = bool(res["detected"] and res["object_held"] and better)
    return res


def stall_case(n: int, realtime: bool, transport: str, out_root: pathlib.Path = OUT, k: int = 3000) -> dict:
    """stall@k:n: the goals: n <= 50 no safety trip, joints under their limit, the 20 ms average
    internal-force error back under STALL_RECOVERY_N within STALL_RECOVERY_S; n = 200: a controlled stop,
    object held."""
    from ..model import scenario as S
    name = f"stall{n}-{'rt' if realtime else 'lockstep'}-{transport}"
    out = out_root / f"stall-{name}"
    cycles = k + n + 1500
    extra = ["--realtime"] if realtime else []
    rc, _, err = hil(out, cycles, [f"stall@{k}:{n}"], [], extra=extra, transport=transport)
    if rc != 0:
        return {"name": name, "pass": False, "reported": err[-500:]}
    L = logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "COMMAND"])
    s = truth.series(L)
    sc = S.load()
    qd_lim = float(sc["safety"]["qd_limit"])
    e = truth.internal_error(s)
    m_after = s["cycle"] >= k + n
    trips = int(np.count_nonzero((s["status"] != 0) & (s["cycle"] >= k)))
    recovery_s = settling(s["cycle"], e, k + n)
    stop = truth.stop_taken(s, k)
    h = truth.held(s, k * 1e-3)
    r = {"name": name, "stall_cycles": n, "realtime": realtime, "transport": transport,
         "safety_trip_cycles": trips, "detected": trips > 0,
         "detection_cycles": truth.detection(s, k, [lib().VDC_ERR_SAFETY_GAP])[1], "stop": stop,
         "qd_max_rad_s": float(s["qd_max"][s["cycle"] >= k].max()), "qd_limit_rad_s": qd_lim,
         "internal_force_error_peak_N": float(e[m_after].max()),
         "internal_force_error_peak_instantaneous_N": float(truth.internal_error(s, 1)[m_after].max()),
         "recovery_s": recovery_s, "object_held": h["object_held"], "held": h}
    if n <= 50:
        ok = trips == 0 and r["qd_max_rad_s"] < qd_lim and recovery_s is not None and recovery_s <= STALL_RECOVERY_S
    else:
        ok = stop == "controlled" and h["object_held"]
    r["pass"] = bool(ok and h["object_held"])
    return r


def stall_cases(out_root: pathlib.Path = OUT, ns=(5, 10, 20, 50, 200)) -> dict:
    res = {}
    for tr in ("lcm", "can"):
        for rt in (False, True):
            for n in ns:
                r = stall_case(n, rt, tr, out_root)
                res[r["name"]] = r
    return res


MATRIX_CELLS = (("lcm", False), ("lcm", True), ("can", False), ("can", True))


def parse_cells(spec: str):
    """"lcm-lockstep,can-rt" -> the matrix's cells; empty: all of them."""
    names = {f"{tr}-{'rt' if rt else 'lockstep'}": (tr, rt) for tr, rt in MATRIX_CELLS}
    out = [names[c] for c in filter(None, spec.split(","))] if spec else list(MATRIX_CELLS)
    if ("lcm", False) not in out:
        raise ValueError("the matrix always has its first column, lcm-lockstep")
    return tuple(out)


def safety_matrix(out_root: pathlib.Path = OUT, cells=MATRIX_CELLS) -> dict:
    """Every safety case over LCM and CAN, in lockstep and in real time: {case: {cell: result}}, the cells
    named lcm-lockstep, lcm-rt, can-lockstep, can-rt; with the cells counted that pass, keep the box and
    detect the fault (a limit detects itself)."""
    res = {}
    for name in [*cases(), "restart_persisted"]:
        row = {}
        for tr, rt in cells:
            r = restart_persisted(out_root, transport=tr, realtime=rt) if name == "restart_persisted" else \
                run_case(name, out_root, transport=tr, realtime=rt)
            row[f"{tr}-{'rt' if rt else 'lockstep'}"] = r
        res[name] = row
    cells = [r for row in res.values() for r in row.values()]
    res["summary"] = {"cells": len(cells), "passed": sum(bool(r.get("pass")) for r in cells),
                      "object_held": sum(bool(r.get("object_held")) for r in cells),
                      "detected": sum(r.get("detection_cycles") is not None for r in cells)}
    return res


REAL_STALL_MS = (5, 20, 50, 100, 200, 500)
REAL_STALL_ERROR_N = 5.0     # [N] the true internal-force error (20 ms average) once the controller is back
REAL_STALL_CYCLE = 3000      # the same cycle as the injected stall cases, so that the two compare


def real_stall_case(ms: int, transport: str, out_root: pathlib.Path = OUT, k: int = REAL_STALL_CYCLE) -> dict:
    """The controller process itself stopped with SIGSTOP for `ms` ms of wall time at cycle k of a real-time
    run (dp_hil's sigstop fault: the host sends SIGSTOP, and SIGCONT once the time is up, while the plant
    runs on the held command), over LCM or CAN. Judged from the ground truth of every cycle:
      - no replay: the law answered no state that queued while it was stopped (cycles between k and the
        SIGCONT), the first law answer after it is for a state sent after the SIGCONT;
      - the true internal-force error (20 ms average, every window wholly after the SIGCONT) within
        REAL_STALL_ERROR_N to the end; the object held from k to the end (truth.held);
      - ms >= 100 (more lost periods than safety.gap_stop_cycles): a controlled stop; shorter: no stop, no trip.
    While the process is stopped no controller acts at all; the error the plant's open-loop hold builds up
    meanwhile is reported (open_loop_error_peak_N), it is the drive's, not the law's."""
    from ..model import scenario as S
    name = f"sigstop{ms}ms-{transport}"
    out = out_root / f"real-stall-{name}"
    cycles = k + ms + 1500
    rc, _, err = hil(out, cycles, [f"sigstop@{k}:{ms}"], [], extra=["--realtime"], transport=transport)
    if rc != 0:
        return {"name": name, "pass": False, "reported": err[-500:]}
    L = logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "COMMAND", "HIL"])
    s = truth.series(L)
    if not np.array_equal(s["cycle"], np.arange(cycles)):
        return {"name": name, "pass": False, "reported": "ground truth not contiguous"}
    ev = L["HIL"]
    back = [int(c) for c, kd in zip(ev["cycle"], ev["kind"]) if kd == 6]
    if not back:
        return {"name": name, "pass": False, "reported": "the host never continued the controller"}
    k_back = back[0]
    stopped_ms = float([v for v, kd in zip(ev["value_ns"], ev["kind"]) if kd == 6][0]) * 1e-6
    cmd_cycle, cmd_status = np.asarray(L["COMMAND"]["cycle"]), np.asarray(L["COMMAND"]["status"])
    law = cmd_status != APP_ERR_TIMEOUT          # the watchdog's safe commands are not the law's answers
    replayed = np.unique(cmd_cycle[law & (cmd_cycle > k) & (cmd_cycle < k_back)])
    after = cmd_cycle[law & (cmd_cycle >= k_back)]
    first_after = int(after.min()) if after.size else None
    e = truth.internal_error(s)
    c = s["cycle"]
    judged = c >= k_back + truth.WINDOW
    during = (c >= k) & (c < k_back)
    qd_lim = float(S.load()["safety"]["qd_limit"])
    stop = truth.stop_taken(s, k)
    h = truth.held(s, k * 1e-3)
    expect_stop = "controlled" if ms >= 100 else "none"
    r = {"name": name, "stopped_ms": ms, "stopped_ms_measured": round(stopped_ms, 2), "transport": transport,
         "realtime": True, "stopped_at_cycle": k, "continued_at_cycle": k_back,
         "first_law_answer_after": first_after, "replayed_states": int(replayed.size),
         "open_loop_error_peak_N": float(e[during].max()) if during.any() else 0.0,
         "internal_force_error_peak_N": float(e[judged].max()),
         "internal_force_error_peak_cycle": int(c[judged][np.argmax(e[judged])]),
         "qd_max_rad_s": float(s["qd_max"][c >= k].max()), "qd_limit_rad_s": qd_lim,
         "stop": stop, "expected_stop": expect_stop,
         "detected": stop != "none", "detection_cycles": truth.detection(s, k, [lib().VDC_ERR_SAFETY_GAP])[1],
         "object_held": h["object_held"], "held": h}
    r["pass"] = bool(replayed.size == 0 and first_after is not None and r["internal_force_error_peak_N"] <= REAL_STALL_ERROR_N
                     and r["qd_max_rad_s"] < qd_lim and stop == expect_stop and h["object_held"])
    return r


PIL_STALL_TARGET = "cortex-m4"


def real_stall_case_pil(ms: int, out_root: pathlib.Path = OUT, k: int = REAL_STALL_CYCLE,
                        target: str = PIL_STALL_TARGET, after: int = 1500) -> dict:
    """The PIL image's process (QEMU) stopped with SIGSTOP for `ms` ms at cycle k (pil.stalled). QEMU's
    pseudo-terminal link does not keep up with 1 kHz here (tens to a few hundred round trips a second), so the
    PIL run is lockstep: the plant holds still and re-sends the state while the image is stopped, and the
    image finds every copy queued when it resumes. Judged from the ground truth of every cycle:
      - the law ran once per cycle (the image's DIAG records, one per law run), none twice: the queued copies
        answered without the law, and every cycle answered;
      - the true internal-force error (20 ms average) within REAL_STALL_ERROR_N from k to the end; the object
        held; no stop and no trip (the plant did not move while it waited, so there is no gap to stop for:
        QEMU's -icount clock stands still while the process is stopped)."""
    from ..target import pil
    name = f"sigstop{ms}ms-pil"
    out = out_root / f"real-stall-{name}"
    cycles = k + after
    try:
        res = pil.stalled(target, cycles, out, k, ms)
    except pil.PilError as e:
        return {"name": name, "pass": False, "reported": str(e)[-500:]}
    L = logs.read(res["log"], channels=["TRUTH", "SETPOINT", "COMMAND", "HIL", "DIAG"])
    s = truth.series(L)
    if not np.array_equal(s["cycle"], np.arange(cycles)):
        return {"name": name, "pass": False, "reported": "ground truth not contiguous"}
    ev = L["HIL"]
    back = [float(v) * 1e-6 for v, kd in zip(ev["value_ns"], ev["kind"]) if kd == 6]
    law_runs = np.bincount(np.asarray(L["DIAG"]["cycle"], dtype=np.int64), minlength=cycles)
    e = truth.internal_error(s)
    c = s["cycle"]
    judged = c >= k
    stop = truth.stop_taken(s, k)
    h = truth.held(s, k * 1e-3)
    answers = np.asarray(res["answers"])
    r = {"name": name, "stopped_ms": ms, "stopped_ms_measured": round(back[0], 2) if back else None,
         "transport": f"pil-{target}", "realtime": False, "stopped_at_cycle": k,
         "law_runs_max_per_cycle": int(law_runs.max()), "cycles_without_law_run": int(np.count_nonzero(law_runs == 0)),
         "answers_to_queued_copies": int(answers.size - np.unique(answers).size),
         "answers_to_queued_copies_at_k": int(np.count_nonzero(answers == k) - 1),
         "copies_sent_at_k": int(np.count_nonzero((np.asarray(ev["kind"]) == 4) & (np.asarray(ev["cycle"]) == k))),
         "internal_force_error_peak_N": float(e[judged].max()),
         "internal_force_error_peak_cycle": int(c[judged][np.argmax(e[judged])]),
         "stop": stop, "expected_stop": "none", "detected": stop != "none", "detection_cycles": None,
         "object_held": h["object_held"], "held": h, "diag_records": res["diag"]}
    r["pass"] = bool(back and r["law_runs_max_per_cycle"] == 1 and r["cycles_without_law_run"] == 0
                     and r["internal_force_error_peak_N"] <= REAL_STALL_ERROR_N and stop == "none" and h["object_held"])
    return r


def real_stall_cases(out_root: pathlib.Path = OUT, ms=REAL_STALL_MS, transports=("lcm", "can", "pil")) -> dict:
    res = {}
    for tr in transports:
        for n in ms:
            r = real_stall_case_pil(n, out_root) if tr == "pil" else real_stall_case(n, tr, out_root)
            res[r["name"]] = r
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--stall", action="store_true", help="also the stall cases")
    ap.add_argument("--real-stall", action="store_true",
                    help="also the real stalls (SIGSTOP of the controller process)")
    ap.add_argument("--matrix", action="store_true", help="also every case over LCM and CAN, lockstep and real time")
    ap.add_argument("--out", default=str(OUT), help="output directory")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n in a.only.split(",") if n] or ([] if (a.real_stall or a.matrix) and not a.stall else [*cases(), "restart_persisted"])
    res = {"safety_cases": {n: (restart_persisted(out) if n == "restart_persisted" else run_case(n, out))
                            for n in names}}
    if a.stall:
        res["stall_cases"] = stall_cases(out)
    if a.real_stall:
        res["real_stall_cases"] = real_stall_cases(out)
    if a.matrix:
        m = safety_matrix(out)
        summary = m.pop("summary")
        res["safety_matrix"] = {f"{n}@{cell}": r for n, row in m.items() for cell, r in row.items()}
        print(f"  safety matrix: {summary}")
    ok = True
    for group in res.values():
        for n, r in group.items():
            ok &= r["pass"]
            print(f"  {n:28s} {'pass' if r['pass'] else 'FAIL'}  detected {r.get('detected')} "
                  f"({r.get('detection_cycles')} cycles), stop {r.get('stop')}, held {r.get('object_held')}")
    print(json.dumps(res, indent=1, default=str)[:0])
    (out / "safety_cases.json").write_text(json.dumps(res, indent=2, default=str) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
