"""The communication-constraints reflex against franka-sim (dualarm_vdc.franka.reflex_case): a controller
process of ours in torque control, stopped for real (SIGSTOP) for 30 ms, loses 30 cycles of the robot's
own 1 kHz clock; franka-sim, as the FCI, aborts the motion with communication_constraints_violation after
20, and the client reports libfranka's error as the robot's stop. A 5 ms stall is within the budget: no
error. franka-sim runs from its own venv (make franka-sim)."""
import pytest

from dualarm_vdc.franka import reflex_case


@pytest.mark.skipif(not reflex_case.venv_python().exists(), reason="make franka-sim")
@pytest.mark.parametrize("stall_ms, reflex", [(30.0, True), (5.0, False)])
def test_a_stalled_controller_gets_the_reflex_and_reports_it(tmp_path, stall_ms, reflex):
    doc = reflex_case.run_case(stall_ms, calm=500, report=tmp_path / "report.json", after=1000)
    assert doc["stall_ms"] >= stall_ms
    assert doc["reflex_expected"] is reflex
    if reflex:
        err = doc["error"]
        assert err["kind"] == "ControlException" and err["stop"] == "robot", err
        assert "communication_constraints_violation" in err["message"]
        assert "communication_constraints_violation" in doc["last_motion_errors"]
        assert doc["cycles"] > 500                                  # it ran until the stall, then the reflex
    else:
        assert doc["error"] is None and doc["cycles"] == 1500
    assert doc["success_rate_min_calm"] > 0.9                      # before the stall it met the budget
    assert doc["pass"]
