"""cffi (ABI mode) binding of the C++ plant (host/plant/dp_plant.h).

As for the controller, the declarations come from the header itself, run
through the preprocessor, so the Python side cannot drift from the C++ side.
"""
from __future__ import annotations

import functools

import cffi
import numpy as np

from ..core.arm import ArmModel, write_arm  # noqa: F401  (write_arm: the plant's arm struct)
from ..core import paths
from . import scenario as S

MAX_DOF = 7


class PlantLib:
    def __init__(self):
        cdef = paths.cdef("dp_plant")
        cdef = "\n".join(line for line in cdef.splitlines() if not line.startswith("typedef") or "int" not in line
                         or "{" in line or "struct" in line or "enum" in line)
        self.ffi = cffi.FFI()
        self.ffi.cdef(_strip_stdint(cdef))
        self.lib = self.ffi.dlopen(str(paths.compiled("libdp_plant.so")))

    def new(self, ctype: str):
        return self.ffi.new(ctype + " *")

    def arr(self, field, shape=None) -> np.ndarray:
        """A numpy view on a fixed-size double array field."""
        a = np.frombuffer(self.ffi.buffer(field), dtype=np.float64)
        return a.reshape(shape) if shape is not None else a

    def status_str(self, st: int) -> str:
        return self.ffi.string(self.lib.dp_status_str(st)).decode()


def _strip_stdint(cdef: str) -> str:
    # the preprocessed header holds glibc's stdint typedefs, which cffi knows already
    out = []
    for line in cdef.splitlines():
        s = line.strip()
        if s.startswith("typedef") and s.endswith(";") and any(
                t in s for t in ("int8_t", "int16_t", "int32_t", "int64_t", "intptr_t", "intmax_t", "__")):
            continue
        out.append(line)
    return "\n".join(out)


@functools.lru_cache(maxsize=None)
def load() -> PlantLib:
    return PlantLib()


class ArmDyn:
    """One arm's dynamics from the plant library (no closed chain)."""

    def __init__(self, arm: ArmModel, gravity=(0.0, -9.8, 0.0)):
        self.pl = load()
        self.n = arm.n
        self.a = self.pl.new("dp_arm_t")
        write_arm(self.pl, arm, self.a)
        self.g = self.pl.ffi.new("double[3]", list(gravity))

    def _buf(self, v=None):
        b = self.pl.ffi.new(f"double[{MAX_DOF}]")
        if v is not None:
            self.pl.arr(b)[: self.n] = v
        return b

    def forward(self, q, qd, tau) -> np.ndarray:
        out = self._buf()
        st = self.pl.lib.dp_arm_forward_dynamics(self.a, self.g, self._buf(q), self._buf(qd), self._buf(tau), out)
        assert st == 0, self.pl.status_str(st)
        return self.pl.arr(out)[: self.n].copy()

    def inverse(self, q, qd, qdd) -> np.ndarray:
        out = self._buf()
        st = self.pl.lib.dp_arm_inverse_dynamics(self.a, self.g, self._buf(q), self._buf(qd), self._buf(qdd), out)
        assert st == 0, self.pl.status_str(st)
        return self.pl.arr(out)[: self.n].copy()

    def mass_matrix(self, q) -> np.ndarray:
        out = self.pl.ffi.new(f"double[{MAX_DOF * MAX_DOF}]")
        st = self.pl.lib.dp_arm_mass_matrix(self.a, self._buf(q), out)
        assert st == 0
        return self.pl.arr(out)[: self.n * self.n].reshape(self.n, self.n).copy()


class Plant:
    """The closed-chain plant of a scenario, stepped from Python (tests, tools)."""

    def __init__(self, sc: dict | None, params=None):
        """From a scenario, or (sc = None) from a filled dp_plant_params_t *."""
        self.pl = load()
        self.p = S.plant_params(self.pl, sc) if params is None else params
        out = self.pl.ffi.new("dp_plant_t **")
        st = self.pl.lib.dp_plant_create(self.p, out)
        if st != 0:
            raise ValueError(f"plant rejected its parameters: {self.pl.status_str(st)}")
        self.h = self.pl.ffi.gc(out[0], self.pl.lib.dp_plant_destroy)
        self.n = int(self.p.arm[0].n_dof)
        self._tau = self.pl.ffi.new("double[2][7]")
        self._m = self.pl.new("dp_meas_t")
        self._g = self.pl.new("dp_truth_t")

    def reset(self) -> None:
        """Back to the initial state (and the noise generator to its seed)."""
        self.pl.lib.dp_plant_reset(self.h)

    def step(self, tau, dt=1e-3) -> int:
        t = self.pl.arr(self._tau, (2, 7))
        t[:] = 0.0
        t[:, : self.n] = tau
        return int(self.pl.lib.dp_plant_step(self.h, self._tau, dt))

    def evaluate(self, z, zd, tau, t=0.0, generic=False, runtime_sizes=False):
        """z'' and lambda (6) at any state (dp_plant_evaluate): the planar
        form the plant integrates, with generic=True the general 3-D form,
        with runtime_sizes=True the planar form without its fixed-size code."""
        nz = 2 * self.n + 3
        zb, zdb = self.pl.ffi.new(f"double[{nz}]", list(z)), self.pl.ffi.new(f"double[{nz}]", list(zd))
        tb = self.pl.ffi.new("double[2][7]")
        self.pl.arr(tb, (2, 7))[:, : self.n] = tau
        zdd, lam = self.pl.ffi.new(f"double[{nz}]"), self.pl.ffi.new("double[6]")
        st = self.pl.lib.dp_plant_evaluate(self.h, 1 if generic else (2 if runtime_sizes else 0), t, zb, zdb, tb, zdd,
                                           lam)
        if st != 0:
            raise ValueError(self.pl.status_str(st))
        return self.pl.arr(zdd).copy(), self.pl.arr(lam).copy()

    def measure(self) -> dict:
        self.pl.lib.dp_plant_measure(self.h, self._m)
        m, a = self._m, self.pl.arr
        return {"t": m.t, "q": a(m.q, (2, 7))[:, : self.n].copy(), "qd": a(m.qd, (2, 7))[:, : self.n].copy(),
                "wrench": a(m.wrench, (2, 6)).copy(), "f_contact": m.f_contact}

    def truth(self) -> dict:
        self.pl.lib.dp_plant_truth(self.h, self._g)
        g, a, n = self._g, self.pl.arr, self.n
        out = {k: getattr(g, k) for k in ("t", "f_contact", "penetration", "violation_pos", "violation_rot", "energy")}
        for k in ("q", "qd", "qdd", "tau_applied", "tau_disturbance"):
            out[k] = a(getattr(g, k), (2, 7))[:, :n].copy()
        for k in ("obj_p", "obj_v", "obj_w", "f_disturbance"):
            out[k] = a(getattr(g, k)).copy()
        out["obj_R"] = a(g.obj_R).reshape(3, 3).copy()
        out["wrench"] = a(g.wrench, (2, 6)).copy()
        out["steps"] = int(g.steps)
        return out
