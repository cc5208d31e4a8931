"""The Franka Emika Panda from the `example-robot-data` wheel: its URDF loaded
with Pinocchio, the fingers locked, and the 7-joint arm turned into our arm table (ArmModel, the
table the firmware and the plant read). No number of the robot is written here: the joint
placements, masses, centres of mass, inertias and limits all come from the URDF.

    from dualarm_vdc import panda
    model = panda.model()           # Pinocchio, 7 revolute joints (the fingers' bodies merged)
    arm = panda.arm()               # ArmModel: joints, links, the flange (panda_link8) as the tool

The flange frame is the tool (the issue's box sits between the flanges). Every Panda joint turns
about its local z axis (the URDF's axis "0 0 1"), as our table requires; `arm()` checks it.
"""
from __future__ import annotations

import functools
import pathlib
import sysconfig

import numpy as np

from ..core.arm import ArmModel

URDF_REL = pathlib.Path("cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf")
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
FLANGE = "panda_link8"


def urdf_path() -> pathlib.Path:
    for base in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
        p = pathlib.Path(base) / URDF_REL
        if p.exists():
            return p
    raise FileNotFoundError(f"{URDF_REL} not found: install example-robot-data (host/requirements.txt)")


@functools.lru_cache(maxsize=None)
def model():
    """The Panda's URDF as a Pinocchio model of its 7 arm joints: every other joint (the fingers)
    locked at 0, their bodies merged into link 7 (pinocchio.buildReducedModel)."""
    import pinocchio as pin
    full = pin.buildModelFromUrdf(str(urdf_path()))
    lock = [full.getJointId(n) for n in full.names[1:] if n not in ARM_JOINTS]
    m = pin.buildReducedModel(full, lock, pin.neutral(full))
    if tuple(m.names[1:]) != ARM_JOINTS:
        raise ValueError(f"unexpected joints in the Panda URDF: {list(m.names[1:])}")
    return m


def arm(base_p=(0.0, 0.0, 0.0), base_R=np.eye(3), task_rows=(0, 1, 2, 3, 4, 5)) -> ArmModel:
    """The Panda as our arm table, mounted at (base_p, base_R) in the world."""
    m = model()
    n = m.nq
    for j in range(1, m.njoints):
        if m.joints[j].shortname() != "JointModelRZ":
            raise ValueError(f"{m.names[j]} is a {m.joints[j].shortname()}, not a revolute joint about its z axis")
    jp = np.array([m.jointPlacements[j].translation for j in range(1, n + 1)])
    jR = np.array([m.jointPlacements[j].rotation for j in range(1, n + 1)])
    mass = np.array([m.inertias[j].mass for j in range(1, n + 1)])
    com = np.array([m.inertias[j].lever for j in range(1, n + 1)])
    Ic = np.array([m.inertias[j].inertia for j in range(1, n + 1)])
    f = m.frames[m.getFrameId(FLANGE)]
    if f.parentJoint != n:
        raise ValueError(f"{FLANGE} is not on the last joint")
    tool = f.placement
    return ArmModel(joint_p=jp, joint_R=jR, mass=mass, com=com, inertia_c=Ic,
                    base_p=np.asarray(base_p, dtype=float), base_R=np.asarray(base_R, dtype=float),
                    tool_p=np.array(tool.translation), tool_R=np.array(tool.rotation), task_rows=tuple(task_rows),
                    q_min=np.array(m.lowerPositionLimit), q_max=np.array(m.upperPositionLimit))


# ---------------------------------------------------------------- two Pandas facing each other
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])   # Franka's "ready" posture


def _newton_ik(m, d, fid, target, q, q_min, q_max, tol, iters):
    import pinocchio as pin
    for _ in range(iters):
        pin.framesForwardKinematics(m, d, q)
        err = pin.log6(d.oMf[fid].actInv(target)).vector
        e = np.linalg.norm(err)
        if e < tol:
            return q
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL)
        lam2 = 1e-4 if e > 1e-4 else 1e-14   # damped far away, plain Newton near
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), err)
        step = np.abs(dq).max()
        q = np.clip(q + (dq * (0.2 / step) if step > 0.2 else dq), q_min, q_max)
    return None


def limit_fraction(arm: ArmModel, q) -> float:
    """The largest |q_i - mid_i| / half-range_i: 0 at the middle of every range, 1 at a limit."""
    mid, half = 0.5 * (arm.q_min + arm.q_max), 0.5 * (arm.q_max - arm.q_min)
    return float(np.max(np.abs(np.asarray(q) - mid) / half))


def _centre_self_motion(m, d, fid, target, q, arm: ArmModel, lo, hi, iters: int = 400):
    """Move q along the arm's self-motion (the null space of its 6 x 7 Jacobian) toward the middle of
    the joint ranges, gradient steps on sum(((q - mid) / half)^p) with p = 8 (close to the largest
    fraction, but smooth), each followed by a Newton correction back onto the target pose."""
    import pinocchio as pin
    mid, half = 0.5 * (arm.q_min + arm.q_max), 0.5 * (arm.q_max - arm.q_min)
    best, best_f = q.copy(), limit_fraction(arm, q)
    for _ in range(iters):
        u = (q - mid) / half
        grad = 8.0 * u ** 7 / half
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL)
        N = np.eye(len(q)) - np.linalg.pinv(J) @ J
        step = N @ grad
        ns = np.linalg.norm(step)
        if ns < 1e-12:
            break
        q2 = _newton_ik(m, d, fid, target, np.clip(q - 0.02 * step / ns, lo, hi), lo, hi, 1e-12, 50)
        if q2 is None:
            break
        f2 = limit_fraction(arm, q2)
        if f2 >= best_f - 1e-9:
            break
        q, best, best_f = q2, q2.copy(), f2
    return best


def solve_ik(arm: ArmModel, target, seeds: int = 24, tol: float = 1e-12, iters: int = 300, margin: float = 0.1):
    """q (within the joint limits less `margin`) with the tool frame of `arm` at the SE3 `target`:
    damped Newton on log6 of the pose error, projected on the limits, from Franka's ready posture and
    `seeds` deterministic random postures. The arm has one joint more than the task, so each solution
    is then moved along its self-motion toward the middle of the joint ranges (_centre_self_motion);
    of the solutions, the one with the smallest largest limit fraction (limit_fraction). Raises if
    none converges."""
    m = arm.pinocchio((0.0, 0.0, -9.81))
    d = m.createData()
    fid = m.getFrameId("ee")
    lo, hi = arm.q_min + margin, arm.q_max - margin
    rng = np.random.default_rng(0)
    best, best_f = None, np.inf
    for q0 in [READY] + [rng.uniform(lo, hi) for _ in range(seeds)]:
        q = _newton_ik(m, d, fid, target, np.clip(np.array(q0, dtype=float), lo, hi), lo, hi, tol, iters)
        if q is not None:
            q = _centre_self_motion(m, d, fid, target, q, arm, lo, hi)
            f = limit_fraction(arm, q)
            if f < best_f:
                best, best_f = q, f
    if best is None:
        raise ValueError("no IK solution within the joint limits")
    return best


def dual_setup(separation: float = 1.2, box_width: float = 0.3, height: float = 0.5):
    """Two Pandas on the x axis facing each other (bases at x = -+separation / 2, arm b turned by pi
    about z), their flanges on the two faces of a box of width box_width centred at (0, 0, height),
    each flange's z axis (the tool axis) pointing into the box, its x axis up. Returns
    (arm_a, arm_b, q_a, q_b, box_centre); the grasp poses are reached to 1e-12 by solve_ik. The three
    lengths are ASSUMPTIONs of the dual-Panda scenario, not Franka's."""
    import pinocchio as pin
    a = arm(base_p=(-separation / 2, 0.0, 0.0))
    b = arm(base_p=(separation / 2, 0.0, 0.0), base_R=np.diag([-1.0, -1.0, 1.0]))
    centre = np.array([0.0, 0.0, height])
    # columns: the flange's x, y, z in the world
    Ra = np.column_stack([(0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0)])
    Rb = np.column_stack([(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)])
    qa = solve_ik(a, pin.SE3(Ra, centre - np.array([box_width / 2, 0.0, 0.0])))
    qb = solve_ik(b, pin.SE3(Rb, centre + np.array([box_width / 2, 0.0, 0.0])))
    return a, b, qa, qb, centre
