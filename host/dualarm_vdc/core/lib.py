"""cffi (ABI mode) binding of the controller library.

The C declarations come from the library's own public headers, run through
the C preprocessor with -DVDC_CFFI (so the struct layouts can never drift
from the C code). The builds: 'f' (float, the firmware's scalar), 'd' (double,
the reference build), and of the planar3 preset of vdc_config.h (the paper's
board) 'f3' (float), 'd3' (double) and 'q3' (fixed point, Q31.32: its vdc_real
is a struct of the raw integer here; core/qreal.py converts).
"""
from __future__ import annotations

import functools

import cffi
import numpy as np

from . import paths, version


VARIANTS = {"f": "float", "d": "double", "f3": "float, planar3", "d3": "double, planar3",
            "q3": "fixed point Q31.32, planar3"}


class Vdc:
    """One loaded build: `ffi`, `lib`, the numpy dtype of vdc_real, and helpers."""

    def __init__(self, variant: str):
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {', '.join(f'{k!r} ({v})' for k, v in VARIANTS.items())}")
        self.variant = variant
        self.dtype = {"d": np.float64, "d3": np.float64, "q3": np.int64}.get(variant, np.float32)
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
        """A numpy *view* on a fixed-size vdc_real array field (writes go to C); in the fixed-point build the
        raw integers (core/qreal.py converts)."""
        a = np.frombuffer(self.ffi.buffer(field), dtype=self.dtype)
        return a.reshape(shape) if shape is not None else a

    def carr(self, values, n: int | None = None):
        """A new vdc_real[] holding values (flattened)."""
        if self.variant == "q3" and np.asarray(values).dtype.kind not in "iu":
            raise TypeError("the fixed-point build's arrays hold raw Q31.32 integers: convert with qreal.to_raw")
        v = np.ascontiguousarray(np.asarray(values, dtype=self.dtype).ravel())
        buf = self.ffi.new(f"vdc_real[{max(n or v.size, 1)}]")
        self.arr(buf)[: v.size] = v
        return buf

    def status_str(self, st: int) -> str:
        return self.ffi.string(self.lib.vdc_status_str(st)).decode()


@functools.lru_cache(maxsize=None)
def load(variant: str = "d") -> Vdc:
    return Vdc(variant)
