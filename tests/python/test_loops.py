"""Inner loop (23)-(25), internal-force PI (28) and outer loop (30)-(33)
against the independent numpy reference, and the outer loop's convergence
to the desired force against a spring environment whose stiffness and
position the controller does not know.

Tolerances: the C double build and numpy run the same arithmetic in a
different order, so they agree to ~1e-12 of the signal scale (asserted
1e-9); the float build to 1e-4..2e-4 relative over 2000 steps (24-bit
mantissa, errors of the integrators add up over the steps), and d(t) to
1e-3 (see the comment there).
"""
import numpy as np
import pytest

from dualarm_vdc.verify import reference as ref

DT = 1e-3


def make_inner(vdc, H=1.0, D=80.0, K=300.0, e_max=0.05):
    p = vdc.new("vdc_inner_params_t")
    p.m = 3
    vdc.arr(p.H, (2, 6))[:] = H
    vdc.arr(p.D, (2, 6))[:] = D
    vdc.arr(p.K, (2, 6))[:] = K
    vdc.arr(p.e_max, (2, 6))[:] = e_max
    s = vdc.new("vdc_inner_state_t")
    assert vdc.lib.vdc_inner_init(p, s) == 0
    return p, s


def make_outer(vdc, alpha=0.01, adapt_psi=1, dyn_damping=1, K=300.0, K_env_max=8000.0):
    p = vdc.new("vdc_outer_params_t")
    p.H, p.K, p.alpha, p.beta, p.d0 = 3.0, K, alpha, 20.0, 10.0
    p.dt_nominal, p.env_stiffness_max, p.e_max, p.psi_max = DT, K_env_max, 0.1, 0.1
    p.adapt_psi, p.dyn_damping = adapt_psi, dyn_damping
    s = vdc.new("vdc_outer_state_t")
    bound = vdc.ffi.new("vdc_real *")
    st = vdc.lib.vdc_outer_init(p, s, bound)
    return p, s, st, float(bound[0])


@pytest.mark.parametrize("variant", ["d", "f"])
def test_inner_step_response_matches_numpy(variant, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    p, s = make_inner(vdc)
    r = ref.Inner(np.ones((2, 3)), 80 * np.ones((2, 3)), 300 * np.ones((2, 3)), 0.05)
    FId = np.array([[25.0, 0, 0], [-25.0, 0, 0]])
    FI_c = vdc.ffi.new("vdc_real[2][6]")
    FId_c = vdc.ffi.new("vdc_real[2][6]")
    vdc.arr(FId_c, (2, 6))[:, :3] = FId
    for k in range(4000):
        FI = np.array([[20.0, 1.0, -0.5], [-30.0, 2.0, 0.1]]) * (1 if k < 1000 else 0.5)
        vdc.arr(FI_c, (2, 6))[:, :3] = FI
        assert vdc.lib.vdc_inner_step(p, s, FI_c, FId_c, DT) == 0
        e, ed, edd = r.step(FI, FId, DT)
        tol = 1e-9 if variant == "d" else 1e-4
        assert np.abs(vdc.arr(s.e, (2, 6))[:, :3] - e).max() <= tol * 0.05
        assert np.abs(vdc.arr(s.e_dot, (2, 6))[:, :3] - ed).max() <= tol * 1.0
    # the step settles at e = (F_Id - F_I) / K (slow pole -3.9 1/s, 3 s after the step)
    assert np.allclose(e, (FId - FI) / 300.0, atol=1e-6)


def test_ifc_matches_numpy_and_clamps(vd):
    p = vd.new("vdc_ifc_params_t")
    p.m = 3
    vd.arr(p.Kp, (2, 6))[:] = 5.0
    vd.arr(p.Ki, (2, 6))[:] = 20.0
    vd.arr(p.z_max, (2, 6))[:] = 10.0
    s = vd.new("vdc_ifc_state_t")
    assert vd.lib.vdc_ifc_init(p, s) == 0
    r = ref.Ifc(5.0 * np.ones((2, 3)), 20.0 * np.ones((2, 3)), 10.0)
    FI_c, FId_c, u_c = (vd.ffi.new("vdc_real[2][6]") for _ in range(3))
    FId = np.array([[25.0, 0, 0], [-25.0, 0, 0]])
    vd.arr(FId_c, (2, 6))[:, :3] = FId
    for k in range(1500):
        FI = FId - np.array([[1.0, -0.5, 0.2], [-1.0, 0.3, 0.0]])
        vd.arr(FI_c, (2, 6))[:, :3] = FI
        assert vd.lib.vdc_ifc_step(p, s, FI_c, FId_c, DT, u_c) == 0
        u = r.step(FI, FId, DT)
        assert np.abs(vd.arr(u_c, (2, 6))[:, :3] - u).max() < 1e-9
    # after 1.5 s the 1 N error has integrated 20 * 1.5 = 30 N > 10: clamped (anti-windup)
    assert s.clamped == 1 and np.isclose(vd.arr(s.z, (2, 6))[0, 0], 10.0)


@pytest.mark.parametrize("variant", ["d", "f"])
@pytest.mark.parametrize("adapt_psi,dyn_damping", [(1, 1), (1, 0), (0, 1)])
def test_outer_step_response_matches_numpy(variant, adapt_psi, dyn_damping, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    p, s, st, _ = make_outer(vdc, adapt_psi=adapt_psi, dyn_damping=dyn_damping)
    assert st == 0
    r = ref.Outer(3.0, 300.0, 0.01, 20.0, 10.0, bool(adapt_psi), bool(dyn_damping), 0.1, 0.1)
    rng = np.random.default_rng(11)
    for k in range(2000):
        Fd = 10.0 if k >= 200 else 0.0
        F = 8.0 + 0.2 * rng.normal() if k >= 300 else 0.0
        assert vdc.lib.vdc_outer_step(p, s, F, Fd, DT) == 0
        e, ed, _ = r.step(F, Fd, DT)
        tol = 1e-9 if variant == "d" else 2e-4
        assert abs(s.e - e) <= tol * max(1e-3, abs(e)) + (0 if variant == "d" else 1e-7)
        assert abs(s.psi - r.psi) <= tol * max(1e-3, abs(r.psi)) + (0 if variant == "d" else 1e-7)
        # float: F itself is rounded to 24 bits (~5e-7 N) and d is steep in it
        # (|dd/dF| <= beta (d0 - 1) = 180 1/N), so d agrees to ~1e-4; assert 1e-3
        assert abs(s.d - r.d) <= (1e-9 if variant == "d" else 1e-3)


@pytest.mark.parametrize("variant", ["d", "f"])
def test_outer_damping_low_pass(variant, request):
    """Ours (docs/spatial.md): with d_tau > 0, d(t) of (32) is low-passed. Against the reference step for step;
    on a noisy force (the contact sensor's 0.5 N) the raw d jumps across most of [1, d0] from one cycle to the
    next, the low-passed one moves by a fraction dt / (d_tau + dt) of that at most."""
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    p, s, st, _ = make_outer(vdc)
    p.d_tau = 0.03
    assert vdc.lib.vdc_outer_init(p, s, vdc.ffi.NULL) == 0
    r = ref.Outer(3.0, 300.0, 0.01, 20.0, 10.0, True, True, 0.1, 0.1, d_tau=0.03)
    raw = ref.Outer(3.0, 300.0, 0.01, 20.0, 10.0, True, True, 0.1, 0.1)
    rng = np.random.default_rng(5)
    d, d_raw = [], []
    for k in range(2000):
        Fd = 10.0 if k >= 200 else 0.0
        F = (8.0 if k >= 300 else 0.0) + 0.5 * rng.normal()
        assert vdc.lib.vdc_outer_step(p, s, F, Fd, DT) == 0
        r.step(F, Fd, DT)
        raw.step(F, Fd, DT)
        assert abs(s.d - r.d) <= (1e-9 if variant == "d" else 1e-4)
        assert abs(s.e - r.e) <= (1e-9 if variant == "d" else 2e-4) * max(1e-3, abs(r.e)) + (0 if variant == "d" else 1e-7)
        d.append(float(s.d))
        d_raw.append(raw.d)
    jump, jump_raw = np.abs(np.diff(d)).max(), np.abs(np.diff(d_raw)).max()
    assert jump_raw > 5.0                                  # the paper's d(t) on this force: from ~1 to ~d0 in a cycle
    assert jump <= DT / (0.03 + DT) * 9.0 + 1e-6           # at most a fraction of (d0 - 1) per cycle
    # out of range: refused by init, named
    p.d_tau = -0.01
    assert vdc.lib.vdc_outer_init(p, s, vdc.ffi.NULL) == vdc.lib.VDC_ERR_GAIN_NEGATIVE


@pytest.mark.parametrize("variant", ["d", "f"])
def test_outer_release_in_free_motion(variant, request):
    """Our release of psi (docs/conventions.md): after a contact stage, with no
    force wanted and none sensed, psi and e decay to zero (tau = 0.2 s); while
    a force is wanted or sensed, the release is off and the C code matches
    the reference step for step."""
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    p, s, st, _ = make_outer(vdc)
    p.release_rate, p.free_threshold = 5.0, 1.0
    assert vdc.lib.vdc_outer_init(p, s, vdc.ffi.NULL) == 0
    r = ref.Outer(3.0, 300.0, 0.01, 20.0, 10.0, True, True, 0.1, 0.1, release_rate=5.0, free_threshold=1.0)
    tol = 1e-9 if variant == "d" else 2e-4
    for k in range(4000):
        Fd, F = (10.0, 4.0) if k < 1500 else (0.0, 0.0)
        assert vdc.lib.vdc_outer_step(p, s, F, Fd, DT) == 0
        r.step(F, Fd, DT)
        assert abs(s.psi - r.psi) <= tol * max(1e-3, abs(r.psi)) + (0 if variant == "d" else 1e-7)
        if k == 1499:
            psi_contact = float(s.psi)
    assert psi_contact > 0.01                    # learnt in contact (F below F_d: advance)
    assert abs(s.psi) < 1e-4 * psi_contact       # 2.5 s = 12 time constants later
    assert abs(s.e) < 1e-3 * psi_contact


def test_outer_release_rejects_negative(vd):
    p, s, st, _ = make_outer(vd)
    p.release_rate = -1.0
    assert vd.lib.vdc_outer_init(p, s, vd.ffi.NULL) == vd.lib.VDC_ERR_GAIN_NEGATIVE
    p.release_rate, p.free_threshold = 1.0, float("nan")
    assert vd.lib.vdc_outer_init(p, s, vd.ffi.NULL) == vd.lib.VDC_ERR_PARAM_NONFINITE


def spring_loop(vdc, K_env, x_wall, F_d=10.0, x_d=1.1, T=4.0, **kw):
    """Ideal position tracking: the object sits at x_d - e; F = K_env * penetration."""
    p, s, st, _ = make_outer(vdc, **kw)
    assert st == 0
    F = 0.0
    hist = []
    for k in range(int(T / DT)):
        assert vdc.lib.vdc_outer_step(p, s, F, F_d, DT) == 0
        x = x_d - s.e
        F = K_env * max(0.0, x - x_wall)
        hist.append(F)
    return np.array(hist)


@pytest.mark.parametrize("K_env", [4000.0, 8000.0, 20000.0])
@pytest.mark.parametrize("x_wall", [1.08, 1.09, 1.10])
def test_outer_converges_with_unknown_environment(vd, K_env, x_wall):
    F = spring_loop(vd, K_env, x_wall, K_env_max=20000.0)
    assert abs(F[-500:].mean() - 10.0) < 0.01
    assert np.abs(F[-500:] - 10.0).max() < 0.05


def test_without_adaptive_stiffness_steady_error_grows_with_Ko(vd):
    """Algorithm 3 (psi = 0): steady error (K_env (x_d - x_w) - F_d) K_o / (K_o + K_env)."""
    errs = []
    for K in [100.0, 300.0, 1000.0]:
        F = spring_loop(vd, 8000.0, 1.09, adapt_psi=0, K=K)
        err = F[-200:].mean() - 10.0
        expect = (8000.0 * 0.01 - 10.0) * K / (K + 8000.0)
        assert abs(err - expect) < 0.05 * abs(expect)
        errs.append(abs(err))
    assert errs[0] < errs[1] < errs[2]


def test_alpha_beyond_bound_is_rejected_with_the_bound(vd):
    bound = ref.alpha_bound(3.0, 300.0, DT, 8000.0)
    assert abs(bound - 0.0203431) < 1e-6  # the notes: alpha < 0.0203 for the paper's gains
    _, _, st, b = make_outer(vd, alpha=0.01)
    assert st == 0 and abs(b - bound) < 1e-12
    _, _, st, b = make_outer(vd, alpha=0.021)
    assert st == vd.lib.VDC_ERR_ALPHA_BOUND and abs(b - bound) < 1e-12
    assert "(66)" in vd.status_str(st)
    _, _, st, _ = make_outer(vd, alpha=0.0)
    assert st == vd.lib.VDC_ERR_ALPHA_BOUND
