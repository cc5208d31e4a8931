"""Metrics of a run, computed from its log (ground truth, setpoints,
diagnostics, commands), so any logged run gets them the same way."""
from __future__ import annotations

import numpy as np

CONTACT = (2.0, 8.0)             # contact stage of (76)-(77) [s]
FREE = ((0.5, 2.0), (8.0, 10.0))  # free-motion stages [s]
INTERNAL = (1.0, 10.0)           # after the first second
RIPPLE_WINDOW = 0.05             # [s]
PLATEAU_TAIL = 0.5               # [s]


def _mask(t, a, b):
    return (t >= a) & (t <= b)


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over n samples (edges use the samples available; a series shorter than n is
    averaged over its own length, as np.convolve's "same" would otherwise return n samples)."""
    n = max(1, min(n, len(x)))
    k = np.ones(n)
    num = np.convolve(x, k, mode="same")
    den = np.convolve(np.ones_like(x), k, mode="same")
    return num / den


def _align(ch: dict, cycles: np.ndarray, name: str, fill: bool = False) -> np.ndarray:
    """Indices of the first message of each cycle in `cycles` (a resend repeats a cycle).
    fill: a cycle without a message takes the last earlier one (a real-time run where a
    lost state left the controller silent for that cycle: the plant held the last command)."""
    c = ch["cycle"]
    order = np.argsort(c, kind="stable")
    cs = c[order]
    first = np.ones(len(cs), dtype=bool)
    first[1:] = cs[1:] != cs[:-1]
    uniq, idx = cs[first], order[first]
    pos = np.searchsorted(uniq, cycles)
    ok = (pos < len(uniq)) & (uniq[np.minimum(pos, len(uniq) - 1)] == cycles)
    if not ok.all():
        if not fill:
            raise ValueError(f"{name}: {np.count_nonzero(~ok)} of {len(cycles)} cycles of the ground truth have no message")
        # the last earlier message (or the first one for leading gaps)
        prev = np.searchsorted(uniq, cycles, side="right") - 1
        pos = np.where(ok, pos, np.maximum(prev, 0))
    return idx[np.minimum(pos, len(uniq) - 1)]


def internal_part(F: np.ndarray, R: np.ndarray, grasp_r, rows=(0, 1, 2, 3, 4, 5)) -> np.ndarray:
    """(n, 2, len(rows)): the internal part of the wrenches F (n, 2, 6; each end-effector's on the object, world
    axes, at its grasp point) by the grasp matrix of the object orientations R (n, 3, 3) and the grasp points
    grasp_r (2, 3, object frame), on the task rows `rows` (0-2 force, 3-5 moment; the planar arms' are 0, 1, 5):
    W = [G_a^T, G_b^T] (the wrenches at the object's centre), F_E = W^+ W F, F_I = F - F_E (the force separation
    (16)-(19), computed here from the ground truth, independently of the firmware's)."""
    n, rows = len(F), list(rows)
    W = np.zeros((n, 6, 12))
    for k in range(2):
        r = np.einsum("nij,j->ni", R, np.asarray(grasp_r[k], float))
        S = np.zeros((n, 3, 3))
        S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
        S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
        W[:, :3, 6 * k:6 * k + 3] = np.eye(3)
        W[:, 3:, 6 * k:6 * k + 3] = S
        W[:, 3:, 6 * k + 3:6 * k + 6] = np.eye(3)
    cols = [6 * k + j for k in range(2) for j in rows]
    Wr = W[:, rows][:, :, cols]
    Fr = np.asarray(F, float)[:, :, rows].reshape(n, 2 * len(rows))
    FE = np.einsum("nij,nj->ni", np.linalg.pinv(Wr), np.einsum("nij,nj->ni", Wr, Fr))
    return (Fr - FE).reshape(n, 2, len(rows))


def series(L: dict, fill: bool = False, grasp_r=None) -> dict:
    """The time series the metrics and figures use, aligned on the cycle counter
    of the ground truth (first message of each cycle on every other channel). With the grasp points
    (scenario.grasp's r), also the internal force of the true wrist wrenches (f_int_truth)."""
    g = L["TRUTH"]
    tk = _align(g, np.unique(g["cycle"]), "TRUTH")
    cycles = g["cycle"][tk]
    sp, d, c = ({k: v[_align(L[name], cycles, name, fill)] for k, v in L[name].items()}
                for name in ("SETPOINT", "DIAG", "COMMAND"))
    g = {k: v[tk] for k, v in g.items()}
    nd = 3
    extra = {}
    if grasp_r is not None:
        extra["f_int_truth"] = internal_part(g["wrench"], g["obj_R"].reshape(-1, 3, 3), grasp_r, rows=(0, 1, 5))
    return {**extra,
        "t": g["t"],
        "f": g["f_contact"],
        "f_d": sp["f_env_d"].astype(float),
        "p": g["obj_p"][:, :2],
        "p_d": sp["p"][:, :2].astype(float),
        "f_int": d["f_int"].astype(float),
        "f_int_d": d["f_int_d"].astype(float),
        "tau": c["tau"][:, :, :nd].astype(float),
        "tau_dis": g["tau_disturbance"][:, :, :nd],
        "status": c["status"],
        "cycle_ns": d["cycle_ns"],
        "violation": g["constraint_violation"],
        "psi": d["psi"].astype(float),
        "d": d["d"].astype(float),
        **({"q_sat": d["q_sat"]} if "q_sat" in d else {}),
    }


def plateaus(t, f_d, lo=CONTACT[0], hi=CONTACT[1], min_len=0.1):
    """(start, end, value) of each constant stretch of F_d > 0 inside [lo, hi] that lasts at least min_len
    [s] (shorter ones are the blends of a ramped schedule's steps, not plateaus)."""
    out = []
    m = _mask(t, lo, hi)
    idx = np.nonzero(m)[0]
    if len(idx) == 0:
        return out
    # a stretch ends where F_d changes or the samples inside [lo, hi] stop being consecutive
    brk = np.nonzero((f_d[idx[1:]] != f_d[idx[:-1]]) | (idx[1:] != idx[:-1] + 1))[0] + 1
    for a, b in zip(np.r_[0, brk], np.r_[brk - 1, len(idx) - 1]):
        start, end = idx[a], idx[b]
        if f_d[start] > 0 and t[end] - t[start] >= min_len:
            out.append((float(t[start]), float(t[end]), float(f_d[start])))
    return out


def compute(L: dict, dt: float = 1e-3, fill: bool = False, grasp_r=None) -> dict:
    return compute_series(series(L, fill, grasp_r), dt)


def compute_series(s: dict, dt: float = 1e-3, force_rows: int = 2, normal_axis: int = 1) -> dict:
    """The metrics of a run's series (series() of a log, or the spatial scenario's records):
    force_rows, the internal wrench's force rows (2 planar: x, y; 3 spatial); normal_axis, the world
    axis of object_y_deviation_contact_m (y for the paper's surface, z for the spatial table)."""
    t, f, fd = s["t"], s["f"], s["f_d"]
    mc = _mask(t, *CONTACT)
    err = f - fd
    ripple = f - moving_average(f, max(1, int(round(RIPPLE_WINDOW / dt))))
    steady = []
    for a, b, v in plateaus(t, fd):
        m = _mask(t, max(a, b - PLATEAU_TAIL), b)
        steady.append({"t": [a, b], "f_d": v, "mean_abs_error_N": float(np.mean(np.abs(err[m]))),
                       "mean_error_N": float(np.mean(err[m])), "std_N": float(np.std(f[m]))})
    mi = _mask(t, *INTERNAL)
    fi_err = np.abs(s["f_int"][:, :, :force_rows] - s["f_int_d"][:, :, :force_rows])   # force rows of both arms [N]
    truth = {}
    if "f_int_truth" in s:
        # the planar run's f_int is the controller's filtered estimate (DIAG); this is the true wrist wrenches'
        ft = np.abs(s["f_int_truth"][:, :, :force_rows] - s["f_int_d"][:, :, :force_rows])
        truth = {"internal_force_max_error_truth_N": float(ft[mi].max()) if ft[mi].size else None,
                 "internal_force_rms_error_truth_N": float(np.sqrt(np.mean(ft[mi] ** 2))) if ft[mi].size else None}
    mf = np.zeros_like(t, dtype=bool)
    for a, b in FREE:
        mf |= _mask(t, a, b)
    pe = np.linalg.norm(s["p"] - s["p_d"], axis=1)
    ye = s["p"][:, normal_axis] - s["p_d"][:, normal_axis]
    def rms(x):
        return float(np.sqrt(np.mean(x ** 2))) if x.size else None   # None: the run is shorter than the window

    def mean(x):
        return float(np.mean(x)) if np.size(x) else None

    # overshoot: on each contact plateau, once the force has reached its demand, its largest excursion past
    # the demand on the far side from where it came (coming from below: above F_d; from above: below it) [N];
    # the largest over the plateaus (0: it never crossed, or never went past)
    over = []
    for a, b, v in plateaus(t, fd):
        e = f[_mask(t, a, b)] - v
        side = np.sign(e[0]) if e.size and e[0] != 0.0 else 1.0
        crossed = np.nonzero(side * e <= 0.0)[0]
        over.append(float(max(0.0, np.max(-side * e[crossed[0]:]))) if crossed.size else 0.0)
    # contact losses: cycles where the true force drops to 0 from above while a force is demanded (2-8 s)
    lost = (f[1:] <= 0.0) & (f[:-1] > 0.0) & (fd[1:] > 0.0) & mc[1:]

    return {
        "contact_force_rmse_N": rms(err[mc]),
        "contact_force_ripple_N": rms(ripple[mc]),
        "contact_force_steady_error_N": mean([p["mean_abs_error_N"] for p in steady]),
        "contact_force_plateaus": steady,
        "contact_force_steady_bias_N": mean([p["mean_error_N"] for p in steady]),
        "contact_force_plateau_std_N": mean([p["std_N"] for p in steady]),
        "contact_force_overshoot_N": max(over) if over else None,
        "contact_losses": int(np.count_nonzero(lost)),
        "internal_force_max_error_N": float(fi_err[mi].max()) if fi_err[mi].size else None,
        "internal_force_rms_error_contact_N": rms(fi_err[mc]),
        **truth,
        "object_position_rmse_m_free": rms(pe[mf]),
        "object_y_deviation_contact_m": mean(ye[mc]),
        "max_abs_joint_torque_Nm": float(np.abs(s["tau"]).max()),
        "controller_cycle_ns_median": int(np.median(s["cycle_ns"])),
        "constraint_violation_max_m": float(s["violation"].max()),
        "controller_faults": int(np.count_nonzero(s["status"])),
        # the fixed-point build's saturated operations since init, the most any cycle reported (0 in float)
        "fixed_point_saturations": int(np.max(s["q_sat"])) if "q_sat" in s and np.size(s["q_sat"]) else None,
        "cycles": int(len(t)),
    }
