"""Arm models: the parameter table the firmware reads, its inertial
parameters in both VDC forms, and an independent Pinocchio model of the
same arm (the oracle of the tests)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass
class ArmModel:
    """A serial arm of revolute joints about local z (see vdc_kin.h)."""
    joint_p: np.ndarray                 # (n, 3) origin of joint i in frame i-1 [m]
    joint_R: np.ndarray                 # (n, 3, 3)
    mass: np.ndarray                    # (n,) [kg]
    com: np.ndarray                     # (n, 3) centre of mass in link frame i [m]
    inertia_c: np.ndarray               # (n, 3, 3) inertia about the COM, link axes [kg m^2]
    base_p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    tool_p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tool_R: np.ndarray = field(default_factory=lambda: np.eye(3))
    task_rows: tuple = (0, 1, 5)
    q_min: np.ndarray | None = None
    q_max: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.mass)

    # ---------------------------------------------------------- parameters
    def inertia_origin(self, i: int) -> np.ndarray:
        """Inertia of link i about its frame origin [kg m^2] (parallel axes)."""
        c = self.com[i]
        return self.inertia_c[i] + self.mass[i] * (c @ c * np.eye(3) - np.outer(c, c))

    def theta_spatial(self) -> np.ndarray:
        """(n, 10): [m, m c_x, m c_y, m c_z, Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the origin."""
        out = np.zeros((self.n, 10))
        for i in range(self.n):
            I = self.inertia_origin(i)
            out[i] = [self.mass[i], *(self.mass[i] * self.com[i]),
                      I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        return out

    def theta_planar(self) -> np.ndarray:
        """(n, 4): [m, m c_x, m c_y, Izz about the origin]."""
        ts = self.theta_spatial()
        return ts[:, [0, 1, 2, 6]]

    # ---------------------------------------------------------- C structs
    def write_c(self, vdc, p, w_min: float, lambda_max: float) -> None:
        """Fill a vdc_arm_params_t. w_min and lambda_max: the damped least squares' threshold and damping (a
        scenario's [controller] w_min and lambda_max, or the table's defaults: params.default)."""
        n = self.n
        p.n_dof = n
        p.m = len(self.task_rows)
        for j, r in enumerate(self.task_rows):
            p.task_rows[j] = r
        vdc.arr(p.base_p)[:] = self.base_p
        vdc.arr(p.base_R)[:] = np.asarray(self.base_R).ravel()
        vdc.arr(p.tool_p)[:] = self.tool_p
        vdc.arr(p.tool_R)[:] = np.asarray(self.tool_R).ravel()
        jp = vdc.arr(p.joint_p, (vdc.MAX_DOF, 3))
        jR = vdc.arr(p.joint_R, (vdc.MAX_DOF, 9))
        jp[:n] = self.joint_p
        jR[:n] = np.asarray(self.joint_R).reshape(n, 9)
        qmin = self.q_min if self.q_min is not None else -2 * np.pi * np.ones(n)
        qmax = self.q_max if self.q_max is not None else 2 * np.pi * np.ones(n)
        vdc.arr(p.q_min)[:n] = qmin
        vdc.arr(p.q_max)[:n] = qmax
        p.w_min = w_min
        p.lambda_max = lambda_max

    # ---------------------------------------------------------- Pinocchio
    def pinocchio(self, gravity=(0.0, -9.8, 0.0)):
        """An independent Pinocchio model of the same arm (joints RZ)."""
        import pinocchio as pin
        model = pin.Model()
        model.gravity.linear = np.asarray(gravity, dtype=float)
        parent = 0
        for i in range(self.n):
            M = pin.SE3(np.asarray(self.joint_R[i]), np.asarray(self.joint_p[i], dtype=float))
            if i == 0:
                M = pin.SE3(np.asarray(self.base_R), np.asarray(self.base_p, dtype=float)) * M
            parent = model.addJoint(parent, pin.JointModelRZ(), M, f"j{i + 1}")
            model.appendBodyToJoint(parent, pin.Inertia(float(self.mass[i]), np.asarray(self.com[i], float),
                                                        np.asarray(self.inertia_c[i], float)), pin.SE3.Identity())
        model.addFrame(pin.Frame("ee", parent, 0, pin.SE3(np.asarray(self.tool_R), np.asarray(self.tool_p, float)),
                                 pin.FrameType.OP_FRAME))
        return model


def rod_link(mass: float, length: float, radius: float = 0.03):
    """A uniform rod along the link's x axis: (mass, com, inertia about the com)."""
    I = np.diag([0.5 * mass * radius**2,
                 mass * (3 * radius**2 + length**2) / 12.0,
                 mass * (3 * radius**2 + length**2) / 12.0])
    return mass, np.array([length / 2.0, 0.0, 0.0]), I


def planar_arm(lengths, masses, base_p=(0.0, 0.0), base_angle=0.0, radius=0.03) -> ArmModel:
    """A planar arm in the world x-y plane; link i of length l_i along its x axis."""
    n = len(lengths)
    joint_p = np.zeros((n, 3))
    for i in range(1, n):
        joint_p[i, 0] = lengths[i - 1]
    links = [rod_link(m, l, radius) for m, l in zip(masses, lengths)]
    return ArmModel(joint_p=joint_p, joint_R=np.stack([np.eye(3)] * n),
                    mass=np.array([l[0] for l in links]), com=np.stack([l[1] for l in links]),
                    inertia_c=np.stack([l[2] for l in links]),
                    base_p=np.array([base_p[0], base_p[1], 0.0]), base_R=rotz(base_angle),
                    tool_p=np.array([lengths[-1], 0.0, 0.0]), task_rows=(0, 1, 5))


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_spatial_arm(rng, n: int = 6) -> ArmModel:
    """A random spatial arm with general (non-diagonal) link inertias."""
    joint_p = rng.uniform(-0.4, 0.4, size=(n, 3))
    joint_R = np.stack([random_rotation(rng) for _ in range(n)])
    mass = rng.uniform(0.5, 5.0, size=n)
    com = rng.uniform(-0.2, 0.2, size=(n, 3))
    inertia = []
    for _ in range(n):
        R = random_rotation(rng)
        d = rng.uniform(0.01, 0.2, size=3)
        # principal moments that satisfy the triangle inequality
        d = np.array([d[0] + d[1], d[1] + d[2], d[0] + d[2]])
        inertia.append(R @ np.diag(d) @ R.T)
    return ArmModel(joint_p=joint_p, joint_R=joint_R, mass=mass, com=com, inertia_c=np.stack(inertia),
                    base_p=rng.uniform(-1, 1, size=3), base_R=random_rotation(rng),
                    tool_p=rng.uniform(-0.2, 0.2, size=3), tool_R=random_rotation(rng),
                    task_rows=(0, 1, 2, 3, 4, 5))


def write_arm(pl, arm: ArmModel, a) -> None:
    """Fill a dp_arm_t of the plant library pl (plant.PlantLib) from an ArmModel (the same table the
    firmware reads)."""
    n = arm.n
    max_dof = len(pl.arr(a.mass))
    a.n_dof = n
    pl.arr(a.base_p)[:] = arm.base_p
    pl.arr(a.base_R)[:] = np.asarray(arm.base_R).ravel()
    pl.arr(a.tool_p)[:] = arm.tool_p
    pl.arr(a.tool_R)[:] = np.asarray(arm.tool_R).ravel()
    pl.arr(a.joint_p, (max_dof, 3))[:n] = arm.joint_p
    pl.arr(a.joint_R, (max_dof, 9))[:n] = np.asarray(arm.joint_R).reshape(n, 9)
    pl.arr(a.mass)[:n] = arm.mass
    pl.arr(a.com, (max_dof, 3))[:n] = arm.com
    pl.arr(a.inertia_c, (max_dof, 9))[:n] = np.asarray(arm.inertia_c).reshape(n, 9)
