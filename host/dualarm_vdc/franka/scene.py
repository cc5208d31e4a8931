"""The cell's world around the two FR3s of franky-sim: the box they hold, the table it is pressed onto,
the paper's disturbances, the wrist force-torque sensors and the table's load cell, and the ground truth.

    setup = scene.cell_setup(sc)                  # bases, the grasp posture (IK), the box's pose
    sim = MujocoSimulator(); scene = Scene(sc, setup, sim)   # adds the arms and the box to the MJCF
    ... SimulationServer(sim) starts the simulation ...
    scene.start()                                 # welds the box to the hands, registers the callbacks

The model (docs/franka.md, "The cell"):
- arm a's base at (-separation / 2, 0, 0), arm b's at (+separation / 2, 0, 0) turned by pi about z; both
  start in the posture that puts each end-effector frame (the TCP the robot reports, flange * F_T_EE) on a
  face of the box, its z axis into the box, its x axis up (panda.solve_ik on the FR3's URDF);
- the box: a free solid cuboid welded (MuJoCo weld equalities) to the two hands at the TCPs. It collides
  with nothing: the grasp is the welds, and the table is a force (next);
- the table: F_c = -(K delta + D delta') n at the centre of the box's bottom face while
  delta = (p_c - p_w).n > 0, never pulling, no friction (the paper's (50) in 3-D, as the spatial plant);
- (79) joint friction -coulomb tanh(qd / sign_width) - viscous qd and (80) sum amp_j sin(omega_j t) on
  every joint, added to the torques the robot applies; (81) a force on the box's centre while t0 <= t < t1.
  The FR3's MJCF adds its own joint friction (frictionloss), damping and armature, which the URDF lacks;
- the wrist sensors: the wrench the box exerts on each hand, at the TCP, in TCP axes (the tool load an
  ATI sensor reports), plus noise; the table's load cell: |F_c| plus noise.
The ground truth of each physics step is taken after the step at the new state (mj_forward with the
forces of that state): joints, the box's pose and twist, the true wrist wrenches (the welds' constraint
forces on the box), the contact force and the penetration.
"""
from __future__ import annotations

import dataclasses
import time
import xml.etree.ElementTree as ET

import numpy as np

from . import fr3

TCP_SITE = "tcp"


@dataclasses.dataclass
class CellSetup:
    arms: tuple                      # (ArmModel a, ArmModel b): URDF + end effector, with their bases
    q0: np.ndarray                   # (2, 7) the grasp posture
    box_p: np.ndarray                # (3,) the box's centre at the start [m]
    box_R: np.ndarray                # (3, 3)
    box_size: np.ndarray             # (3,) [m]
    box_mass: float
    tcp: np.ndarray                  # (2, 4, 4) the TCPs at q0 (world)
    ee: fr3.EndEffector
    q_min: np.ndarray                # (7,) the joint ranges of the cell's FR3 (its MJCF) [rad]
    q_max: np.ndarray


def mjcf_ranges():
    """(q_min, q_max) of the seven arm joints in franky-sim's FR3 MJCF: the robot's ranges in the cell."""
    from franky_sim import mujoco_simulator as ms
    root = ET.parse(ms._XML_PATH).getroot()
    lo, hi = np.zeros(7), np.zeros(7)
    for j in root.iter("joint"):
        name = j.get("name", "")
        if name.startswith("fr3_joint"):
            i = int(name[-1]) - 1
            lo[i], hi[i] = map(float, j.get("range").split())
    return lo, hi


def franky_end_effector() -> fr3.EndEffector:
    """The end effector franky-sim's robots report (its RobotParameters' defaults: the Franka Hand)."""
    import pinocchio as pin
    from franky_sim.base_simulator import RobotParameters
    rp = RobotParameters()
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*rp.ee_tcp_rpy)
    T[:3, 3] = rp.ee_tcp_xyz
    return fr3.EndEffector(rp.ee_mass, tuple(rp.ee_com), tuple(rp.ee_inertia), tuple(T.ravel(order="F")))


def cell_setup(sc: dict) -> CellSetup:
    """The cell's geometry from the scenario: the bases, the box, and the grasp posture by IK on the URDF
    within the cell's joint ranges."""
    import pinocchio as pin
    from ..model import panda
    r, o = sc["robot"], sc["object"]
    ee = franky_end_effector()
    lo, hi = mjcf_ranges()
    sep, size, h = float(r["separation"]), np.asarray(o["size"], float), float(r["height"])
    a = fr3.arm(ee, base_p=(-sep / 2, 0.0, 0.0), q_min=lo, q_max=hi)
    b = fr3.arm(ee, base_p=(sep / 2, 0.0, 0.0), base_R=np.diag([-1.0, -1.0, 1.0]), q_min=lo, q_max=hi)
    centre = np.array([0.0, 0.0, h])
    Ra = np.column_stack([(0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0)])
    Rb = np.column_stack([(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)])
    qa = panda.solve_ik(a, pin.SE3(Ra, centre - np.array([size[0] / 2, 0.0, 0.0])))
    qb = panda.solve_ik(b, pin.SE3(Rb, centre + np.array([size[0] / 2, 0.0, 0.0])))
    tcp = []
    for arm, q in ((a, qa), (b, qb)):
        m = arm.pinocchio((0.0, 0.0, -9.81))
        d = m.createData()
        pin.framesForwardKinematics(m, d, q)
        tcp.append(d.oMf[m.getFrameId("ee")].homogeneous)
    return CellSetup((a, b), np.array([qa, qb]), centre, np.eye(3), size, float(o["mass"]), np.array(tcp), ee, lo, hi)


def _quat_wxyz(R) -> np.ndarray:
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, float).ravel())
    return q


class Scene:
    """The box, the table and the disturbances in a franky-sim MujocoSimulator, and the sensors' readings
    and the ground truth of its physics steps."""

    def __init__(self, sc: dict, setup: CellSetup, sim):
        self.sc, self.s, self.sim = sc, setup, sim
        e, d, sn = sc["environment"], sc["disturbance"], sc["sensors"]
        self.K, self.D = float(e["stiffness"]), float(e["damping"])
        self.n_env = np.asarray(e["normal"], float)
        self.p_env = np.array([0.0, 0.0, float(e["table_z"])])
        self.coulomb, self.viscous, self.eps = float(d["coulomb"]), float(d["viscous"]), float(d["sign_width"])
        self.amp, self.omega = np.asarray(d["torque_amp"], float), np.asarray(d["torque_omega"], float)
        self.f_dis = np.asarray(d["object_force"], float)
        self.f_dis_t = tuple(float(v) for v in d["object_force_t"])
        self.noise = (float(sn["force_noise"]), float(sn["moment_noise"]), float(sn["contact_noise"]))
        self.rng = np.random.default_rng(int(sc["run"]["seed"]))
        self.contact_point = np.array([0.0, 0.0, -setup.box_size[2] / 2])
        self.robots = []
        for k in range(2):
            rob = sim.add_robot(initial_q=tuple(setup.q0[k]), position=tuple(setup.arms[k].base_p))
            body = sim.worldbody[-1]
            body.set("quat", " ".join(f"{v:.17g}" for v in _quat_wxyz(setup.arms[k].base_R)))
            self.robots.append(rob)
        box = ET.SubElement(sim.worldbody, "body", name="box", pos=" ".join(map(repr, setup.box_p.tolist())))
        ET.SubElement(box, "freejoint", name="box_free")
        ET.SubElement(box, "geom", name="box_geom", type="box", size=" ".join(repr(float(v) / 2) for v in setup.box_size),
                      mass=repr(setup.box_mass), contype="0", conaffinity="0", rgba="0.8 0.6 0.3 1")
        top = float(e["table_z"])
        ET.SubElement(sim.worldbody, "geom", name="table", type="box", pos=f"0 0 {top - 0.02}",
                      size="0.4 0.4 0.02", contype="0", conaffinity="0", rgba="0.5 0.5 0.5 0.5")
        eq = sim.scene.find("equality")
        for k in range(2):
            ET.SubElement(eq, "weld", name=f"grasp{k}", body1=f"robot{k}_hand", body2="box", active="false",
                          solref="0.002 1", solimp="0.95 0.99 0.001")   # stiff: a rigid grasp, stable at 1 ms
        self.steps = 0
        self.jumps = []                  # (step, t, (2, 6) passive_jump, (3, 3) box_R) at each edge of (81)
        self.log = {key: [] for key in ("step", "t", "q", "qd", "box_p", "box_R", "box_v", "box_w", "wrench",
                                        "f_contact", "penetration", "weld_err", "tau_robot", "contacts", "limits", "wall")}

    # ------------------------------------------------------------ after the simulation has started
    def start(self) -> None:
        """Weld the box to the hands at its start pose, put the arms and the box at rest at the start, and
        register the callbacks (franky-sim has run its warm-up by now, with the welds off)."""
        import mujoco
        sim, s = self.sim, self.s
        m, d = sim.model, sim.data
        m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        cell = self.sc.get("cell", {})
        m.dof_frictionloss[:] *= float(cell.get("joint_friction", 1.0))
        m.dof_armature[:] *= float(cell.get("armature", 1.0))
        self.box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "box")
        jnt = m.body_jntadr[self.box]
        self.box_qpos, self.box_dof = m.jnt_qposadr[jnt], m.jnt_dofadr[jnt]
        self.hands = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"robot{k}_hand") for k in range(2)]
        self.welds = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"grasp{k}") for k in range(2)]
        for rob in self.robots:
            for a, q in zip(rob._qpos_addrs, rob.initial_q):
                d.qpos[a] = q
        d.qpos[self.box_qpos:self.box_qpos + 3] = s.box_p
        d.qpos[self.box_qpos + 3:self.box_qpos + 7] = _quat_wxyz(s.box_R)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.hand_tcp = []
        for k in range(2):
            Rh, ph = d.xmat[self.hands[k]].reshape(3, 3), d.xpos[self.hands[k]]
            # the TCP in the hand's frame: from the URDF's TCP at q0 and MuJoCo's hand there
            self.hand_tcp.append((Rh.T @ s.tcp[k][:3, :3], Rh.T @ (s.tcp[k][:3, 3] - ph)))
            rel_p = Rh.T @ (s.box_p - ph)
            rel_R = Rh.T @ s.box_R
            m.eq_data[self.welds[k], 0:3] = 0.0                    # the weld's point: the box's centre
            m.eq_data[self.welds[k], 3:6] = rel_p
            m.eq_data[self.welds[k], 6:10] = _quat_wxyz(rel_R)
            m.eq_data[self.welds[k], 10] = 1.0
            d.eq_active[self.welds[k]] = 1
        mujoco.mj_forward(m, d)
        sim.register_pre_step_callback(lambda _sim: self.apply())
        sim.register_post_step_callback(lambda _sim: self.after_step())
        self.apply()
        mujoco.mj_forward(m, d)
        self.record()

    def _joint_state(self):
        d = self.sim.data
        q = np.array([[d.qpos[a] for a in rob._qpos_addrs] for rob in self.robots])
        qd = np.array([[d.qvel[a] for a in rob._dof_addrs] for rob in self.robots])
        return q, qd

    def _box(self):
        d = self.sim.data
        p = d.xpos[self.box].copy()
        R = d.xmat[self.box].reshape(3, 3).copy()
        v = d.qvel[self.box_dof:self.box_dof + 3].copy()            # world, of the centre
        w = R @ d.qvel[self.box_dof + 3:self.box_dof + 6]            # the free joint's is in box axes
        return p, R, v, w

    def contact(self, p, R, v, w):
        """(F_c (3,) world, delta [m]): the table's force on the box at its contact point."""
        pc = p + R @ self.contact_point
        delta = float((pc - self.p_env) @ self.n_env)
        if delta <= 0.0:
            return np.zeros(3), delta
        vc = v + np.cross(w, pc - p)
        mag = self.K * delta + self.D * float(vc @ self.n_env)
        return (-max(mag, 0.0)) * self.n_env, delta

    def apply(self, flip_disturbance: bool = False) -> None:
        """The forces of the present state: (79) and (80) on the joints, over the torques the robots apply;
        the table and (81) on the box (with flip_disturbance, (81) as it is not at this time)."""
        d = self.sim.data
        t = float(d.time)
        _, qd = self._joint_state()
        tau_dis = float(self.amp @ np.sin(self.omega * t))
        for k, rob in enumerate(self.robots):
            fr = -self.coulomb * np.tanh(qd[k] / self.eps) - self.viscous * qd[k]
            for i, a in enumerate(rob._dof_addrs):
                d.qfrc_applied[a] = rob._applied_torques[i] + fr[i] + tau_dis
        p, R, v, w = self._box()
        Fc, _ = self.contact(p, R, v, w)
        on = (self.f_dis_t[0] <= t < self.f_dis_t[1]) != flip_disturbance
        F = Fc + (self.f_dis if on else 0.0)
        pc = p + R @ self.contact_point
        d.xfrc_applied[self.box, :3] = F
        d.xfrc_applied[self.box, 3:] = np.cross(pc - d.xipos[self.box], Fc)

    def after_step(self) -> None:
        import mujoco
        self.steps += 1
        mujoco.mj_kinematics(self.sim.model, self.sim.data)   # the step left xpos and xmat at its start
        self.apply()
        mujoco.mj_forward(self.sim.model, self.sim.data)
        self.record()
        t = float(self.sim.data.time)
        if len(self.jumps) < len(self.f_dis_t) and t >= self.f_dis_t[len(self.jumps)] - 1e-9:
            self.jumps.append((self.steps, t, self.passive_jump(), self._box()[1]))

    def passive_jump(self) -> np.ndarray:
        """(2, 6): what (81)'s edge alone does to the wrenches the hands exert on the box (weld_wrenches), at
        the first step at or after the edge: the wrenches at this state and these torques less those with
        (81) as it was before the edge. The simulation is left as it was (the forces re-applied, mj_forward
        again, which depends only on the state and the forces)."""
        import mujoco
        m, d = self.sim.model, self.sim.data
        W = self.weld_wrenches()
        self.apply(flip_disturbance=True)
        mujoco.mj_forward(m, d)
        W_before = self.weld_wrenches()
        self.apply()
        mujoco.mj_forward(m, d)
        return W - W_before

    def weld_wrenches(self) -> np.ndarray:
        """(2, 6): the wrench each hand exerts on the box through its weld, world axes, at the TCP
        ([force; moment]): J^T f of the weld's constraint rows on the box's free joint."""
        import mujoco
        m, d = self.sim.model, self.sim.data
        nv = m.nv
        J = d.efc_J[:d.nefc * nv].reshape(d.nefc, nv)
        p, R, _, _ = self._box()
        out = np.zeros((2, 6))
        for k, eid in enumerate(self.welds):
            rows = np.nonzero((d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                              & (d.efc_id[:d.nefc] == eid))[0]
            g = J[rows][:, self.box_dof:self.box_dof + 6].T @ d.efc_force[rows]
            F, M_c = g[:3], R @ g[3:]                              # at the box's centre
            p_tcp = self.tcp_world(k)[1]
            out[k, :3], out[k, 3:] = F, M_c + np.cross(p - p_tcp, F)
        return out

    def tcp_world(self, k: int):
        d = self.sim.data
        Rh, ph = d.xmat[self.hands[k]].reshape(3, 3), d.xpos[self.hands[k]]
        R_ht, p_ht = self.hand_tcp[k]
        return Rh @ R_ht, ph + Rh @ p_ht

    def record(self) -> None:
        import mujoco
        d = self.sim.data
        q, qd = self._joint_state()
        p, R, v, w = self._box()
        Fc, delta = self.contact(p, R, v, w)
        W = self.weld_wrenches()
        err = []
        for k in range(2):
            Rt, pt = self.tcp_world(k)
            err.append(np.linalg.norm(pt - (p + R @ (self.s.box_R.T @ (self.s.tcp[k][:3, 3] - self.s.box_p)))))
        L = self.log
        L["step"].append(self.steps)
        L["wall"].append(time.monotonic())           # CLOCK_MONOTONIC, the same in every process
        L["t"].append(float(d.time))
        L["q"].append(q)
        L["qd"].append(qd)
        L["box_p"].append(p)
        L["box_R"].append(R)
        L["box_v"].append(v)
        L["box_w"].append(w)
        L["wrench"].append(W)
        L["f_contact"].append(float(np.linalg.norm(Fc)))
        L["penetration"].append(delta)
        L["weld_err"].append(max(err))
        L["tau_robot"].append(np.array([rob._applied_torques for rob in self.robots]))
        L["contacts"].append(int(d.ncon))          # MuJoCo's contacts: the robots' links, fingers, ground
        L["limits"].append(int(np.count_nonzero(d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)))
        self.last = (W, float(np.linalg.norm(Fc)))

    # ------------------------------------------------------------ the sensors
    def readings(self):
        """The sensors at the present step: ((2, 6) each wrist's reading, the load cell's): the wrench the
        box exerts on hand k in its TCP axes at the TCP, and |F_c|, each plus Gaussian noise."""
        W, fc = self.last
        out = np.zeros((2, 6))
        sf, sm, sc = self.noise
        for k in range(2):
            Rt, _ = self.tcp_world(k)
            out[k, :3] = Rt.T @ (-W[k, :3]) + sf * self.rng.standard_normal(3)
            out[k, 3:] = Rt.T @ (-W[k, 3:]) + sm * self.rng.standard_normal(3)
        return out, fc + sc * self.rng.standard_normal()

    def truth_arrays(self) -> dict:
        out = {k: np.asarray(v) for k, v in self.log.items()}
        out["jump_step"] = np.array([j[0] for j in self.jumps], np.int64)
        out["jump_t"] = np.array([j[1] for j in self.jumps], float)
        out["jump"] = np.array([j[2] for j in self.jumps], float).reshape(-1, 2, 6)
        out["jump_R"] = np.array([j[3] for j in self.jumps], float).reshape(-1, 3, 3)
        return out
