"""The control cycle: float build against double build over long random
sequences, bad input, safe output, and the algorithm switches."""
import numpy as np
import pytest

from dualarm_vdc.core.blocks import Ctrl, paper_q0

N = 10000  # 10 s at 1 kHz, across every edge of the schedules (76)-(77)


def synthetic_inputs(vd, seed):
    """Smooth joint motion around (73)-(74), noisy wrenches around the
    squeeze (75) plus the object's weight, and a noisy contact force."""
    rng = np.random.default_rng(seed)
    q0 = paper_q0(vd)
    q0[0, 0] -= 0.1
    t = np.arange(N) * 1e-3
    w = rng.uniform(0.5, 3, (2, 3))
    a = rng.uniform(0.02, 0.1, (2, 3))
    q = q0[None] + a[None] * np.sin(w[None] * t[:, None, None])
    qd = a[None] * w[None] * np.cos(w[None] * t[:, None, None])
    W = np.zeros((N, 2, 6))
    W[:, 0, 0], W[:, 1, 0], W[:, :, 1] = 25.0, -25.0, 4.9
    W[:, :, [0, 1, 5]] += rng.normal(size=(N, 2, 3)) * np.array([1.0, 1.0, 0.1])
    fc = np.clip(10 * np.sin(t) + rng.normal(size=N), 0, None)
    return q, qd, W, fc


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_float_agrees_with_double_over_long_sequences(vd, vf, seed):
    """Tolerance 0.03 N m on every torque of every cycle (torques reach the
    300 N m limit; observed max 8e-3 N m, i.e. 3e-5 relative). The float
    rounding (eps 6e-8) is amplified by the integrators of the adaptation
    and the loops, by the steep d(t) of (32) (beta = 20 1/N) and by the
    continuous sign of (14) (slope 1/0.01 s/rad); 0.03 N m is 0.01 % of
    the torque range and far below any physical effect."""
    q, qd, W, fc = synthetic_inputs(vd, seed)
    cd, cf = Ctrl(vd), Ctrl(vf)
    worst = 0.0
    for k in range(N):
        td, sd, _, _ = cd.step(q[k], qd[k], W[k], fc[k])
        tf, sf, _, _ = cf.step(q[k], qd[k], W[k], fc[k])
        assert sd == 0 and sf == 0
        worst = max(worst, np.abs(td - tf).max())
    assert worst <= 0.03
    th_d = vd.arr(cd.diag.theta_link, (2, 7, 10))[:, :3, :4]
    th_f = vf.arr(cf.diag.theta_link, (2, 7, 10))[:, :3, :4].astype(float)
    assert np.abs(th_d - th_f).max() <= 1e-3 * np.abs(th_d).max()
    assert abs(cd.diag.psi - cf.diag.psi) <= 1e-5


def at_rest(vd):
    q = paper_q0(vd)
    W = np.zeros((2, 6))
    W[0, 0], W[1, 0] = 25.0, -25.0
    return q, np.zeros((2, 3)), W


@pytest.mark.parametrize("field,index,value,status", [
    ("q", (0, 1), np.nan, "VDC_ERR_INPUT_NONFINITE"),
    ("qd", (1, 2), np.inf, "VDC_ERR_INPUT_NONFINITE"),
    ("W", (1, 0), -np.inf, "VDC_ERR_INPUT_NONFINITE"),
    ("fc", None, np.nan, "VDC_ERR_INPUT_NONFINITE"),
    ("q", (1, 0), 7.0, "VDC_ERR_INPUT_RANGE"),
    ("qd", (0, 0), 50.0, "VDC_ERR_INPUT_RANGE"),
    ("W", (0, 1), 1e4, "VDC_ERR_INPUT_RANGE"),
    ("fc", None, -600.0, "VDC_ERR_INPUT_RANGE"),
])
@pytest.mark.parametrize("variant", ["d", "f"])
def test_bad_input_gives_distinct_status_and_safe_ramp(variant, field, index, value, status, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    c = Ctrl(vdc)
    q, qd, W = at_rest(vdc)
    for _ in range(50):
        tau_ok, st, _, _ = c.step(q, qd, W, 0.0)
        assert st == 0
    inputs = dict(q=q.copy(), qd=qd.copy(), W=W.copy(), fc=0.0)
    if index is None:
        inputs[field] = value
    else:
        inputs[field][index] = value
    prev = tau_ok
    ramp = 200.0 * 1e-3  # safe_ramp_rate * dt
    for k in range(5):
        tau, st, flags, bad = c.step(inputs["q"], inputs["qd"], inputs["W"], inputs["fc"])
        assert st == getattr(vdc.lib, status)
        assert flags & vdc.lib.VDC_FLAG_SAFE_STATE
        assert np.all(np.isfinite(tau))
        # no jump: each torque moves toward zero by at most the ramp step
        assert np.all(np.abs(tau - prev) <= ramp + 1e-4)
        assert np.all(np.abs(tau) <= np.abs(prev) + 1e-6)
        prev = tau
    expect_bad = {"q": 0, "qd": 100, "W": 200, "fc": 300}[field]
    if index is not None:
        expect_bad += index[0] * (7 if field in ("q", "qd") else 6) + index[1]
    assert bad == expect_bad
    # recovery: the next valid input runs the control law again
    tau, st, flags, bad = c.step(q, qd, W, 0.0)
    assert st == 0 and not (flags & vdc.lib.VDC_FLAG_SAFE_STATE) and bad == -1


def test_bad_dt_and_setpoint(vd):
    c = Ctrl(vd)
    q, qd, W = at_rest(vd)
    for dt in [0.0, -1e-3, np.nan, 1.0]:
        _, st, _, bad = c.step(q, qd, W, 0.0, dt=dt)
        assert st == vd.lib.VDC_ERR_DT and bad == vd.lib.VDC_IDX_DT

    def streamed(vdc, p):
        p.reference_source = vdc.lib.VDC_REF_STREAMED
    c = Ctrl(vd, modify=streamed)
    sp = vd.new("vdc_setpoint_t")
    vd.arr(sp.R)[:] = np.eye(3).ravel()
    vd.arr(sp.p)[:] = [0.5, 1.0, 0.0]
    _, st, _, _ = c.step(q, qd, W, 0.0, sp=sp)
    assert st == 0
    sp.f_env_d = np.nan
    _, st, _, bad = c.step(q, qd, W, 0.0, sp=sp)
    assert st == vd.lib.VDC_ERR_INPUT_NONFINITE and bad == vd.lib.VDC_IDX_SETPOINT + 24
    sp.f_env_d = 5.0
    vd.arr(sp.R)[:] = 2 * np.eye(3).ravel()
    _, st, _, bad = c.step(q, qd, W, 0.0, sp=sp)
    assert st == vd.lib.VDC_ERR_INPUT_RANGE and bad == vd.lib.VDC_IDX_SETPOINT + 9
    _, st, _, _ = c.step(q, qd, W, 0.0, sp=None)
    assert st == vd.lib.VDC_ERR_NULL


def test_torque_saturation_is_flagged(vd):
    def low_limit(vdc, p):
        vdc.arr(p.tau_max, (2, 7))[:] = 1.0
    c = Ctrl(vd, modify=low_limit)
    q, qd, W = at_rest(vd)
    tau, st, flags, _ = c.step(q, qd, W, 0.0)
    assert st == 0 and flags & vd.lib.VDC_FLAG_TORQUE_SAT and np.abs(tau).max() <= 1.0


@pytest.mark.parametrize("algorithm", [1, 2, 3, 4])
def test_algorithm_switches(vd, algorithm):
    q, qd, W, fc = synthetic_inputs(vd, 4)
    c = Ctrl(vd, algorithm=algorithm)
    assert c.init_status == 0
    th0 = vd.arr(c.c.link[0].theta, (7, 10))[:3, :4].copy()
    ds = []
    for k in range(3000):
        _, st, _, _ = c.step(q[k], qd[k], W[k], fc[k])
        assert st == 0
        ds.append(c.diag.d)
    th = vd.arr(c.c.link[0].theta, (7, 10))[:3, :4]
    moved = np.abs(th - th0).max() > 1e-6
    assert moved == (algorithm != 4)            # 4: no VDC adaptation
    assert (max(ds) == 1.0) == (algorithm == 2)  # 2: no dynamic damping
    assert (c.diag.psi == 0.0) == (algorithm == 3)  # 3: no adaptive stiffness


def test_init_rejects_bad_configuration(vd):
    cases = {
        "VDC_ERR_ALGORITHM": lambda v, p: setattr(p, "algorithm", 6),
        "VDC_ERR_ALPHA_BOUND": lambda v, p: setattr(p.outer, "alpha", 0.05),
        "VDC_ERR_GAIN_NEGATIVE": lambda v, p: v.arr(p.link[0].KD, (7, 6)).__setitem__((0, 0), -1.0),
        "VDC_ERR_PARAM_NONFINITE": lambda v, p: setattr(p.inner, "H", [[np.nan] * 6, [1.0] * 6]),
        "VDC_ERR_BOUNDS": lambda v, p: v.arr(p.link[1].theta0, (7, 10)).__setitem__((0, 0), 100.0),
        "VDC_ERR_ROTATION": lambda v, p: v.arr(p.arm[0].base_R).__setitem__(0, 2.0),
        "VDC_ERR_TASK_ROWS": lambda v, p: setattr(p.arm[1], "task_rows", [0, 0, 5, 0, 0, 0]),
        "VDC_ERR_SCHEDULE": lambda v, p: v.arr(p.f_env_schedule.t).__setitem__(2, 1.0),
        "VDC_ERR_GAIN_NONPOSITIVE": lambda v, p: setattr(p, "safe_ramp_rate", 0.0),
        "VDC_ERR_DIM": lambda v, p: setattr(p.kf, "n_ch", 5),
    }
    for name, fn in cases.items():
        c = Ctrl(vd, modify=fn)
        assert c.init_status == getattr(vd.lib, name), (name, vd.status_str(c.init_status))
    c = Ctrl(vd, modify=cases["VDC_ERR_ALPHA_BOUND"])
    assert abs(c.bound[0] - 0.0203431) < 1e-6
    # a step before a successful init is refused and outputs zero torque
    q, qd, W = at_rest(vd)
    tau, st, _, _ = c.step(q, qd, W, 0.0)
    assert st == vd.lib.VDC_ERR_NOT_INITIALISED and np.all(tau == 0.0)


def test_velocity_low_pass_is_the_law_on_filtered_velocities(vd):
    """qd_tau > 0 (ours, docs/spatial.md): the law runs on joint velocities low-passed by backward Euler,
    y += dt / (qd_tau + dt) (qd - y), from the first cycle's reading. Checked against the same controller
    without the filter fed velocities filtered here in numpy: every torque of 10 s equal to 1e-9 N m (the
    same operations in double). The checks see the raw velocities: a raw one out of range is refused
    although its filtered value would not be. A negative qd_tau is refused by init, named."""
    tau_f = 0.005
    q, qd, W, fc = synthetic_inputs(vd, 4)
    qd = qd + np.random.default_rng(9).normal(scale=6e-3, size=qd.shape)   # an encoder's difference noise

    def with_filter(v, p):
        p.qd_tau = tau_f

    ca, cb = Ctrl(vd, modify=with_filter), Ctrl(vd)
    assert ca.init_status == 0 and cb.init_status == 0
    a = 1e-3 / (tau_f + 1e-3)
    y = qd[0].copy()
    worst = 0.0
    for k in range(N):
        if k > 0:
            y = y + a * (qd[k] - y)
        ta, sa, _, _ = ca.step(q[k], qd[k], W[k], fc[k])
        tb, sb, _, _ = cb.step(q[k], y, W[k], fc[k])
        assert sa == 0 and sb == 0
        worst = max(worst, np.abs(ta - tb).max())
    assert worst <= 1e-9
    bad = qd[N - 1].copy()
    bad[0, 0] = 50.0                                  # beyond qd_max: the raw reading is checked
    _, st, _, idx = ca.step(q[N - 1], bad, W[N - 1], fc[N - 1])
    assert st == vd.lib.VDC_ERR_INPUT_RANGE

    def negative(v, p):
        p.qd_tau = -1e-3

    c = Ctrl(vd, modify=negative)
    assert c.init_status == vd.lib.VDC_ERR_GAIN_NEGATIVE
    assert vd.ffi.string(c.c.param_error).decode() == "qd_tau"
