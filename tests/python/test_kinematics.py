"""Task-space inversion (26)-(27): exact for square J, damped least squares
near singularities (reported), finite-difference checks of J and J-dot."""
import numpy as np

from dualarm_vdc.core.arm import planar_arm
from dualarm_vdc.core.blocks import Kin


def arm_a():
    return planar_arm([1.0, 1.0, 0.25], [4.0, 3.0, 1.0], base_p=(-0.6, 1.25))


def test_exact_inverse_when_regular(vd):
    kin = Kin(vd, arm_a())
    kin.p.w_min = 0.05
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = np.array([rng.uniform(-3, 3), rng.uniform(0.5, 2.6) * rng.choice([-1, 1]), rng.uniform(-3, 3)])
        k = kin.step(q)
        Jt = k["J"][[0, 1, 5]]
        x = rng.normal(size=3)
        st, qd, dls = kin.solve(x)
        assert st == 0 and not dls
        assert np.allclose(Jt @ qd, x, atol=1e-12)
        assert np.isclose(k["w"], abs(np.linalg.det(Jt)), rtol=1e-12)


def test_dls_near_singularity(vd):
    """Stretched elbow (q2 = 0): det J = 0. DLS is used, reported, and the
    result is finite and equals J^T (J J^T + lambda^2 I)^-1 x."""
    kin = Kin(vd, arm_a())
    kin.p.w_min = 0.05
    kin.p.lambda_max = 0.1
    for q2 in [0.0, 1e-6, 0.02]:
        k = kin.step(np.array([0.3, q2, -0.2]))
        Jt = k["J"][[0, 1, 5]]
        x = np.array([0.1, -0.2, 0.05])
        st, qd, dls = kin.solve(x)
        assert st == 0 and dls and np.all(np.isfinite(qd))
        w = abs(np.linalg.det(Jt))
        lam2 = 0.1**2 * (1 - (w / 0.05) ** 2)
        ref = Jt.T @ np.linalg.solve(Jt @ Jt.T + lam2 * np.eye(3), x)
        assert np.allclose(qd, ref, atol=1e-9)
        assert np.abs(qd).max() < 1e3


def test_jacobian_and_jdot_by_finite_differences(vd):
    kin = Kin(vd, arm_a())
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(10):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3)
        k = kin.step(q, qd)
        # J columns: derivative of the end-effector pose along each joint
        for i in range(3):
            dq = np.zeros(3)
            dq[i] = h
            kp, km = kin.step(q + dq), kin.step(q - dq)
            assert np.allclose((kp["pe"] - km["pe"]) / (2 * h), k["J"][:3, i], atol=1e-7)
        kp, km = kin.step(q + h * qd), kin.step(q - h * qd)
        assert np.allclose((kp["J"] - km["J"]) / (2 * h), k["Jdot"], atol=1e-7)
