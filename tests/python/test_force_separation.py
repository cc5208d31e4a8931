"""Force separation (16)-(19) on random poses and wrenches, planar (m = 3)
and spatial (m = 6): F_E + F_I = F, J_o^T F_I = 0, and F_E equals numpy's
pseudo-inverse result. Tolerances: 1e-10 relative to |F| in double;
2e-5 in float (a few ulps through a 6x6 Cholesky)."""
import numpy as np
import pytest

from dualarm_vdc.verify import reference as ref
from dualarm_vdc.core.arm import random_rotation, rotz
from dualarm_vdc.core.blocks import fsep, object_jacobian


@pytest.mark.parametrize("variant", ["d", "f"])
@pytest.mark.parametrize("rows", [(0, 1, 5), (0, 1, 2, 3, 4, 5)])
def test_separation_identities(variant, rows, request):
    vdc = request.getfixturevalue("vd" if variant == "d" else "vf")
    rng = np.random.default_rng(10)
    m = len(rows)
    rtol = 1e-10 if variant == "d" else 2e-5
    for _ in range(200):
        R = rotz(rng.uniform(-np.pi, np.pi)) if m == 3 else random_rotation(rng)
        ra = rng.uniform(-0.5, 0.5, 3)
        rb = rng.uniform(-0.5, 0.5, 3)
        if m == 3:
            ra[2] = rb[2] = 0.0
        Joa = object_jacobian(vdc, rows, R, ra)
        Job = object_jacobian(vdc, rows, R, rb)
        assert np.allclose(Joa, ref.object_jacobian(R, ra, rows), atol=1e-6)
        F = rng.normal(size=2 * m) * 30.0
        FE, FI = fsep(vdc, Joa, Job, F)
        scale = np.abs(F).max()
        Jo = np.vstack([Joa, Job])
        assert np.abs(FE + FI - F).max() <= rtol * scale
        assert np.abs(Jo.T @ FI).max() <= 10 * rtol * scale
        FE_ref, FI_ref = ref.force_separation(Joa, Job, F)
        assert np.abs(FE - FE_ref).max() <= 10 * rtol * scale
        assert np.abs(FI - FI_ref).max() <= 10 * rtol * scale


def test_pure_squeeze_is_internal(vd):
    """Eq. (75) squeeze of a level object: all internal, no external part."""
    rows = (0, 1, 5)
    R = np.eye(3)
    Joa = object_jacobian(vd, rows, R, np.array([-0.1, 0, 0]))
    Job = object_jacobian(vd, rows, R, np.array([0.1, 0, 0]))
    F = np.array([25.0, 0, 0, -25.0, 0, 0])
    FE, FI = fsep(vd, Joa, Job, F)
    assert np.abs(FE).max() < 1e-12 and np.allclose(FI, F)
    # carrying the weight (9.8 N up, shared) is all external
    F = np.array([0, 4.9, 0, 0, 4.9, 0.0])
    FE, FI = fsep(vd, Joa, Job, F)
    assert np.abs(FI).max() < 1e-12
