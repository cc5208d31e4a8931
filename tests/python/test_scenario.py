"""The paper's scenario in closed loop (`make run`'s code path): the log, the
metrics, the paper's findings, robustness to the unknown environment, and
the scenario file's overrides."""
import json
import subprocess

import numpy as np
import pytest

from dualarm_vdc.core import logs, metrics
from dualarm_vdc.jobs import run as runner
from dualarm_vdc.model import scenario as S
from dualarm_vdc.core.paths import ROOT
from dualarm_vdc.model.sim import Sim, SimError

METRIC_KEYS = ["contact_force_rmse_N", "contact_force_ripple_N", "contact_force_steady_error_N",
               "internal_force_max_error_N", "object_position_rmse_m_free", "object_y_deviation_contact_m",
               "max_abs_joint_torque_Nm", "controller_cycle_ns_median"]


@pytest.fixture(scope="module", params=["float", "fixed"])
def paper(request, tmp_path_factory):
    """`make run` with the firmware's float build, and with the fixed-point build (Q31.32, the planar3 preset:
    docs/fixed-point.md): the paper's findings below hold on both."""
    out = tmp_path_factory.mktemp(f"paper-{request.param}")
    assert runner.main(["--out", str(out), "--progress", "never",
                        "--set", f'run.controller_scalar="{request.param}"']) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["_about"]["controller_scalar"] == request.param
    return out, m


def test_metrics_json_has_every_algorithm_and_metric(paper):
    out, m = paper
    for a in (1, 2, 3, 4):
        for k in METRIC_KEYS:
            assert np.isfinite(m[f"algorithm_{a}"][k]), (a, k)
        assert m[f"algorithm_{a}"]["controller_faults"] == 0
    for f in ("fig4_contact_force_alg1_alg2", "fig5_contact_force_alg3_alg4", "fig6_y_position_error",
              "fig7_internal_force_error", "fig8_torque_joint1", "fig9_torque_joint2", "fig10_torque_joint3"):
        png = out / f"{f}.png"
        assert png.stat().st_size > 20000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_log_holds_every_cycle_and_liblcm_reads_it(paper, tmp_path):
    """Every cycle on every channel, counters contiguous; liblcm's own reader
    (lcm-logfilter) parses the file and what it writes lcm.EventLog reads back."""
    out, _ = paper
    log = out / "algorithm_1.lcmlog"
    L = logs.read(log)
    assert L["_undecodable"] == {} and L["LINK"] == {}
    for ch in ("STATE", "COMMAND", "SETPOINT", "DIAG", "TRUTH"):
        assert np.array_equal(L[ch]["cycle"], np.arange(10000)), ch
        assert np.array_equal(L[ch]["utime"], np.arange(10000) * 1000), ch
    dst = tmp_path / "truth.lcmlog"
    subprocess.run([str(ROOT / ".venv" / "bin" / "lcm-logfilter"), "-c", "DUALARM_TRUTH", str(log), str(dst)],
                   check=True, capture_output=True)
    T = logs.read(dst, channels=["TRUTH"])["TRUTH"]
    assert np.array_equal(T["cycle"], np.arange(10000))
    assert np.array_equal(T["f_contact"], L["TRUTH"]["f_contact"])


def test_metrics_recomputed_from_the_log_match(paper):
    out, m = paper
    again = metrics.compute(logs.read(out / "algorithm_2.lcmlog"))
    for k in METRIC_KEYS:
        assert again[k] == pytest.approx(m["algorithm_2"][k], rel=1e-12)


def test_dynamic_damping_reduces_vibration(paper):
    """Paper: algorithm 1 tracks the contact force with less vibration than 2.
    Measured ripple 0.15 N against 5.5 N (algorithm 2 bounces off the surface)."""
    _, m = paper
    assert m["algorithm_1"]["contact_force_ripple_N"] < 0.5 * m["algorithm_2"]["contact_force_ripple_N"]
    assert m["algorithm_1"]["contact_force_rmse_N"] < m["algorithm_2"]["contact_force_rmse_N"]


def test_adaptive_position_removes_the_steady_error_which_grows_with_K_o(paper):
    """Paper: algorithm 3 (psi = 0) keeps a steady force error that grows with
    K_o; algorithm 1 removes it. Expected for psi = 0 with the wall 1 cm inside
    the path: (K_env dx - F_d) K_o / (K_o + K_env)."""
    _, m = paper
    b1 = m["algorithm_1"]["contact_force_steady_bias_N"]
    b3 = m["algorithm_3"]["contact_force_steady_bias_N"]
    by = m["algorithm_3_by_K_o"]
    assert abs(b1) < 0.1
    assert b3 > 0.5 and b3 > 10 * abs(b1)
    assert b3 < by["1000"]["contact_force_steady_bias_N"] < by["3000"]["contact_force_steady_bias_N"]
    # the static prediction per plateau (wall dx = 5 mm inside the path): about 1 N at K_o = 300.
    # It assumes a rigid position loop, so it holds while K_o is small against the arms' own
    # stiffness (at K_o = 3000 the arms yield: 6.2 N measured for 8.2 N predicted at F_d = 10 N)
    dx = 1.1 - S.load()["environment"]["surface_y"]
    for p in m["algorithm_3"]["contact_force_plateaus"]:
        pred = (8000 * dx - p["f_d"]) * 300 / (300 + 8000)
        assert p["mean_error_N"] == pytest.approx(pred, abs=0.3), p


def test_without_vdc_adaptation_the_grasp_vibrates_more(paper):
    """Paper: without VDC adaptation "the vibration of the object is always
    existing in the contact stage". What our run shows (docs/findings.md):
    the object's grasp is less steady in contact, i.e. the internal force
    fluctuates more (RMS error about 40 % larger) and the free-motion tracking
    is worse; the contact force itself is about the same as algorithm 1's
    (with K_D = 80 the low-level feedback absorbs the model error)."""
    _, m = paper
    a1, a4 = m["algorithm_1"], m["algorithm_4"]
    assert a4["internal_force_rms_error_contact_N"] > 1.2 * a1["internal_force_rms_error_contact_N"]
    assert a4["internal_force_max_error_N"] > a1["internal_force_max_error_N"]
    assert a4["object_position_rmse_m_free"] > a1["object_position_rmse_m_free"]


def test_internal_force_error_within_half_a_newton_after_the_first_second(paper):
    """Paper: after the Kalman filter the internal force error is within 0.5 N."""
    _, m = paper
    assert m["algorithm_1"]["internal_force_max_error_N"] <= 0.5


def test_the_true_internal_force_is_the_encoders_and_a_velocity_low_pass_takes_most_of_it(paper, tmp_path):
    """Beyond the paper (docs/findings.md): the internal force of the *true* wrist wrenches (metrics.internal_part
    of the TRUTH channel) is far from the filtered estimate the paper's claim is about: 12.3 N at most after the
    first second, RMS 1.66 N. It comes from the encoders' backward-difference velocities (6e-3 rad/s a count)
    through K_D and the rigid grasps: with the law's velocities low-passed (qd_tau = 5.3 ms, off in the paper's
    scenario) the RMS falls to 0.24 N."""
    _, m = paper
    a1 = m["algorithm_1"]
    assert a1["internal_force_max_error_truth_N"] > 10 * a1["internal_force_max_error_N"]
    assert a1["internal_force_rms_error_truth_N"] > 1.0
    if m["_about"]["controller_scalar"] == "fixed":
        # the planar3 preset has no low-pass on the law's velocities: the fixed-point build refuses qd_tau
        sc = S.load(sets=["controller.qd_tau=0.0053", 'run.controller_scalar="fixed"'])
        with pytest.raises(SimError, match="preset"):
            Sim(sc, 1)
        return
    sc = S.load()
    S.apply_set(sc, "controller.qd_tau=0.0053")
    sim = Sim(sc, 1, tmp_path / "qd_tau.lcmlog")
    sim.run(int(round(sc["run"]["duration"] / sc["run"]["dt"])))
    sim.close()
    f = metrics.compute(logs.read(tmp_path / "qd_tau.lcmlog"), sc["run"]["dt"], grasp_r=S.grasp(sc)[2])
    assert f["internal_force_rms_error_truth_N"] < 0.25 * a1["internal_force_rms_error_truth_N"]
    assert f["internal_force_max_error_N"] <= 0.5 and f["controller_faults"] == 0


def test_tracking_precise_in_free_motion_and_deviating_in_contact(paper):
    """Paper: a visible Y deviation in contact, precise tracking outside it.
    Free = no contact force (ground truth), from 0.5 s on and from 0.3 s after
    the object leaves the surface."""
    out, m = paper
    s = metrics.series(logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "DIAG", "COMMAND"]))
    t, c = s["t"], s["f"] > 0
    i0, i1 = np.argmax(c), len(c) - 1 - np.argmax(c[::-1])
    free = ((t >= 0.5) & (t < t[i0])) | (t > t[i1] + 0.3)
    ye = s["p"][:, 1] - s["p_d"][:, 1]
    free_rmse = np.sqrt(np.mean(ye[free] ** 2))
    dev = abs(m["algorithm_1"]["object_y_deviation_contact_m"])
    assert free_rmse < 2e-3                      # measured 0.8 mm
    assert dev > 3 * free_rmse and dev > 2e-3    # measured 3.7 mm: the surface stops the object


@pytest.mark.parametrize("sets", [["environment.stiffness=4000.0"], ["environment.stiffness=20000.0"],
                                  ["environment.surface_y=1.085"], ["environment.surface_y=1.105"]],
                         ids=["K_env=4000", "K_env=20000", "wall-1cm", "wall+1cm"])
def test_algorithm_1_converges_with_unknown_environment(sets, tmp_path):
    """The controller knows neither the stiffness nor the position of the
    surface: with K_env 4000 / 20000 N/m and the wall moved by -1 / +1 cm,
    algorithm 1 still reaches each force plateau (mean error over the last
    0.5 s of each plateau below 0.3 N, no fault)."""
    sc = S.load(sets=sets + ["run.algorithms=[1]"])
    sim = Sim(sc, 1, tmp_path / "run.lcmlog")
    assert sim.run(sim.n_cycles) == 10000
    sim.close()
    m = metrics.compute(logs.read(tmp_path / "run.lcmlog"))
    assert m["controller_faults"] == 0
    for p in m["contact_force_plateaus"]:
        assert abs(p["mean_error_N"]) < 0.3, p


def test_runs_are_deterministic(tmp_path):
    sc = S.load(sets=["run.duration=1.0"])
    for name in ("a", "b"):
        s = Sim(sc, 1, tmp_path / f"{name}.lcmlog")
        s.run(s.n_cycles)
        s.close()
    assert (tmp_path / "a.lcmlog").read_bytes().count(b"DUALARM_DIAG") == 1000
    A = logs.read(tmp_path / "a.lcmlog")
    B = logs.read(tmp_path / "b.lcmlog")
    for ch in ("STATE", "COMMAND", "TRUTH"):
        for k, v in A[ch].items():
            assert np.array_equal(v, B[ch][k]), (ch, k)


def test_scenario_overrides_and_errors():
    sc = S.load(sets=["environment.stiffness=20000", "run.algorithms=[1, 3]", 'run.controller_scalar="double"'])
    assert sc["environment"]["stiffness"] == 20000.0 and sc["run"]["algorithms"] == [1, 3]
    with pytest.raises(S.ScenarioError, match="unknown key 'stifness'"):
        S.load(sets=["environment.stifness=1"])
    with pytest.raises(S.ScenarioError, match="no section"):
        S.load(sets=["nosuch.key=1"])
    with pytest.raises(S.ScenarioError, match="expected float"):
        S.load(sets=["environment.stiffness=soft"])
    with pytest.raises(S.ScenarioError, match="algorithms"):
        S.load(sets=["run.algorithms=[6]"])
    with pytest.raises(SimError, match="alpha bound"):
        Sim(S.load(sets=["controller.alpha=0.03"]), 1)
    with pytest.raises(SimError, match="DP_ERR_ENV"):
        Sim(S.load(sets=["environment.stiffness=-5.0"]), 1)
    assert runner.main(["--set", "environment.stifness=1", "--out", "/tmp/unused"]) == 2


def test_logtool_turns_a_log_into_numpy_and_metrics(paper, tmp_path):
    out, m = paper
    py = str(ROOT / ".venv" / "bin" / "python")
    tool = str(ROOT / "tools" / "logtool.py")
    subprocess.run([py, tool, "npz", str(out / "algorithm_1.lcmlog"), str(tmp_path / "a1.npz")], check=True,
                   capture_output=True)
    z = np.load(tmp_path / "a1.npz")
    assert z["TRUTH.f_contact"].shape == (10000,) and z["COMMAND.tau"].shape == (10000, 2, 7)
    res = subprocess.run([py, tool, "metrics", str(out / "algorithm_1.lcmlog")], check=True, capture_output=True,
                         text=True)
    again = json.loads(res.stdout)["algorithm_1"]
    assert again["contact_force_rmse_N"] == pytest.approx(m["algorithm_1"]["contact_force_rmse_N"], rel=1e-12)
