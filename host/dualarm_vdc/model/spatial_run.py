"""The spatial scenario: two Pandas, the box, the table, the controller in 6-D.

    sc = spatial_run.load("host/scenarios/dual_panda.toml")
    rec = spatial_run.run(sc, algorithm=1)        # per-cycle records of the closed loop

The loop is the in-process one of the planar scenario (the controller library, float or double,
stepped with the plant in lockstep), written in Python around the spatial plant
(`spatial_plant.SpatialPlant`) and `vdc_ctrl_step`.
"""
from __future__ import annotations

import functools
import json
import time
import tomllib

import numpy as np

from ..core import lib as vdclib
from ..links import loop
from ..core import metrics as M
from . import panda
from . import spatial_plant as sp
from ..core import paths
from . import scenario as S
from .scenario import ScenarioError, apply_set

DUAL_PANDA = paths.data("scenarios", "dual_panda.toml")


def is_spatial(path) -> bool:
    """A scenario file of the spatial kind (it has a [robot] section)."""
    with open(path, "rb") as f:
        return "robot" in tomllib.load(f)


def load(path=DUAL_PANDA, sets=()) -> dict:
    with open(path, "rb") as f:
        sc = tomllib.load(f)
    for s in sets:
        apply_set(sc, s)
    check(sc)
    return sc


def check(sc: dict) -> None:
    r, o, e = sc["robot"], sc["object"], sc["environment"]
    if not (0.5 <= r["separation"] <= 2.0):
        raise ScenarioError("robot.separation must lie in [0.5, 2] m")
    if any(v <= 0 for v in o["size"]) or o["mass"] <= 0:
        raise ScenarioError("object.size and object.mass must be positive")
    if e["stiffness"] < 0 or e["damping"] < 0:
        raise ScenarioError("environment.stiffness and damping must be >= 0")
    if abs(np.linalg.norm(e["normal"]) - 1.0) > 1e-9:
        raise ScenarioError("environment.normal must be a unit vector")
    if not (0.5 < sc["safety"]["limit_fraction"] <= 1.0):
        raise ScenarioError("safety.limit_fraction must lie in (0.5, 1]")
    if sc["run"]["controller_scalar"] not in ("float", "double"):
        raise ScenarioError('run.controller_scalar must be "float" or "double"')
    if sc["plant"]["start"] not in ("zero", "holding"):
        raise ScenarioError('plant.start must be "zero" or "holding"')


@functools.lru_cache(maxsize=8)
def _setup(separation, size, height, mass) -> sp.DualSetup:
    return sp.dual_panda_setup(separation, size, height, mass)


def setup(sc: dict) -> sp.DualSetup:
    r, o = sc["robot"], sc["object"]
    return _setup(float(r["separation"]), tuple(float(v) for v in o["size"]), float(r["height"]), float(o["mass"]))


def plant_params(sc: dict, s: sp.DualSetup | None = None):
    s = s or setup(sc)
    e, d, sn, pp = sc["environment"], sc["disturbance"], sc["sensors"], sc["plant"]
    p = sp.params(s, gravity=pp["gravity"], table_height=e["table_z"], stiffness=e["stiffness"],
                  damping=e["damping"], substeps=pp["substeps"], baumgarte=pp["baumgarte_omega"])
    L = sp.load()
    L.arr(p.env_normal)[:] = e["normal"]
    n = s.arm_a.n
    L.arr(p.fric_coulomb, (2, 7))[:, :n] = d["coulomb"]
    L.arr(p.fric_viscous, (2, 7))[:, :n] = d["viscous"]
    p.fric_eps = d["sign_width"]
    L.arr(p.dis_amp)[:] = d["torque_amp"]
    L.arr(p.dis_omega)[:] = d["torque_omega"]
    L.arr(p.dis_joint_mask, (2, 7))[:, :n] = 1.0
    L.arr(p.f_dis)[:] = d["object_force"]
    p.f_dis_t0, p.f_dis_t1 = d["object_force_t"]
    p.noise_force, p.noise_moment, p.noise_contact = sn["force_noise"], sn["moment_noise"], sn["contact_noise"]
    p.encoder_counts_per_rev = sn["encoder_counts_per_rev"]
    p.velocity_from_encoder = 1 if sn["velocity"] == "encoder" else 0
    p.seed = int(sc["run"]["seed"])
    return p


def ctrl_params(vdc, sc: dict, algorithm: int, s: sp.DualSetup | None = None, robot=None):
    """vdc_ctrl_params_t for two 7-joint arms (the two Pandas unless s and robot say otherwise): 6 task rows
    per arm, the spatial VDC form, the filter's 13 channels, the limits of `robot`'s URDF (a Pinocchio
    model; default the Panda's)."""
    s = s or setup(sc)
    m0 = panda.model() if robot is None else robot
    p = vdc.new("vdc_ctrl_params_t")
    N, NP, T = vdc.MAX_DOF, vdc.LINK_NP_MAX, vdc.TASK_MAX
    if N < 7 or T < 6:
        raise ScenarioError(f"the {vdc.preset} preset cannot hold two 7-joint arms with 6 task rows")
    vdc.lib.vdc_paper_defaults(p)
    c, sf, ref = sc["controller"], sc["safety"], sc["reference"]
    p.algorithm = algorithm
    p.reference_source = 1
    p.tip_wrench_ff = 0
    p.qd_tau = c["qd_tau"]
    g = sc["plant"]["gravity"]
    for k, arm in enumerate((s.arm_a, s.arm_b)):
        n = arm.n
        arm.write_c(vdc, p.arm[k], w_min=c["w_min"], lambda_max=c["lambda_max"])
        p.arm[k].posture_gain = sc["robot"]["posture_gain"]
        vdc.arr(p.arm[k].q_posture)[:n] = (s.q_a, s.q_b)[k]     # the start's posture, centred by panda.solve_ik
        vdc.arr(p.grasp_r[k])[:] = s.grasp_p[k]
        vdc.arr(p.grasp_R[k])[:] = s.grasp_R[k].ravel()
        lp, jp = p.link[k], p.joint[k]
        lp.form = 1   # VDC_FORM_SPATIAL
        vdc.arr(lp.gravity)[:] = g
        KD = vdc.arr(lp.KD, (N, 6))
        KD[:, :3] = c["K_D"]
        KD[:, 3:] = c["K_D_rot"]
        vdc.arr(lp.P, (N, NP))[:] = c["P"]
        S.write_link_theta(vdc, lp, arm.theta_spatial(), c["theta_init_factor"])
        jp.n_dof = n
        vdc.arr(jp.kd)[:] = c["joint_kd"]
        vdc.arr(jp.P, (N, 4))[:] = np.asarray(c["joint_P"], float)
        vdc.arr(p.tau_max, (2, N))[k, :n] = m0.effortLimit
        vdc.arr(p.qd_max, (2, N))[k, :n] = 2.0 * m0.velocityLimit
        lo, hi = m0.lowerPositionLimit, m0.upperPositionLimit
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * sf["limit_fraction"]
        vdc.arr(p.safety.q_min, (2, N))[k, :n] = mid - half
        vdc.arr(p.safety.q_max, (2, N))[k, :n] = mid + half
        vdc.arr(p.safety.qd_limit, (2, N))[k, :n] = m0.velocityLimit
    S.write_gains(vdc, p, c, sc["run"]["dt"], 6)
    p.kf.n_ch = 2 * 6 + 1   # the force filter's channels: two 6-D wrenches and the contact force
    kq, kr = vdc.arr(p.kf.q), vdc.arr(p.kf.r)
    sn, (fl_f, fl_m, fl_c) = sc["sensors"], c["kf_noise_floor"]
    for k in range(2):
        kq[6 * k:6 * k + 3], kq[6 * k + 3:6 * k + 6] = c["kf_q_force"], c["kf_q_moment"]
        kr[6 * k:6 * k + 3] = max(sn["force_noise"], fl_f) ** 2
        kr[6 * k + 3:6 * k + 6] = max(sn["moment_noise"], fl_m) ** 2
    kq[12], kr[12] = c["kf_q_contact"], max(sn["contact_noise"], fl_c) ** 2
    p.kf.dt_steady = c["kf_dt_steady"]
    p.kf.gate = c["kf_gate"]
    vdc.arr(p.contact_n)[:] = sc["environment"]["normal"]
    S.write_safety(vdc, p, sf, sn, sc["object"]["mass"])
    vdc.arr(p.ref_f_int_d, (2, T))[:, :6] = internal_demand(sc)
    vdc.arr(p.ref_R)[:] = s.box_R.ravel()
    S.write_reference(vdc, p, ref)
    return p


class Controller:
    """One controller of the library (a loaded build, its parameters) stepped on measurement dicts (q and qd
    2 x 7, wrench 2 x 6, f_contact), its clock set from the cycle counter as the controller process does."""

    def __init__(self, vdc, p):
        self.vdc, self.p = vdc, p
        self.c = vdc.new("vdc_ctrl_t")
        st = vdc.lib.vdc_ctrl_init(p, self.c, vdc.ffi.NULL)
        if st != 0:
            raise ScenarioError(f"vdc_ctrl_init: {vdc.status_str(st)}")
        self.meas, self.out, self.diag = vdc.new("vdc_meas_t"), vdc.new("vdc_output_t"), vdc.new("vdc_diag_t")
        N = vdc.MAX_DOF
        self.q, self.qd = vdc.arr(self.meas.q, (2, N)), vdc.arr(self.meas.qd, (2, N))
        self.wrench = vdc.arr(self.meas.wrench, (2, 6))
        self.tau = vdc.arr(self.out.tau, (2, N))[:, :7]   # a view: this cycle's torques
        self.step_ns = 0                                  # vdc_ctrl_step's own duration in the last cycle

    def step(self, k: int, m: dict, dt: float, diag: bool = True) -> int:
        """Cycle k on the measurements m; the status. The torques are in self.tau, the diagnostics (if diag) in
        self.diag."""
        v = self.vdc
        self.q[:], self.qd[:], self.wrench[:] = m["q"], m["qd"], m["wrench"]
        self.meas.f_contact = m["f_contact"]
        v.lib.vdc_ctrl_sync(self.p, self.c, int(round(k * dt * 1e6)), dt)
        t0 = time.perf_counter_ns()
        st = v.lib.vdc_ctrl_step(self.p, self.c, self.meas, v.ffi.NULL, dt, self.out,
                                 self.diag if diag else v.ffi.NULL)
        self.step_ns = time.perf_counter_ns() - t0
        return st

    def inputs(self) -> np.ndarray:
        """The last cycle's inputs as the controller received them (vdc_real): a target replay record's 41 numbers."""
        return np.concatenate([self.q[:, :7].ravel(), self.qd[:, :7].ravel(), self.wrench.ravel(),
                               [self.meas.f_contact]])


def internal_demand(sc: dict) -> np.ndarray:
    """(2, 6): the internal wrench demanded of each arm (ctrl_params' ref_f_int_d): the squeeze along the grasp
    axis (world x), arm a pushing +x, moments 0."""
    fid = np.zeros((2, 6))
    fid[0, 0], fid[1, 0] = sc["reference"]["squeeze"], -sc["reference"]["squeeze"]
    return fid


def holding_torques(pl: sp.SpatialPlant, s: sp.DualSetup, sc: dict) -> np.ndarray:
    """(2, 7): the torques that hold the chain still at its present state with the demanded internal wrench:
    the joints' accelerations 0 (the box's with them) and the internal part of the wrist wrenches
    (metrics.internal_part) equal to internal_demand. All of it is affine in the torques, so the least-squares
    solution comes from 15 evaluations of the plant (exact for the 8 motions and 6 internal directions the
    14 torques span; ValueError if the residual is not at rounding level)."""
    gt = pl.truth()
    x, t, R = pl.state(), gt["t"], gt["obj_R"].reshape(1, 3, 3)
    fid = internal_demand(sc)

    def residual(tau):
        qdd, acc, lam = pl.evaluate(x, tau.reshape(2, 7), t)
        fi = M.internal_part(-lam.reshape(1, 2, 6), R, s.grasp_p)[0]
        return np.concatenate([qdd, acc, (fi - fid).ravel()])

    r0 = residual(np.zeros(14))
    A = np.stack([residual(np.eye(14)[j]) - r0 for j in range(14)], axis=1)
    tau = np.linalg.lstsq(A, -r0, rcond=None)[0]
    res = np.abs(residual(tau)).max()
    if not res <= 1e-6 * max(1.0, np.abs(r0).max()):
        raise ValueError(f"no torques hold the chain still at this state (residual {res:.3g})")
    return tau.reshape(2, 7)


def make_plant(sc: dict, s: sp.DualSetup) -> sp.SpatialPlant:
    """The scenario's plant at its start: `plant.start` "zero" (no torque before the controller's first, the
    paper's start) or "holding" (the robot holds the box still with the demanded squeeze before the
    controller takes over: holding_torques, SpatialPlant.hold), so that the first measurement is of that."""
    pl = sp.SpatialPlant(plant_params(sc, s))
    if sc["plant"]["start"] == "holding":
        try:
            pl.hold(holding_torques(pl, s, sc))
        except ValueError as e:
            raise ScenarioError(f'plant.start = "holding": {e}') from e
    return pl


class PassiveJump:
    """The internal wrench that the object disturbance (81) carries by itself at a state of the closed chain:
    the true wrist wrenches' internal part (metrics.internal_part) with (81)'s force on the box minus without
    it, at the same state, torques and time. The chain is rigid, so the force's share of the constraint
    forces appears at once, at its onset and (with the opposite sign) at its end: a controller that does not
    know (81) can react only from the next sample on. The constraint forces are affine in the box's
    force with a coefficient of the configuration alone, so the jump does not depend on the torques (nor on
    the controller that led to the state). Two plants of the scenario's own: (81) always on, never on."""

    def __init__(self, sc: dict, s: sp.DualSetup):
        self.s = s
        self.plants = []
        for on in (True, False):
            v = json.loads(json.dumps(sc))
            d = v["disturbance"]
            if not on:
                d["object_force"] = [0.0, 0.0, 0.0]
            d["object_force_t"] = [-1e9, 1e9]
            self.plants.append(sp.SpatialPlant(plant_params(v, s)))

    def __call__(self, x, tau, t: float, R) -> np.ndarray:
        """(2, 6): the jump at state x (SpatialPlant.state) under the torques tau (2, 7) at time t, the box's
        orientation R (3, 3) (the grasp matrix of metrics.internal_part)."""
        F = [-self.plants[j].evaluate(x, tau, t)[2].reshape(1, 2, 6) for j in (0, 1)]
        Rb = np.asarray(R, float).reshape(1, 3, 3)
        return (M.internal_part(F[0], Rb, self.s.grasp_p) - M.internal_part(F[1], Rb, self.s.grasp_p))[0]


def disturbance_edges(sc: dict, duration: float) -> list:
    """The times (81)'s force starts and ends within the run (none when it is zero)."""
    d = sc["disturbance"]
    if not np.any(np.asarray(d["object_force"], float)):
        return []
    return [float(t) for t in d["object_force_t"] if 0.0 < float(t) < duration]


class RunLog:
    """A dual-Panda run's LCM log, as the planar runs write theirs: per cycle the plant's STATE, the
    controller's COMMAND, its DIAG, the SETPOINT and the plant's TRUTH, stamped with simulated time
    (utime = k dt), so a lockstep run's log is the same on every machine."""

    def __init__(self, path, vdc, cp, dt: float, prefix: str = "DUALARM_"):
        import lcm
        from ..core import logs
        from ..links.lcm_link import Messages
        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        self.log.write_event(0, prefix + "RUN", logs.run_info_event("dualarm-vdc"))   # who, which version
        self.msgs, self.T, self.vdc, self.dt, self.prefix = Messages(vdc, cp, 7), logs.types(), vdc, dt, prefix
        c_fields = dict(vdc.ffi.typeof("vdc_diag_t").fields)
        self.diag_fields = {f: self._shape(c_fields[f].type) for f in self.T["DIAG"].__slots__ if f in c_fields}
        self.prev_tau = None

    def _write(self, utime: int, suffix: str, data: bytes) -> None:
        self.log.write_event(utime, self.prefix + suffix, data)

    def cycle(self, k: int, g: dict, m: dict, ctl, applied: np.ndarray) -> None:
        ut = int(round(k * self.dt * 1e6))
        self._write(ut, "STATE", self.msgs.state(k, ut, m, self.prev_tau))
        c = self.T["COMMAND"]()
        c.utime, c.cycle = ut, k
        c.tau = np.asarray(ctl.tau, float).tolist()
        c.status, c.flags, c.bad_index = int(ctl.out.status), int(ctl.out.flags), int(ctl.out.bad_index)
        self._write(ut, "COMMAND", c.encode())
        d = self.T["DIAG"]()
        d.utime, d.cycle = ut, k
        for name, tn, dims in zip(d.__slots__, d.__typenames__, d.__dimensions__):
            if name not in self.diag_fields:
                continue
            if not dims:   # a scalar: as the message's type has it (q_sat, an integer count)
                x = getattr(ctl.diag, name)
                setattr(d, name, float(x) if tn in ("float", "double") else int(x))
                continue
            v = self.vdc.arr(getattr(ctl.diag, name))
            full = v.reshape(self.diag_fields[name])   # the C arrays at the preset's maximum sizes: the LCM type's
            setattr(d, name, full[tuple(slice(0, n) for n in dims)].astype(float).tolist())   # leading part of each axis
        d.cycle_ns, d.fresh = int(ctl.step_ns), 1
        self._write(ut, "DIAG", d.encode())
        self._write(ut, "SETPOINT", self.msgs.setpoint(k, ut, float(ctl.diag.t)))
        self._write(ut, "TRUTH", self.msgs.truth(k, ut, g, applied))
        self.prev_tau = applied

    @staticmethod
    def _shape(t) -> tuple:
        """The shape of a cffi array type (() for a scalar)."""
        shape = []
        while t.kind == "array":
            shape.append(t.length)
            t = t.item
        return tuple(shape)

    def close(self) -> None:
        self.log.close()


def run(sc: dict, algorithm: int = 1, cycles: int | None = None, variant: str | None = None,
        meas_filter=None, tau_filter=None, log=None) -> dict:
    """The closed loop for `cycles` periods (default the scenario's duration): per-cycle arrays of the
    ground truth (contact force, box pose, the internal wrench of each arm from the true wrist
    wrenches), the controller's reference and torques. meas_filter(k, m) and tau_filter(k, tau), if given,
    stand for a transport between the plant and the controller (what the other side decodes: the CAN FD
    run's reference, spatial_can); the plant gets tau_filter's torques (rec["tau_applied"]). log: a path for
    the run's LCM log (RunLog)."""
    variant = variant or ("f" if sc["run"]["controller_scalar"] == "float" else "d")
    vdc = vdclib.load(variant)
    s = setup(sc)
    pl = make_plant(sc, s)
    p = ctrl_params(vdc, sc, algorithm, s)
    ctl = Controller(vdc, p)
    out, diag, spt = ctl.out, ctl.diag, vdc.new("vdc_setpoint_t")
    dt = sc["run"]["dt"]
    n = cycles if cycles is not None else int(round(sc["run"]["duration"] / dt))
    rec = {"t": np.zeros(n), "f_contact": np.zeros(n), "f_contact_d": np.zeros(n), "f_env_filt": np.zeros(n),
           "box_p": np.zeros((n, 3)), "box_p_d": np.zeros((n, 3)), "box_R": np.zeros((n, 3, 3)),
           "box_R_d": s.box_R.copy(), "wrench": np.zeros((n, 2, 6)), "f_int_d": np.zeros((n, 2, 6)),
           "q": np.zeros((n, 2, 7)), "tau": np.zeros((n, 2, 7)), "status": np.zeros(n, np.int32),
           "flags": np.zeros(n, np.uint32), "violation_pos": np.zeros(n), "psi": np.zeros(n),
           "cycle_ns": np.zeros(n, np.int64),
           # the controller's inputs as it received them (vdc_real), the 41 numbers of a target replay record
           "inputs": np.zeros((n, 41), vdc.dtype), "tau_applied": np.zeros((n, 2, 7)),
           "f_int_est": np.zeros((n, 2, 6))}   # the controller's filtered internal wrench (diagnostics)
    x_d = vdc.arr(diag.x_obj_d)
    # (81)'s passive jump at the first cycle at or after each of its edges, at that cycle's state and the torques
    # held over the step into it (PassiveJump): rec["disturbance_jump_t"] (k,), rec["disturbance_jump"] (k, 2, 6)
    edges = disturbance_edges(sc, n * dt)
    jump = PassiveJump(sc, s) if edges else None
    jt, jw = [], []

    def at_truth(i, gt):
        if len(jt) < len(edges) and gt["t"] >= edges[len(jt)] - 1e-9:
            jt.append(gt["t"])
            jw.append(jump(pl.state(), rec["tau_applied"][i - 1] if i > 0 else np.zeros((2, 7)), gt["t"], gt["obj_R"]))

    def at_answer(i, gt, mm, applied):
        rec["inputs"][i] = ctl.inputs()
        rec["cycle_ns"][i] = ctl.step_ns
        vdc.lib.vdc_ctrl_internal_setpoint(p, diag.t, spt)
        rec["t"][i] = gt["t"]
        rec["f_contact"][i] = gt["f_contact"]
        rec["f_contact_d"][i] = spt.f_env_d
        rec["f_env_filt"][i] = diag.f_env
        rec["box_p"][i] = gt["obj_p"]
        rec["box_p_d"][i] = x_d
        rec["box_R"][i] = gt["obj_R"]
        rec["wrench"][i] = gt["wrench"]
        rec["f_int_d"][i] = vdc.arr(spt.f_int_d, (2, vdc.TASK_MAX))[:, :6]
        rec["q"][i] = gt["q"]
        rec["tau"][i] = ctl.tau
        rec["status"][i] = out.status
        rec["flags"][i] = out.flags
        rec["violation_pos"][i] = gt["violation_pos"]
        rec["psi"][i] = diag.psi
        rec["f_int_est"][i] = vdc.arr(diag.f_int, (2, vdc.TASK_MAX))[:, :6]
        rec["tau_applied"][i] = applied
        if run_log is not None:
            run_log.cycle(i, gt, mm, ctl, applied)

    run_log = RunLog(log, vdc, p, dt) if log is not None else None
    try:
        loop.lockstep(pl, loop.InProcess(ctl, dt, meas_filter, tau_filter), n, dt, truth=at_truth, answer=at_answer)
    finally:
        if run_log is not None:
            run_log.close()
    rec["disturbance_jump_t"] = np.asarray(jt, float)
    rec["disturbance_jump"] = np.asarray(jw, float).reshape(len(jw), 2, 6)
    return rec


# ------------------------------------------------------------------ metrics
def internal_wrench(rec: dict, s: sp.DualSetup) -> np.ndarray:
    """(n, 2, 6): the internal part of the true wrist wrenches at every cycle, by the grasp matrix of the
    true box pose (metrics.internal_part, independently of the firmware's separation)."""
    return M.internal_part(rec["wrench"], rec["box_R"], s.grasp_p)


def orientation_error_deg(rec: dict) -> np.ndarray:
    A = np.einsum("nij,kj->nik", rec["box_R"], rec["box_R_d"])
    c = np.clip(0.5 * (np.trace(A, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    return np.degrees(np.arccos(c))


def metrics_of(rec: dict, s: sp.DualSetup, dt: float) -> dict:
    """The paper's metrics (metrics.compute_series) of the spatial run, each from the ground truth of every
    cycle, and the dual-Panda scenario's: the internal moments' largest error after the first second, the box's
    orientation error in free motion, the joints' largest limit fraction."""
    fi = internal_wrench(rec, s)
    ser = {"t": rec["t"], "f": rec["f_contact"], "f_d": rec["f_contact_d"], "p": rec["box_p"], "p_d": rec["box_p_d"],
           "f_int": fi, "f_int_d": rec["f_int_d"], "tau": rec["tau"], "status": rec["status"],
           "cycle_ns": rec["cycle_ns"], "violation": rec["violation_pos"]}
    out = M.compute_series(ser, dt, force_rows=3, normal_axis=2)
    t = rec["t"]
    mi = M._mask(t, *M.INTERNAL)
    ei = (fi - rec["f_int_d"])[mi]     # every row of both arms after the first second
    out["internal_moment_max_error_Nm"] = float(np.abs(ei[:, :, 3:]).max()) if mi.any() else None
    # the RMS beside the maxima (docs/spatial.md)
    out["internal_force_rms_error_N"] = float(np.sqrt(np.mean(ei[:, :, :3] ** 2))) if mi.any() else None
    out["internal_moment_rms_error_Nm"] = float(np.sqrt(np.mean(ei[:, :, 3:] ** 2))) if mi.any() else None
    if "f_int_est" in rec and mi.any():
        # the controller's own filtered estimate (what the planar scenario's internal_force_max_error_N is of):
        # for comparison only; the verdicts above are of the truth
        ee = np.abs(rec["f_int_est"] - rec["f_int_d"])[mi]
        out["internal_force_max_error_estimate_N"] = float(ee[:, :, :3].max())
        out["internal_moment_max_error_estimate_Nm"] = float(ee[:, :, 3:].max())
    mf = np.zeros_like(t, dtype=bool)
    for a, b in M.FREE:
        mf |= M._mask(t, a, b)
    ang = orientation_error_deg(rec)
    out["object_orientation_rmse_deg_free"] = float(np.sqrt(np.mean(ang[mf] ** 2))) if mf.any() else None
    out["object_orientation_max_error_deg"] = float(ang.max())
    lo, hi = panda.model().lowerPositionLimit, panda.model().upperPositionLimit
    frac = np.abs(rec["q"] - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
    out["max_joint_limit_fraction"] = float(frac.max())
    # the internal wrench that (81) carries by itself at its edges (PassiveJump): the least error at that cycle
    # of any controller that does not know (81) (docs/spatial.md)
    jw = rec.get("disturbance_jump", np.zeros((0, 2, 6)))
    out["internal_force_passive_jump_N"] = float(np.abs(jw[:, :, :3]).max()) if len(jw) else None
    out["internal_moment_passive_jump_Nm"] = float(np.abs(jw[:, :, 3:]).max()) if len(jw) else None
    return out


ROBUSTNESS = (("stiffness x0.5", "environment.stiffness", 0.5, "scale"),
              ("stiffness x2.5", "environment.stiffness", 2.5, "scale"),
              ("table +1 cm", "environment.table_z", 0.01, "add"),
              ("table -1 cm", "environment.table_z", -0.01, "add"))


def variant(sc: dict, key: str, value: float, how: str) -> dict:
    v = json.loads(json.dumps(sc))
    sec, leaf = key.split(".")
    v[sec][leaf] = v[sec][leaf] * value if how == "scale" else v[sec][leaf] + value
    return v
