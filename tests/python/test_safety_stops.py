"""Safety stops in the firmware (vdc_ctrl.h, vdc_safety.c, docs/safety.md): the stop
categories per fault class, the gap handling of vdc_ctrl_sync (bumpless resync,
the LINK fault), and the plausibility monitors (stuck channel, encoder rate,
contact sensor against the wrists, degraded mode). Each case on the double build
and, where the arithmetic matters, the float build too."""
import numpy as np
import pytest

from dualarm_vdc.core.blocks import Ctrl
from test_safety import rest


def setter(**kw):
    """modify= for Ctrl: safety.<name> = value; stop_<class> = VDC_STOP_* name."""
    def mod(v, p):
        for k, val in kw.items():
            if k in ("stop_limit", "stop_sensor", "stop_link", "stop_law"):
                p.safety.stop[getattr(v.lib, "VDC_FAULT_" + k[5:].upper())] = getattr(v.lib, "VDC_STOP_" + val.upper())
            else:
                setattr(p.safety, k, val)
    return mod


def fl(v, f, name):
    return bool(f & getattr(v.lib, "VDC_FLAG_" + name))


def warm(c, q, qd, W, n=50, fc=0.0):
    for _ in range(n):
        tau, st, f, b = c.step(q, qd, W, fc)
        assert st == 0
    return tau


def test_controlled_stop_holds_with_the_law_and_returns(vd):
    """A joint over its limit: the law keeps running on the stop setpoint (no ramp, torques keep
    holding the arms), status latched, then after recover_cycles the return blend (flag, status 0)."""
    c = Ctrl(vd, modify=setter(recover_cycles=100))
    q, qd, W = rest(vd)
    tau0 = warm(c, q, qd, W)
    q2 = q.copy()
    q2[0, 0] = 3.1
    tau, st, f, b = c.step(q2, qd, W, 0.0)
    assert st == vd.lib.VDC_ERR_SAFETY_Q and b == 0
    assert fl(vd, f, "SAFETY") and fl(vd, f, "CONTROLLED_STOP") and not fl(vd, f, "SAFE_STATE")
    assert c.c.stop == vd.lib.VDC_STOP_CONTROLLED and c.c.stop_phase == 1
    assert c.c.link_p[0].adapt == 0 and c.c.joint_p[0].adapt == 0          # estimates frozen in the stop
    held = []
    for k in range(99):
        tau, st, f, b = c.step(q, qd, W, 0.0)
        assert st == vd.lib.VDC_ERR_SAFETY_Q and fl(vd, f, "CONTROLLED_STOP")
        held.append(np.abs(tau).max())
    # the law still carries the arms against gravity: nothing like the ramp to zero
    assert min(held) > 0.5 * np.abs(tau0).max()
    tau, st, f, b = c.step(q, qd, W, 0.0)
    assert st == 0 and fl(vd, f, "CONTROLLED_STOP") and fl(vd, f, "RESYNC")   # returning, blended
    assert c.c.stop_phase == 2 and c.c.link_p[0].adapt == 1
    for k in range(600):
        tau, st, f, b = c.step(q, qd, W, 0.0)
        assert st == 0
    assert c.c.stop_phase == 0 and not fl(vd, f, "CONTROLLED_STOP")
    assert c.c.safety_trips == 1


def test_stop_setpoint_lifts_and_ramps_the_force_demand(vd):
    c = Ctrl(vd, modify=setter(recover_cycles=0, lift=0.03, stop_time=0.2))
    q, qd, W = rest(vd)
    warm(c, q, qd, W)
    qd2 = qd.copy()
    qd2[0, 1] = 6.0
    _, st, _, _ = c.step(q, qd2, W, 0.0)
    assert st == vd.lib.VDC_ERR_SAFETY_QD
    p0 = np.array(vd.arr(c.c.stop_p0)).astype(float)
    f0 = float(c.c.stop_f0)
    for k in range(300):
        c.step(q, qd, W, 0.0)
    sp = c.c.sp_last
    n = np.array(vd.arr(c.p.contact_n)).astype(float)
    assert np.allclose(np.array(vd.arr(sp.p)).astype(float), p0 - 0.03 * n, atol=1e-9)   # lifted by `lift` along -n
    assert float(sp.f_env_d) == 0.0 and f0 >= 0.0                                        # force demand ramped out
    assert np.allclose(np.array(vd.arr(sp.f_int_d, (2, 6)))[:, 0], [25.0, -25.0])          # squeeze kept


def test_zero_stop_and_ramp_stop(vd):
    for stop, check in (("zero", lambda t, t0: np.all(t == 0.0)),
                        ("ramp", lambda t, t0: np.all(np.abs(t) <= np.abs(t0) + 1e-12) and np.abs(t).max() > 0)):
        c = Ctrl(vd, modify=setter(stop_limit=stop))
        q, qd, W = rest(vd)
        tau0 = warm(c, q, qd, W)
        q2 = q.copy()
        q2[1, 2] = -3.2
        tau, st, f, b = c.step(q2, qd, W, 0.0)
        assert st == vd.lib.VDC_ERR_SAFETY_Q and b == 9 and fl(vd, f, "SAFE_STATE")
        assert check(tau, tau0), stop


@pytest.mark.parametrize("name,kw", [("safety.stop", {"stop_law": "controlled"}),   # the law cannot hold itself
                                     ("safety.stop", {"stop_limit": "none"}),
                                     ("safety.stop_time", {"stop_time": 0.0}),
                                     ("safety.lift", {"lift": 0.5}),
                                     ("safety.gap_stop_cycles", {"gap_stop_cycles": 0}),
                                     ("safety.encoder_tol", {"encoder_tol": 0.0}),
                                     ("safety.contact_cycles", {"contact_cycles": 0})])
def test_stop_and_monitor_parameters_are_range_checked_by_name(vd, name, kw):
    c = Ctrl(vd, modify=setter(**kw))
    assert c.init_status == vd.lib.VDC_ERR_SAFETY_PARAM
    assert vd.ffi.string(c.c.param_error).decode() == name


@pytest.mark.parametrize("variant", ["d", "f"])
def test_gap_blends_from_the_held_torque(variant, request):
    """11 periods lost: the law's clock jumps to the plant's, the output blends over 12 cycles
    (each covers 1/left of the rest); a twin without the blend jumps at once."""
    v = request.getfixturevalue("vd" if variant == "d" else "vf")
    cs = [Ctrl(v), Ctrl(v, modify=setter(resync_cycles=0))]
    q, qd, W = rest(v)
    for c in cs:
        warm(c, q, qd, W, 200)
    W2 = W.copy()
    W2[0, 0] = 45.0                              # the squeeze changed while no state came: the law answers
    W2[1, 0] = -45.0
    steps = []
    for c in cs:
        prev = np.array(v.arr(c.c.tau_prev, (2, 7)))[:, :3].astype(float)
        t_us = int(c.c.t_us) + 11 * 1000
        v.lib.vdc_ctrl_sync(c.p, c.c, t_us, 1e-3)
        assert int(c.c.t_us) == t_us and float(c.c.t) == pytest.approx(t_us * 1e-6, abs=1e-6)
        assert c.c.gap_lost == 11 and c.c.gaps == 1 and c.c.gap_lost_max == 11
        tau, st, f, b = c.step(q, qd, W2, 0.0)
        assert st == 0
        steps.append((np.abs(tau - prev).max(), f))
    blended, direct = steps
    assert fl(v, blended[1], "RESYNC") and not fl(v, direct[1], "RESYNC")
    assert blended[0] < direct[0] / 10.0
    n = 1
    while True:
        _, st, f, _ = cs[0].step(q, qd, W2, 0.0)
        if not fl(v, f, "RESYNC"):
            break
        n += 1
    assert n == 12


def test_gap_over_the_limit_is_a_link_fault(vd):
    c = Ctrl(vd, modify=setter(gap_stop_cycles=100))
    q, qd, W = rest(vd)
    warm(c, q, qd, W)
    vd.lib.vdc_ctrl_sync(c.p, c.c, int(c.c.t_us) + 100 * 1000, 1e-3)     # 100 lost: allowed
    _, st, _, _ = c.step(q, qd, W, 0.0)
    assert st == 0
    vd.lib.vdc_ctrl_sync(c.p, c.c, int(c.c.t_us) + 150 * 1000, 1e-3)
    _, st, f, b = c.step(q, qd, W, 0.0)
    assert st == vd.lib.VDC_ERR_SAFETY_GAP and b == 150 and fl(vd, f, "CONTROLLED_STOP")
    assert vd.ffi.string(vd.lib.vdc_status_str(st)).decode().startswith("safety: the state stream")


def test_stuck_wrist_channel(vd):
    c = Ctrl(vd, modify=setter(stuck_cycles_wrench=10))
    q, qd, W = rest(vd)
    rng = np.random.default_rng(3)
    for k in range(300):                          # a live sensor: noise on every reading
        _, st, _, _ = c.step(q, qd, W + rng.normal(0, 0.5, W.shape), 0.0)
        assert st == 0
    Wf = W + rng.normal(0, 0.5, W.shape)
    for k in range(11):                           # the reading, then its 10th repetition to the bit trips
        _, st, f, b = c.step(q, qd, Wf, 0.0)
        assert (st == 0) == (k < 10), k
    assert st == vd.lib.VDC_ERR_SENSOR_STUCK and b == vd.lib.VDC_IDX_WRENCH + 0 and fl(vd, f, "CONTROLLED_STOP")
    assert c.c.monitor_status == st and c.c.monitor_bad_index == b


def test_encoder_rate(vd):
    """q stuck while qd says 0.5 rad/s: 5e-4 rad per period against the tolerance of 1e-4."""
    c = Ctrl(vd, modify=setter(encoder_cycles=3, encoder_tol=1e-4))
    q, qd, W = rest(vd)
    qd2 = qd.copy()
    qd2[1, 1] = 0.5
    q2 = q.copy()
    for k in range(100):                          # consistent: the position moves with the velocity
        q2[1, 1] += 0.5e-3
        _, st, _, _ = c.step(q2, qd2, W, 0.0)
        assert st == 0
    for k in range(3):
        _, st, f, b = c.step(q2, qd2, W, 0.0)
    assert st == vd.lib.VDC_ERR_SENSOR_ENCODER and b == vd.lib.VDC_IDX_Q + 7 + 1


@pytest.mark.parametrize("degraded", [1, 0])
def test_contact_sensor_against_the_wrists(vd, degraded):
    """The wrists carry the 1 kg object (2 x 4.9 N up) and push nothing into the surface; the
    contact sensor says 30 N. Degraded mode: status ok, flag, the outer loop on the estimate;
    without it: a sensor fault and a stop."""
    c = Ctrl(vd, modify=setter(obj_mass=1.0, contact_tol=10.0, contact_cycles=20, degraded=degraded))
    q, qd, W = rest(vd)
    warm(c, q, qd, W, 100)
    assert abs(float(c.c.f_contact_est)) < 0.5
    seen = None
    for k in range(100):
        _, st, f, b = c.step(q, qd, W, 30.0)
        if st != 0 or fl(vd, f, "DEGRADED"):
            seen = k
            break
    assert seen is not None and 20 <= seen + 1 <= 40        # 20 cycles of disagreement after the filter moves 10 N
    if degraded:
        assert st == 0 and b == vd.lib.VDC_IDX_CONTACT and c.c.degraded == 1
        assert abs(float(c.diag.f_env)) < 0.5                  # the outer loop sees the estimate, not 30 N
        for k in range(200):                                   # latched: not believed again
            _, st, f, _ = c.step(q, qd, W, 0.0)
            assert st == 0 and fl(vd, f, "DEGRADED")
    else:
        assert st == vd.lib.VDC_ERR_SENSOR_CONTACT and b == vd.lib.VDC_IDX_CONTACT and fl(vd, f, "CONTROLLED_STOP")
    assert c.c.monitor_status == vd.lib.VDC_ERR_SENSOR_CONTACT
