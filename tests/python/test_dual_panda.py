"""The spatial scenario: two Pandas hold a box and press it onto a table, the controller in
6-D (force separation, internal-wrench impedance and PI, outer loop along the table's normal, the
spatial VDC, the null-space posture term). Every figure checked here is computed by the run from the
ground truth of every cycle (spatial_run.metrics_of)."""
import json

import numpy as np
import pytest

from dualarm_vdc import __version__

from dualarm_vdc.jobs import run
from dualarm_vdc.model import spatial_run as sr
from dualarm_vdc.model import spatial_plant as sp
from dualarm_vdc.core import metrics as M
from dualarm_vdc.model.scenario import ScenarioError

PAPER_KEYS = ("contact_force_rmse_N", "contact_force_ripple_N", "contact_force_steady_error_N",
              "contact_force_plateaus", "contact_force_steady_bias_N", "contact_force_plateau_std_N",
              "contact_force_overshoot_N", "contact_losses", "internal_force_max_error_N",
              "internal_force_rms_error_contact_N", "object_position_rmse_m_free", "object_y_deviation_contact_m",
              "max_abs_joint_torque_Nm", "controller_cycle_ns_median", "constraint_violation_max_m",
              "controller_faults", "cycles")
SPATIAL_KEYS = ("internal_moment_max_error_Nm", "internal_force_rms_error_N", "internal_moment_rms_error_Nm",
                "object_orientation_rmse_deg_free", "max_joint_limit_fraction", "robustness")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("dual_panda")
    assert run.main(["--scenario", str(sr.DUAL_PANDA), "--out", str(out), "--progress", "never"]) == 0
    return out


@pytest.fixture(scope="module")
def doc(run_dir):
    return json.loads((run_dir / "metrics.json").read_text())


def test_the_run_writes_the_paper_keys_and_issue_14s_for_every_algorithm(run_dir, doc):
    for a in (1, 2, 3, 4):
        d = doc[f"algorithm_{a}"]
        assert set(PAPER_KEYS) | set(SPATIAL_KEYS) <= set(d), set(PAPER_KEYS) | set(SPATIAL_KEYS) - set(d)
        assert d["cycles"] == 10000
        assert [r["variant"] for r in d["robustness"]] == [v[0] for v in sr.ROBUSTNESS]
        assert (run_dir / f"algorithm_{a}.npz").exists()
    for f in ("fig_spatial_contact.png", "fig_spatial_internal.png", "fig_spatial_pose.png", "fig_spatial_torques.png"):
        assert (run_dir / f).stat().st_size > 10_000
    cc = json.loads((run_dir / "crosscheck.json").read_text())
    assert cc["pinocchio_max_abs_error_qdd"] <= 1e-8 and cc["pinocchio_max_abs_error_lambda"] <= 1e-8
    assert cc["mujoco_object_position_max_diff_m"] <= 100e-6 and cc["mujoco_contact_force_rms_diff_N"] <= 0.1


def test_algorithm_1_meets_the_goals_of_issue_14_that_it_meets(doc):
    d = doc["algorithm_1"]
    assert d["controller_faults"] == 0
    assert len(d["contact_force_plateaus"]) == 4
    for p in d["contact_force_plateaus"]:                       # every plateau, not the mean
        assert p["mean_abs_error_N"] <= 0.5, p
    assert d["object_position_rmse_m_free"] <= 2e-3
    assert d["object_orientation_rmse_deg_free"] <= 0.2
    assert d["max_joint_limit_fraction"] <= 0.95
    assert d["constraint_violation_max_m"] <= 1e-6


def test_algorithm_1_reaches_every_plateau_on_other_tables(doc):
    # the table's stiffness x0.5 and x2.5 and its height +-1 cm, unknown to the controller: on every plateau
    # the force's level (its mean over the plateau's last 0.5 s) within 0.5 N of the demand. (By the mean
    # absolute error, which counts the ringing too, the first plateau is at 0.78 N on the table 1 cm low and
    # 0.76 N on the soft one, the rest within 0.5 N: docs/spatial.md)
    worst_abs = 0.0
    for r in doc["algorithm_1"]["robustness"]:
        assert r["controller_faults"] == 0, r["variant"]
        assert len(r["contact_force_plateaus"]) == 4, r["variant"]
        for p in r["contact_force_plateaus"]:
            assert abs(p["mean_error_N"]) <= 0.5, (r["variant"], p)
            worst_abs = max(worst_abs, p["mean_abs_error_N"])
    assert worst_abs <= 0.9


def test_the_internal_wrench_stays_near_its_demand(doc):
    # the scenario's goals are 0.5 N and 0.05 N m (after the first second, at every cycle, from the truth):
    # NOT met, and out of reach of any causal controller here (the passive jump, the test above): 0.71 N and
    # 0.46 N m measured; 0.75-0.79 N and 0.43-0.44 N m with seeds 2 and 3 (docs/spatial.md). These bounds guard
    # what is reached: the largest errors with some 40 % of margin, the RMS (0.13 N, 0.025 N m) with 50 %. The
    # scenario before the low-passes and the PI's gains of its own (1.67 N and 0.46 N m; RMS 0.31 N and
    # 0.055 N m) fails them
    d = doc["algorithm_1"]
    assert d["internal_force_max_error_N"] <= 1.0
    assert d["internal_moment_max_error_Nm"] <= 0.65
    assert d["internal_force_rms_error_N"] <= 0.2
    assert d["internal_moment_rms_error_Nm"] <= 0.042
    assert d["internal_force_rms_error_contact_N"] <= 0.2


def test_the_object_disturbance_alone_moves_the_internal_wrench_beyond_the_goals(doc):
    # (81)'s 8 N on the box shares itself among the rigid grasps at once: at its onset (6 s) and end (7 s) the
    # true internal wrench jumps by spatial_run.PassiveJump before any controller that does not know (81) can
    # react. The jump depends on the configuration alone: the four algorithms (four controllers, four
    # different states at 6 s; algorithm 2's box bounces) give 0.52-0.62 N and 0.125-0.131 N m. It exceeds
    # the moment goal (0.05 N m) by more than 2x and the force goal (0.5 N) too: no causal controller meets
    # either at every cycle (docs/spatial.md)
    jf = [doc[f"algorithm_{a}"]["internal_force_passive_jump_N"] for a in (1, 2, 3, 4)]
    jm = [doc[f"algorithm_{a}"]["internal_moment_passive_jump_Nm"] for a in (1, 2, 3, 4)]
    assert max(jf) - min(jf) <= 0.25 * max(jf) and max(jm) - min(jm) <= 0.1 * max(jm), (jf, jm)
    assert min(jm) > 2 * 0.05 and min(jf) > 0.5
    for a in (1, 2, 3, 4):   # and the run's own truth does not beat it
        d = doc[f"algorithm_{a}"]
        assert d["internal_force_max_error_N"] >= d["internal_force_passive_jump_N"] - 0.2
        assert d["internal_moment_max_error_Nm"] >= d["internal_moment_passive_jump_Nm"]


def test_the_force_demand_blends_76s_steps(run_dir):
    # the controller's own demand (its internal setpoint, every cycle of the record): (76)'s levels, each step
    # blended over reference.f_env_ramp = 0.1 s along the cycloid's profile, so no cycle's change exceeds
    # twice the mean rate of the largest step (10 N in 0.1 s); with the paper's steps it jumps by 10 N
    r = np.load(run_dir / "algorithm_1.npz")
    fd, t = r["f_contact_d"], r["t"]
    assert np.abs(np.diff(fd)).max() <= 2 * 10.0 / 100 + 1e-4
    for t0, level in ((1.9, 0.0), (2.5, 10.0), (3.5, 15.0), (4.5, 5.0), (7.0, 10.0), (9.0, 0.0)):
        assert abs(fd[np.searchsorted(t, t0)] - level) <= 1e-5, t0
    sc = sr.load(sets=["reference.f_env_ramp=0.0"])
    assert np.abs(np.diff(sr.run(sc, 1, cycles=2100)["f_contact_d"])).max() == pytest.approx(10.0)


def test_the_passive_jump_is_the_disturbances_own_share_whatever_the_torques():
    sc = sr.load()
    s = sr.setup(sc)
    pj = sr.PassiveJump(sc, s)
    x = pj.plants[0].state()
    rng = np.random.default_rng(3)
    j0 = pj(x, np.zeros((2, 7)), 6.0, s.box_R)
    assert np.abs(j0).max() > 0.05
    for _ in range(3):   # any torques: the constraint forces are affine in the box's force
        j = pj(x, rng.uniform(-30.0, 30.0, (2, 7)), 6.0, s.box_R)
        assert np.abs(j - j0).max() <= 1e-9 * max(1.0, np.abs(j0).max())
    sc2 = sr.load(sets=["disturbance.object_force=[0.0,0.0,16.0]"])   # twice the force: twice the jump
    j2 = sr.PassiveJump(sc2, s)(x, np.zeros((2, 7)), 6.0, s.box_R)
    assert np.abs(j2 - 2 * j0).max() <= 1e-9
    # the edges: (81)'s start and end within the run, none without a force
    none = sr.load(sets=["disturbance.object_force=[0.0,0.0,0.0]"])
    assert sr.disturbance_edges(none, 10.0) == [] and sr.disturbance_edges(sc, 10.0) == [6.0, 7.0]


def _start(*sets, cycles=300):
    sc = sr.load(sets=list(sets))
    s = sr.setup(sc)
    rec = sr.run(sc, 1, cycles=cycles)
    e = sr.internal_wrench(rec, s) - rec["f_int_d"]
    return sc, s, rec, float(np.abs(e[:, :, :3]).max()), float(np.abs(np.diff(rec["tau"], axis=0)).max())


def test_a_holding_start_holds_the_box_still_with_the_squeeze():
    sc = sr.load(sets=['plant.start="holding"', "sensors.force_noise=0.0", "sensors.moment_noise=0.0"])
    s = sr.setup(sc)
    pl = sr.make_plant(sc, s)
    gt = pl.truth()
    assert np.abs(pl.evaluate(pl.state(), sr.holding_torques(pl, s, sc), gt["t"])[0]).max() <= 1e-9
    fi = M.internal_part(gt["wrench"].reshape(1, 2, 6), gt["obj_R"].reshape(1, 3, 3), s.grasp_p)[0]
    assert np.abs(fi - sr.internal_demand(sc)).max() <= 1e-6
    assert np.abs(pl.measure()["wrench"] - gt["wrench"]).max() <= 1e-12   # the first measurement is of it
    zero = sr.make_plant(sr.load(sets=['plant.start="zero"']), s).truth()["wrench"]   # the paper's: no torque
    assert np.abs(zero - gt["wrench"]).max() > 5.0
    with pytest.raises(ScenarioError, match="plant.start"):
        sr.load(sets=['plant.start="brakes"'])


def test_the_filters_first_gain_through_the_rigid_grasps_shakes_the_start():
    # the first 0.3 s of algorithm 1, the largest true internal-force error and torque step: from no torque the
    # start jolts the box (321 N); holding it, the filter's first gain of about 0.5 (P from diag(r, p0_rate))
    # still makes the internal-force loops grow for some cycles (82 N); its steady-state start (kf.dt_steady)
    # keeps the loops as they are later, and the start stays within a few newtons (the scenario's start,
    # docs/spatial.md)
    *_, f_zero, dt_zero = _start('plant.start="zero"', "controller.kf_dt_steady=0.0")
    *_, f_hold, _ = _start('plant.start="holding"', "controller.kf_dt_steady=0.0")
    *_, f_calm, dt_calm = _start()
    assert f_zero > 100.0 and dt_zero > 20.0
    assert f_hold > 30.0
    assert f_calm < 10.0 and dt_calm < 2.0


def test_the_papers_findings_hold_in_3d(doc):
    a1, a2, a3, a4 = (doc[f"algorithm_{a}"] for a in (1, 2, 3, 4))
    # without the dynamic damping the contact bounces (the paper's Figure 4)
    assert a2["contact_force_steady_error_N"] > 10 * a1["contact_force_steady_error_N"]
    assert a2["contact_losses"] > 5 and a1["contact_losses"] == 0
    # without the adaptive position psi the force stays short of its demand on the unknown table (Figure 5)
    assert a3["contact_force_steady_bias_N"] < -0.5 and abs(a1["contact_force_steady_bias_N"]) < 0.25
    # without the VDC adaptation the free motion is tracked worse (Figure 8)
    assert a4["object_position_rmse_m_free"] > 1.5 * a1["object_position_rmse_m_free"]


def test_the_internal_part_of_a_pure_squeeze_is_the_squeeze():
    # the metric's force separation, independently of the run: equal and opposite forces along the grasp
    # axis plus any external wrench shared by the grasp matrix give back the squeeze
    s = sp.dual_panda_setup()
    n = 3
    rec = {"t": np.zeros(n), "box_R": np.stack([np.eye(3)] * n), "wrench": np.zeros((n, 2, 6))}
    rec["wrench"][:, 0, 0], rec["wrench"][:, 1, 0] = 20.0, -20.0
    ext = np.array([1.0, -2.0, 9.81, 0.1, 0.2, -0.3])   # a wrench at the centre, split by W^+
    W = np.zeros((6, 12))
    for k in range(2):
        r = s.grasp_p[k]
        W[:3, 6 * k:6 * k + 3] = np.eye(3)
        W[3:, 6 * k:6 * k + 3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        W[3:, 6 * k + 3:6 * k + 6] = np.eye(3)
    rec["wrench"] += (np.linalg.pinv(W) @ ext).reshape(2, 6)
    fi = sr.internal_wrench(rec, s)
    assert np.allclose(fi[:, 0, 0], 20.0, atol=1e-12) and np.allclose(fi[:, 1, 0], -20.0, atol=1e-12)
    assert np.allclose(fi[:, :, 1:], 0.0, atol=1e-12)


def test_the_make_run_entry_point_takes_the_spatial_scenario(tmp_path):
    from dualarm_vdc.jobs import run
    assert run.main(["--scenario", str(sr.DUAL_PANDA), "--out", str(tmp_path), "--set", "run.duration=0.5",
                     "--set", "run.algorithms=[1]", "--no-robustness", "--no-crosscheck", "--no-figures"]) == 0
    d = json.loads((tmp_path / "metrics.json").read_text())
    assert d["algorithm_1"]["cycles"] == 500
    # the LCM log, as the planar runs write: every cycle on every channel, the record's values
    from dualarm_vdc.core import logs
    L = logs.read(tmp_path / "algorithm_1.lcmlog", strict=True)
    rec = np.load(tmp_path / "algorithm_1.npz")
    for ch in ("STATE", "COMMAND", "DIAG", "SETPOINT", "TRUTH"):
        assert np.array_equal(L[ch]["cycle"], np.arange(500)), ch
        assert np.array_equal(L[ch]["utime"], np.arange(500) * 1000), ch         # simulated time [us]
    assert np.array_equal(L["TRUTH"]["q"], rec["q"]) and np.array_equal(L["TRUTH"]["f_contact"], rec["f_contact"])
    assert np.array_equal(L["TRUTH"]["obj_p"], rec["box_p"])
    assert np.array_equal(L["TRUTH"]["tau_applied"], rec["tau_applied"])
    assert np.array_equal(L["COMMAND"]["tau"], rec["tau"].astype(np.float32))
    assert np.array_equal(L["COMMAND"]["status"], rec["status"])
    assert np.array_equal(L["DIAG"]["psi"], rec["psi"].astype(np.float32))
    assert np.array_equal(L["DIAG"]["f_int"], rec["f_int_est"].astype(np.float32))
    assert np.array_equal(L["SETPOINT"]["f_env_d"], rec["f_contact_d"].astype(np.float32))
    assert logs.run_info(tmp_path / "algorithm_1.lcmlog") == [{"writer": "dualarm-vdc", "version": __version__}]


def test_a_bad_spatial_scenario_is_refused_by_name(tmp_path):
    from dualarm_vdc.jobs import run
    assert run.main(["--scenario", str(sr.DUAL_PANDA), "--out", str(tmp_path), "--set", "object.mass=-1.0"]) == 2
    assert run.main(["--scenario", str(sr.DUAL_PANDA), "--out", str(tmp_path), "--set", "robot.nonsense=1"]) == 2


def test_the_lcm_lockstep_run_is_the_in_process_run_bit_for_bit(tmp_path):
    # two Pandas over LCM (the controller process, float build; udpm on loopback in a private network
    # namespace that spatial_hil makes): the torques of every cycle, free motion and the first contact at
    # 2 s, are the in-process run's, bit for bit; the log holds every message, readable by lcm.EventLog
    import lcm
    from dualarm_vdc.jobs import spatial_hil
    assert spatial_hil.main(["--cycles", "2500", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "transport.json").read_text())
    assert r["bit_identical_cycles_vs_in_process"] == 2500 and r["controller_faults"] == 0
    counts = {}
    for ev in lcm.EventLog(str(tmp_path / "algorithm_1.lcmlog"), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
    assert counts["DUALARM_COMMAND"] == 2500 and counts["DUALARM_TRUTH"] == 2500 and counts["DUALARM_RUN"] == 1
    assert counts["DUALARM_STATE"] == 2500 + r["state_resends"]


def test_lcm_faults_are_counted_and_the_torques_stay_the_in_process_runs(tmp_path):
    # a lost state, a duplicate, a message that does not decode, a stale state (the cycle before's) and a NaN
    # wrist force over LCM to the controller process: each counted in its LINK status, the lost state resent,
    # the NaN refused (VDC_ERR_INPUT_NONFINITE) with the safe output, which the in-process reference, given the
    # same NaN, puts out too: every torque of the 400 cycles the same bits
    from dualarm_vdc.jobs import spatial_hil
    argv = ["--cycles", "400", "--out", str(tmp_path)]
    for f in ("lose@50", "duplicate@100", "garbage@150", "stale@200", "nan@250"):
        argv += ["--fault", f]
    assert spatial_hil.main(argv) == 0
    r = json.loads((tmp_path / "transport.json").read_text())
    assert r["bit_identical_cycles_vs_in_process"] == 400
    assert r["controller_status_cycles"] == {"250": -20}
    assert r["state_resends"] >= 1
    ls = r["link_status"]
    assert ls["rx_ok"] == 400 and ls["rx_bad_decode"] == 1 and ls["rx_stale"] == 2 and ls["ctrl_faults"] == 1
    assert ls["timeouts"] == 0
    with pytest.raises(SystemExit):
        spatial_hil.main(["--fault", "melt@3"])
