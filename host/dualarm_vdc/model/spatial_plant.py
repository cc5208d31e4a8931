"""The spatial closed chain (host/plant/dp_spatial.h) from Python: two arms in 3-D,
the free box they hold by rigid 6-D grasps, the compliant table.

    from dualarm_vdc import spatial_plant as sp
    setup = sp.dual_panda_setup()               # two Pandas facing each other, the box between them
    pl = sp.SpatialPlant(sp.params(setup))
    pl.step(tau, 1e-3); gt = pl.truth()

The declarations come from the header through the preprocessor (as plant.py does), so the two sides
cannot drift.
"""
from __future__ import annotations

import dataclasses
import functools

import cffi
import numpy as np

from . import plant as _plant
from ..core.arm import ArmModel
from ..core import paths
MAX_DOF = _plant.MAX_DOF


class SpatialLib(_plant.PlantLib):
    def __init__(self):
        self.ffi = cffi.FFI()
        self.ffi.cdef(_plant._strip_stdint(paths.cdef("dp_spatial")))
        self.lib = self.ffi.dlopen(str(paths.compiled("libdp_plant.so")))


@functools.lru_cache(maxsize=None)
def load() -> SpatialLib:
    return SpatialLib()


@dataclasses.dataclass
class DualSetup:
    """Two arms, their initial joints and the box they hold (the box frame's pose at the start)."""
    arm_a: ArmModel
    arm_b: ArmModel
    q_a: np.ndarray
    q_b: np.ndarray
    box_p: np.ndarray                 # the box's centre [m]
    box_R: np.ndarray
    box_mass: float
    box_inertia_c: np.ndarray         # about the centre, box axes [kg m^2]
    grasp_p: np.ndarray               # (2, 3): end-effector k's origin in the box frame [m]
    grasp_R: np.ndarray               # (2, 3, 3)
    box_size: np.ndarray              # (3,) edge lengths [m]


def box_inertia(mass: float, size) -> np.ndarray:
    """A solid cuboid's inertia about its centre [kg m^2]."""
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def dual_panda_setup(separation: float = 1.2, box_size=(0.3, 0.2, 0.2), height: float = 0.5,
                     box_mass: float = 2.0) -> DualSetup:
    """panda.dual_setup's two Pandas with a solid box of `box_size` and `box_mass` between the
    flanges (every number an ASSUMPTION of the scenario, docs/spatial.md); the box frame is
    world-aligned at the start."""
    from . import panda
    a, b, qa, qb, centre = panda.dual_setup(separation, box_size[0], height)
    ka, kb = a.pinocchio((0.0, 0.0, -9.81)), b.pinocchio((0.0, 0.0, -9.81))
    poses = []
    for arm_model, q in ((ka, qa), (kb, qb)):
        import pinocchio as pin
        d = arm_model.createData()
        pin.framesForwardKinematics(arm_model, d, q)
        poses.append(d.oMf[arm_model.getFrameId("ee")])
    box_R = np.eye(3)
    gp = np.array([box_R.T @ (P.translation - centre) for P in poses])
    gR = np.array([box_R.T @ P.rotation for P in poses])
    return DualSetup(a, b, qa, qb, centre, box_R, box_mass, box_inertia(box_mass, box_size), gp, gR,
                     np.asarray(box_size, dtype=float))


def params(s: DualSetup, gravity=(0.0, 0.0, -9.81), table_height: float | None = None, stiffness: float = 5e4,
           damping: float = 0.0, substeps: int = 2, baumgarte: float = 50.0, **extra):
    """A dp_spatial_params_t for the setup: the table's surface at table_height (default: the box's
    bottom face, just touching), its normal -z (into the table); the contact point the centre of the
    box's bottom face. Extra keyword arguments set fields of the struct by name."""
    L = load()
    p = L.new("dp_spatial_params_t")
    for k, arm in enumerate((s.arm_a, s.arm_b)):
        _plant.write_arm(L, arm, p.arm[k])
        L.arr(p.grasp_p[k])[:] = s.grasp_p[k]
        L.arr(p.grasp_R[k])[:] = s.grasp_R[k].ravel()
        L.arr(p.q0[k])[:arm.n] = (s.q_a, s.q_b)[k]
    L.arr(p.gravity)[:] = gravity
    p.obj_mass = s.box_mass
    L.arr(p.obj_inertia_c)[:] = s.box_inertia_c.ravel()
    L.arr(p.contact_point)[:] = (0.0, 0.0, -s.box_size[2] / 2)
    p.env_enabled = 1
    p.env_stiffness = stiffness
    p.env_damping = damping
    h = s.box_p[2] - s.box_size[2] / 2 if table_height is None else table_height
    L.arr(p.env_point)[:] = (0.0, 0.0, h)
    L.arr(p.env_normal)[:] = (0.0, 0.0, -1.0)
    p.fric_eps = 0.01
    p.substeps = substeps
    p.baumgarte_omega = baumgarte
    p.seed = 1
    for name, v in extra.items():
        setattr(p, name, v)
    return p


class SpatialPlant:
    def __init__(self, p):
        self.L = load()
        self.p = p
        out = self.L.ffi.new("dp_spatial_t **")
        st = self.L.lib.dp_spatial_create(p, out)
        if st != 0:
            raise ValueError(f"dp_spatial_create: {self.L.status_str(st)}")
        self.h = self.L.ffi.gc(out[0], self.L.lib.dp_spatial_destroy)
        self.n = (p.arm[0].n_dof, p.arm[1].n_dof)
        self.nx = self.L.lib.dp_spatial_state(self.h, self.L.ffi.NULL)
        self.held = None   # the torques hold() set before the first step, if any

    def state(self) -> np.ndarray:
        x = np.zeros(self.nx)
        self.L.lib.dp_spatial_state(self.h, self.L.ffi.cast("double *", x.ctypes.data))
        return x

    def set_state(self, x) -> None:
        x = np.ascontiguousarray(x, dtype=float)
        st = self.L.lib.dp_spatial_set_state(self.h, self.L.ffi.cast("double *", x.ctypes.data))
        if st != 0:
            raise ValueError(self.L.status_str(st))

    def _tau_c(self, tau):
        t = self.L.ffi.new("double[2][7]")
        a = np.frombuffer(self.L.ffi.buffer(t), dtype=np.float64).reshape(2, 7)
        a[0, :self.n[0]] = tau[0][:self.n[0]]
        a[1, :self.n[1]] = tau[1][:self.n[1]]
        return t

    def step(self, tau, dt: float = 1e-3) -> None:
        st = self.L.lib.dp_spatial_step(self.h, self._tau_c(tau), dt)
        if st != 0:
            raise RuntimeError(f"dp_spatial_step: {self.L.status_str(st)}")

    def hold(self, tau) -> None:
        """Hold the torques tau (2, 7) at the current state and time, without a step (dp_spatial_hold)."""
        st = self.L.lib.dp_spatial_hold(self.h, self._tau_c(tau))
        if st != 0:
            raise ValueError(f"dp_spatial_hold: {self.L.status_str(st)}")
        self.held = np.array(tau, float)

    def evaluate(self, x, tau, t: float = 0.0):
        """(qdd (n_a + n_b,), acc_o [a_o; wd_o] world (6,), lambda (12,)) at state x."""
        x = np.ascontiguousarray(x, dtype=float)
        qdd, acc, lam = np.zeros(sum(self.n)), np.zeros(6), np.zeros(12)
        c = lambda a: self.L.ffi.cast("double *", a.ctypes.data)
        st = self.L.lib.dp_spatial_evaluate(self.h, t, c(x), self._tau_c(tau), c(qdd), c(acc), c(lam))
        if st != 0:
            raise RuntimeError(f"dp_spatial_evaluate: {self.L.status_str(st)}")
        return qdd, acc, lam

    def truth(self) -> dict:
        gt = self.L.new("dp_truth_t")
        self.L.lib.dp_spatial_truth(self.h, gt)
        a = self.L.arr
        return {"t": gt.t, "q": a(gt.q, (2, 7)).copy(), "qd": a(gt.qd, (2, 7)).copy(),
                "obj_p": a(gt.obj_p).copy(), "obj_R": a(gt.obj_R, (3, 3)).copy(), "obj_v": a(gt.obj_v).copy(),
                "obj_w": a(gt.obj_w).copy(), "wrench": a(gt.wrench, (2, 6)).copy(), "f_contact": gt.f_contact,
                "penetration": gt.penetration, "violation_pos": gt.violation_pos,
                "violation_rot": gt.violation_rot, "energy": gt.energy,
                "tau_disturbance": a(gt.tau_disturbance, (2, 7)).copy(), "f_disturbance": a(gt.f_disturbance).copy()}

    def measure(self) -> dict:
        m = self.L.new("dp_meas_t")
        self.L.lib.dp_spatial_measure(self.h, m)
        a = self.L.arr
        return {"t": m.t, "q": a(m.q, (2, 7)).copy(), "qd": a(m.qd, (2, 7)).copy(),
                "wrench": a(m.wrench, (2, 6)).copy(), "f_contact": m.f_contact}
