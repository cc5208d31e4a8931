"""The dual-Panda scenario's robot: the Franka Emika Panda of the example-robot-data wheel (dualarm_vdc.model.panda).
Its URDF, loaded by Pinocchio with the fingers locked, is the oracle; our arm table is built from the
same model, and three independent computations must agree with its RNEA / CRBA on random states:
- the table itself, rebuilt by ArmModel.pinocchio (joint by joint, RZ joints): 1e-9;
- the plant's general 3-D arm dynamics (host/plant/arm_dynamics.cpp): 1e-9;
- the firmware's spatial VDC with exact parameters (adaptation off, K_D = 0, q_r = q), double build:
  1e-9 N m (the brief's bound); the float build: test_vdc_pinocchio.py's 2e-5 (1 + |tau|).
Gravity along -z, the URDF's world."""
import numpy as np
import pinocchio as pin
import pytest

from dualarm_vdc.model import panda
from dualarm_vdc.core.blocks import Link
from dualarm_vdc.model.plant import ArmDyn

G = (0.0, 0.0, -9.81)


def states(rng, arm, k):
    for _ in range(k):
        q = rng.uniform(arm.q_min, arm.q_max)
        yield q, rng.uniform(-2.0, 2.0, arm.n), rng.uniform(-5.0, 5.0, arm.n)


def oracle():
    m = panda.model().copy()
    m.gravity.linear = np.array(G)
    return m, m.createData()


def test_the_panda_comes_from_the_urdf():
    arm = panda.arm()
    m = panda.model()
    assert arm.n == 7 and m.nq == 7
    assert np.allclose(arm.mass.sum(), sum(m.inertias[j].mass for j in range(1, 8)))
    assert np.all(arm.q_min < arm.q_max) and arm.tool_p[2] > 0.05        # the flange is ahead of joint 7


def test_our_table_rebuilt_equals_the_urdf_model():
    arm = panda.arm()
    ours = arm.pinocchio(G)
    d_ours = ours.createData()
    m, d = oracle()
    rng = np.random.default_rng(14)
    worst = 0.0
    for q, v, a in states(rng, arm, 50):
        worst = max(worst, np.abs(pin.rnea(ours, d_ours, q, v, a) - pin.rnea(m, d, q, v, a)).max())
    assert worst < 1e-9, worst


def test_the_plant_arm_dynamics_match_pinocchio_on_the_panda():
    arm = panda.arm()
    dyn = ArmDyn(arm, gravity=G)
    m, d = oracle()
    rng = np.random.default_rng(15)
    for q, v, a in states(rng, arm, 50):
        assert np.abs(dyn.inverse(q, v, a) - pin.rnea(m, d, q, v, a)).max() < 1e-9
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(dyn.mass_matrix(q) - M).max() < 1e-9


@pytest.mark.parametrize("variant", ["d", "f"])
def test_the_spatial_vdc_equals_rnea_on_the_panda(variant, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    arm = panda.arm()
    link = Link(vdc, arm, "spatial", gravity=G)
    m, d = oracle()
    rng = np.random.default_rng(16)
    worst = 0.0
    for q, v, a in states(rng, arm, 40):
        ref = pin.rnea(m, d, q, v, a)
        tau = link.step(q, v, v, a)
        err = np.abs(tau - ref).max()
        bound = 1e-9 if variant == "d" else 2e-5 * (1.0 + np.abs(ref).max())
        assert err <= bound, (variant, err, bound)
        worst = max(worst, err)
    print(f"{variant}: largest difference {worst:.3g} N m")


def test_two_pandas_hold_the_box_between_their_flanges():
    """dual_setup's postures (the IK of the dual-Panda scenario, its lengths ASSUMPTIONs): checked on the
    URDF model, placed at each base, independently of the IK's own model: the flanges are on the box's
    two faces (box_width apart, centred on the box), their z axes point at each other, the joints are
    inside their limits, and the two arms' postures mirror each other."""
    m = panda.model()
    a, b, qa, qb, centre = panda.dual_setup(separation=1.2, box_width=0.3, height=0.5)
    poses = []
    for arm_k, q in ((a, qa), (b, qb)):
        assert np.all(q > arm_k.q_min) and np.all(q < arm_k.q_max)
        d = m.createData()
        pin.framesForwardKinematics(m, d, q)
        base = pin.SE3(np.asarray(arm_k.base_R), np.asarray(arm_k.base_p))
        poses.append(base * d.oMf[m.getFrameId(panda.FLANGE)])
    pa, pb = poses
    assert np.allclose(pa.translation, centre - [0.15, 0.0, 0.0], atol=1e-9)
    assert np.allclose(pb.translation, centre + [0.15, 0.0, 0.0], atol=1e-9)
    assert np.allclose(pa.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-9)
    assert np.allclose(pb.rotation[:, 2], [-1.0, 0.0, 0.0], atol=1e-9)
    assert np.allclose(qa, qb, atol=1e-9)                       # the mirror image
