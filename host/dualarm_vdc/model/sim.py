"""The in-process closed loop (host/sim/dp_sim.h): plant and controller in
lockstep at 1 kHz, every cycle logged to an LCM log file."""
from __future__ import annotations

import functools

import cffi
import numpy as np

from ..core import params
from . import scenario as S
from ..core import paths
from ..core.lib import load as load_vdc
from .plant import _strip_stdint, load as load_plant



class SimLib:
    def __init__(self, variant: str):
        self.ffi = cffi.FFI()
        self.ffi.cdef(_strip_stdint(paths.cdef("dp_sim")))
        self.lib = self.ffi.dlopen(str(paths.compiled(f"libdp_sim_{variant}.so")))
        self.variant = variant


@functools.lru_cache(maxsize=None)
def load(variant: str) -> SimLib:
    return SimLib(variant)


class SimError(RuntimeError):
    pass


def sample_dtype(ffi) -> np.dtype:
    """dp_sim_sample_t as a numpy dtype, from cffi's layout of the struct (names, offsets, C types)."""
    base = {"int64_t": np.int64, "int32_t": np.int32, "uint32_t": np.uint32, "double": np.float64, "float": np.float32}
    names, formats, offsets = [], [], []
    for name, f in ffi.typeof("dp_sim_sample_t").fields:
        ty, shape = f.type, []
        while ty.kind == "array":
            shape.append(ty.length)
            ty = ty.item
        names.append(name)
        formats.append((base[ty.cname], tuple(shape)) if shape else base[ty.cname])
        offsets.append(f.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": ffi.sizeof("dp_sim_sample_t")})


class Sim:
    """One closed-loop run of a scenario for one algorithm."""

    def __init__(self, sc: dict, algorithm: int, log_path=None, variant=None, samples: int = 0, watch=None):
        """samples: record that many cycles' metric values in memory (dp_sim_sample_t; read by samples());
        watch: a range watch (target.ranges.Watch) whose extremes every cycle updates."""
        self.s = None
        variant = variant or S.SCALARS[sc["run"]["controller_scalar"]]
        # the fixed-point build's parameters: written and checked by the double build of its preset, converted
        self.vdc = load_vdc("d3" if variant == "q3" else variant)
        self.pl = load_plant()
        self.sl = load(variant)
        self.pp = S.plant_params(self.pl, sc)
        self.cp = S.ctrl_params(self.vdc, sc, algorithm)
        bound = self.vdc.ffi.new("vdc_real *")
        c = self.vdc.new("vdc_ctrl_t")
        st = self.vdc.lib.vdc_ctrl_init(self.cp, c, bound)
        if st != 0:
            extra = f" (alpha bound (66): {bound[0]:.6g})" if st == self.vdc.lib.VDC_ERR_ALPHA_BOUND else ""
            if c.param_error != self.vdc.ffi.NULL:
                name = self.vdc.ffi.string(c.param_error).decode()
                extra += f": {name} must lie in [{c.param_lo:g}, {c.param_hi:g}]"
                what = params.describe(name)   # the firmware's table: unit, range, equation, meaning
                extra += f" ({what})" if what else ""
            raise SimError(f"controller configuration rejected: {self.vdc.status_str(st)}{extra}")
        self.opts = self.sl.ffi.new("dp_sim_opts_t *")
        self.opts.dt = sc["run"]["dt"]
        self._log = self.sl.ffi.new("char[]", str(log_path).encode()) if log_path else self.sl.ffi.NULL
        self.opts.log_path = self._log
        self.opts.channel_prefix = self.sl.ffi.NULL
        self._samples = self.sl.ffi.new("dp_sim_sample_t[]", samples) if samples > 0 else self.sl.ffi.NULL
        self.opts.samples = self._samples
        self.opts.samples_cap = samples
        if watch is not None:
            watch.attach(self.sl.ffi, self.opts)
        out = self.sl.ffi.new("dp_sim_t **")
        size = self.vdc.ffi.sizeof("vdc_ctrl_params_t")
        # the structs live in other cffi instances: pass them by address
        addr = lambda ffi, ptr: int(ffi.cast("uintptr_t", ptr))  # noqa: E731
        if variant == "q3":
            from ..core import qreal
            try:
                self._cp_q = self.sl.ffi.from_buffer(qreal.to_q(self.vdc, self.cp, "vdc_ctrl_params_t"))
            except qreal.QRealError as e:
                raise SimError(f"controller configuration rejected: {e}") from None
            cp = self.sl.ffi.cast("void *", self._cp_q)
        else:
            cp = self.sl.ffi.cast("void *", addr(self.vdc.ffi, self.cp))
        st = self.sl.lib.dp_sim_create(self.sl.ffi.cast("dp_plant_params_t *", addr(self.pl.ffi, self.pp)),
                                       cp, size, self.opts, out)
        if st != 0:
            if st <= -1000:
                raise SimError(f"controller init failed: {self.vdc.status_str(st + 1000)}")
            raise SimError(f"plant configuration rejected: {self.pl.status_str(st)}")
        self.s = out[0]
        self.n_cycles = int(round(sc["run"]["duration"] / sc["run"]["dt"]))

    def run(self, n: int) -> int:
        return int(self.sl.lib.dp_sim_run(self.s, n))

    def samples(self, n: int) -> np.ndarray:
        """The first n recorded cycles as a numpy structured array (a view on the C records)."""
        ffi = self.sl.ffi
        if self._samples == ffi.NULL or n > self.opts.samples_cap:
            raise SimError("not that many cycles recorded")
        return np.frombuffer(ffi.buffer(self._samples, n * ffi.sizeof("dp_sim_sample_t")), dtype=sample_dtype(ffi))

    def stats(self) -> dict:
        st = self.sl.ffi.new("dp_sim_stats_t *")
        self.sl.lib.dp_sim_stats(self.s, st)
        return {k: getattr(st, k) for k in dir(st)}

    def close(self):
        if self.s is not None:
            self.sl.lib.dp_sim_destroy(self.s)
            self.s = None

    def __del__(self):
        self.close()
