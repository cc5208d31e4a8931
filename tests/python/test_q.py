"""The Q-format operations of a fixed-point build (firmware/src/vdc_q.c) against exact integer arithmetic and
numpy in double: the rounding, the saturation and its count, and the error bounds stated in vdc_q.h."""
import math

import numpy as np
import pytest

from dualarm_vdc.core.lib import load as load_vdc

LIM = (-2 ** 31, 2 ** 31 - 1)


@pytest.fixture(scope="module")
def q():
    return load_vdc("f")


def rnd(num: int, den_bits: int) -> int:
    """num / 2^den_bits rounded to nearest, ties away from zero (den_bits <= 0: num 2^-den_bits)."""
    if den_bits <= 0:
        return num << -den_bits
    half = 1 << (den_bits - 1)
    return (num + half) >> den_bits if num >= 0 else -((-num + half) >> den_bits)


def sat(v: int) -> tuple[int, int]:
    return (min(max(v, LIM[0]), LIM[1]), int(v < LIM[0] or v > LIM[1]))


def ints(rng, n):
    """int32 values of every magnitude: log-uniform, both signs, and the limits."""
    mag = np.exp2(rng.uniform(0, 31, n)).astype(np.int64)
    v = np.where(rng.random(n) < 0.5, -mag, mag)
    return [int(x) for x in np.clip(v, *LIM)] + [LIM[0], LIM[1], 0, 1, -1]


def test_mul_shift_add_are_exact_and_saturate_counted(q):
    rng = np.random.default_rng(3)
    s = q.ffi.new("uint32_t *")
    A, B = ints(rng, 3000), ints(rng, 3000)
    for a, b in zip(A, B):
        fa, fb = int(rng.integers(0, 32)), int(rng.integers(0, 32))
        fr = int(rng.integers(max(0, fa + fb - 62), 32))
        want, n_sat = sat(rnd(a * b, fa + fb - fr))
        before = s[0]
        assert q.lib.vdc_q_mul(a, fa, b, fb, fr, s) == want, (a, fa, b, fb, fr)
        assert s[0] - before == n_sat
        fs = int(rng.integers(0, 32))
        want, n_sat = sat(rnd(a, fa - fs))
        before = s[0]
        assert q.lib.vdc_q_shift(a, fa, fs, s) == want and s[0] - before == n_sat
        for op, f in ((q.lib.vdc_q_add, a + b), (q.lib.vdc_q_sub, a - b)):
            want, n_sat = sat(f)
            before = s[0]
            assert op(a, b, s) == want and s[0] - before == n_sat
    assert q.lib.vdc_q_mul(LIM[1], 0, LIM[1], 0, 0, q.ffi.NULL) == LIM[1]          # a NULL count is allowed


def _check(q, fn, exact, rel, args, fr_of):
    """fn(*args, fr, sat) within rel of exact (relative) plus one LSB, or saturated and counted when the exact
    result is beyond the format."""
    s = q.ffi.new("uint32_t *")
    worst = 0.0
    for a in args:
        x = exact(*a)
        fr = fr_of(x)
        before = s[0]
        got = fn(*a, fr, s)
        want = x * 2.0 ** fr
        tol = rel * abs(want) + 1.0
        if want > LIM[1] or want < LIM[0]:
            # beyond the format: saturated and counted (within the error of the limit, the limit either way)
            assert got == (LIM[1] if want > 0 else LIM[0]), (a, fr, got, want)
            assert s[0] - before == 1 or abs(abs(want) - 2 ** 31) <= tol, (a, fr, got, want)
            continue
        err = abs(got - want)
        assert err <= tol, (a, fr, got, want)
        assert s[0] == before
        worst = max(worst, err / max(abs(want), 1.0))
    return worst


def test_reciprocal_and_division_within_their_bound(q):
    rng = np.random.default_rng(4)
    ds = [d for d in ints(rng, 4000) if d != 0]
    fd = [int(rng.integers(0, 32)) for _ in ds]

    def fr_of(x):      # a result format with 30 significant bits where one exists, else one that saturates
        return int(np.clip(30 - math.floor(math.log2(abs(x))) + int(rng.integers(-3, 2)), 0, 31))
    _check(q, lambda d, f, fr, s: q.lib.vdc_q_recip(d, f, fr, s), lambda d, f: 2.0 ** f / d, 2 ** -28,
           list(zip(ds, fd)), fr_of)
    ns = ints(rng, len(ds))[:len(ds)]
    fn = [int(rng.integers(0, 32)) for _ in ds]
    _check(q, lambda n, f1, d, f2, fr, s: q.lib.vdc_q_div(n, f1, d, f2, fr, s),
           lambda n, f1, d, f2: (n * 2.0 ** -f1) / (d * 2.0 ** -f2), 2 ** -28,
           [(n, f1, d, f2) for n, f1, d, f2 in zip(ns, fn, ds, fd) if n != 0], fr_of)
    s = q.ffi.new("uint32_t *")
    assert q.lib.vdc_q_recip(0, 10, 20, s) == LIM[1] and s[0] == 1                 # 1/0 saturates, counted
    assert q.lib.vdc_q_div(-5, 0, 0, 0, 0, s) == LIM[0] and s[0] == 2


def test_square_root_and_its_inverse_within_their_bound(q):
    rng = np.random.default_rng(5)
    xs = [x for x in ints(rng, 4000) if x > 0]
    fx = [int(rng.integers(0, 32)) for _ in xs]

    def fr_of(v):
        return int(np.clip(30 - math.floor(math.log2(abs(v))) + int(rng.integers(-2, 2)), 0, 31))
    _check(q, lambda x, f, fr, s: q.lib.vdc_q_rsqrt(x, f, fr, s), lambda x, f: 1.0 / math.sqrt(x * 2.0 ** -f),
           2 ** -28, list(zip(xs, fx)), fr_of)
    _check(q, lambda x, f, fr, s: q.lib.vdc_q_sqrt(x, f, fr, s), lambda x, f: math.sqrt(x * 2.0 ** -f),
           2 ** -27, list(zip(xs, fx)), fr_of)
    s = q.ffi.new("uint32_t *")
    assert q.lib.vdc_q_sqrt(0, 10, 20, s) == 0 and s[0] == 0
    assert q.lib.vdc_q_sqrt(-4, 0, 20, s) == 0 and s[0] == 1                       # a negative x: 0, counted
    assert q.lib.vdc_q_rsqrt(0, 0, 20, s) == LIM[1] and s[0] == 2


def test_sine_and_cosine_within_their_bound(q):
    rng = np.random.default_rng(6)
    s, c = q.ffi.new("vdc_q_t *"), q.ffi.new("vdc_q_t *")
    worst = 0.0
    for fa in (16, 20, 24, 25, 26, 27):           # formats holding +-64 rad down to +-16 rad
        lim = min(64.0, 2.0 ** (31 - fa) - 1)
        xs = np.concatenate([rng.uniform(-lim, lim, 4000), np.pi / 4 * np.arange(-16, 17), [0.0]])
        for x in xs:
            a = int(round(x * 2 ** fa))
            ang = a * 2.0 ** -fa                    # the angle the value stands for, exactly
            q.lib.vdc_q_sincos(a, fa, s, c)
            es, ec = abs(s[0] - math.sin(ang) * 2 ** 30), abs(c[0] - math.cos(ang) * 2 ** 30)
            worst = max(worst, es, ec)
            bound = 3.0 + abs(ang) / 8.0                  # vdc_q.h, in LSB of Q1.30
            assert es <= bound and ec <= bound, (fa, ang, es, ec)
    assert worst > 0.0                                # not exact: the bound is the interpolation's
