"""The spatial closed chain (host/plant/dp_spatial.h): two Pandas, a free box held
by rigid 6-D grasps, the compliant table. Checked against Pinocchio's constrained dynamics, for its
invariants (orthonormal rotation, grasps held, energy) and for its refusals."""
import math

import numpy as np
import pytest

from dualarm_vdc.verify import spatial_check
from dualarm_vdc.model import spatial_plant as sp


@pytest.fixture(scope="module")
def setup():
    return sp.dual_panda_setup()


def test_accelerations_and_constraint_wrenches_equal_pinocchio_constraint_dynamics(setup):
    # 1e-8 (the bound): both sides solve the same KKT system in double; the states satisfy
    # the grasps to 1e-13 (their IK), which bounds what the Baumgarte-free problems can differ by
    r = spatial_check.compare(setup, n_states=40, seed=3)
    assert 5 <= r["states_in_contact"] <= 35, r       # both sides of the table's law are exercised
    assert r["pinocchio_max_abs_error_qdd"] <= 1e-8, r
    assert r["pinocchio_max_abs_error_box_acc"] <= 1e-8, r
    assert r["pinocchio_max_abs_error_lambda"] <= 1e-8, r


def test_a_wrong_constraint_wrench_would_be_seen(setup):
    # the comparison is sensitive: the same state with the box 10 % heavier on one side differs by
    # orders of magnitude more than the bound above
    s2 = sp.dual_panda_setup(box_mass=setup.box_mass * 1.1)
    rng = np.random.default_rng(1)
    x, _, _ = spatial_check.consistent_state(setup, rng)
    tau = np.zeros((2, 7))
    a = sp.SpatialPlant(sp.params(setup, baumgarte=0.0)).evaluate(x, tau)
    b = sp.SpatialPlant(sp.params(s2, baumgarte=0.0)).evaluate(x, tau)
    assert np.max(np.abs(a[2] - b[2])) > 1e-3
    assert np.max(np.abs(a[0] - b[0])) > 1e-3


def _gravity_torques(setup, pl):
    # the arms' own gravity at the current joints (Pinocchio), plus half the box's weight each: it keeps
    # the chain near rest so the runs below stay in the workspace
    import pinocchio as pin
    gt = pl.truth()
    out = np.zeros((2, 7))
    for k, arm in enumerate((setup.arm_a, setup.arm_b)):
        m = arm.pinocchio((0.0, 0.0, -9.81))
        d = m.createData()
        q = gt["q"][k]
        g = pin.computeGeneralizedGravity(m, d, q)
        J = pin.computeFrameJacobian(m, d, q, m.getFrameId("ee"), pin.LOCAL_WORLD_ALIGNED)
        out[k] = g - J.T @ np.array([0, 0, -0.5 * setup.box_mass * 9.81, 0, 0, 0])
    return out


def test_rotation_stays_orthonormal_and_the_grasps_hold_over_a_tumbling_second(setup):
    # the box spun up (random consistent state), no motor torques but gravity compensation: the
    # quaternion is renormalised after every sub-step, so R^T R = I to rounding at every cycle
    pl = sp.SpatialPlant(sp.params(setup, table_height=-10.0))
    x, _, _ = spatial_check.consistent_state(setup, np.random.default_rng(5), vel=0.2, wvel=1.0)
    pl.set_state(x)
    worst_orth = worst_pos = worst_rot = 0.0
    for i in range(1000):
        if i % 10 == 0:
            tau = _gravity_torques(setup, pl)
        pl.step(tau, 1e-3)
        gt = pl.truth()
        R = gt["obj_R"]
        worst_orth = max(worst_orth, float(np.max(np.abs(R.T @ R - np.eye(3)))))
        worst_pos = max(worst_pos, gt["violation_pos"])
        worst_rot = max(worst_rot, gt["violation_rot"])
    assert worst_orth <= 1e-14
    assert worst_pos <= 1e-8 and worst_rot <= 1e-8, (worst_pos, worst_rot)


def test_energy_is_conserved_without_friction_damping_or_torques(setup):
    # falling onto the table spring (no damping, no friction): the energy of arms, box and spring is
    # constant to the integrator's error; measured about 1e-8 J of 150 J at 2 sub-steps
    pl = sp.SpatialPlant(sp.params(setup, table_height=setup.box_p[2] - setup.box_size[2] / 2 + 0.005))
    e0 = pl.truth()["energy"]
    drift, f_max, pressed = 0.0, 0.0, 0
    for _ in range(300):
        pl.step(np.zeros((2, 7)), 1e-3)
        gt = pl.truth()
        drift = max(drift, abs(gt["energy"] - e0))
        f_max = max(f_max, gt["f_contact"])
        pressed += gt["penetration"] > 0
    assert pressed > 0 and f_max > 10.0            # the spring was loaded
    assert drift <= 1e-5 * abs(e0), drift


def test_the_table_only_pushes_and_only_in_penetration(setup):
    # held above the table (gravity compensation): no force at any cycle; lowered into it: a force that
    # is never negative, zero whenever the contact point is out of the table
    pl = sp.SpatialPlant(sp.params(setup, table_height=setup.box_p[2] - setup.box_size[2] / 2 - 0.02))
    for i in range(300):
        if i % 10 == 0:
            tau = _gravity_torques(setup, pl)
        pl.step(tau, 1e-3)
        gt = pl.truth()
        assert gt["f_contact"] == 0.0 and gt["penetration"] < 0.0
    pl = sp.SpatialPlant(sp.params(setup, damping=500.0))
    touched = 0
    for _ in range(300):
        pl.step(np.zeros((2, 7)), 1e-3)
        gt = pl.truth()
        assert gt["f_contact"] >= 0.0
        if gt["penetration"] <= 0.0:
            assert gt["f_contact"] == 0.0
        else:
            touched += 1
    assert touched > 0


def test_wrist_readings_are_the_constraint_wrenches_and_balance_the_box(setup):
    # at rest under gravity compensation the two wrist wrenches carry the box's weight: the sum of
    # the forces the end-effectors exert on the box is -m g (the box at rest, above the table)
    pl = sp.SpatialPlant(sp.params(setup, table_height=-10.0))
    tau = _gravity_torques(setup, pl)
    pl.step(tau, 1e-3)
    gt = pl.truth()
    m = pl.measure()
    assert np.array_equal(m["wrench"], gt["wrench"])             # noise off: the reading is the truth
    x = pl.state()
    _, acc, lam = pl.evaluate(x, tau, t=gt["t"])
    f_sum = gt["wrench"][0, :3] + gt["wrench"][1, :3]
    assert np.allclose(f_sum + setup.box_mass * np.array([0, 0, -9.81]), setup.box_mass * acc[:3], atol=1e-9)


@pytest.mark.parametrize("field,value,status", [
    ("env_normal", (0.0, 0.0, -2.0), "DP_ERR_ENV"),
    ("obj_mass", -1.0, "DP_ERR_MASS"),
    ("substeps", 0, "DP_ERR_INTEGRATOR"),
    ("substeps", 1001, "DP_ERR_INTEGRATOR"),     # as the planar plant: a run of minutes per second is a mistake
    ("noise_force", -0.1, "DP_ERR_NOISE"),
    ("fric_eps", math.nan, "DP_ERR_NONFINITE"),
])
def test_bad_parameters_are_refused_by_name(setup, field, value, status):
    p = sp.params(setup)
    if isinstance(value, tuple):
        sp.load().arr(getattr(p, field))[:] = value
    else:
        setattr(p, field, value)
    with pytest.raises(ValueError, match=status):
        sp.SpatialPlant(p)


def test_a_grasp_that_does_not_close_is_refused(setup):
    p = sp.params(setup)
    p.q0[1][3] += 0.05       # arm b's elbow off its grasp
    with pytest.raises(ValueError, match="DP_ERR_GRASP"):
        sp.SpatialPlant(p)


def test_nonfinite_torques_and_states_are_refused_and_change_nothing(setup):
    pl = sp.SpatialPlant(sp.params(setup))
    x0 = pl.state()
    tau = np.zeros((2, 7))
    tau[1, 2] = math.nan
    with pytest.raises(RuntimeError, match="DP_ERR_NONFINITE"):
        pl.step(tau)
    x = x0.copy()
    x[20] = math.inf
    with pytest.raises(ValueError, match="DP_ERR_NONFINITE"):
        pl.set_state(x)
    assert np.array_equal(pl.state(), x0)


def test_the_whole_scenario_agrees_with_mujoco():
    # host/scenarios/dual_panda.toml for 10 s, noise and friction off (MuJoCo cannot share them), each plant
    # under its own copy of the controller (double build). MuJoCo: RK4 at 0.25 ms, welds for the grasps
    # (solref 2 ms), the table's spring as xfrc_applied; ours: RK4, 2 sub-steps. The bounds: box
    # within 100 um, contact force RMS within 0.1 N; measured 61 um (the welds' compliance in the start-up
    # transient) and 0.012 N
    from dualarm_vdc.model import spatial_run as sr
    r = spatial_check.compare_mujoco(sr.load(sets=spatial_check.QUIET))
    assert r["cycles"] == 10000 and r["controller_faults"] == 0
    assert r["mujoco_object_position_max_diff_m"] <= 100e-6, r
    assert r["mujoco_contact_force_rms_diff_N"] <= 0.1, r
    assert r["mujoco_object_orientation_max_diff_deg"] <= 0.1, r
