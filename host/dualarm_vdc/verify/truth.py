"""Verdicts from the plant's ground truth, cycle by cycle (never from the
controller's own estimates or from the final state).

The true internal force is the force separation (18)-(19) of the plant's true
constraint wrenches (`DUALARM_TRUTH.wrench`, before sensor noise), with the
object Jacobians (7)-(8) built from the true object orientation and the grasp
of the scenario. It is computed here in numpy (`reference.force_separation`),
independently of the firmware's `vdc_fsep_step`. The desired internal force is
the setpoint the plant host logged for the same cycle (`DUALARM_SETPOINT`).

The true constraint forces of the rigid grasp answer a torque at once, so
they carry a lightly damped mode near 250 Hz that the noise keeps at +-10 N in
every fault-free run (in-process, paper scenario, after 1 s: instantaneous
error of the force rows up to 11.6 N; its 20 ms moving average up to 0.72 N).
The verdicts use the average over WINDOW cycles: the force the object is held
with, not the ringing of the constraint.

"Held": from the event to the end, in every cycle, the true squeeze
of each arm (20 ms average, along the grasp's x) has the sign of F_Id and more
than HELD_SQUEEZE_FRACTION of it; and while a controlled stop holds (status
latched, VDC_FLAG_CONTROLLED_STOP), from HELD_AFTER_S after it began, the box
moves slower than HELD_SPEED_MAX.
"""
from __future__ import annotations

import numpy as np

from ..core import metrics
from ..model import scenario as S

ROWS = (0, 1, 5)                # the planar task rows (f_x, f_y, m_z) of a wrench
HELD_SQUEEZE_FRACTION = 0.5     # "internal force > 50 % of F_Id"
HELD_SPEED_MAX = 0.1            # [m/s] "box speed < 0.1 m/s"
HELD_AFTER_S = 1.0              # [s] after the event
WINDOW = 20                     # [cycles] the moving average of the true internal force
FLAG_CONTROLLED_STOP = 0x0800   # vdc_status.h
FLAG_SAFE_STATE = 0x0080
FLAG_DEGRADED = 0x1000
FLAG_GATED = 0x4000             # the force filter's innovation gate did not take a sample


def _jo(R, r):
    """(N,3,3) object Jacobians (7) for the planar rows: [[1, 0, -(R r)_y], [0, 1, (R r)_x], [0, 0, 1]]."""
    rw = np.einsum("nij,j->ni", R, r)
    J = np.zeros((len(R), 3, 3))
    J[:, 0, 0] = J[:, 1, 1] = J[:, 2, 2] = 1.0
    J[:, 0, 2] = -rw[:, 1]
    J[:, 1, 2] = rw[:, 0]
    return J


def internal_force(obj_R: np.ndarray, wrench: np.ndarray, sc: dict) -> np.ndarray:
    """(N,2,3) true internal wrench per arm and task row, (19): F_I = (I - pinv(Jo^T) Jo^T) F."""
    _, _, r, _ = S.grasp(sc)
    R = obj_R.reshape(-1, 3, 3)
    Jo = np.concatenate([_jo(R, np.asarray(r[0])), _jo(R, np.asarray(r[1]))], axis=1)   # (N,6,3)
    F = wrench[:, :, list(ROWS)].reshape(-1, 6)
    JT = np.transpose(Jo, (0, 2, 1))                                                     # (N,3,6)
    P = np.linalg.pinv(JT) @ JT                                                          # (N,6,6)
    FI = F - np.einsum("nij,nj->ni", P, F)
    return FI.reshape(-1, 2, 3)


def series(L: dict, sc: dict | None = None) -> dict:
    """Per cycle of the ground truth: time, true internal force and its setpoint, contact force and its
    setpoint, box speed, joint speeds, command status and flags (the command that answered the cycle,
    or the last earlier one)."""
    sc = sc or S.load()
    g = L["TRUTH"]
    tk = metrics._align(g, np.unique(g["cycle"]), "TRUTH")
    g = {k: v[tk] for k, v in g.items()}
    cycles = g["cycle"]
    sp = {k: v[metrics._align(L["SETPOINT"], cycles, "SETPOINT", True)] for k, v in L["SETPOINT"].items()}
    out = {
        "cycle": cycles, "t": g["t"],
        "f_int": internal_force(g["obj_R"], g["wrench"], sc),
        "f_int_d": sp["f_int_d"][:, :, :3].astype(float),
        "f_contact": g["f_contact"], "f_contact_d": sp["f_env_d"].astype(float),
        "obj_p": g["obj_p"], "obj_speed": np.linalg.norm(g["obj_v"], axis=1),
        "qd_max": np.abs(g["qd"]).max(axis=(1, 2)),
        "tau_max": np.abs(g["tau_applied"]).max(axis=(1, 2)),
    }
    if L.get("COMMAND"):
        c = {k: v[metrics._align(L["COMMAND"], cycles, "COMMAND", True)] for k, v in L["COMMAND"].items()}
        out["status"] = c["status"]
        out["flags"] = c["flags"]
        out["tau_cmd_max"] = np.abs(c["tau"]).max(axis=(1, 2))
    return out


def first(mask: np.ndarray, cycles: np.ndarray):
    i = np.flatnonzero(mask)
    return int(cycles[i[0]]) if i.size else None


def moving_average(x: np.ndarray, w: int = WINDOW) -> np.ndarray:
    """Causal mean over the last w samples along axis 0 (the first ones over what there is)."""
    c = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    n = np.minimum(np.arange(1, len(x) + 1), w).reshape((-1,) + (1,) * (x.ndim - 1))
    return (c[1:] - c[np.maximum(np.arange(1, len(x) + 1) - w, 0)]) / n


def internal_error(s: dict, w: int = WINDOW) -> np.ndarray:
    """(N,) the largest error of the force rows (x, y) of both arms [N], of the w-cycle average."""
    fi = moving_average(s["f_int"][:, :, :2], w)
    return np.abs(fi - s["f_int_d"][:, :, :2]).max(axis=(1, 2))


def held(s: dict, t_event: float) -> dict:
    """Whether the object is held from t_event to the end (module doc)."""
    m = s["t"] >= t_event
    if not m.any():
        return {"object_held": False, "why": "the run ends before the event"}
    fd = s["f_int_d"][:, :, 0]
    fi = moving_average(s["f_int"][:, :, 0])
    squeeze = np.all((np.abs(fi) > HELD_SQUEEZE_FRACTION * np.abs(fd)) & (fi * fd > 0), axis=1)
    ok = np.where(m, squeeze, True)
    res = {"squeeze_min_fraction": float(np.min((np.abs(fi) / np.maximum(np.abs(fd), 1e-9))[m]))}
    if "flags" in s:
        holding = (s["status"] != 0) & ((s["flags"] & FLAG_CONTROLLED_STOP) != 0) & m
        if holding.any():
            t0 = s["t"][np.flatnonzero(holding)[0]]
            late = holding & (s["t"] >= t0 + HELD_AFTER_S)
            slow = np.where(late, s["obj_speed"] < HELD_SPEED_MAX, True)
            ok &= slow
            res["hold_s"] = float(holding.sum() * (s["t"][1] - s["t"][0]))
            res["box_speed_max_in_hold_m_s"] = float(s["obj_speed"][late].max()) if late.any() else None
    res["object_held"] = bool(ok.all())
    if not ok.all():
        res["first_unheld_cycle"] = first(~ok, s["cycle"])
    return res


def stop_taken(s: dict, since: int) -> str:
    """The stop the controller took from cycle `since` on, from its command flags and torques:
    controlled, ramp, zero or none."""
    m = s["cycle"] >= since
    f, st = s["flags"][m], s["status"][m]
    if np.any(((f & FLAG_CONTROLLED_STOP) != 0) & (st != 0)):
        return "controlled"
    safe = ((f & FLAG_SAFE_STATE) != 0) & (st != 0)
    if safe.any():
        i = np.flatnonzero(m)[np.flatnonzero(safe)]
        return "zero" if np.all(s["tau_cmd_max"][i] == 0.0) else "ramp"
    return "none"


def detection(s: dict, since: int, statuses=(), flag: int = 0):
    """The first cycle from `since` on whose command carries one of `statuses` or `flag`; and the
    number of cycles after `since` (None, None if never)."""
    m = (s["cycle"] >= since) & (np.isin(s["status"], list(statuses)) | ((s["flags"] & flag) != 0 if flag else False))
    c = first(m, s["cycle"])
    return (c, c - since) if c is not None else (None, None)
