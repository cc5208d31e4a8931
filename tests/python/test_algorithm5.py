"""Algorithm 5 (ours, docs/algorithm5.md): algorithm 1 with the outer loop scheduled on an online estimate of the
environment's stiffness. The estimate against a known spring at both ends of the stiffness range, the schedules
it drives, the approach's and the demand's rate limits, the closed loop at both ends, and the preset that leaves
it out."""
import math

import numpy as np
import pytest

from dualarm_vdc.core.lib import load
from dualarm_vdc.model import scenario as S
from dualarm_vdc.sweeps import batch

DT = 0.001


@pytest.fixture(scope="module")
def v():
    return load("d")


def outer(v, **over):
    """The paper's outer block with algorithm 5 on, initialised."""
    cp = v.new("vdc_ctrl_params_t")
    v.lib.vdc_paper_defaults(cp)
    p = v.new("vdc_outer_params_t")
    p[0] = cp.outer
    p.env_adapt = 1
    for k, val in over.items():
        setattr(p, k, val)
    s = v.new("vdc_outer_state_t")
    assert v.lib.vdc_outer_init(p, s, v.ffi.NULL) == 0
    return p, s


@pytest.mark.parametrize("k_env", [1000.0, 8000.0, 150000.0])
def test_the_estimate_finds_the_stiffness_of_a_spring(v, k_env):
    """F = K_env (x - s) + noise as the surface is pressed by a slow sine (the force's steps give the same
    excitation): the estimate within 5 % after 2 s, at both ends of the range and at the paper's own K_env."""
    p, s = outer(v)
    rng = np.random.default_rng(5)
    surface = 1.095
    for k in range(3000):
        depth = (7.0 + 4.0 * math.sin(2 * math.pi * 1.5 * k * DT)) / k_env     # 3 ... 11 N
        x = surface + depth + rng.normal(0.0, 2e-6)                             # the object's position [m]
        f = k_env * (x - surface) + rng.normal(0.0, 0.05)
        v.lib.vdc_outer_observe(p, s, f, 8.0, x, DT)
    assert s.learnt == 3000 and s.in_contact == 1
    assert abs(s.k_hat - k_env) < 0.05 * k_env, (s.k_hat, k_env)
    # the schedules at the estimate: (66)'s margin kept, the contact mode's damping ratio that of the design point
    k_ref = p.env_stiffness_max
    assert s.alpha_hat == pytest.approx(p.alpha * (p.K + s.k_hat) * k_ref / ((p.K + k_ref) * s.k_hat), rel=1e-12)
    assert s.d0_hat == pytest.approx(max(1.0, p.d0 * math.sqrt((p.K + s.k_hat) / (p.K + k_ref))), rel=1e-12)
    assert (s.d0_hat > p.d0) == (s.k_hat > k_ref)      # raised above the design stiffness, lowered below it
    assert s.alpha_hat < v.lib.vdc_outer_alpha_bound(p) * (p.K + s.k_hat) * k_ref / ((p.K + k_ref) * s.k_hat)


def test_without_contact_nothing_is_learnt_and_the_gains_are_the_papers(v):
    p, s = outer(v)
    for k in range(500):
        v.lib.vdc_outer_observe(p, s, 0.5, 10.0, 1.09, DT)      # below env_f_min: no contact
    assert s.learnt == 0 and s.k_hat == p.env_stiffness_max
    assert s.alpha_hat == pytest.approx(p.alpha, rel=1e-15) and s.d0_hat == p.d0


def test_the_approach_and_the_demand_are_rate_limited(v):
    """No contact and a demand: psi moves at most env_approach [m/s]; the demand's step reaches the loop as a ramp
    of env_fd_rate [N/s]. With algorithm 5 off (algorithm 1) the same step winds psi up at alpha F_d / K_o a cycle."""
    p, s = outer(v, env_approach=0.02, env_fd_rate=50.0)
    psi = []
    for k in range(400):
        v.lib.vdc_outer_observe(p, s, 0.0, 10.0, 1.0, DT)
        assert v.lib.vdc_outer_step(p, s, 0.0, 10.0, DT) == 0
        psi.append(s.psi)
        if k < 199:
            assert s.fd_lim == pytest.approx(50.0 * DT * (k + 1), rel=1e-12)
    assert s.fd_lim == 10.0
    assert np.max(np.abs(np.diff(psi))) <= 0.02 * DT * (1 + 1e-12)
    assert abs(psi[-1]) > 0.02 * DT * 300        # it does move, at the limit
    p1, s1 = outer(v, env_adapt=0)
    for k in range(3):
        v.lib.vdc_outer_step(p1, s1, 0.0, 10.0, DT)
    assert abs(s1.psi) == pytest.approx(3 * p1.alpha * 10.0 / p1.K, rel=1e-12)   # (31), every sample


def stiff_or_soft(k_env, alg):
    sc = S.load(sets=[f"environment.stiffness={k_env}"])
    return batch.run(sc, alg)


def test_the_closed_loop_holds_the_stiff_end_where_algorithm_1_does_not():
    """K_env = 150,000 N/m on the paper's surface: algorithm 1 is unstable by the batch criterion (every cycle's
    status and the true contact force's envelope on each plateau) and loses contact; algorithm 5 is stable, keeps
    contact while a force is demanded and meets its steady-error goal."""
    a1, a5 = stiff_or_soft(150000.0, 1), stiff_or_soft(150000.0, 5)
    assert not a1["stable"] and a1["metrics"]["contact_losses"] > 0
    assert a5["stable"], a5["unstable_because"]
    m = a5["metrics"]
    assert m["contact_losses"] == 0 and m["controller_faults"] == 0
    assert all(pl["mean_abs_error_N"] <= 0.5 for pl in m["contact_force_plateaus"]), m["contact_force_plateaus"]


def test_the_closed_loop_at_the_soft_end_is_stable_and_keeps_contact():
    """K_env = 1,000 N/m: algorithm 5 stable, no contact loss, no fault. (Its steady error there is not yet
    within the goal of 0.5 N: docs/algorithm5.md names the cells.)"""
    a5 = stiff_or_soft(1000.0, 5)
    assert a5["stable"], a5["unstable_because"]
    assert a5["metrics"]["contact_losses"] == 0 and a5["metrics"]["controller_faults"] == 0


def test_the_paper_preset_leaves_algorithm_5_out():
    """planar3 (the paper's board, VDC_ALG5 = 0): the switch's range is the paper's 1..4."""
    f3 = load("f3")
    cp = f3.new("vdc_ctrl_params_t")
    f3.lib.vdc_paper_defaults(cp)
    cp.algorithm = 5
    c = f3.new("vdc_ctrl_t")
    assert f3.lib.vdc_ctrl_init(cp, c, f3.ffi.NULL) == f3.lib.VDC_ERR_ALGORITHM
    assert f3.ffi.string(f3.lib.vdc_status_str(f3.lib.VDC_ERR_ALGORITHM)).decode().endswith("1..4")


PAPER_METRICS = ("contact_force_rmse_N", "contact_force_ripple_N", "contact_force_steady_error_N",
                 "contact_force_plateau_std_N", "contact_force_overshoot_N", "contact_losses",
                 "internal_force_max_error_N", "internal_force_rms_error_contact_N", "object_position_rmse_m_free",
                 "object_y_deviation_contact_m", "max_abs_joint_torque_Nm")


def test_on_the_papers_scenario_algorithm_5_is_as_good_as_algorithm_1_within_5_percent():
    """Every metric of docs/findings.md's table of the paper's scenario (each an error or a cost: smaller is
    better, in magnitude): algorithm 5's within 5 % of algorithm 1's, or better."""
    sc = S.load()
    m1, m5 = batch.run(sc, 1)["metrics"], batch.run(sc, 5)["metrics"]
    worse = {k: (m1[k], m5[k]) for k in PAPER_METRICS if abs(m5[k]) > 1.05 * abs(m1[k]) + 1e-12}
    assert not worse, worse


def test_the_dual_panda_study_runs_and_reports_every_run(tmp_path):
    """tools/dual_panda_alg5.py (docs/algorithm5.md's 3-D table): a short run of each algorithm at the table's
    own stiffness, each with the metrics of the table, from the ground truth of every cycle."""
    import json
    import pathlib
    import subprocess
    import sys
    root = pathlib.Path(__file__).resolve().parents[2]
    out = tmp_path / "dp.json"
    r = subprocess.run([sys.executable, str(root / "tools" / "dual_panda_alg5.py"), "--factors", "1",
                        "--cycles", "2500", "--out", str(out)], capture_output=True, text=True, cwd=root)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert [(x["factor"], x["algorithm"]) for x in doc["runs"]] == [(1.0, 1), (1.0, 5)]
    for x in doc["runs"]:
        assert x["controller_faults"] == 0 and x["contact_losses"] == 0
        assert x["stiffness_N_per_m"] == 8000.0
