"""cffi (ABI mode) binding of the controller library.

The C declarations come from the library's own public headers, run through
the C preprocessor with -DVDC_CFFI (so the struct layouts can never drift
from the C code). Three builds exist: 'f' (float, the firmware's scalar),
'd' (double, the reference build) and 'f3' (float, the planar3 preset of
vdc_config.h: the paper's board).
"""
from __future__ import annotations

import functools

import cffi
import numpy as np

from . import paths, version


class Vdc:
    """One loaded build: `ffi`, `lib`, the numpy dtype of vdc_real, and helpers."""

    def __init__(self, variant: str):
        if variant not in ("f", "d", "f3"):
            raise ValueError("variant must be 'f' (float), 'd' (double) or 'f3' (float, the planar3 preset)")
        self.variant = variant
        self.dtype = np.float64 if variant == "d" else np.float32
        self.ffi = cffi.FFI()
        self.ffi.cdef(paths.cdef(f"vdc_{variant}"))
        self.lib = self.ffi.dlopen(str(paths.compiled(f"libvdc_{variant}.so")))
        if self.lib.vdc_real_size() != np.dtype(self.dtype).itemsize:
            raise RuntimeError("scalar size of the loaded library does not match its variant")
        # the preset's maximum dimensions (vdc_config.h), read from the struct layouts, never retyped
        f = dict(self.ffi.typeof("vdc_ctrl_params_t").fields)
        link = dict(self.ffi.typeof("vdc_link_params_t").fields)
        self.MAX_DOF = f["tau_max"].type.item.length
        self.TASK_MAX = f["lambda"].type.length
        self.LINK_NP_MAX = link["P"].type.item.length
        self.KF_MAX_CH = dict(self.ffi.typeof("vdc_kf_params_t").fields)["q"].type.length
        self.preset = self.ffi.string(self.lib.vdc_preset_name()).decode()
        self.version = self.ffi.string(self.lib.vdc_version()).decode()
        if self.version != version.__version__:
            raise RuntimeError(f"the controller library {paths.compiled(f'libvdc_{variant}.so')} is version "
                               f"{self.version}, this package {version.__version__}: rebuild it (make build)")

    # --- helpers -------------------------------------------------------
    def new(self, ctype: str):
        """A zero-initialised C object, e.g. new('vdc_arm_params_t')."""
        return self.ffi.new(ctype + " *")

    def arr(self, field, shape=None) -> np.ndarray:
        """A numpy *view* on a fixed-size vdc_real array field (writes go to C)."""
        a = np.frombuffer(self.ffi.buffer(field), dtype=self.dtype)
        return a.reshape(shape) if shape is not None else a

    def carr(self, values, n: int | None = None):
        """A new vdc_real[] holding values (flattened)."""
        v = np.ascontiguousarray(np.asarray(values, dtype=self.dtype).ravel())
        buf = self.ffi.new(f"vdc_real[{max(n or v.size, 1)}]")
        self.arr(buf)[: v.size] = v
        return buf

    def status_str(self, st: int) -> str:
        return self.ffi.string(self.lib.vdc_status_str(st)).decode()


@functools.lru_cache(maxsize=None)
def load(variant: str = "d") -> Vdc:
    return Vdc(variant)
