"""The float build's own sin, cos, atan2 and exp (firmware/src/vdc_fastmath.c)
against numpy in double: the error bounds stated in vdc_fastmath.h."""
import numpy as np
import pytest


def call(vf, name, *args):
    f = getattr(vf.lib, name)
    return np.array([f(*a) for a in zip(*args)], dtype=np.float64)


def test_sin_cos(vf):
    x = np.concatenate([np.linspace(-64, 64, 200001), np.linspace(-1e-3, 1e-3, 2001),
                        np.pi / 4 * np.arange(-80, 81)]).astype(np.float32)
    xd = x.astype(np.float64)            # the float input, exactly
    es = np.abs(call(vf, "vdc_sinf", x) - np.sin(xd)).max()
    ec = np.abs(call(vf, "vdc_cosf", x) - np.cos(xd)).max()
    assert es <= 2.5e-7 and ec <= 2.5e-7, (es, ec)
    # against libm's float functions the difference is an ulp or two, not more
    assert np.abs(call(vf, "vdc_sinf", x) - np.sin(x).astype(np.float64)).max() <= 3e-7


def test_atan2(vf):
    rng = np.random.default_rng(1)
    y = rng.normal(size=100000).astype(np.float32) * np.float32(10) ** rng.integers(-3, 4, 100000).astype(np.float32)
    x = rng.normal(size=100000).astype(np.float32) * np.float32(10) ** rng.integers(-3, 4, 100000).astype(np.float32)
    e = np.abs(call(vf, "vdc_atan2f", y, x) - np.arctan2(y.astype(float), x.astype(float))).max()
    assert e <= 3e-7, e
    z = np.float32(0.0)
    special = [(z, z, 0.0), (-z, z, -0.0), (z, -z, np.pi), (-z, -z, -np.pi), (1, 0, np.pi / 2), (-1, 0, -np.pi / 2),
               (0, -1, np.pi), (-z, -1, -np.pi), (1, 1, np.pi / 4), (1, -1, 3 * np.pi / 4)]
    for yy, xx, want in special:
        got = vf.lib.vdc_atan2f(float(yy), float(xx))
        assert got == pytest.approx(want, abs=3e-7) and np.signbit(got) == np.signbit(want), (yy, xx, got)
    assert np.isnan(vf.lib.vdc_atan2f(float("nan"), 1.0))


def test_exp(vf):
    x = np.linspace(-87, 88, 200001).astype(np.float32)
    got = call(vf, "vdc_expf", x)
    want = np.exp(x.astype(np.float64))
    assert (np.abs(got - want) / want).max() <= 3e-7
    assert vf.lib.vdc_expf(-100.0) == 0.0 and np.isinf(vf.lib.vdc_expf(100.0)) and np.isnan(vf.lib.vdc_expf(float("nan")))
    assert vf.lib.vdc_expf(0.0) == 1.0
