"""VDC link dynamics with exact parameters, adaptation off and K_D = 0
(q_r = q) must equal inverse dynamics. Oracle: Pinocchio's RNEA on an
independently built model of the same arm.

Tolerances:
- double build: 1e-9 N m absolute (the brief's requirement; observed ~1e-13).
- float build: 2e-5 * (1 + |tau|_inf). Single precision has eps = 6e-8; the
  recursion over <= 6 links does O(100) flops per torque, and sin/cos of
  |q| <= pi lose ~1 ulp, so the expected relative error is ~1e-6; the bound
  leaves a 20x margin and still catches any wrong term (a missing term is
  >= 1e-3 relative on these random states).
"""
import numpy as np
import pinocchio as pin
import pytest

from dualarm_vdc.core.arm import planar_arm, random_spatial_arm
from dualarm_vdc.core.blocks import Kin, Link

G = (0.0, -9.8, 0.0)


def paper_arms():
    a = planar_arm([1.0, 1.0, 0.25], [4.0, 3.0, 1.0], base_p=(-0.6, 1.25))
    b = planar_arm([1.0, 1.0, 0.25], [4.0, 3.0, 1.0], base_p=(1.6, 1.25), base_angle=np.pi)
    return [a, b]


def tol(variant, tau_ref):
    return 1e-9 if variant == "d" else 2e-5 * (1.0 + np.abs(tau_ref).max())


@pytest.mark.parametrize("variant", ["d", "f"])
@pytest.mark.parametrize("form", ["planar", "spatial"])
def test_planar_arm_equals_rnea(variant, form, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    rng = np.random.default_rng(2)
    for arm in paper_arms():
        link = Link(vdc, arm, form, gravity=G)
        model = arm.pinocchio(G)
        data = model.createData()
        for _ in range(50):
            q = rng.uniform(-np.pi, np.pi, 3)
            v = rng.uniform(-3, 3, 3)
            a = rng.uniform(-10, 10, 3)
            tau = link.step(q, v, v, a)
            ref = pin.rnea(model, data, q, v, a)
            assert np.abs(tau - ref).max() <= tol(variant, ref), (q, v, a, tau, ref)


@pytest.mark.parametrize("variant", ["d", "f"])
def test_spatial_arm_equals_rnea(variant, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    rng = np.random.default_rng(3)
    for trial in range(5):
        g = rng.normal(size=3) * 5.0
        arm = random_spatial_arm(rng, n=6 if trial % 2 == 0 else 7)
        link = Link(vdc, arm, "spatial", gravity=g)
        model = arm.pinocchio(g)
        data = model.createData()
        for _ in range(20):
            q, v, a = rng.uniform(-np.pi, np.pi, arm.n), rng.uniform(-2, 2, arm.n), rng.uniform(-5, 5, arm.n)
            tau = link.step(q, v, v, a)
            ref = pin.rnea(model, data, q, v, a)
            assert np.abs(tau - ref).max() <= tol(variant, ref)


def test_tip_wrench_adds_jacobian_transpose(vd):
    """F_{n+1,r} = F: tau = RNEA + J^T F (J from Pinocchio at the tool frame)."""
    rng = np.random.default_rng(4)
    arm = random_spatial_arm(rng, 6)
    link = Link(vd, arm, "spatial", gravity=G)
    model = arm.pinocchio(G)
    data = model.createData()
    fid = model.getFrameId("ee")
    for _ in range(20):
        q, v, a = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        F = rng.normal(size=6) * 20.0
        tau = link.step(q, v, v, a, F_tip=F)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        ref = pin.rnea(model, data, q, v, a) + J.T @ F
        assert np.abs(tau - ref).max() <= 1e-9


@pytest.mark.parametrize("variant", ["d", "f"])
def test_planar_and_spatial_forms_agree_on_planar_motion(variant, request):
    """Same planar arm, both forms, with feedback (K_D > 0), V_r != V, and
    adaptation running for 200 steps: torques agree and the adapted planar
    parameters equal the spatial ones they correspond to."""
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    rng = np.random.default_rng(5)
    arm = paper_arms()[1]
    th_s = arm.theta_spatial() * 0.8
    th_p = th_s[:, [0, 1, 2, 6]]
    lp = Link(vdc, arm, "planar", theta=th_p, KD=80.0, P=1.0, adapt=True, gravity=G)
    ls = Link(vdc, arm, "spatial", theta=th_s, KD=80.0, P=1.0, adapt=True, gravity=G)
    t = 0.0
    for k in range(200):
        t = k * 1e-3
        q = np.array([np.sin(t), 0.5 + np.cos(2 * t), -0.3 * t])
        qd = np.array([np.cos(t), -2 * np.sin(2 * t), -0.3])
        qd_r = qd + rng.normal(size=3) * 0.1
        qdd_r = rng.normal(size=3)
        F = np.array([rng.normal() * 10, rng.normal() * 10, 0, 0, 0, rng.normal()])
        tp = lp.step(q, qd, qd_r, qdd_r, F_tip=F)
        ts = ls.step(q, qd, qd_r, qdd_r, F_tip=F)
        assert np.abs(tp - ts).max() <= (1e-9 if variant == "d" else 2e-4 * (1 + np.abs(ts).max()))
    # planar parameters are the spatial ones [m, hx, hy, Izz]; the others never move
    assert np.abs(lp.theta - ls.theta[:, [0, 1, 2, 6]]).max() <= (1e-9 if variant == "d" else 1e-4)
    assert np.abs(ls.theta[:, [3, 4, 5, 7, 8, 9]] - th_s[:, [3, 4, 5, 7, 8, 9]]).max() <= 1e-6
    assert np.abs(lp.theta - th_p).max() > 1e-4  # adaptation did act


def test_kinematics_against_pinocchio(vd):
    rng = np.random.default_rng(6)
    for _ in range(5):
        arm = random_spatial_arm(rng, 6)
        kin = Kin(vd, arm)
        model = arm.pinocchio(G)
        data = model.createData()
        fid = model.getFrameId("ee")
        for _ in range(20):
            q, v = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6)
            k = kin.step(q, v)
            pin.forwardKinematics(model, data, q, v)
            pin.updateFramePlacements(model, data)
            pin.computeJointJacobians(model, data, q)
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            Jd = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            assert np.abs(data.oMf[fid].translation - k["pe"]).max() < 1e-12
            assert np.abs(data.oMf[fid].rotation - k["Re"]).max() < 1e-12
            assert np.abs(J - k["J"]).max() < 1e-12
            assert np.abs(Jd - k["Jdot"]).max() < 1e-12
            assert np.abs(J @ v - k["ve"]).max() < 1e-12
