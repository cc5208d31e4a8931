"""The safety monitor (vdc_ctrl.h, docs/safety.md): torque-rate limit,
joint position and velocity limits, internal- and contact-force bounds,
latching, the automatic and the explicit way back, named parameter errors."""
import numpy as np
import pytest

from dualarm_vdc.model import scenario as S
from dualarm_vdc.core.blocks import Ctrl, paper_q0
from dualarm_vdc.model.sim import Sim, SimError


def rest(vd):
    q = paper_q0(vd)
    q[0, 0] -= 0.1            # (73) without its +0.1, as the scenario
    W = np.zeros((2, 6))
    W[0, 0], W[1, 0] = 25.0, -25.0
    W[:, 1] = 4.9
    return q, np.zeros((2, 3)), W


def flags(vd, f):
    return {n for n in ("VDC_FLAG_RATE_LIMIT", "VDC_FLAG_SAFETY", "VDC_FLAG_SAFE_STATE") if f & getattr(vd.lib, n)}


@pytest.mark.parametrize("variant", ["d", "f"])
def test_torque_rate_limit(variant, request):
    """With 2000 N m/s (2 N m per cycle) the start-up from zero torque is a ramp."""
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    c = Ctrl(vdc, modify=lambda v, p: setattr(p.safety, "tau_rate_max", 2000.0))
    q, qd, W = rest(vdc)
    prev = np.zeros((2, 3))
    limited = 0
    for k in range(50):
        tau, st, f, _ = c.step(q, qd, W, 0.0)
        assert st == 0
        assert np.abs(tau - prev).max() <= 2000.0 * 1e-3 * (1 + 1e-5)
        limited += bool(f & vdc.lib.VDC_FLAG_RATE_LIMIT)
        prev = tau
    assert limited >= 10


@pytest.mark.parametrize("field,index,value,status,bad", [
    ("q", (0, 0), 3.1, "VDC_ERR_SAFETY_Q", 0), ("q", (1, 2), -3.2, "VDC_ERR_SAFETY_Q", 9),
    ("qd", (0, 1), 6.0, "VDC_ERR_SAFETY_QD", 101), ("fc", None, 250.0, "VDC_ERR_SAFETY_F_CONTACT", 300)])
def test_violation_latches_ramps_and_recovers_after_good_cycles(vd, field, index, value, status, bad):
    c = Ctrl(vd, modify=lambda v, p: p.safety.stop.__setitem__(v.lib.VDC_FAULT_LIMIT, v.lib.VDC_STOP_RAMP))
    q, qd, W = rest(vd)
    for _ in range(30):
        tau0, st, _, _ = c.step(q, qd, W, 0.0)
    fc = 0.0
    q2, qd2 = q.copy(), qd.copy()
    if field == "q":
        q2[index] = value
    elif field == "qd":
        qd2[index] = value
    trips = 60 if field == "fc" else 1          # the contact force is filtered: it takes a few cycles
    seen = None
    last = tau0
    for k in range(trips):
        tau, st, f, b = c.step(q2, qd2, W, value if field == "fc" else fc)
        if st != 0:
            seen = (st, f, b, tau)
            break
        last = tau
    assert seen is not None
    st, f, b, tau = seen
    assert st == getattr(vd.lib, status) and b == bad
    assert {"VDC_FLAG_SAFETY", "VDC_FLAG_SAFE_STATE"} <= flags(vd, f)
    assert np.all(np.abs(tau) <= np.abs(last) + 1e-9)                  # ramping down from the last output, no jump
    # back inside the limits: still latched for 99 cycles, the 100th returns (contact: until the filter settles)
    n_back = 0
    for k in range(400):
        tau, st, f, b = c.step(q, qd, W, 0.0)
        if st == 0:
            n_back = k + 1
            break
        assert st == getattr(vd.lib, status)
    assert 100 <= n_back <= 300
    assert "VDC_FLAG_SAFETY" not in flags(vd, f)
    assert c.c.safety_trips == 1


def test_explicit_reset_when_recover_cycles_is_zero(vd):
    c = Ctrl(vd, modify=lambda v, p: setattr(p.safety, "recover_cycles", 0))
    q, qd, W = rest(vd)
    q2 = q.copy()
    q2[0, 1] = -3.3
    _, st, _, _ = c.step(q2, qd, W, 0.0)
    assert st == vd.lib.VDC_ERR_SAFETY_Q
    for _ in range(500):
        _, st, _, _ = c.step(q, qd, W, 0.0)
        assert st == vd.lib.VDC_ERR_SAFETY_Q               # held: no automatic return
    vd.lib.vdc_ctrl_safety_reset(c.c)
    _, st, _, _ = c.step(q, qd, W, 0.0)
    assert st == 0


def test_internal_force_bound(vd):
    """Squeezing with 300 N (filtered) is more than f_int_max = 200 N: the object could be crushed."""
    c = Ctrl(vd)
    q, qd, W = rest(vd)
    W2 = W.copy()
    W2[0, 0], W2[1, 0] = 300.0, -300.0
    for k in range(200):
        _, st, _, b = c.step(q, qd, W2, 0.0)
        if st != 0:
            break
    assert st == vd.lib.VDC_ERR_SAFETY_F_INT and b in (0, 1)


@pytest.mark.parametrize("name,setter", [
    ("safety.tau_rate_max", lambda v, p: setattr(p.safety, "tau_rate_max", -1.0)),
    ("safety.f_int_max", lambda v, p: setattr(p.safety, "f_int_max", 1e6)),
    ("safety.f_contact_limit", lambda v, p: setattr(p.safety, "f_contact_limit", 0.0)),
    ("safety.q_max", lambda v, p: v.arr(p.safety.q_max, (2, 7)).__setitem__((1, 2), 7.0)),
    ("safety.qd_limit", lambda v, p: v.arr(p.safety.qd_limit, (2, 7)).__setitem__((0, 0), 50.0)),
])
def test_every_safety_parameter_is_range_checked_by_name(vd, name, setter):
    c = Ctrl(vd, modify=setter)
    assert c.init_status == vd.lib.VDC_ERR_SAFETY_PARAM
    assert vd.ffi.string(c.c.param_error).decode() == name
    assert c.c.param_lo <= c.c.param_hi


def test_scenario_names_the_bad_safety_parameter():
    with pytest.raises(SimError, match=r"safety.tau_rate_max must lie in \[0, 1e\+07\]"):
        Sim(S.load(sets=["safety.tau_rate_max=-5.0"]), 1)


@pytest.mark.parametrize("name,setter,status", [
    ("inner.K", lambda v, p: v.arr(p.inner.K, (2, 6)).__setitem__((1, 0), -1.0), "VDC_ERR_GAIN_NEGATIVE"),
    ("outer.alpha (Eq. (66))", lambda v, p: setattr(p.outer, "alpha", 0.03), "VDC_ERR_ALPHA_BOUND"),
    ("kf.r", lambda v, p: v.arr(p.kf.r).__setitem__(3, 0.0), None),
    ("link.P", lambda v, p: v.arr(p.link[0].P, (7, 10)).__setitem__((1, 2), -0.5), None),
    ("dt_max", lambda v, p: setattr(p, "dt_max", 0.0), None),
    ("outer.d0", lambda v, p: setattr(p.outer, "d0", 0.5), "VDC_ERR_GAIN_NEGATIVE"),
    ("arm.w_min", lambda v, p: setattr(p.arm[1], "w_min", float("nan")), None),
])
def test_every_parameter_is_named_with_its_range(vd, name, setter, status):
    """The blocks keep their own status codes; vdc_ctrl_init names the first
    parameter outside its allowed range, and gives the range."""
    c = Ctrl(vd, modify=setter)
    assert c.init_status != 0
    if status:
        assert c.init_status == getattr(vd.lib, status)
    assert c.c.param_error != vd.ffi.NULL
    assert vd.ffi.string(c.c.param_error).decode() == name
    assert c.c.param_lo <= c.c.param_hi
    if name.startswith("outer.alpha"):
        assert c.c.param_hi == pytest.approx(0.0203431, rel=1e-5)


def test_a_valid_configuration_names_nothing(vd):
    c = Ctrl(vd)
    assert c.init_status == 0 and c.c.param_error == vd.ffi.NULL
