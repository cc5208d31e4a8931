"""The fixed-point build (vdc_real = Q31.32, firmware/include/vdc/vdc_qreal.h; docs/fixed-point.md): its
operations against exact integer arithmetic, its parameters' conversion, and its closed loop against the float
build on the paper's scenario."""
import math
from fractions import Fraction

import numpy as np
import pytest

from dualarm_vdc.core import metrics, qreal
from dualarm_vdc.core.lib import load
from dualarm_vdc.model import scenario as S
from dualarm_vdc.model.sim import Sim, SimError
from dualarm_vdc.sweeps import batch

ONE = 1 << 32
MAX = (1 << 63) - 1
rng = np.random.default_rng(20261225)


@pytest.fixture(scope="module")
def q3():
    return load("q3")


def round_away(fr: Fraction) -> int:
    """round to nearest, ties away from zero"""
    n = abs(fr.numerator) * 2 + fr.denominator
    m = n // (2 * fr.denominator)
    return m if fr >= 0 else -m


def operands(n: int, lo_bits: int = 0, hi_bits: int = 62) -> list[int]:
    """raw values of every magnitude, both signs"""
    bits = rng.integers(lo_bits, hi_bits + 1, n)
    vals = [int(rng.integers(0, 1 << int(b))) if b > 0 else int(rng.integers(0, 2)) for b in bits]
    return [v if rng.random() < 0.5 else -v for v in vals]


def sat(x: int) -> int:
    return max(-MAX, min(MAX, x))


def round_up(fr: Fraction) -> int:
    """round to nearest, ties up: floor(x + 1/2)"""
    return math.floor(fr + Fraction(1, 2))


def test_multiply_and_divide_are_the_exactly_rounded_result(q3):
    lib = q3.lib
    # every magnitude, and many below 2^14 (2^46 raw), where the inline multiply takes its short path
    a_s, b_s = operands(3000) + operands(3000, 0, 46), operands(3000) + operands(3000, 0, 46)
    a_s += [-(1 << 45), 1 << 45, -(1 << 46)]
    b_s += [(1 << 31) - 1, -(1 << 31) + 1, 1 << 31]   # ties of both signs
    before = lib.vdc_qreal_saturations()
    expect_sat = 0
    for a, b in zip(a_s, b_s):
        exact = round_up(Fraction(a * b, ONE))
        expect_sat += 2 * (abs(exact) > MAX)
        assert lib.vdc_qreal_mul_full(a, b) == sat(exact), (a, b)
        assert lib.vdc_qreal_mul_c(a, b) == sat(exact), (a, b)
        if b != 0:
            exact = round_away(Fraction(a * ONE, b))
            expect_sat += abs(exact) > MAX   # the division's ties go away from zero
            assert lib.vdc_qreal_div(a, b) == sat(exact), (a, b)
    assert lib.vdc_qreal_div(5 * ONE, 0) == MAX and lib.vdc_qreal_div(-5 * ONE, 0) == -MAX
    # the operators' division by a whole constant gives the general division's result
    assert lib.vdc_qreal_div_small_c(-MAX - 1, 1) == lib.vdc_qreal_div(-MAX - 1, ONE) == -MAX   # -2^63: saturated
    for a in a_s[:1500] + [3, -3, 5, -5, 1, -1, MAX, -MAX]:
        for n in (1, 2, 3, 4, 6, 7, 12, 1000, 65535, 65536):
            assert lib.vdc_qreal_div_small_c(a, n) == round_away(Fraction(a, n)) == lib.vdc_qreal_div(a, n * ONE), (a, n)
    # every result beyond the format was counted, and nothing else (the two divisions by 0 and the two of -2^63
    # by 1 with them)
    assert lib.vdc_qreal_saturations() - before == expect_sat + 4
    assert expect_sat > 100   # operands up to 2^62 do overflow: the saturating path was taken


def test_add_subtract_saturate_and_count(q3):
    lib = q3.lib
    before = lib.vdc_qreal_saturations()
    expect = 0
    # every magnitude, and many near the format's limit, where the sums overflow
    for a, b in zip(operands(2000, 0, 63) + operands(2000, 62, 63), operands(2000, 0, 63) + operands(2000, 62, 63)):
        for got, exact in ((lib.vdc_qreal_add_c(a, b), a + b), (lib.vdc_qreal_sub_c(a, b), a - b)):
            expect += abs(exact) > MAX
            assert got == sat(exact), (a, b)
    assert expect > 100 and lib.vdc_qreal_saturations() - before == expect
    before = lib.vdc_qreal_saturations()
    half = MAX // 2 + 1
    assert lib.vdc_qreal_mul_c(half, 2 * ONE) == MAX   # 2^62 * 2 = 2^63: beyond
    assert lib.vdc_qreal_mul_c(-half, 2 * ONE) == -MAX
    assert lib.vdc_qreal_mul_c(half - 1, 2 * ONE) == 2 * (half - 1)   # the largest that fits
    assert lib.vdc_qreal_saturations() - before == 2


def test_square_root_is_exactly_rounded_and_exp_within_its_bound(q3):
    lib = q3.lib
    for x in [abs(v) for v in operands(3000)] + [1, 2, 3, ONE, MAX]:
        m = x * ONE
        r = math.isqrt(m)
        r += (m - r * r) > r   # to nearest: M >= (r + 1/2)^2
        assert lib.vdc_qreal_sqrt(x) == r, x
    before = lib.vdc_qreal_saturations()
    assert lib.vdc_qreal_sqrt(0) == 0 and lib.vdc_qreal_sqrt(-ONE) == 0
    assert lib.vdc_qreal_saturations() - before == 1   # the negative argument, counted
    worst = 0.0
    for v in list(np.linspace(-30.0, 21.0, 3001)) + list(rng.uniform(-23.0, 0.0, 2000)):
        x = int(round(v * ONE))
        exact = math.exp(x / ONE)
        got = lib.vdc_qreal_exp(x)
        err = abs(got - exact * ONE)
        assert err <= exact * ONE * 2.0 ** -30 + 1.0, v   # vdc_qreal.h: 2^-30 relative plus 1 LSB
        worst = max(worst, err / (exact * ONE))
    assert lib.vdc_qreal_exp(int(22 * ONE)) == MAX   # e^22 > 2^31
    assert worst > 0.0


def float32_nearest_even(x: Fraction) -> int:
    """The IEEE single-precision bits nearest to x (ties to even), from exact arithmetic: the float below and
    above x by the float grid of x's binade, then the nearer, the even one on a tie."""
    import struct
    if x == 0:
        return 0
    sign, m = (0x80000000 if x < 0 else 0), abs(x)
    e = math.floor(math.log2(m.numerator) - math.log2(m.denominator))
    while Fraction(2) ** e > m:
        e -= 1
    while Fraction(2) ** (e + 1) <= m:
        e += 1
    q = m / Fraction(2) ** (e - 23)                # the significand in units of the last place: [2^23, 2^24)
    lo = math.floor(q)
    frac = q - lo
    n = lo + (frac > Fraction(1, 2) or (frac == Fraction(1, 2) and lo % 2 == 1))
    f = struct.unpack("<I", struct.pack("<f", float(Fraction(n) * Fraction(2) ** (e - 23))))[0]
    return sign | f


def test_conversion_to_float_is_rounded_to_nearest_even_with_integer_operations(q3):
    """What the messages carry (COMMAND's torques, DIAG): the float build's bits of the fixed-point value,
    by integer operations only (the image on the M3 computes no floating point). Exact values, ties (a 24-bit
    significand plus a half), and values beside them."""
    lib = q3.lib
    vals = operands(4000, 0, 63) + [0, 1, -1, ONE, -ONE, MAX, -MAX, -MAX - 1, (1 << 24) - 1, (1 << 24) + 1]
    for k in (25, 30, 40, 55, 62):
        tie = (1 << k) + (1 << (k - 24))             # halfway between two floats: 2^k and its next float
        vals += [tie, tie + 1, tie - 1, -tie, tie + (1 << (k - 23)), (1 << (k + 1)) - (1 << (k - 25))]
    for r in vals:
        assert lib.vdc_qreal_to_float_bits(r) == float32_nearest_even(Fraction(r, ONE)), r


def test_sine_and_cosine_within_their_bound(q3):
    lib, s, c = q3.lib, q3.ffi.new("int64_t *"), q3.ffi.new("int64_t *")
    worst = 0
    for v in list(np.linspace(-20.0, 20.0, 4001)) + list(rng.uniform(-4.0, 4.0, 2000)):
        x = int(round(v * ONE))
        lib.vdc_qreal_sincos(x, s, c)
        for got, exact in ((s[0], math.sin(x / ONE)), (c[0], math.cos(x / ONE))):
            err = abs(got - exact * ONE) / 4.0   # in LSB of Q1.30
            assert err <= 4.0, v
            worst = max(worst, err)
    assert worst > 1.0   # the table's interpolation error is there, and within its bound


def test_a_nan_measurement_is_refused_not_lost(q3):
    """The host's conversion into the fixed-point build (the in-process loop's, vdc_qreal's constructor): rounded to
    nearest, saturated, and a NaN sent to the format's limit, which the controller's input check refuses and
    names; a zero would have been taken as a reading."""
    lib, ffi = q3.lib, q3.ffi
    assert lib.vdc_qreal_from_double(1.5) == 3 * ONE // 2 and lib.vdc_qreal_from_double(-2.5 / ONE) == -3
    assert lib.vdc_qreal_from_double(float("inf")) == MAX and lib.vdc_qreal_from_double(-1e30) == -MAX
    assert lib.vdc_qreal_from_double(float("nan")) == MAX
    d3 = load("d3")
    sc = S.load(sets=['run.controller_scalar="fixed"'])
    p = ffi.from_buffer("vdc_ctrl_params_t *", bytearray(qreal.to_q(d3, S.ctrl_params(d3, sc, 1), "vdc_ctrl_params_t")))
    c, m, o = q3.new("vdc_ctrl_t"), q3.new("vdc_meas_t"), q3.new("vdc_output_t")
    assert lib.vdc_ctrl_init(p, c, ffi.NULL) == 0
    q = qreal.from_q(q3, p, "vdc_ctrl_params_t")
    q3.arr(m.q, (2, 3))[:] = qreal.to_raw([[q[f"arm[{k}].q_min[{i}]"] / 2 + q[f"arm[{k}].q_max[{i}]"] / 2
                                              for i in range(3)] for k in range(2)])
    q3.arr(m.q, (2, 3))[1, 2] = lib.vdc_qreal_from_double(float("nan"))
    dt = ffi.new("vdc_real *", [int(qreal.to_raw(1e-3))])[0]
    st = lib.vdc_ctrl_step(p, c, m, ffi.NULL, dt, o, ffi.NULL)
    assert st == lib.VDC_ERR_INPUT_RANGE and o.bad_index == lib.VDC_IDX_Q + 1 * 3 + 2
    assert np.all(q3.arr(o.tau) != MAX)   # the safe output, not the saturated value


def test_layouts_agree_and_parameters_convert_with_their_names():
    d3, q3 = load("d3"), load("q3")
    for ctype in ("vdc_ctrl_params_t", "vdc_meas_t", "vdc_output_t", "vdc_diag_t", "vdc_ctrl_t"):
        qreal.check_layouts(d3, q3, ctype)
    sc = S.load(sets=['run.controller_scalar="fixed"'])
    p = S.ctrl_params(d3, sc, 1)
    b = qreal.to_q(d3, p, "vdc_ctrl_params_t")
    back = qreal.from_q(q3, q3.ffi.from_buffer("vdc_ctrl_params_t *", bytearray(b)), "vdc_ctrl_params_t")
    assert back["outer.K"] == sc["controller"]["K_o"] and back["outer.alpha"] == pytest.approx(0.01, abs=2 ** -33)
    # a value beyond the format is refused with its field's name: by the conversion ...
    p.outer.env_stiffness_max = 3.0e9
    with pytest.raises(qreal.QRealError, match=r"outer\.env_stiffness_max = 3e\+09 is beyond Q31\.32"):
        qreal.to_q(d3, p, "vdc_ctrl_params_t")
    # ... and in the loop, before anything runs
    with pytest.raises(SimError, match="outer.env_stiffness_max"):
        Sim(S.load(sets=['run.controller_scalar="fixed"', "controller.env_stiffness_max=3e9"]), 1)
    # a value out of the table's range is refused by the double build's check of the same table
    with pytest.raises(SimError, match="outer.K"):
        Sim(S.load(sets=['run.controller_scalar="fixed"', "controller.K_o=-1.0"]), 1)


def closed_loop(sets, algorithm):
    sc = S.load(sets=sets)
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    sim = Sim(sc, algorithm, None, samples=n)
    assert sim.run(n) == n
    r = sim.samples(n).copy()
    sim.close()
    return r, metrics.compute(batch.channels(r), sc["run"]["dt"])


QUIET = ['sensors.velocity="true"', "sensors.force_noise=0.0", "sensors.moment_noise=0.0",
         "sensors.contact_noise=0.0"]


@pytest.mark.parametrize("algorithm", [1, 2, 3, 4])
def test_closed_loop_agrees_with_the_float_build(algorithm):
    """The issue's goals on the paper's scenario: the contact force's steady error within 0.1 N of float's on
    every plateau, the filtered internal force's largest error within 0.1 N, no saturation, and the torques'
    RMS difference within 0.5 % of the torque limit. That last one is a property of the arithmetic only without
    the sensors' noise and quantisation: with them, any two builds drift apart by one encoder count now and then
    and the law's velocity feedback turns the count into a torque step (the float and the double build differ
    by 0.38 % on algorithm 1). So with the paper's sensors it is held to the float build's own difference from
    the double build, within a factor of 1.5, and to 0.5 % where the contact holds (algorithm 2 bounces)."""
    limit = S.load()["controller"]["tau_max"]
    tau_rms = {}
    for name, sensors in (("paper", []), ("quiet", QUIET)):
        runs = {v: closed_loop(sensors + [f'run.controller_scalar="{v}"'], algorithm)
                for v in ("float", "double", "fixed")}
        (rf, mf), (rd, _), (rq, mq) = runs["float"], runs["double"], runs["fixed"]
        assert mq["controller_faults"] == 0 and mq["fixed_point_saturations"] == 0
        assert mf["fixed_point_saturations"] == 0
        assert len(mq["contact_force_plateaus"]) == len(mf["contact_force_plateaus"]) == 4
        for a, b in zip(mq["contact_force_plateaus"], mf["contact_force_plateaus"]):
            assert abs(a["mean_abs_error_N"] - b["mean_abs_error_N"]) <= 0.1, (name, a, b)
        assert abs(mq["internal_force_max_error_N"] - mf["internal_force_max_error_N"]) <= 0.1
        tau_rms[name] = (np.sqrt(np.mean((rq["tau"] - rf["tau"]) ** 2)) / limit,
                         np.sqrt(np.mean((rd["tau"] - rf["tau"]) ** 2)) / limit)
    q_quiet, _ = tau_rms["quiet"]
    assert q_quiet <= 0.005 / 10   # measured 0.005 %: ten times inside the goal
    q_paper, d_paper = tau_rms["paper"]
    assert q_paper <= 1.5 * d_paper
    if algorithm != 2:
        assert q_paper <= 0.005


def test_the_fixed_point_controller_process_reads_its_own_parameters_only(tmp_path):
    """vdc_ctrl_app_q3 (the POSIX controller process on the fixed-point build): it takes a parameter file of its
    own scalar code (0x108, qreal.to_q's bytes) and refuses a double planar3 file of the very same size, which read
    as raw integers would be other numbers; its planar3 preset has no CAN FD link, which it says."""
    import subprocess
    from dualarm_vdc.core.paths import native as build_dir
    from dualarm_vdc.jobs.hil_setup import write_params
    app = build_dir() / "vdc_ctrl_app_q3"
    d3 = load("d3")
    sc = S.load(sets=['run.controller_scalar="fixed"'])
    cp = S.ctrl_params(d3, sc, 1)
    dbl, fix = tmp_path / "d3.bin", tmp_path / "q3.bin"
    write_params(dbl, d3, cp)
    write_params(fix, d3, qreal.to_q(d3, cp, "vdc_ctrl_params_t"))
    assert dbl.stat().st_size == fix.stat().st_size
    r = subprocess.run([str(app), "--params", str(dbl)], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "of scalar 8; this build needs" in r.stderr and "of scalar 264" in r.stderr
    r = subprocess.run([str(app), "--params", str(fix), "--transport", "canfd"], capture_output=True, text=True,
                       timeout=10)
    assert r.returncode == 2 and "carry 7 joints per arm" in r.stderr and "planar3" in r.stderr
    # the right file passes the check and the controller's init: the process stops only at its link, absent here
    r = subprocess.run([str(app), "--params", str(fix), "--transport", "can", "--can-link", str(tmp_path / "none")],
                       capture_output=True, text=True, timeout=10)
    assert r.returncode == 1 and "cannot link" in r.stderr and "param" not in r.stderr, r.stderr


def test_a_stored_state_is_restored_by_its_own_scalar_only(q3):
    """The A/B store's slot (vdc_persist.h) carries the scalar code: the fixed-point build takes its own slot and
    refuses a double build's of the same size, whose 8-byte words would read as other numbers."""
    d3 = load("d3")
    sc = S.load(sets=['run.controller_scalar="fixed"'])
    pd_ = S.ctrl_params(d3, sc, 1)
    pq = q3.ffi.from_buffer("vdc_ctrl_params_t *", bytearray(qreal.to_q(d3, pd_, "vdc_ctrl_params_t")))
    cd, cq = d3.new("vdc_ctrl_t"), q3.new("vdc_ctrl_t")
    assert d3.lib.vdc_ctrl_init(pd_, cd, d3.ffi.NULL) == 0 and q3.lib.vdc_ctrl_init(pq, cq, q3.ffi.NULL) == 0
    sd, sq = d3.new("vdc_persist_slot_t"), q3.new("vdc_persist_slot_t")
    assert d3.ffi.sizeof("vdc_persist_slot_t") == q3.ffi.sizeof("vdc_persist_slot_t")
    d3.lib.vdc_persist_capture(pd_, cd, 1, sd)
    q3.lib.vdc_persist_capture(pq, cq, 1, sq)
    assert (sd.scalar, sq.scalar) == (8, 0x108)
    assert q3.lib.vdc_persist_check(pq, sq) == 0
    foreign = q3.ffi.from_buffer("vdc_persist_slot_t *", bytearray(d3.ffi.buffer(sd)))
    assert q3.lib.vdc_persist_check(pq, foreign) == q3.lib.VDC_ERR_PERSIST_HEADER
