"""An MJCF model of the same closed chain, for MuJoCo as an independent
oracle (tests) and for the benchmark.

Two planar arms of hinge joints about z, the object on a planar
(slide x, slide y, hinge z) base, the grasp as two weld equalities, the wall
spring (50) applied as an explicit force (xfrc_applied) before every MuJoCo
step, contacts disabled. Friction (79) is left out (MuJoCo's joint friction
is a different model); (80) and (81) are applied as qfrc_applied / xfrc_applied.
"""
from __future__ import annotations

import numpy as np

from . import scenario as S
from ..core.arm import ArmModel


def _quat(R) -> np.ndarray:
    """Rotation matrix -> MuJoCo quaternion (w, x, y, z)."""
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


def _f(v) -> str:
    return " ".join(f"{x:.17g}" for x in np.ravel(v))


def fullinertia(I) -> str:
    """MJCF's fullinertia of a symmetric 3 x 3 inertia: Ixx Iyy Izz Ixy Ixz Iyz."""
    return _f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def arm_xml(arm: ArmModel, name: str) -> tuple[str, str]:
    open_tags, close_tags = [], []
    for i in range(arm.n):
        pos, R = arm.joint_p[i], arm.joint_R[i]
        if i == 0:
            pos = arm.base_p + arm.base_R @ pos
            R = arm.base_R @ R
        I = arm.inertia_c[i]
        open_tags.append(
            f'<body name="{name}{i + 1}" pos="{_f(pos)}" quat="{_f(_quat(R))}">'
            f'<joint name="{name}_j{i + 1}" type="hinge" axis="0 0 1"/>'
            f'<inertial pos="{_f(arm.com[i])}" mass="{arm.mass[i]:.17g}" '
            f'fullinertia="{fullinertia(I)}"/>')
        close_tags.append("</body>")
    return "".join(open_tags), "".join(close_tags)


def weld_xml(arm: ArmModel, name: str, body: str, r, Rg) -> str:
    """The grasp of arm `name` as a weld between its last link and `body`, whose frame holds the end-effector
    at (r, Rg): the body's frame in the last link's frame is T_link->ee * T_ee->body, T_ee->body = (Rg, r)^-1."""
    R_eo, p_eo = Rg.T, -Rg.T @ r
    R_lo, p_lo = arm.tool_R @ R_eo, arm.tool_p + arm.tool_R @ p_eo
    return (f'<weld body1="{name}{arm.n}" body2="{body}" relpose="{_f(p_lo)} {_f(_quat(R_lo))}" '
            f'solref="0.002 1" solimp="0.999 0.9999 0.0001"/>')


def mjcf(sc: dict, timestep: float = 2.5e-4) -> str:
    a, b = S.arms(sc)
    c, Ro, r, Rg = S.grasp(sc)
    o = sc["object"]
    g = sc["plant"]["gravity"]
    parts = []
    for arm, name in ((a, "a"), (b, "b")):
        op, cl = arm_xml(arm, name)
        parts.append(op + cl)
    welds = [weld_xml(arm, name, "object", r[k], Rg[k]) for k, (arm, name) in enumerate(((a, "a"), (b, "b")))]
    phi0 = np.arctan2(Ro[1, 0], Ro[0, 0])
    return f"""<mujoco model="dualarm-vdc closed chain">
  <option timestep="{timestep}" gravity="{g[0]} {g[1]} 0" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <worldbody>
    {parts[0]}
    {parts[1]}
    <body name="object" pos="{c[0]:.17g} {c[1]:.17g} 0" euler="0 0 {phi0:.17g}">
      <joint name="obj_x" type="slide" axis="1 0 0"/>
      <joint name="obj_y" type="slide" axis="0 1 0"/>
      <joint name="obj_phi" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{o['mass']}" diaginertia="{o['izz']} {o['izz']} {o['izz']}"/>
    </body>
  </worldbody>
  <equality>
    {welds[0]}
    {welds[1]}
  </equality>
</mujoco>
"""


class MjPlant:
    """MuJoCo twin of the plant: step(tau) advances one control period."""

    def __init__(self, sc: dict, dt: float = 1e-3, substeps: int = 4):
        import mujoco
        self.mj = mujoco
        self.sc = sc
        self.dt, self.sub = dt, substeps
        self.model = mujoco.MjModel.from_xml_string(mjcf(sc, dt / substeps))
        self.data = mujoco.MjData(self.model)
        a, _ = S.arms(sc)
        self.n = a.n
        self.data.qpos[: self.n] = sc["arms"]["a"]["q0"]
        self.data.qpos[self.n: 2 * self.n] = sc["arms"]["b"]["q0"]
        mujoco.mj_forward(self.model, self.data)
        self.obj = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "object")
        e = sc["environment"]
        self.K, self.Dw = e["stiffness"], e["damping"]
        self.y_w, self.nrm = e["surface_y"], np.array([*e["normal"], 0.0])
        self.x_lo, self.x_hi = e["x_min"], e["x_max"]
        d = sc["disturbance"]
        self.dis_amp, self.dis_w = d["torque_amp"], d["torque_omega"]
        self.dis_mask = np.asarray(d["torque_joints"], float)
        self.f_dis, self.f_dis_t = np.array([*d["object_force"], 0.0]), d["object_force_t"]
        self.t = 0.0
        self.f_contact = 0.0

    def object_pose(self):
        i = self.obj
        return self.data.xpos[i].copy(), self.data.xmat[i].reshape(3, 3).copy()

    def _contact(self):
        p, _ = self.object_pose()     # contact point = centre (scenario contact_point = 0)
        v = self.data.qvel[2 * self.n: 2 * self.n + 2]
        delta = (p[1] - self.y_w) * self.nrm[1] + (p[0] - 0.0) * self.nrm[0] * 0.0
        delta = float(np.dot(p - np.array([0.0, self.y_w, 0.0]), self.nrm))
        if delta > 0 and self.x_lo <= p[0] <= self.x_hi:
            return max(0.0, self.K * delta + self.Dw * float(np.dot([*v, 0.0], self.nrm)))
        return 0.0

    def step(self, tau):
        d = self.data
        for s in range(self.sub):
            t = self.t + s * self.dt / self.sub
            dis = self.dis_amp[0] * np.sin(self.dis_w[0] * t) + self.dis_amp[1] * np.sin(self.dis_w[1] * t)
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[: self.n] = np.asarray(tau[0]) + self.dis_mask[0] * dis
            d.qfrc_applied[self.n: 2 * self.n] = np.asarray(tau[1]) + self.dis_mask[1] * dis
            f = self._contact()
            F = -f * self.nrm + (self.f_dis if self.f_dis_t[0] <= t < self.f_dis_t[1] else 0.0)
            d.xfrc_applied[self.obj, :3] = F
            d.xfrc_applied[self.obj, 3:] = 0.0
            self.mj.mj_step(self.model, d)
        self.t += self.dt
        self.f_contact = self._contact()

    def q(self):
        return self.data.qpos[: 2 * self.n].reshape(2, self.n).copy()

    def qd(self):
        return self.data.qvel[: 2 * self.n].reshape(2, self.n).copy()


def _ee_jacobian(M: MjPlant, k: int, arm: ArmModel) -> np.ndarray:
    """(3 x n) planar Jacobian (v_x, v_y, w_z) of arm k's end-effector origin, from MuJoCo."""
    mj = M.mj
    body = mj.mj_name2id(M.model, mj.mjtObj.mjOBJ_BODY, f"{'ab'[k]}{arm.n}")
    R = M.data.xmat[body].reshape(3, 3)
    point = M.data.xpos[body] + R @ arm.tool_p
    jp, jr = np.zeros((3, M.model.nv)), np.zeros((3, M.model.nv))
    mj.mj_jac(M.model, M.data, jp, jr, point, body)
    cols = slice(k * M.n, (k + 1) * M.n)
    return np.vstack([jp[0, cols], jp[1, cols], jr[2, cols]])


def measure(M: MjPlant) -> dict:
    """Sensor readings without noise: q, qd, and the wrench each end-effector
    exerts on the object from the weld's generalised constraint forces,
    qfrc_constraint = J_k^T lambda_k (lambda: the object's wrench on the arm)."""
    M.mj.mj_forward(M.model, M.data)
    arms = S.arms(M.sc)
    W = np.zeros((2, 6))
    for k in range(2):
        J = _ee_jacobian(M, k, arms[k])
        lam = np.linalg.solve(J.T, M.data.qfrc_constraint[k * M.n:(k + 1) * M.n])
        W[k, [0, 1, 5]] = -lam
    return {"q": M.q(), "qd": M.qd(), "wrench": W, "f_contact": M._contact()}
