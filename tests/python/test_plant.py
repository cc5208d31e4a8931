"""The plant (host/plant): single-arm dynamics against Pinocchio, the closed
chain against MuJoCo, constraint violation, energy, and the wrist sensors.
Tolerances and their reasons: docs/tolerances.md."""
import numpy as np
import pinocchio as pin
import pytest

from dualarm_vdc.model import mujoco_model as MJ
from dualarm_vdc.model import scenario as S
from dualarm_vdc.core.arm import planar_arm, random_spatial_arm
from dualarm_vdc.core.blocks import Ctrl
from dualarm_vdc.model.plant import ArmDyn, Plant

QUIET = list(S.QUIET)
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
    from dualarm_vdc.model.plant import load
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


def test_planar_evaluation_equals_the_general_3d_form():
    """The plant integrates a planar form of the closed chain (angle sums,
    planar CRBA and RNEA, planar_arm.hpp). On random states (off the grasp
    manifold too, so that Baumgarte's terms count), random torques and times,
    its z'' and lambda equal the general 3-D form's (arm_dynamics.hpp, the
    form checked against Pinocchio above) to 1e-12 relative (and the form
    compiled for 3 joints equals its run-time-sized twin bit for bit): both are exact
    algorithms in double, so they differ by rounding only (about 1e-15 times
    the condition of the 6 x 6 constraint system). Also with off-diagonal
    link inertias and out-of-line centres of mass, which only the general
    form carries explicitly."""
    rng = np.random.default_rng(11)
    base = Plant(S.load(sets=["environment.stiffness=20000"]))
    variant_params = base.pl.ffi.new("dp_plant_params_t *", base.p[0])
    for k in range(2):
        a = variant_params.arm[k]
        for i in range(3):
            a.com[i][1] = 0.05 * (i + 1) * (-1) ** k
            a.com[i][2] = 0.1
            for d in (0, 4, 8):
                a.inertia_c[i][d] += 0.05
            a.inertia_c[i][2] = a.inertia_c[i][6] = 0.01
            a.inertia_c[i][5] = a.inertia_c[i][7] = -0.02
    variant_params.gravity[2] = 1.5   # out of the plane: no effect on either form
    worst = 0.0
    for p in (base, Plant(None, params=variant_params)):
        g0 = p.truth()
        z0 = np.concatenate([g0["q"][0], g0["q"][1], g0["obj_p"][:2], [0.0]])
        for _ in range(200):
            z = z0 + rng.normal(size=z0.size) * 0.05
            zd = rng.normal(size=z0.size) * 1.5
            tau = rng.normal(size=(2, 3)) * 30
            t = rng.uniform(0, 10)
            a1, l1 = p.evaluate(z, zd, tau, t)
            a2, l2 = p.evaluate(z, zd, tau, t, generic=True)
            a3, l3 = p.evaluate(z, zd, tau, t, runtime_sizes=True)
            # the 3-joint code with compile-time sizes is the run-time-sized code unrolled: bit for bit
            assert np.array_equal(a1, a3) and np.array_equal(l1, l3)
            worst = max(worst, np.max(np.abs(a1 - a2)) / max(1.0, np.max(np.abs(a2))),
                        np.max(np.abs(l1 - l2)) / max(1.0, np.max(np.abs(l2))))
    print("worst relative difference", worst)
    assert worst < 1e-12, worst


def test_plant_accuracy_against_16_substeps():
    """docs/plant.md's accuracy, measured as make bench measures it: the
    whole closed loop (double controller, noise off) at the default 2 RK4
    sub-steps against 16. Bounds: 1 um on the object's centre, 10 mN on the
    contact force, 1e-10 m constraint violation, orders of magnitude apart
    from what one sub-step gives (docs/plant.md's table, generated)."""
    from dualarm_vdc.perf.bench import plant_accuracy
    a = plant_accuracy([])
    assert a["substeps"] == 2 and a["reference_substeps"] == 16 and a["cycles"] == 10000
    assert a["object_centre_max_error_m"] < 1e-6, a
    assert a["contact_force_max_error_N"] < 1e-2, a
    assert a["constraint_violation_max_m"] < 1e-10, a
    one = plant_accuracy(["plant.substeps=1"])
    assert one["object_centre_max_error_m"] > 1e-5   # the measure tells integrators apart
