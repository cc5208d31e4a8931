"""Verdicts from the plant's ground truth, cycle by cycle (never from the
controller's own estimates or from the final state).

The true internal force is the force separation (18)-(19) of the plant's true
constraint wrenches (`DUALARM_TRUTH.wrench`, before sensor noise), with the
object Jacobians (7)-(8) built from the true object orientation and the grasp
of the scenario. It is computed here in numpy (`reference.force_separation`),
independently of the firmware's `vdc_fsep_step`. The desired internal force is
the setpoint the plant host logged for the same cycle (`DUALARM_SETPOINT`).

"Held" (issue #11): the true internal force of each arm along the squeeze is
above HELD_SQUEEZE_FRACTION of the desired one and the box's speed below
HELD_SPEED_MAX in every cycle from one second after the event to the end.
"""
from __future__ import annotations

import numpy as np

from . import metrics
from . import scenario as S

ROWS = (0, 1, 5)                # the planar task rows (f_x, f_y, m_z) of a wrench
HELD_SQUEEZE_FRACTION = 0.5     # issue #11: "internal force > 50 % of F_Id"
HELD_SPEED_MAX = 0.1            # [m/s] issue #11: "box speed < 0.1 m/s"
HELD_AFTER_S = 1.0              # [s] after the event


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
    return out


def first(mask: np.ndarray, cycles: np.ndarray):
    i = np.flatnonzero(mask)
    return int(cycles[i[0]]) if i.size else None


def internal_error(s: dict) -> np.ndarray:
    """(N,) the largest error of the force rows (x, y) of both arms [N]."""
    return np.abs(s["f_int"][:, :, :2] - s["f_int_d"][:, :, :2]).max(axis=(1, 2))


def held(s: dict, t_event: float, after: float = HELD_AFTER_S) -> dict:
    """Whether the object is held from t_event + after to the end, in every cycle."""
    m = s["t"] >= t_event + after
    if not m.any():
        return {"object_held": False, "why": "the run ends before the window"}
    fd = s["f_int_d"][m][:, :, 0]                       # the squeeze along the grasp's x [N]
    fi = s["f_int"][m][:, :, 0]
    squeeze_ok = np.all(np.abs(fi) > HELD_SQUEEZE_FRACTION * np.abs(fd), axis=1) & np.all(fi * fd > 0, axis=1)
    slow = s["obj_speed"][m] < HELD_SPEED_MAX
    ok = squeeze_ok & slow
    cyc = s["cycle"][m]
    res = {"object_held": bool(ok.all()),
           "squeeze_min_fraction": float(np.min(np.abs(fi) / np.maximum(np.abs(fd), 1e-9))),
           "box_speed_max_m_s": float(s["obj_speed"][m].max())}
    if not ok.all():
        res["first_unheld_cycle"] = first(~ok, cyc)
    return res
