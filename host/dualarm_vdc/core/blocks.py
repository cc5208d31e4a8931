"""numpy-facing wrappers of the controller blocks (one call per block)."""
from __future__ import annotations

import numpy as np

from . import params
from .arm import ArmModel


class Kin:
    """Kinematics of one arm through the C library."""

    def __init__(self, vdc, arm: ArmModel, w_min: float | None = None, lambda_max: float | None = None):
        """w_min, lambda_max: the damped least squares' (None: the table's defaults)."""
        self.vdc, self.arm = vdc, arm
        self.p = vdc.new("vdc_arm_params_t")
        arm.write_c(vdc, self.p, params.default("arm.w_min") if w_min is None else w_min,
                    params.default("arm.lambda_max") if lambda_max is None else lambda_max)
        st = vdc.lib.vdc_kin_init(self.p)
        if st != 0:
            raise ValueError(vdc.status_str(st))
        self.s = vdc.new("vdc_kin_state_t")

    def step(self, q, qd=None):
        v = self.vdc
        n = self.arm.n
        qd = np.zeros(n) if qd is None else qd
        v.lib.vdc_kin_step(self.p, v.carr(q), v.carr(qd), self.s)
        return dict(pe=v.arr(self.s.pe).astype(float).copy(),
                    Re=v.arr(self.s.Re, (3, 3)).astype(float).copy(),
                    J=v.arr(self.s.J, (6, 7))[:, :n].astype(float).copy(),
                    Jdot=v.arr(self.s.Jdot, (6, 7))[:, :n].astype(float).copy(),
                    ve=v.arr(self.s.ve).astype(float).copy(), w=float(self.s.w))

    def solve(self, x):
        v = self.vdc
        out = v.carr(np.zeros(self.arm.n))
        dls = v.ffi.new("int *")
        st = v.lib.vdc_kin_solve(self.p, self.s, v.carr(x), out, dls)
        return st, v.arr(out).astype(float).copy(), bool(dls[0])


class Link:
    """VDC link dynamics of one arm (lines 1-14)."""

    def __init__(self, vdc, arm: ArmModel, form: str = "planar", theta=None, KD=0.0, P=0.0, adapt=False,
                 gravity=(0.0, -9.8, 0.0), bounds=None):
        self.vdc, self.arm = vdc, arm
        self.kin = Kin(vdc, arm)
        self.form = 0 if form == "planar" else 1
        npar = 4 if self.form == 0 else 10
        if theta is None:
            theta = arm.theta_planar() if self.form == 0 else arm.theta_spatial()
        self.p = vdc.new("vdc_link_params_t")
        p = self.p
        p.form = self.form
        p.adapt = 1 if adapt else 0
        vdc.arr(p.gravity)[:] = gravity
        n = arm.n
        vdc.arr(p.KD, (7, 6))[:n] = KD
        vdc.arr(p.P, (7, 10))[:n, :npar] = P
        vdc.arr(p.theta0, (7, 10))[:n, :npar] = theta
        if bounds is None:
            lo, hi = theta - 0.5 * np.abs(theta) - 0.01, theta + 0.5 * np.abs(theta) + 0.01
        else:
            lo, hi = bounds
        vdc.arr(p.theta_min, (7, 10))[:n, :npar] = lo
        vdc.arr(p.theta_max, (7, 10))[:n, :npar] = hi
        self.s = vdc.new("vdc_link_state_t")
        st = vdc.lib.vdc_link_init(p, self.kin.p, self.s)
        if st != 0:
            raise ValueError(vdc.status_str(st))

    def step(self, q, qd, qd_r, qdd_r, F_tip=None, dt=1e-3):
        v = self.vdc
        self.kin.step(q, qd)
        tau = v.carr(np.zeros(self.arm.n))
        ftip = v.ffi.NULL if F_tip is None else v.carr(F_tip)
        st = v.lib.vdc_link_step(self.p, self.kin.p, self.kin.s, v.carr(qd), v.carr(qd_r), v.carr(qdd_r),
                                 ftip, dt, self.s, tau)
        if st != 0:
            raise RuntimeError(v.status_str(st))
        return v.arr(tau).astype(float).copy()

    @property
    def theta(self):
        npar = 4 if self.form == 0 else 10
        return self.vdc.arr(self.s.theta, (7, 10))[: self.arm.n, :npar].astype(float).copy()


def fsep(vdc, Joa, Job, F):
    m = Joa.shape[0]
    FE = vdc.carr(np.zeros(2 * m))
    FI = vdc.carr(np.zeros(2 * m))
    st = vdc.lib.vdc_fsep_step(m, vdc.carr(Joa), vdc.carr(Job), vdc.carr(F), FE, FI)
    if st != 0:
        raise RuntimeError(vdc.status_str(st))
    return vdc.arr(FE).astype(float).copy(), vdc.arr(FI).astype(float).copy()


def object_jacobian(vdc, rows, R_obj, r_k):
    m = len(rows)
    Jo = vdc.carr(np.zeros(m * m))
    vdc.lib.vdc_object_jacobian(vdc.ffi.new("uint8_t[]", list(rows)), m, vdc.carr(R_obj), vdc.carr(r_k), Jo)
    return vdc.arr(Jo).astype(float).reshape(m, m).copy()


class Ctrl:
    """The whole control cycle (vdc_ctrl_step) with the paper's defaults,
    optionally modified by `modify(vdc, params)` before init."""

    def __init__(self, vdc, algorithm: int = 1, modify=None):
        self.vdc = vdc
        self.p = vdc.new("vdc_ctrl_params_t")
        vdc.lib.vdc_paper_defaults(self.p)
        self.p.algorithm = algorithm
        if modify is not None:
            modify(vdc, self.p)
        self.c = vdc.new("vdc_ctrl_t")
        self.bound = vdc.ffi.new("vdc_real *")
        self.init_status = vdc.lib.vdc_ctrl_init(self.p, self.c, self.bound)
        self.m = vdc.new("vdc_meas_t")
        self.out = vdc.new("vdc_output_t")
        self.diag = vdc.new("vdc_diag_t")

    def step(self, q, qd, wrench, f_contact, dt=1e-3, sp=None):
        v = self.vdc
        v.arr(self.m.q, (2, 7))[:, :3] = q
        v.arr(self.m.qd, (2, 7))[:, :3] = qd
        v.arr(self.m.wrench, (2, 6))[:] = wrench
        self.m.f_contact = f_contact
        st = v.lib.vdc_ctrl_step(self.p, self.c, self.m, sp if sp is not None else v.ffi.NULL, dt, self.out,
                                 self.diag)
        tau = v.arr(self.out.tau, (2, 7))[:, :3].astype(float).copy()
        return tau, int(st), int(self.out.flags), int(self.out.bad_index)


def paper_q0(vdc):
    q = np.zeros((2, 3))
    for k in range(2):
        buf = vdc.carr(np.zeros(3))
        vdc.lib.vdc_paper_q0(k, buf)
        q[k] = vdc.arr(buf)
    return q
