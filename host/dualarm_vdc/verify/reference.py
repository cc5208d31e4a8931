"""Independent double-precision numpy reference of the force and impedance
blocks, written from the paper's equations (not from the C code):
(16)-(19) force separation, (23)-(25) inner loop, (28) internal-force PI,
(30)-(33) outer loop. Same sign conventions as docs/conventions.md."""
from __future__ import annotations

import numpy as np


def object_jacobian(R_obj, r_k, rows=(0, 1, 5)):
    """Eq. (7)/(8): [I, -S(R r); 0, I], restricted to the task rows/columns."""
    rw = R_obj @ r_k
    S = np.array([[0, -rw[2], rw[1]], [rw[2], 0, -rw[0]], [-rw[1], rw[0], 0]])
    J = np.eye(6)
    J[:3, 3:] = -S
    rows = list(rows)
    return J[np.ix_(rows, rows)]


def force_separation(Joa, Job, F):
    """Eqs. (18)-(19) with numpy's pseudo-inverse."""
    Jo = np.vstack([Joa, Job])
    P = np.linalg.pinv(Jo.T) @ Jo.T
    FE = P @ F
    return FE, F - FE


class Inner:
    """(23): H edd + D ed + K e = F_Id - F_I, semi-implicit Euler."""

    def __init__(self, H, D, K, e_max=np.inf):
        self.H, self.D, self.K, self.e_max = map(np.asarray, (H, D, K, e_max))
        self.e = np.zeros_like(self.H, dtype=float)
        self.ed = np.zeros_like(self.e)
        self.edd = np.zeros_like(self.e)

    def step(self, FI, FId, dt):
        self.edd = (FId - FI - self.D * self.ed - self.K * self.e) / self.H
        self.ed = self.ed + dt * self.edd
        self.e = self.e + dt * self.ed
        over = np.abs(self.e) > self.e_max
        self.e = np.clip(self.e, -self.e_max, self.e_max)
        self.ed = np.where(over, 0.0, self.ed)
        return self.e, self.ed, self.edd


class Ifc:
    """(28): u = F_Id + Kp (F_Id - F_I) + Ki int(F_Id - F_I), integral clamped."""

    def __init__(self, Kp, Ki, z_max):
        self.Kp, self.Ki, self.z_max = map(np.asarray, (Kp, Ki, z_max))
        self.z = np.zeros_like(self.Kp, dtype=float)

    def step(self, FI, FId, dt):
        err = FId - FI
        self.z = np.clip(self.z + dt * self.Ki * err, -self.z_max, self.z_max)
        return FId + self.Kp * err + self.z


class Outer:
    """(30)-(33) with the (31) update from the previous sample."""

    def __init__(self, H, K, alpha, beta, d0, adapt_psi=True, dyn_damping=True, e_max=np.inf, psi_max=np.inf,
                 release_rate=0.0, free_threshold=0.0, d_tau=0.0):
        self.H, self.K, self.alpha, self.beta, self.d0 = H, K, alpha, beta, d0
        self.d_tau = d_tau
        self.release_rate, self.free_threshold = release_rate, free_threshold
        self.adapt_psi, self.dyn_damping = adapt_psi, dyn_damping
        self.e_max, self.psi_max = e_max, psi_max
        self.e = self.ed = self.edd = self.psi = 0.0
        self.d = 1.0
        self.prev = None

    def step(self, F, Fd, dt):
        if self.prev is None:
            self.prev = (F, Fd)
        Fp, Fdp = self.prev
        free = self.release_rate > 0 and Fd <= 0 and F < self.free_threshold
        if not self.adapt_psi:
            self.psi = 0.0
        elif self.release_rate > 0 and Fd <= 0:
            self.psi = float(np.clip(self.psi * max(0.0, 1.0 - self.release_rate * dt), -self.psi_max, self.psi_max))
        else:
            self.psi = float(np.clip(self.psi + self.alpha * (Fdp - Fp) / self.K, -self.psi_max, self.psi_max))
        d = self.d0 - (self.d0 - 1.0) * np.exp(-self.beta * abs(F - Fp)) if self.dyn_damping and not free else 1.0
        # ours: a first-order low-pass on d(t) (backward Euler, time constant d_tau; 0 = none, the paper)
        self.d = self.d + dt / (self.d_tau + dt) * (d - self.d) if self.d_tau > 0 else d
        D = 2.0 * self.d * np.sqrt(self.K * self.H)
        self.edd = (F - Fd - D * self.ed - self.K * (self.e + self.psi)) / self.H
        self.ed += dt * self.edd
        self.e += dt * self.ed
        if abs(self.e) > self.e_max:
            self.e = float(np.clip(self.e, -self.e_max, self.e_max))
            self.ed = 0.0
        self.prev = (F, Fd)
        return self.e, self.ed, self.edd


def alpha_bound(H, K, dt, K_env):
    """Eq. (66)."""
    c = 2.0 * dt * np.sqrt(K * H)
    return c * (K + K_env) / ((H + c) * K_env)
