"""The Franka Research 3 as our arm table, from the URDF of the robot and the end effector it reports.

    m = fr3.model(ee)                     # Pinocchio: the 7 arm joints, the end effector's inertia in link 7
    arm = fr3.arm(ee, base_p, base_R)     # ArmModel: the tool frame is the end effector's (the TCP)

`ee` (EndEffector) is what a Franka reports in its state: the end effector's mass `m_ee` [kg], its centre
of mass in the flange frame `F_x_Cee` [m], its inertia about that centre `I_ee` (column-major 3 x 3)
[kg m^2] and the flange-to-EE transform `F_T_EE` (column-major 4 x 4). The URDF is the FR3's that
franky-sim serves (`franky_sim.urdf.URDF_PATH`). pylibfranka 0.21.3 does not expose libfranka's
`Robot::getRobotModel()`, so the URDF is not fetched from the robot over the network; that it is the one
the robot serves is checked against the robot's own model (`Robot.load_model()`: mass matrix, gravity,
Coriolis, zero Jacobian) in tests/python/test_franka_model.py. No number of the robot is written here.
"""
from __future__ import annotations

import dataclasses
import functools
import pathlib

import numpy as np

from ..core.arm import ArmModel

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FLANGE = "link8"


@dataclasses.dataclass(frozen=True)
class EndEffector:
    m_ee: float
    F_x_Cee: tuple            # (3,) [m]
    I_ee: tuple               # (9,) column-major [kg m^2]
    F_T_EE: tuple             # (16,) column-major

    @classmethod
    def of_state(cls, st) -> "EndEffector":
        """From a libfranka RobotState (pylibfranka)."""
        return cls(float(st.m_ee), tuple(map(float, st.F_x_Cee)), tuple(map(float, st.I_ee)),
                   tuple(map(float, st.F_T_EE)))

    def flange_to_ee(self) -> np.ndarray:
        return np.array(self.F_T_EE, float).reshape(4, 4, order="F")


def urdf_path() -> pathlib.Path:
    from franky_sim.urdf import URDF_PATH
    return pathlib.Path(URDF_PATH)


@functools.lru_cache(maxsize=None)
def _bare():
    import pinocchio as pin
    m = pin.buildModelFromUrdf(str(urdf_path()))
    if tuple(m.names[1:]) != ARM_JOINTS:
        raise ValueError(f"unexpected joints in the FR3 URDF: {list(m.names[1:])}")
    return m


def model(ee: EndEffector | None = None):
    """The FR3's URDF as a Pinocchio model, the end effector's inertia added to link 7 at the flange, as
    libfranka's model does (a copy; the URDF's own model is cached)."""
    import pinocchio as pin
    m = _bare().copy()
    if ee is not None and ee.m_ee > 0:
        f = m.frames[m.getFrameId(FLANGE)]
        Y = pin.Inertia(ee.m_ee, np.array(ee.F_x_Cee), np.array(ee.I_ee).reshape(3, 3, order="F"))
        m.inertias[f.parentJoint] = m.inertias[f.parentJoint] + f.placement.act(Y)
    return m


def arm(ee: EndEffector, base_p=(0.0, 0.0, 0.0), base_R=np.eye(3), task_rows=(0, 1, 2, 3, 4, 5),
        q_min=None, q_max=None) -> ArmModel:
    """The FR3 with its end effector as our arm table, mounted at (base_p, base_R) in the world; the tool is
    the end-effector frame (flange * F_T_EE). q_min, q_max: joint ranges other than the URDF's."""
    import pinocchio as pin
    m = model(ee)
    n = m.nq
    for j in range(1, m.njoints):
        if m.joints[j].shortname() != "JointModelRZ":
            raise ValueError(f"{m.names[j]} is a {m.joints[j].shortname()}, not a revolute joint about its z axis")
    f = m.frames[m.getFrameId(FLANGE)]
    if f.parentJoint != n:
        raise ValueError(f"{FLANGE} is not on the last joint")
    T = ee.flange_to_ee()
    tool = f.placement * pin.SE3(T[:3, :3], T[:3, 3])
    return ArmModel(joint_p=np.array([m.jointPlacements[j].translation for j in range(1, n + 1)]),
                    joint_R=np.array([m.jointPlacements[j].rotation for j in range(1, n + 1)]),
                    mass=np.array([m.inertias[j].mass for j in range(1, n + 1)]),
                    com=np.array([m.inertias[j].lever for j in range(1, n + 1)]),
                    inertia_c=np.array([m.inertias[j].inertia for j in range(1, n + 1)]),
                    base_p=np.asarray(base_p, dtype=float), base_R=np.asarray(base_R, dtype=float),
                    tool_p=np.array(tool.translation), tool_R=np.array(tool.rotation), task_rows=tuple(task_rows),
                    q_min=np.array(m.lowerPositionLimit if q_min is None else q_min, float),
                    q_max=np.array(m.upperPositionLimit if q_max is None else q_max, float))
