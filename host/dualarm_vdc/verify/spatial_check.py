"""Cross-checks of the spatial closed chain against Pinocchio's constrained
dynamics: the same two Pandas (built here from the URDF model, not from our arm table), the box as a
free-flyer, one 6-D rigid constraint model per grasp (`pin.RigidConstraintModel(CONTACT_6D)`), solved
by `pin.constraintDynamics`.

The states are consistent with the grasps (the chain's positions and velocities satisfy both
constraints), so the Baumgarte terms vanish and both sides solve the same acceleration-level problem:
    dualarm-vdc dual-panda-check           # prints the largest differences over 50 states
"""
from __future__ import annotations

import json
import sys

import numpy as np

from ..model import panda
from ..model import spatial_plant as sp


def pinocchio_model(s: sp.DualSetup, gravity=(0.0, 0.0, -9.81)):
    """(model, flange joint ids, flange placements, box joint id): two copies of the URDF's reduced
    Panda on their bases, then the box on a free-flyer joint."""
    import pinocchio as pin
    m0 = panda.model()
    fl = m0.frames[m0.getFrameId(panda.FLANGE)]
    model = pin.Model()
    model.gravity.linear = np.asarray(gravity, dtype=float)
    tips = []
    for tag, arm in (("a", s.arm_a), ("b", s.arm_b)):
        parent = 0
        for j in range(1, m0.njoints):
            M = m0.jointPlacements[j]
            if j == 1:
                M = pin.SE3(np.asarray(arm.base_R, dtype=float), np.asarray(arm.base_p, dtype=float)) * M
            parent = model.addJoint(parent, pin.JointModelRZ(), M, f"{tag}_{m0.names[j]}")
            model.appendBodyToJoint(parent, m0.inertias[j], pin.SE3.Identity())
        tips.append(parent)
    box = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "box")
    model.appendBodyToJoint(box, pin.Inertia(float(s.box_mass), np.zeros(3), np.asarray(s.box_inertia_c, float)),
                            pin.SE3.Identity())
    return model, tips, [fl.placement, fl.placement], box


def constraint_models(model, tips, flange, box, s: sp.DualSetup):
    import pinocchio as pin
    cms = pin.StdVec_RigidConstraintModel()
    for k in range(2):
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, tips[k], flange[k], box,
                                      pin.SE3(np.asarray(s.grasp_R[k]), np.asarray(s.grasp_p[k])),
                                      pin.ReferenceFrame.LOCAL)
        bp = cm.m_baumgarte_parameters   # no Baumgarte terms (the states are consistent)
        bp.Kp = 0.0
        bp.Kd = 0.0
        cm.setBaumgarteCorrectorParameters(bp)
        cms.append(cm)
    return cms


def _quat_R(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _R_quat(R):
    import pinocchio as pin
    q = pin.Quaternion(R)   # coeffs x y z w
    c = q.coeffs()
    return np.array([c[3], c[0], c[1], c[2]])


def consistent_state(s: sp.DualSetup, rng, pos=0.05, ang=0.3, vel=0.3, wvel=0.6, qd_null=0.5):
    """A state of the chain near the setup's: the box moved by up to `pos` [m] and turned by up to
    `ang` [rad], each arm's joints by Newton from the setup's onto its grasp (to 1e-13), a random box
    twist and each arm's joint rates mapping onto it plus a random self-motion. Returns
    (x in dp_spatial's layout, box R, its p)."""
    import pinocchio as pin
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = pin.exp3(axis * rng.uniform(-ang, ang)) @ s.box_R
    p = s.box_p + rng.uniform(-pos, pos, size=3)
    v, w = rng.uniform(-vel, vel, size=3), rng.uniform(-wvel, wvel, size=3)
    qs, qds = [], []
    for k, (arm, q0) in enumerate(((s.arm_a, s.q_a), (s.arm_b, s.q_b))):
        m = arm.pinocchio((0.0, 0.0, -9.81))
        d = m.createData()
        fid = m.getFrameId("ee")
        target = pin.SE3(R @ s.grasp_R[k], p + R @ s.grasp_p[k])
        q = np.array(q0, dtype=float)
        for _ in range(100):
            pin.framesForwardKinematics(m, d, q)
            err = pin.log6(d.oMf[fid].actInv(target)).vector
            if np.linalg.norm(err) < 1e-13:
                break
            J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL)
            q = q + np.linalg.pinv(J) @ err
        else:
            raise RuntimeError("consistent_state: no IK convergence")
        pin.framesForwardKinematics(m, d, q)
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)   # [v; w] of the flange origin, world
        r = R @ s.grasp_p[k]
        twist = np.concatenate([v + np.cross(w, r), w])
        Jp = np.linalg.pinv(J)
        N = np.eye(arm.n) - Jp @ J
        qds.append(Jp @ twist + N @ rng.uniform(-qd_null, qd_null, size=arm.n))
        qs.append(q)
    x = np.concatenate([qs[0], qs[1], p, _R_quat(R), qds[0], qds[1], v, w])
    return x, R, p


def compare(s: sp.DualSetup, n_states: int = 50, seed: int = 0, with_contact: bool = True) -> dict:
    """Our chain (Baumgarte off) against pin.constraintDynamics on n_states consistent states with
    random torques; with_contact: the table 1 cm into the box's travel, so that about half the states
    press it (the table's wrench enters Pinocchio as the box joint's generalised force, computed
    here from the contact law). Returns the largest absolute differences."""
    import pinocchio as pin
    rng = np.random.default_rng(seed)
    table = s.box_p[2] - s.box_size[2] / 2 + (0.01 if with_contact else -1.0)
    k_env, d_env = 5e4, 200.0
    p = sp.params(s, table_height=table, stiffness=k_env, damping=d_env, baumgarte=0.0)
    pl = sp.SpatialPlant(p)
    model, tips, flange, box = pinocchio_model(s)
    data = model.createData()
    cms = constraint_models(model, tips, flange, box, s)
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-14, 0.0, 1)
    err_qdd = err_box = err_lam = 0.0
    contacts = 0
    c_box = np.array([0.0, 0.0, -s.box_size[2] / 2])
    for _ in range(n_states):
        x, R, pbox = consistent_state(s, rng)
        tau = rng.uniform(-20.0, 20.0, size=(2, 7))
        qdd, acc_o, lam = pl.evaluate(x, tau)
        # Pinocchio: q = [arm a, arm b, box (p, quat x y z w)], v = [.., .., box v, w in the box frame]
        v_w, w_w = x[35:38], x[38:41]
        qpin = np.concatenate([x[:14], pbox, x[18:21], x[17:18]])
        vpin = np.concatenate([x[21:35], R.T @ v_w, R.T @ w_w])
        taupin = np.concatenate([tau[0], tau[1], np.zeros(6)])
        # the table's force at the contact point, as our contact law (50) gives it
        rc = R @ c_box
        delta = -(pbox[2] + rc[2] - table)
        if delta > 0:
            vc = v_w + np.cross(w_w, rc)
            fmag = max(0.0, k_env * delta + d_env * (-vc[2]))
            F = np.array([0.0, 0.0, fmag])
            taupin[14:17] += R.T @ F
            taupin[17:20] += R.T @ np.cross(rc, F)
            contacts += 1
        ddq = pin.constraintDynamics(model, data, qpin, vpin, taupin, cms, cds, prox)
        err_qdd = max(err_qdd, float(np.max(np.abs(ddq[:14] - qdd))))
        # the box: classical acceleration of its centre, world = R (vdot_local + w_local x v_local)
        a_pin = R @ (ddq[14:17] + np.cross(R.T @ w_w, R.T @ v_w))
        wd_pin = R @ ddq[17:20]
        err_box = max(err_box, float(np.max(np.abs(np.concatenate([a_pin, wd_pin]) - acc_o))))
        # lambda: Pinocchio's contact wrench in the flange frame (LOCAL), on arm k's flange from the box;
        # ours, the same wrench in world axes at the flange origin
        pin.framesForwardKinematics(model, data, qpin)
        for k in range(2):
            oMf = data.oMi[tips[k]] * flange[k]
            lam_loc = cds[k].contact_force.vector   # the contact wrench, LOCAL (pin 4.1, host/requirements.txt)
            ours = np.concatenate([oMf.rotation @ lam_loc[:3], oMf.rotation @ lam_loc[3:]])
            err_lam = max(err_lam, float(np.max(np.abs(ours - lam[6 * k:6 * k + 6]))))
    return {"states": n_states, "states_in_contact": contacts, "pinocchio_max_abs_error_qdd": err_qdd,
            "pinocchio_max_abs_error_box_acc": err_box, "pinocchio_max_abs_error_lambda": err_lam}




# ------------------------------------------------------------------ MuJoCo over the whole scenario
def mjcf(s: sp.DualSetup, gravity, timestep: float) -> str:
    """The two arms (the table's joints, links and inertias), the box on a free joint, the grasps as
    weld equalities, contacts off: the table's spring is applied as a force (MjSpatial.step)."""
    from ..model.mujoco_model import _f, _quat, arm_xml, fullinertia, weld_xml
    parts = ["".join(arm_xml(arm, name)) for arm, name in ((s.arm_a, "a"), (s.arm_b, "b"))]
    welds = [weld_xml(arm, name, "box", s.grasp_p[k], s.grasp_R[k])
             for k, (arm, name) in enumerate(((s.arm_a, "a"), (s.arm_b, "b")))]
    return f"""<mujoco model="dualarm-vdc spatial closed chain">
  <option timestep="{timestep}" gravity="{_f(gravity)}" integrator="RK4"><flag contact="disable"/></option>
  <worldbody>
    {parts[0]}
    {parts[1]}
    <body name="box" pos="{_f(s.box_p)}" quat="{_f(_quat(s.box_R))}">
      <freejoint name="box"/>
      <inertial pos="0 0 0" mass="{s.box_mass:.17g}" fullinertia="{fullinertia(s.box_inertia_c)}"/>
    </body>
  </worldbody>
  <equality>{welds[0]}{welds[1]}</equality>
</mujoco>
"""


class MjSpatial:
    """MuJoCo twin of the spatial plant: the same disturbances (80)-(81), the table's spring (50) at the
    box's contact point as xfrc_applied; friction (79) left out (MuJoCo's is another model)."""

    def __init__(self, sc: dict, s: sp.DualSetup, dt: float = 1e-3, substeps: int = 4):
        import mujoco
        self.mj, self.s, self.dt, self.sub = mujoco, s, dt, substeps
        self.model = mujoco.MjModel.from_xml_string(mjcf(s, sc["plant"]["gravity"], dt / substeps))
        self.data = mujoco.MjData(self.model)
        self.n = s.arm_a.n
        self.data.qpos[:self.n], self.data.qpos[self.n:2 * self.n] = s.q_a, s.q_b
        mujoco.mj_forward(self.model, self.data)
        self.box = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "box")
        self.tips = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{c}{self.n}") for c in "ab"]
        e, d = sc["environment"], sc["disturbance"]
        self.K, self.D, self.z_w, self.nrm = e["stiffness"], e["damping"], e["table_z"], np.asarray(e["normal"], float)
        self.c_box = np.array([0.0, 0.0, -s.box_size[2] / 2])
        self.dis_amp, self.dis_w = d["torque_amp"], d["torque_omega"]
        self.f_dis, self.f_dis_t = np.asarray(d["object_force"], float), d["object_force_t"]
        self.t = 0.0

    def hold(self, tau) -> None:
        """The torques tau (2, 7) on the joints before the first step (spatial_run.make_plant's "holding" start):
        measure() then sees the welds under them."""
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[:self.n] = np.asarray(tau[0][:self.n])
        self.data.qfrc_applied[self.n:2 * self.n] = np.asarray(tau[1][:self.n])

    def box_pose(self):
        return self.data.xpos[self.box].copy(), self.data.xmat[self.box].reshape(3, 3).copy()

    def _contact(self):
        p, R = self.box_pose()
        rc = R @ self.c_box
        delta = float(np.dot(p + rc - np.array([0.0, 0.0, self.z_w]), self.nrm))
        if delta <= 0.0:
            return 0.0, rc
        # the free joint's qvel: linear velocity in world axes, angular in the body's
        v = self.data.qvel[2 * self.n:2 * self.n + 3]
        w = R @ self.data.qvel[2 * self.n + 3:2 * self.n + 6]
        return max(0.0, self.K * delta + self.D * float(np.dot(v + np.cross(w, rc), self.nrm))), rc

    def step(self, tau):
        d = self.data
        for i in range(self.sub):
            t = self.t + i * self.dt / self.sub
            dis = self.dis_amp[0] * np.sin(self.dis_w[0] * t) + self.dis_amp[1] * np.sin(self.dis_w[1] * t)
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[:self.n] = np.asarray(tau[0][:self.n]) + dis
            d.qfrc_applied[self.n:2 * self.n] = np.asarray(tau[1][:self.n]) + dis
            f, rc = self._contact()
            F = -f * self.nrm + (self.f_dis if self.f_dis_t[0] <= t < self.f_dis_t[1] else 0.0)
            d.xfrc_applied[self.box, :3] = F
            d.xfrc_applied[self.box, 3:] = np.cross(rc, -f * self.nrm)
            self.mj.mj_step(self.model, d)
        self.t += self.dt

    def measure(self) -> dict:
        """q, qd and the wrench each end-effector exerts on the box, from the welds' generalised forces
        (qfrc_constraint = J_k^T lambda_k on arm k's joints), without noise."""
        mj, d = self.mj, self.data
        mj.mj_forward(self.model, d)
        W = np.zeros((2, 6))
        arms = (self.s.arm_a, self.s.arm_b)
        for k in range(2):
            R = d.xmat[self.tips[k]].reshape(3, 3)
            point = d.xpos[self.tips[k]] + R @ arms[k].tool_p
            jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
            mj.mj_jac(self.model, d, jp, jr, point, self.tips[k])
            cols = slice(k * self.n, (k + 1) * self.n)
            J = np.vstack([jp[:, cols], jr[:, cols]])
            lam = np.linalg.lstsq(J.T, d.qfrc_constraint[cols], rcond=None)[0]
            W[k] = -lam
        q = d.qpos[:2 * self.n].reshape(2, self.n).copy()
        qd = d.qvel[:2 * self.n].reshape(2, self.n).copy()
        return {"q": q, "qd": qd, "wrench": W, "f_contact": self._contact()[0]}


QUIET = ("sensors.force_noise=0.0", "sensors.moment_noise=0.0", "sensors.contact_noise=0.0",
         "sensors.encoder_counts_per_rev=0", 'sensors.velocity="true"', "disturbance.coulomb=0.0",
         "disturbance.viscous=0.0")


def compare_mujoco(sc: dict, cycles: int | None = None, algorithm: int = 1) -> dict:
    """The whole scenario (noise and friction off, as MuJoCo cannot share them), each plant under its own
    copy of the controller (double build): the largest difference of the box's position and orientation,
    and the RMS difference of the contact force."""
    from ..core import lib as vdclib
    from ..model import spatial_run as sr
    s = sr.setup(sc)
    vdc = vdclib.load("d")
    P, Mj = sr.make_plant(sc, s), MjSpatial(sc, s, sc["run"]["dt"])
    if P.held is not None:             # the holding start: the twin starts under the same torques
        Mj.hold(P.held)
    ctrls = [sr.Controller(vdc, sr.ctrl_params(vdc, sc, algorithm, s)) for _ in range(2)]
    dt = sc["run"]["dt"]
    n = cycles if cycles is not None else int(round(sc["run"]["duration"] / dt))
    dp = dR = 0.0
    df2, faults = 0.0, 0
    for i in range(n):
        ours, gt, theirs = P.measure(), P.truth(), Mj.measure()
        taus = []
        for ctl, mm in zip(ctrls, (ours, theirs)):
            faults += ctl.step(i, mm, dt, diag=False) != 0
            taus.append(ctl.tau.astype(float))
        pm, Rm = Mj.box_pose()
        dp = max(dp, float(np.linalg.norm(pm - gt["obj_p"])))
        A = Rm @ gt["obj_R"].T
        dR = max(dR, float(np.degrees(np.arccos(np.clip(0.5 * (np.trace(A) - 1.0), -1.0, 1.0)))))
        df2 += (theirs["f_contact"] - gt["f_contact"]) ** 2
        P.step(taus[0], dt)
        Mj.step(taus[1])
    return {"cycles": n, "controller_faults": int(faults), "mujoco_object_position_max_diff_m": dp,
            "mujoco_object_orientation_max_diff_deg": dR, "mujoco_contact_force_rms_diff_N": float(np.sqrt(df2 / n))}


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(description="the dual-Panda plant against Pinocchio's constrained dynamics over "
                                 "random states (and, with --mujoco, against MuJoCo over the whole scenario)")
    ap.add_argument("--mujoco", action="store_true", help="also run the scenario's MuJoCo comparison")
    args = ap.parse_args(argv)
    s = sp.dual_panda_setup()
    r = compare(s)
    if args.mujoco:
        from ..model import spatial_run
        r.update(compare_mujoco(spatial_run.load(sets=list(QUIET))))
    print(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
