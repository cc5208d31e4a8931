"""The fixed-point build's scalar on the host side: Q31.32 (firmware/include/vdc/vdc_qreal.h).

A value x is the int64 round(x 2^32), ties away from zero, as the firmware's host conversion rounds. The
parameters of the fixed-point controller are written as the double build of the same preset writes them
(`d3`: every vdc_real is 8 bytes there as here, so the two layouts are one, which `check_layouts` proves
from cffi's view of both), checked by that build's own parameter check (the table of vdc_params.def), and
converted value by value: a value beyond the format is refused with its field's name. A value below half the
step 2^-32 becomes 0 (a rotation's round-off of an exact 0 among them); the fixed-point build's own parameter
check then refuses any that must not be 0.
"""
from __future__ import annotations

import functools

import numpy as np

FRAC = 32
ONE = float(1 << FRAC)
LIMIT = float(1 << 31)   # |x| < 2^31


class QRealError(ValueError):
    pass


def to_raw(x) -> np.ndarray:
    """round(x 2^32) as int64, ties away from zero; refuses NaN and values beyond the format."""
    a = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise QRealError("a non-finite value has no fixed-point form")
    if np.any(np.abs(a) >= LIMIT):
        raise QRealError(f"{float(np.max(np.abs(a))):g} is beyond Q31.32 (|x| < 2^31)")
    s = a * ONE
    return np.where(s < 0, np.ceil(s - 0.5), np.floor(s + 0.5)).astype(np.int64)


def from_raw(r) -> np.ndarray:
    return np.asarray(r, dtype=np.int64).astype(np.float64) / ONE


def _scalar_slots(ffi, ctype: str, want: str) -> list[tuple[int, str]]:
    """(byte offset, member path) of every scalar of C type `want` inside `ctype` (arrays expanded)."""
    out: list[tuple[int, str]] = []

    def walk(ty, off: int, path: str):
        if ty.kind == "struct":
            if ty.cname == want:
                out.append((off, path))
                return
            for name, f in ty.fields:
                walk(f.type, off + f.offset, f"{path}.{name}" if path else name)
        elif ty.kind == "array":
            size = ffi.sizeof(ty.item)
            for i in range(ty.length):
                walk(ty.item, off + i * size, f"{path}[{i}]")
        elif ty.kind == "primitive" and ty.cname == want:
            out.append((off, path))

    walk(ffi.typeof(ctype), 0, "")
    return out


@functools.lru_cache(maxsize=None)
def slots(ctype: str) -> tuple[np.ndarray, tuple[str, ...]]:
    """The vdc_real slots of a struct of the planar3 builds: offsets (bytes) and member paths, checked to be the
    same in the double and the fixed-point layout."""
    from .lib import load
    d3, q3 = load("d3"), load("q3")
    check_layouts(d3, q3, ctype)
    s = _scalar_slots(d3.ffi, ctype, "double")
    return np.array([o for o, _ in s], dtype=np.int64), tuple(p for _, p in s)


def check_layouts(d3, q3, ctype: str) -> None:
    """The double and the fixed-point build's `ctype` have one size and their vdc_real scalars one place."""
    if d3.ffi.sizeof(ctype) != q3.ffi.sizeof(ctype):
        raise QRealError(f"{ctype}: {d3.ffi.sizeof(ctype)} bytes in the double build, {q3.ffi.sizeof(ctype)} "
                         "in the fixed-point build")
    a = [o for o, _ in _scalar_slots(d3.ffi, ctype, "double")]
    b = [o for o, _ in _scalar_slots(q3.ffi, ctype, "vdc_qreal_c")]
    if a != b:
        raise QRealError(f"{ctype}: the vdc_real scalars lie elsewhere in the two builds")


def to_q(d3, cdata, ctype: str) -> bytes:
    """A `ctype` of the double planar3 build (cdata, as d3 wrote it) as the fixed-point build's bytes."""
    off, names = slots(ctype)
    raw = np.frombuffer(d3.ffi.buffer(cdata), dtype=np.uint8).copy()   # 8-aligned: its size a multiple of 8
    vals = raw.view("<f8")[off // 8]
    bad = ~np.isfinite(vals) | (np.abs(vals) >= LIMIT)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise QRealError(f"{ctype}.{names[i]} = {vals[i]:g} is beyond Q31.32 (|x| < 2^31)")
    raw.view("<i8")[off // 8] = to_raw(vals)
    return raw.tobytes()


def from_q(q3, cdata, ctype: str) -> dict[str, float]:
    """The vdc_real scalars of a fixed-point `ctype` as doubles, by member path."""
    off, names = slots(ctype)
    raw = np.frombuffer(q3.ffi.buffer(cdata), dtype=np.uint8).copy()
    return dict(zip(names, from_raw(raw.view("<i8")[off // 8])))
