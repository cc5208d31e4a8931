"""The plant (host/plant): single-arm dynamics against Pinocchio, the closed
chain against MuJoCo, constraint violation, energy, and the wrist sensors.
Tolerances and their reasons: docs/tolerances.md."""
import numpy as np
import pinocchio as pin
import pytest

from dualarm_vdc import mujoco_model as MJ
from dualarm_vdc import scenario as S
from dualarm_vdc.arm import planar_arm, random_spatial_arm
from dualarm_vdc.blocks import Ctrl
from dualarm_vdc.plant import ArmDyn, Plant

QUIET = ["sensors.force_noise=0", "sensors.moment_noise=0", "sensors.contact_noise=0",
         "sensors.encoder_counts_per_rev=0", 'sensors.velocity="true"']
NO_DIST = ["disturbance.coulomb=0", "disturbance.viscous=0", "disturbance.torque_amp=[0,0]",
           "disturbance.object_force=[0,0]"]


def arms_under_test():
    rng = np.random.default_rng(7)
    yield "paper", planar_arm([1.0, 1.0, 0.25], [4.0, 3.0, 1.0], base_p=(1.6, 1.25), base_angle=np.pi), (0, -9.8, 0)
    for n in (3, 6, 7):
        yield f"spatial{n}", random_spatial_arm(rng, n), tuple(rng.normal(size=3) * 5)


@pytest.mark.parametrize("name,arm,g", list(arms_under_test()), ids=lambda v: v if isinstance(v, str) else "")
def test_arm_dynamics_match_pinocchio(name, arm, g):
    """Forward dynamics (ours: RNEA + CRBA + Cholesky) against Pinocchio's ABA,
    the mass matrix against CRBA and inverse dynamics against RNEA: 1e-9."""
    d = ArmDyn(arm, g)
    model = arm.pinocchio(g)
    data = model.createData()
    rng = np.random.default_rng(len(name))
    worst = 0.0
    for _ in range(50):
        q, qd, tau = rng.uniform(-np.pi, np.pi, arm.n), rng.normal(size=arm.n) * 2, rng.normal(size=arm.n) * 20
        qdd = pin.aba(model, data, q, qd, tau)
        worst = max(worst, np.abs(d.forward(q, qd, tau) - qdd).max())
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(d.mass_matrix(q) - M).max() <= 1e-9
        assert np.abs(d.inverse(q, qd, qdd) - pin.rnea(model, data, q, qd, qdd)).max() <= 1e-9
    assert worst <= 1e-9


def test_plant_rejects_bad_parameters():
    for s, code in [("environment.normal=[0.0,2.0]", "DP_ERR_ENV"), ("object.mass=-1.0", "DP_ERR_MASS"),
                    ("plant.substeps=0", "DP_ERR_INTEGRATOR"), ("sensors.force_noise=-0.1", "DP_ERR_NOISE"),
                    ("disturbance.sign_width=0.0", "DP_ERR_NONFINITE")]:
        with pytest.raises(ValueError, match=code):
            Plant(S.load(sets=[s]))
    # arm b's q0 no longer on its grasp point (the grasp was built from the original q0)
    from dualarm_vdc.plant import load
    pl = load()
    P = S.plant_params(pl, S.load())
    P.q0[1][0] += 0.01
    out = pl.ffi.new("dp_plant_t **")
    assert pl.status_str(pl.lib.dp_plant_create(P, out)).startswith("DP_ERR_GRASP") and out[0] == pl.ffi.NULL
    P = S.plant_params(pl, S.load())
    P.arm[0].mass[1] = float("nan")
    assert pl.status_str(pl.lib.dp_plant_create(P, out)).startswith("DP_ERR_MASS")


def test_energy_is_conserved_without_friction_disturbances_and_control():
    """Torques zero, friction and disturbances off: the closed chain falls
    under gravity onto a floor spring (K_env = 8000 N/m, 510 N peaks) and
    bounces for 3 s. Kinetic + gravity + spring energy stays within 1e-3 J of
    its initial 262.76 J (measured 1.1e-4 J with 2 RK4 sub-steps)."""
    sc = S.load(sets=NO_DIST + ["environment.surface_y=0.9", "environment.normal=[0.0,-1.0]"])
    p = Plant(sc)
    E0 = p.truth()["energy"]
    worst, contact_cycles = 0.0, 0
    for _ in range(3000):
        assert p.step(np.zeros((2, 3))) == 0
        g = p.truth()
        worst = max(worst, abs(g["energy"] - E0))
        contact_cycles += g["f_contact"] > 0
    assert contact_cycles > 500          # the spring was exercised
    assert worst <= 1e-3


def test_wrist_sensors_equal_the_constraint_wrenches():
    """With noise off, the wrist reading of each arm equals the wrench the
    end-effector exerts on the object, recomputed independently from
    Pinocchio: J^T lambda = RNEA(q, qd, qdd) - tau - tau_dis, wrench = -lambda.
    And with noise on, reading minus truth has the configured spread."""
    sc = S.load(sets=QUIET)
    p = Plant(sc)
    arms = S.arms(sc)
    models = [a.pinocchio((0, -9.8, 0)) for a in arms]
    datas = [m.createData() for m in models]
    rng = np.random.default_rng(3)
    for k in range(300):
        p.step(rng.normal(size=(2, 3)) * 20 + np.array([[0, -40, -5], [0, 40, 5]]))
        m, g = p.measure(), p.truth()
        for a in range(2):
            tau_id = pin.rnea(models[a], datas[a], g["q"][a], g["qd"][a], g["qdd"][a])
            JtL = tau_id - g["tau_applied"][a] - g["tau_disturbance"][a]
            fid = models[a].getFrameId("ee")
            J = pin.computeFrameJacobian(models[a], datas[a], g["q"][a], fid, pin.LOCAL_WORLD_ALIGNED)[[0, 1, 5]]
            lam = np.linalg.solve(J.T, JtL)
            assert np.allclose(m["wrench"][a][[0, 1, 5]], -lam, rtol=1e-7, atol=1e-7)
            assert np.allclose(m["wrench"][a], g["wrench"][a], atol=1e-12)
    noisy = Plant(S.load())
    d = []
    for _ in range(4000):
        noisy.step(np.zeros((2, 3)))
        m, g = noisy.measure(), noisy.truth()
        d.append((m["wrench"] - g["wrench"]).ravel())
    sd = np.std(np.array(d), axis=0).reshape(2, 6)
    assert np.allclose(sd[:, :3], 0.5, rtol=0.05) and np.allclose(sd[:, 3:], 0.05, rtol=0.05)


def test_encoder_quantisation():
    p = Plant(S.load(sets=["sensors.encoder_counts_per_rev=4096"]))
    p.step(np.zeros((2, 3)))
    m = p.measure()
    res = 2 * np.pi / 4096
    assert np.allclose(np.round(m["q"] / res) * res, m["q"], atol=1e-12)
    assert np.abs(m["q"] - p.truth()["q"]).max() <= res / 2 + 1e-12


def _ctrl(vdc, sc):
    c = Ctrl(vdc)
    c.p = S.ctrl_params(vdc, sc, 1)
    assert vdc.lib.vdc_ctrl_init(c.p, c.c, c.bound) == 0
    return c


def test_closed_chain_matches_mujoco(vd):
    """The whole scenario (10 s, friction off, noise off), each plant under its
    own copy of the controller (double build): the object centre agrees within
    50 um (measured 3.2 um) and the contact force RMS difference is within
    0.1 N (measured 0.003 N). MuJoCo: RK4 at 0.25 ms, welds for the grasp
    (solref 2 ms), the wall spring as xfrc_applied; our plant: RK4, 2 sub-steps.
    Our constraint violation stays below 1e-7 m over the run."""
    sc = S.load(sets=QUIET + ["disturbance.coulomb=0", "disturbance.viscous=0"])
    P, M = Plant(sc), MJ.MjPlant(sc)
    cP, cM = _ctrl(vd, sc), _ctrl(vd, sc)
    dp, df, viol = [], [], 0.0
    for k in range(10000):
        m, g, mm = P.measure(), P.truth(), MJ.measure(M)
        tP, sP, _, _ = cP.step(m["q"], m["qd"], m["wrench"], m["f_contact"])
        tM, sM, _, _ = cM.step(mm["q"], mm["qd"], mm["wrench"], mm["f_contact"])
        assert sP == 0 and sM == 0
        dp.append(np.linalg.norm(M.object_pose()[0][:2] - g["obj_p"][:2]))
        df.append(mm["f_contact"] - g["f_contact"])
        viol = max(viol, g["violation_pos"])
        assert P.step(tP) == 0
        M.step(tM)
    df = np.array(df)
    assert max(dp) <= 50e-6
    assert np.sqrt(np.mean(df ** 2)) <= 0.1
    assert viol <= 1e-7
