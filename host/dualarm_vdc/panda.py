"""The Franka Emika Panda from the `example-robot-data` wheel (issue 14, item 1): its URDF loaded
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

from .arm import ArmModel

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
    import pinocchio as pin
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
    assert isinstance(tool, pin.SE3)
    return ArmModel(joint_p=jp, joint_R=jR, mass=mass, com=com, inertia_c=Ic,
                    base_p=np.asarray(base_p, dtype=float), base_R=np.asarray(base_R, dtype=float),
                    tool_p=np.array(tool.translation), tool_R=np.array(tool.rotation), task_rows=tuple(task_rows),
                    q_min=np.array(m.lowerPositionLimit), q_max=np.array(m.upperPositionLimit))
