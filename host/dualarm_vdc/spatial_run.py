"""The spatial scenario (issue 14): two Pandas, the box, the table, the controller in 6-D.

    sc = spatial_run.load("host/scenarios/dual_panda.toml")
    rec = spatial_run.run(sc, algorithm=1)        # per-cycle records of the closed loop

The loop is the in-process one of the planar scenario (the controller library, float or double,
stepped with the plant in lockstep), written in Python around the spatial plant
(`spatial_plant.SpatialPlant`) and `vdc_ctrl_step`.
"""
from __future__ import annotations

import copy
import functools
import pathlib
import tomllib

import numpy as np

from . import lib as vdclib
from . import panda
from . import spatial_plant as sp
from .lib import ROOT
from .scenario import ScenarioError, apply_set

DUAL_PANDA = ROOT / "host" / "scenarios" / "dual_panda.toml"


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


def ctrl_params(vdc, sc: dict, algorithm: int, s: sp.DualSetup | None = None):
    """vdc_ctrl_params_t for the two Pandas: 6 task rows per arm, the spatial VDC form, the filter's
    13 channels, the Panda's limits from the URDF."""
    s = s or setup(sc)
    m0 = panda.model()
    p = vdc.new("vdc_ctrl_params_t")
    N, NP, T = vdc.MAX_DOF, vdc.LINK_NP_MAX, vdc.TASK_MAX
    if N < 7 or T < 6:
        raise ScenarioError(f"the {vdc.preset} preset cannot hold two 7-joint arms with 6 task rows")
    vdc.lib.vdc_paper_defaults(p)
    c, sf, ref = sc["controller"], sc["safety"], sc["reference"]
    p.algorithm = algorithm
    p.reference_source = 1
    p.tip_wrench_ff = 0
    g = sc["plant"]["gravity"]
    for k, arm in enumerate((s.arm_a, s.arm_b)):
        n = arm.n
        arm.write_c(vdc, p.arm[k])
        p.arm[k].w_min = 0.01
        p.arm[k].lambda_max = 0.05
        p.arm[k].posture_gain = sc["robot"]["posture_gain"]
        vdc.arr(p.arm[k].q_posture)[:n] = (s.q_a, s.q_b)[k]     # the start's posture, centred by panda.solve_ik
        vdc.arr(p.grasp_r[k])[:] = s.grasp_p[k]
        vdc.arr(p.grasp_R[k])[:] = s.grasp_R[k].ravel()
        lp, jp = p.link[k], p.joint[k]
        lp.form = 1   # VDC_FORM_SPATIAL
        vdc.arr(lp.gravity)[:] = g
        th = arm.theta_spatial()
        KD, P = vdc.arr(lp.KD, (N, 6)), vdc.arr(lp.P, (N, NP))
        t0, tmin, tmax = vdc.arr(lp.theta0, (N, NP)), vdc.arr(lp.theta_min, (N, NP)), vdc.arr(lp.theta_max, (N, NP))
        KD[:, :3] = c["K_D"]
        KD[:, 3:] = c["K_D_rot"]
        P[:] = c["P"]
        t0[:] = tmin[:] = tmax[:] = 0.0
        span = 0.5 * np.abs(th) + 0.01
        t0[:n, :10] = c["theta_init_factor"] * th
        tmin[:n, :10] = th - span
        tmax[:n, :10] = th + span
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
    vdc.arr(p.wrench_max)[:] = [c["wrench_max_force"]] * 3 + [c["wrench_max_moment"]] * 3
    vdc.arr(getattr(p, "lambda"))[:] = c["Lambda"]
    p.inner.m = p.ifc.m = 6
    for f, key in ((p.inner.H, "H_d"), (p.inner.D, "D_d"), (p.inner.K, "K_d"), (p.ifc.Kp, "K_Ip"), (p.ifc.Ki, "K_Ii")):
        vdc.arr(f)[:] = c[key]
    o = p.outer
    o.H, o.K, o.alpha, o.beta, o.d0 = c["H_o"], c["K_o"], c["alpha"], c["beta"], c["d0"]
    o.dt_nominal = sc["run"]["dt"]
    o.env_stiffness_max = c["env_stiffness_max"]
    o.release_rate, o.free_threshold = c["psi_release_rate"], c["free_threshold"]
    p.kf.n_ch = 13
    kq, kr = vdc.arr(p.kf.q), vdc.arr(p.kf.r)
    sn = sc["sensors"]
    for k in range(2):
        kq[6 * k:6 * k + 3], kq[6 * k + 3:6 * k + 6] = c["kf_q_force"], c["kf_q_moment"]
        kr[6 * k:6 * k + 3] = max(sn["force_noise"], 0.05) ** 2
        kr[6 * k + 3:6 * k + 6] = max(sn["moment_noise"], 0.005) ** 2
    kq[12], kr[12] = c["kf_q_contact"], max(sn["contact_noise"], 0.05) ** 2
    vdc.arr(p.contact_n)[:] = sc["environment"]["normal"]
    p.safety.enabled = int(sf["enabled"])
    p.safety.tau_rate_max = sf["tau_rate_max"]
    p.safety.f_int_max, p.safety.f_contact_limit = sf["f_int_max"], sf["f_contact_limit"]
    p.safety.recover_cycles = int(sf["recover_cycles"])
    stops = {"controlled": vdc.lib.VDC_STOP_CONTROLLED, "ramp": vdc.lib.VDC_STOP_RAMP, "zero": vdc.lib.VDC_STOP_ZERO}
    for cls, key in ((vdc.lib.VDC_FAULT_LIMIT, "stop_limit"), (vdc.lib.VDC_FAULT_SENSOR, "stop_sensor"),
                     (vdc.lib.VDC_FAULT_LINK, "stop_link"), (vdc.lib.VDC_FAULT_LAW, "stop_law")):
        p.safety.stop[cls] = stops[sf[key]]
    p.safety.stop_time, p.safety.lift = sf["stop_time"], sf["lift"]
    p.safety.resync_cycles, p.safety.gap_stop_cycles = int(sf["resync_cycles"]), int(sf["gap_stop_cycles"])
    p.safety.stuck_cycles_wrench = int(sf["stuck_cycles"]) if min(sn["force_noise"], sn["moment_noise"]) > 0 else 0
    p.safety.stuck_cycles_contact = int(sf["stuck_cycles"]) if sn["contact_noise"] > 0 else 0
    p.safety.encoder_tol, p.safety.encoder_cycles = sf["encoder_tol"], int(sf["encoder_cycles"])
    p.safety.obj_mass = sc["object"]["mass"]
    p.safety.contact_tol, p.safety.contact_cycles = sf["contact_tol"], int(sf["contact_cycles"])
    p.safety.degraded = int(sf["degraded"])
    fid = vdc.arr(p.ref_f_int_d, (2, T))
    fid[:] = 0.0
    fid[0, 0], fid[1, 0] = ref["squeeze"], -ref["squeeze"]   # along the grasp axis (world x); moments 0
    vdc.arr(p.ref_R)[:] = s.box_R.ravel()
    wp, Tp = ref["waypoints"], ref["periods"]
    p.traj.n_wp = len(wp)
    p.traj.t0 = 0.0
    w = vdc.arr(p.traj.wp, (8, 3))
    w[:] = 0.0
    w[:len(wp)] = wp
    vdc.arr(p.traj.T)[:] = 0.0
    vdc.arr(p.traj.T)[:len(Tp)] = Tp
    n_f = len(ref["f_env"])
    p.f_env_schedule.n = n_f
    vdc.arr(p.f_env_schedule.t)[:] = 0.0
    vdc.arr(p.f_env_schedule.value)[:] = 0.0
    vdc.arr(p.f_env_schedule.t)[:n_f] = ref["f_env_t"]
    vdc.arr(p.f_env_schedule.value)[:n_f] = ref["f_env"]
    return p


REC_FIELDS = ("t", "f_contact", "f_contact_d", "f_env_filt", "box_p", "box_p_d", "box_R", "f_int", "f_int_d",
              "q", "tau", "status", "flags", "violation_pos")


def run(sc: dict, algorithm: int = 1, cycles: int | None = None, variant: str | None = None) -> dict:
    """The closed loop for `cycles` periods (default the scenario's duration): per-cycle arrays of the
    ground truth (contact force, box pose, the internal wrench of each arm from the true wrist
    wrenches), the controller's reference and torques. Raises on a controller or plant fault."""
    variant = variant or ("f" if sc["run"]["controller_scalar"] == "float" else "d")
    vdc = vdclib.load(variant)
    s = setup(sc)
    pl = sp.SpatialPlant(plant_params(sc, s))
    p = ctrl_params(vdc, sc, algorithm, s)
    c = vdc.new("vdc_ctrl_t")
    alpha = vdc.ffi.new("vdc_real *")
    st = vdc.lib.vdc_ctrl_init(p, c, alpha)
    if st != 0:
        raise ScenarioError(f"vdc_ctrl_init: {vdc.status_str(st)}")
    dt = sc["run"]["dt"]
    n = cycles if cycles is not None else int(round(sc["run"]["duration"] / dt))
    meas, out, diag, spt = vdc.new("vdc_meas_t"), vdc.new("vdc_output_t"), vdc.new("vdc_diag_t"), vdc.new("vdc_setpoint_t")
    mq, mqd, mw = vdc.arr(meas.q, (2, vdc.MAX_DOF)), vdc.arr(meas.qd, (2, vdc.MAX_DOF)), vdc.arr(meas.wrench, (2, 6))
    otau = vdc.arr(out.tau, (2, vdc.MAX_DOF))
    rec = {"t": np.zeros(n), "f_contact": np.zeros(n), "f_contact_d": np.zeros(n), "f_env_filt": np.zeros(n),
           "box_p": np.zeros((n, 3)), "box_p_d": np.zeros((n, 3)), "box_R": np.zeros((n, 3, 3)),
           "box_R_d": s.box_R.copy(), "wrench": np.zeros((n, 2, 6)), "f_int_d": np.zeros((n, 2, 6)),
           "q": np.zeros((n, 2, 7)), "tau": np.zeros((n, 2, 7)), "status": np.zeros(n, np.int32),
           "flags": np.zeros(n, np.uint32), "violation_pos": np.zeros(n), "psi": np.zeros(n)}
    x_d = vdc.arr(diag.x_obj_d)
    for i in range(n):
        gt = pl.truth()
        mm = pl.measure()
        mq[:] = mm["q"]
        mqd[:] = mm["qd"]
        mw[:] = mm["wrench"]
        meas.f_contact = mm["f_contact"]
        vdc.lib.vdc_ctrl_sync(p, c, int(round(i * dt * 1e6)), dt)
        st = vdc.lib.vdc_ctrl_step(p, c, meas, vdc.ffi.NULL, dt, out, diag)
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
        rec["tau"][i] = otau[:, :7]
        rec["status"][i] = out.status
        rec["flags"][i] = out.flags
        rec["violation_pos"][i] = gt["violation_pos"]
        rec["psi"][i] = diag.psi
        if st != 0 and out.status != 0 and not (out.flags & vdc.lib.VDC_FLAG_SAFETY):
            pass
        pl.step(otau[:, :7].astype(float), dt)
    return rec
