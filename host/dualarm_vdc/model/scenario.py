"""The scenario file (TOML): loading, `--set key=value` overrides, and the
parameter structs of the plant and of the controller built from it."""
from __future__ import annotations

import copy
import dataclasses
import functools
import pathlib
import tomllib

import numpy as np

from ..core.arm import ArmModel, planar_arm, rotz, write_arm
from ..core import paths

PAPER = paths.data("scenarios", "paper.toml")
# overrides that take the sensors' noise and quantisation away (true velocities): the plant's checks
QUIET = ("sensors.force_noise=0", "sensors.moment_noise=0", "sensors.contact_noise=0",
         "sensors.encoder_counts_per_rev=0", 'sensors.velocity="true"')


class ScenarioError(ValueError):
    pass


# run.controller_scalar: the controller build of the in-process loop (core/lib.py's variants)
SCALARS = {"float": "f", "double": "d", "fixed": "q3"}


def parse_value(text: str):
    """A TOML value ('20000', '[1, 2]', 'true', '"double"'); a bare word is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_set(sc: dict, assignment: str) -> None:
    """Apply 'a.b.c=value' in place. The key must exist (typos are errors)."""
    if "=" not in assignment:
        raise ScenarioError(f"--set needs key=value, got {assignment!r}")
    key, text = assignment.split("=", 1)
    if not key.strip():
        raise ScenarioError(f"--set needs key=value, got {assignment!r}")
    parts = key.strip().split(".")
    node = sc
    for i, p in enumerate(parts[:-1]):
        if not isinstance(node.get(p), dict):
            raise ScenarioError(f"--set {key}: no section {'.'.join(parts[:i + 1])!r} in the scenario")
        node = node[p]
    leaf = parts[-1]
    if leaf not in node:
        known = ", ".join(sorted(k for k in node if not isinstance(node[k], dict)))
        raise ScenarioError(f"--set {key}: unknown key {leaf!r} (known here: {known})")
    if isinstance(node[leaf], dict):
        raise ScenarioError(f"--set {key}: {key!r} is a section, not a value")
    value = parse_value(text.strip())
    old = node[leaf]
    if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type(old) is not type(value) and not (isinstance(old, list) and isinstance(value, list)):
        raise ScenarioError(f"--set {key}: expected {type(old).__name__}, got {text!r}")
    if isinstance(old, list) and not (_shape(old) == _shape(value) or (_flat_numeric(old) and _flat_numeric(value))):
        raise ScenarioError(f"--set {key}: expected a list like {old!r}, got {text!r}")
    node[leaf] = value


def _shape(v):
    """The type skeleton of a TOML value: 'num', 'str', 'bool', ('list', element skeletons)."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (int, float)):
        return "num"
    if isinstance(v, str):
        return "str"
    if isinstance(v, list):
        return ("list", tuple(sorted({_shape(x) for x in v}, key=str)))
    if isinstance(v, dict):
        return "table"
    return type(v).__name__


def check_schema(sc: dict, ref: dict, where: str = "") -> None:
    """Every section and key of the reference scenario, with values of the same kind."""
    for k, rv in ref.items():
        name = f"{where}{k}"
        if k not in sc:
            raise ScenarioError(f"missing {'section' if isinstance(rv, dict) else 'key'} {name!r}")
        v = sc[k]
        if isinstance(rv, dict):
            if not isinstance(v, dict):
                raise ScenarioError(f"{name!r} must be a section")
            check_schema(v, rv, name + ".")
        elif _shape(v) != _shape(rv) and not (isinstance(rv, list) and isinstance(v, list) and
                                               _flat_numeric(v) and _flat_numeric(rv)):
            raise ScenarioError(f"{name!r}: expected a value like {rv!r}, got {v!r}")
    for k in sc:
        if k not in ref and not k.startswith("_"):
            raise ScenarioError(f"unknown {'section' if isinstance(sc[k], dict) else 'key'} {where}{k!r}")


def _flat_numeric(v) -> bool:
    if isinstance(v, list):
        return all(_flat_numeric(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@functools.lru_cache(maxsize=16)
def _parsed(path: str, mtime_ns: int, size: int) -> dict:
    """A TOML file parsed once per version of it (a sweep's worker loads the same scenario for every run);
    callers deep-copy it before changing anything."""
    return tomllib.loads(pathlib.Path(path).read_bytes().decode("utf-8"))


def _parse(path: pathlib.Path) -> dict:
    st = path.stat()
    return _parsed(str(path.resolve()), st.st_mtime_ns, st.st_size)


def _reference() -> dict:
    return _parse(PAPER)   # read only


def load(path=None, sets=()) -> dict:
    path = pathlib.Path(path) if path else PAPER
    try:
        sc = _parse(path)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ScenarioError(f"{path}: {e}") from e
    sc = copy.deepcopy(sc)
    check_schema(sc, _reference())
    for s in sets:
        apply_set(sc, s)
    try:
        check(sc)
        arms(sc), grasp(sc)   # the geometry must compute
    except ScenarioError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError, OverflowError) as e:
        raise ScenarioError(f"{path}: malformed value ({type(e).__name__}: {e})") from e
    sc["_path"] = str(path)
    sc["_sets"] = list(sets)
    return sc


def check(sc: dict) -> None:
    """The checks the C sides cannot make (shapes, names); ranges are checked by the plant and controller inits."""
    r = sc["run"]
    if not (r["duration"] > 0 and 0 < r["dt"] <= 0.01):
        raise ScenarioError("run.duration must be > 0 and run.dt in (0, 0.01] s")
    for k, v in sc["model_error"].items():
        if not (isinstance(v, (int, float)) and 0.1 <= v <= 10.0):
            raise ScenarioError(f"model_error.{k} must be a factor in [0.1, 10], got {v!r}")
    if not r["algorithms"] or any(a not in (1, 2, 3, 4, 5) for a in r["algorithms"]):
        raise ScenarioError(f"run.algorithms must be a list of 1..4 (the paper's) and 5 (ours: "
                            f"docs/algorithm5.md), got {r['algorithms']}")
    if r["controller_scalar"] not in SCALARS:
        raise ScenarioError("run.controller_scalar must be 'float', 'double' or 'fixed' (Q31.32, the planar3 "
                            "preset: docs/fixed-point.md)")
    n = len(sc["arms"]["lengths"])
    if len(sc["arms"]["masses"]) != n or n < 1 or n > 7:
        raise ScenarioError("arms.lengths and arms.masses must have the same length (1..7)")
    for k in ("a", "b"):
        if len(sc["arms"][k]["q0"]) != n:
            raise ScenarioError(f"arms.{k}.q0 must have {n} entries")
    if sc["sensors"]["velocity"] not in ("encoder", "true"):
        raise ScenarioError("sensors.velocity must be 'encoder' or 'true'")
    sf = sc["safety"]
    for k in ("stop_limit", "stop_sensor", "stop_link", "stop_law"):
        allowed = ("ramp", "zero") if k == "stop_law" else ("controlled", "ramp", "zero")
        if sf[k] not in allowed:
            raise ScenarioError(f"safety.{k} must be one of {', '.join(allowed)}, got {sf[k]!r}")
    ref = sc["reference"]
    if len(ref["f_env_t"]) != len(ref["f_env"]) or len(ref["waypoints"]) != len(ref["periods"]) + 1:
        raise ScenarioError("reference: f_env_t/f_env lengths differ, or waypoints != periods + 1")


# ------------------------------------------------------------------ geometry
def arms(sc: dict) -> tuple[ArmModel, ArmModel]:
    A = sc["arms"]
    out = []
    for k in ("a", "b"):
        out.append(planar_arm(A["lengths"], A["masses"], base_p=A[k]["base"], base_angle=A[k]["base_angle"],
                              radius=A["rod_radius"]))
    return out[0], out[1]


def fk(arm: ArmModel, q) -> tuple[np.ndarray, np.ndarray]:
    p, R = np.array(arm.base_p, float), np.array(arm.base_R, float)
    for i in range(arm.n):
        p = p + R @ arm.joint_p[i]
        R = R @ arm.joint_R[i] @ rotz(q[i])
    return p + R @ arm.tool_p, R @ arm.tool_R


def grasp(sc: dict):
    """The grasp from the initial end-effector poses: centre midway, x axis from wrist a to wrist b.
    Returns (obj_p, obj_R, grasp_r[2], grasp_R[2])."""
    a, b = arms(sc)
    pa, Ra = fk(a, sc["arms"]["a"]["q0"])
    pb, Rb = fk(b, sc["arms"]["b"]["q0"])
    c = 0.5 * (pa + pb)
    ab = pb - pa
    Ro = rotz(np.arctan2(ab[1], ab[0]))
    r = [Ro.T @ (pa - c), Ro.T @ (pb - c)]
    Rg = [Ro.T @ Ra, Ro.T @ Rb]
    return c, Ro, r, Rg


# ------------------------------------------------------------------ plant
def plant_params(pl, sc: dict):
    p = pl.new("dp_plant_params_t")
    a, b = arms(sc)
    me = sc["model_error"]   # the plant's truth against the controller's nominal model
    for k, arm in enumerate((a, b)):
        true_arm = dataclasses.replace(arm, mass=arm.mass * me["arm_mass"],
                                       inertia_c=arm.inertia_c * (me["arm_mass"] * me["arm_inertia"]))
        write_arm(pl, true_arm, p.arm[k])
    pp = sc["plant"]
    pl.arr(p.gravity)[:] = [*pp["gravity"], 0.0]
    o = sc["object"]
    p.obj_mass = o["mass"] * me["object_mass"]
    p.obj_izz = o["izz"] * me["object_izz"]
    _, _, r, Rg = grasp(sc)
    for k in range(2):
        pl.arr(p.grasp_r[k])[:] = r[k]
        pl.arr(p.grasp_R[k])[:] = Rg[k].ravel()
        pl.arr(p.q0[k])[: a.n] = sc["arms"]["ab"[k]]["q0"]
    pl.arr(p.contact_point)[:] = [*o["contact_point"], 0.0]
    e = sc["environment"]
    p.env_enabled = 1
    p.env_stiffness = e["stiffness"]
    p.env_damping = e["damping"]
    pl.arr(p.env_point)[:] = [0.0, e["surface_y"], 0.0]
    pl.arr(p.env_normal)[:] = [*e["normal"], 0.0]
    p.env_x_min, p.env_x_max = e["x_min"], e["x_max"]
    d = sc["disturbance"]
    pl.arr(p.fric_coulomb, (2, 7))[:, : a.n] = d["coulomb"]
    pl.arr(p.fric_viscous, (2, 7))[:, : a.n] = d["viscous"]
    p.fric_eps = d["sign_width"]
    pl.arr(p.dis_amp)[:] = d["torque_amp"]
    pl.arr(p.dis_omega)[:] = d["torque_omega"]
    pl.arr(p.dis_joint_mask, (2, 7))[:, : a.n] = np.asarray(d["torque_joints"], float)
    pl.arr(p.f_dis)[:] = [*d["object_force"], 0.0]
    p.f_dis_t0, p.f_dis_t1 = d["object_force_t"]
    s = sc["sensors"]
    p.noise_force, p.noise_moment, p.noise_contact = s["force_noise"], s["moment_noise"], s["contact_noise"]
    p.seed = int(sc["run"]["seed"])
    p.encoder_counts_per_rev = s["encoder_counts_per_rev"]
    p.velocity_from_encoder = 1 if s["velocity"] == "encoder" else 0
    p.substeps = pp["substeps"]
    p.baumgarte_omega = pp["baumgarte_omega"]
    return p


# ------------------------------------------------------------------ controller
def ctrl_params(vdc, sc: dict, algorithm: int):
    """vdc_ctrl_params_t: the paper defaults of the firmware, then every value of the scenario."""
    p = vdc.new("vdc_ctrl_params_t")
    N, NP = vdc.MAX_DOF, vdc.LINK_NP_MAX   # the build's preset (vdc_config.h)
    vdc.lib.vdc_paper_defaults(p)
    c = sc["controller"]
    p.algorithm = algorithm
    p.reference_source = 1  # VDC_REF_INTERNAL
    p.tip_wrench_ff = int(c["tip_wrench_ff"])
    p.qd_tau = c["qd_tau"]
    a, b = arms(sc)
    _, _, r, Rg = grasp(sc)
    for k, arm in enumerate((a, b)):
        arm.write_c(vdc, p.arm[k], w_min=c["w_min"], lambda_max=c["lambda_max"])
        vdc.arr(p.grasp_r[k])[:] = r[k]
        vdc.arr(p.grasp_R[k])[:] = Rg[k].ravel()
        lp, jp = p.link[k], p.joint[k]
        vdc.arr(lp.gravity)[:] = [*sc["plant"]["gravity"], 0.0]
        vdc.arr(lp.KD, (N, 6))[:] = c["K_D"]
        vdc.arr(lp.P, (N, NP))[:] = c["P"]
        write_link_theta(vdc, lp, arm.theta_planar(), c["theta_init_factor"])
        jp.n_dof = arm.n
        vdc.arr(jp.kd)[:] = c["joint_kd"]
        vdc.arr(jp.P, (N, 4))[:] = np.asarray(c["joint_P"], float)
        vdc.arr(p.tau_max, (2, N))[k] = c["tau_max"]
    write_gains(vdc, p, c, sc["run"]["dt"], 3)
    kq = vdc.arr(p.kf.q)
    kq[:] = c["kf_q_force"]
    kq[[2, 5]] = c["kf_q_moment"]
    kq[6] = c["kf_q_contact"]
    p.kf.gate = c["kf_gate"]
    vdc.arr(p.contact_n)[:] = [*sc["environment"]["normal"], 0.0]
    sf = sc["safety"]
    vdc.arr(p.safety.q_min, (2, N))[:] = -sf["q_limit"]
    vdc.arr(p.safety.q_max, (2, N))[:] = sf["q_limit"]
    vdc.arr(p.safety.qd_limit, (2, N))[:] = sf["qd_limit"]
    write_safety(vdc, p, sf, sc["sensors"], sc["object"]["mass"])
    ref = sc["reference"]
    fid = vdc.arr(p.ref_f_int_d, (2, vdc.TASK_MAX))
    fid[:] = 0.0
    fid[:, :3] = ref["f_int_d"]
    write_reference(vdc, p, ref)
    return p


# the parts of vdc_ctrl_params_t that the planar and the spatial scenario (spatial_run.ctrl_params) fill alike
def write_link_theta(vdc, lp, th, factor: float) -> None:
    """A link block's estimates: theta0 = factor * th, projected onto th -+ (|th| / 2 + 0.01), on the arm's
    links (th's rows) and the form's parameters (its columns); the rest 0."""
    sh = (vdc.MAX_DOF, vdc.LINK_NP_MAX)
    t0, tmin, tmax = vdc.arr(lp.theta0, sh), vdc.arr(lp.theta_min, sh), vdc.arr(lp.theta_max, sh)
    t0[:] = tmin[:] = tmax[:] = 0.0
    n, n_p = th.shape
    span = 0.5 * np.abs(th) + 0.01
    t0[:n, :n_p] = factor * th
    tmin[:n, :n_p] = th - span
    tmax[:n, :n_p] = th + span


def write_gains(vdc, p, c: dict, dt: float, m: int) -> None:
    """The input ranges of the wrenches, Lambda, the inner loop, the PI on m task rows and the outer loop from
    a scenario's [controller]."""
    vdc.arr(p.wrench_max)[:] = [c["wrench_max_force"]] * 3 + [c["wrench_max_moment"]] * 3
    vdc.arr(getattr(p, "lambda"))[:] = c["Lambda"]   # `lambda` is a Python keyword
    p.inner.m = p.ifc.m = m
    for f, key in ((p.inner.H, "H_d"), (p.inner.D, "D_d"), (p.inner.K, "K_d"), (p.ifc.Kp, "K_Ip"), (p.ifc.Ki, "K_Ii")):
        g = vdc.arr(f, (2, vdc.TASK_MAX))
        g[:] = c[key]
        if m == 6 and key + "_rot" in c:   # the moment rows' own value (the spatial scenario's [controller])
            g[:, 3:6] = c[key + "_rot"]
    o = p.outer
    o.H, o.K, o.alpha, o.beta, o.d0 = c["H_o"], c["K_o"], c["alpha"], c["beta"], c["d0"]
    o.dt_nominal = dt
    o.env_stiffness_max = c["env_stiffness_max"]
    o.release_rate, o.free_threshold = c["psi_release_rate"], c["free_threshold"]
    o.d_tau = c["d_tau"]
    # algorithm 5's parameters (the presets that have it, vdc_config.h: VDC_ALG5; docs/algorithm5.md); a scenario
    # without them keeps the library's defaults
    if hasattr(o, "env_forget"):
        for key in ALG5_KEYS:
            if key in c:
                setattr(o, key, c[key])


ALG5_KEYS = ("env_forget", "env_f_min", "env_k_min", "env_k_max", "env_approach", "env_fd_rate")


def write_safety(vdc, p, sf: dict, sn: dict, obj_mass: float) -> None:
    """The monitor's parameters from a scenario's [safety] and [sensors], all but its joint limits (the
    caller's: a bound per joint in the planar scenario, the URDF's range in the spatial one)."""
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
    # a channel without noise repeats its reading legitimately: no stuck check on it
    p.safety.stuck_cycles_wrench = int(sf["stuck_cycles"]) if min(sn["force_noise"], sn["moment_noise"]) > 0 else 0
    p.safety.stuck_cycles_contact = int(sf["stuck_cycles"]) if sn["contact_noise"] > 0 else 0
    p.safety.encoder_tol, p.safety.encoder_cycles = sf["encoder_tol"], int(sf["encoder_cycles"])
    p.safety.obj_mass = obj_mass   # ASSUMPTION: the payload's mass is known to the controller
    p.safety.contact_tol, p.safety.contact_cycles = sf["contact_tol"], int(sf["contact_cycles"])
    p.safety.degraded = int(sf["degraded"])


def write_reference(vdc, p, ref: dict) -> None:
    """The internal reference's cycloid (77) through ref's waypoints (2 or 3 coordinates) and the contact-force
    schedule (76)."""
    wp, T = ref["waypoints"], ref["periods"]
    p.traj.n_wp = len(wp)
    p.traj.t0 = 0.0
    w = vdc.arr(p.traj.wp, (8, 3))
    w[:] = 0.0
    w[: len(wp), : len(wp[0])] = wp
    vdc.arr(p.traj.T)[:] = 0.0
    vdc.arr(p.traj.T)[: len(T)] = T
    p.f_env_schedule.n = len(ref["f_env"])
    vdc.arr(p.f_env_schedule.t)[:] = 0.0
    vdc.arr(p.f_env_schedule.value)[:] = 0.0
    vdc.arr(p.f_env_schedule.t)[: len(ref["f_env"])] = ref["f_env_t"]
    vdc.arr(p.f_env_schedule.value)[: len(ref["f_env"])] = ref["f_env"]
    p.f_env_schedule.ramp = ref.get("f_env_ramp", 0.0)   # the spatial scenario's blend of (76)'s steps


def add_set_option(ap, help: str = "override a scenario value, KEY=VALUE (repeatable)", **kw) -> None:
    """The `--set KEY=VALUE` option of every command that runs a scenario (into `sets`, a list)."""
    ap.add_argument("--set", dest="sets", action="append", default=[], help=help, **kw)
