"""The failures themselves, judged from the plant's ground truth: the controller process stopped with
SIGSTOP in real time (dp_hil's sigstop fault), a burst of queued states, a drive that holds a command
that came late (hold), and a single-sample spike on a wrist sensor against the force filter's
innovation gate. Each check is paired with the case it must tell apart, so that it can fail."""
import numpy as np
import pytest

from dualarm_vdc.core import logs
from dualarm_vdc.suites import safety_cases as SC
from dualarm_vdc.verify import truth
from test_hil_host import hil, read, transport

CONTROLLED = truth.FLAG_CONTROLLED_STOP


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_a_stopped_controller_process_resumes_without_replay(tmp_path, transport_):
    """SIGSTOP of the controller for 200 ms at cycle 1500 of a real-time run, then SIGCONT: the law never runs
    on a state that queued while it was stopped; the first state after the SIGCONT takes it into a controlled
    stop (more lost periods than gap_stop_cycles); the true internal force stays within 5 N once it is back,
    and the object is held in every cycle."""
    r = SC.real_stall_case(200, transport_, tmp_path, k=1500)
    assert "reported" not in r, r.get("reported")
    assert 200 <= r["stopped_ms_measured"] < 260
    assert r["replayed_states"] == 0
    assert r["first_law_answer_after"] is not None and r["first_law_answer_after"] >= r["continued_at_cycle"]
    assert r["stop"] == "controlled"
    assert r["internal_force_error_peak_N"] <= SC.REAL_STALL_ERROR_N
    assert r["object_held"], r["held"]
    assert r["pass"]


def test_a_short_stop_blends_back_without_a_stop(tmp_path):
    """20 ms stopped: fewer lost periods than gap_stop_cycles, so the law blends back and takes no stop."""
    r = SC.real_stall_case(20, "lcm", tmp_path, k=1500)
    assert r["replayed_states"] == 0 and r["stop"] == "none" and r["pass"], r


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_a_burst_of_queued_states_is_passed_over_whole(tmp_path, transport_):
    """stall_burst: 50 held-back states arrive at once, then the next one. None of the burst runs (the newest
    of a queue need not be the plant's present state); the link counts the burst, the law runs again on a
    state that came alone, and the object is held with the true internal force within 5 N."""
    hil(tmp_path, transport_, "--cycles", "3300", "--fault", "stall_burst@3000:50")
    L = read(tmp_path, "LINK")
    cmd = np.asarray(L["COMMAND"]["cycle"])
    # the burst's first state can come alone, before the rest is there to show it is a burst: it may run, no other
    ran = sorted(set(cmd[(cmd >= 3000) & (cmd < 3050)].tolist()))
    assert ran in ([], [3000]), ran
    assert cmd[np.searchsorted(cmd, 3001)] >= 3050      # then the next answer is for a state after the burst
    # passed over as a burst (one wake-up brought more than a live link can) or state by state, superseded by
    # the newer ones queued behind it: which, depends on how the pseudo-terminal hands the queue on
    link = L["LINK"]
    assert int(link["bursts"][-1]) >= 1 or int(link["rx_superseded"][-1]) - int(link["rx_superseded"][0]) >= 49
    s = truth.series(read(tmp_path))
    assert truth.held(s, 3.0)["object_held"]
    assert float(truth.internal_error(s)[s["cycle"] >= 3050].max()) <= SC.REAL_STALL_ERROR_N


def _release_step(out, k, n):
    L = logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "LINK"])
    c = np.asarray(L["TRUTH"]["cycle"])
    tau = np.asarray(L["TRUTH"]["tau_applied"])
    step = np.abs(np.diff(tau, axis=0)).max(axis=(1, 2))      # step[i]: from cycle c[i] to c[i + 1]
    before = step[(c[1:] >= 1000) & (c[1:] < k)]
    return float(step[np.flatnonzero(c[1:] == k + n)[0]]), float(np.percentile(before, 99)), L["LINK"]


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_a_held_late_command_is_seen_by_the_law(tmp_path, transport_):
    """hold@3000:50: the drive holds the command of cycle 2999 for 50 cycles while every state is answered.
    The states say whose command was applied, so the law starts from it: when the drive takes commands again
    the applied torque moves by less than the run's own 99th percentile of a cycle's step. A drive that does not
    say so (--no-applied-cycle) gets a step far above it: the step the controller never saw."""
    k, n = 3000, 50
    seen, blind = tmp_path / "seen", tmp_path / "blind"
    hil(seen, transport_, "--cycles", "3300", "--fault", f"hold@{k}:{n}")
    hil(blind, transport_, "--cycles", "3300", "--fault", f"hold@{k}:{n}", "--no-applied-cycle")
    s_seen, p99_seen, link_seen = _release_step(seen, k, n)
    s_blind, p99_blind, link_blind = _release_step(blind, k, n)
    assert int(link_seen["held_commands"][-1]) == n and int(link_blind["held_commands"][-1]) == 0
    assert s_seen < p99_seen, (s_seen, p99_seen)
    assert s_blind > 1.5 * p99_blind, (s_blind, p99_blind)
    assert transport(seen)["faults_injected"] == {"hold": 1}


def test_the_innovation_gate_rejects_a_spike_without_a_stop(tmp_path):
    """One 400 N reading on arm a's wrist f_x: with the gate (kf.gate = 100 standard deviations) the filter does
    not take it (VDC_FLAG_GATED in that very cycle, and no other), there is no stop, and the true internal force
    stays within 1 N; without it the same spike moves the true internal force by more than that."""
    err = {}
    for gate in (0.0, 100.0):
        out = tmp_path / f"gate{int(gate)}"
        hil(out, "lcm", "--cycles", "2500", "--fault", "spike@1500:400", "--set", f"controller.kf_gate={gate}")
        s = truth.series(read(out))
        gated = s["cycle"][(s["flags"] & truth.FLAG_GATED) != 0]
        assert gated.tolist() == ([1500] if gate else [])
        assert truth.stop_taken(s, 1500) == "none" and truth.held(s, 1.5)["object_held"]
        err[gate] = float(truth.internal_error(s)[s["cycle"] >= 1500].max())
    assert err[100.0] <= SC.SPIKE_ERROR_N < err[0.0], err


def test_a_stopped_pil_image_answers_its_queued_copies_without_the_law(tmp_path):
    """QEMU's process stopped for 100 ms at cycle 300 of a lockstep PIL run: the plant re-sends the state every
    20 ms meanwhile, so the image finds about five copies queued. It answers them without running the law
    again: one law run per cycle (its DIAG), every cycle answered, the object held, no stop."""
    r = SC.real_stall_case_pil(100, tmp_path, k=300, after=400)
    assert "reported" not in r, r.get("reported")
    assert 100 <= r["stopped_ms_measured"] < 160
    # the host re-sends after 20 ms of silence, so a 100 ms stop queues about four copies. Whether the image
    # answers some of them again or passes them over in one read depends on where in QEMU's UART the stop fell:
    # either way the law runs once per cycle
    assert r["copies_sent_at_k"] >= 3, r["copies_sent_at_k"]
    assert r["law_runs_max_per_cycle"] == 1 and r["cycles_without_law_run"] == 0
    assert r["stop"] == "none" and r["object_held"] and r["pass"], r


def test_sigstop_is_refused_when_the_host_does_not_own_the_controller(tmp_path):
    r = hil(tmp_path, "lcm", "--cycles", "50", "--external-controller", "--fault", "sigstop@10:100", ok=False)
    assert r.returncode == 2 and "did not start it" in r.stderr and "--stop-pid" in r.stderr, r.stderr


@pytest.mark.parametrize("transport_,realtime", [("lcm", False), ("can", False), ("lcm", True), ("can", True)])
def test_a_restarted_controller_takes_over_the_running_plant(tmp_path, transport_, realtime):
    """The controller process killed at cycle 2000 and started again 150 ms later (restart; in real time the
    plant runs on, on the command it holds). The new process starts from the torque the plant applies (the
    state's tau_applied; CAN: the TAU frames, which a plant sends with a held command and with a resend) and
    blends to its own law: the true internal force, cycle by cycle (no averaging), stays within twice its own
    largest value over the 500 cycles before the kill (the sensors' noise and the law's ripple). A new process
    that started from 0 N m, with its filter started as at rest, reached 40 to 340 N here. In real time over
    CAN the plant can say only that it has held its command for 16 or more periods: that is a controlled stop."""
    k = 2000
    hil(tmp_path, transport_, "--cycles", "2800", "--fault", f"restart@{k}:150", *(["--realtime"] if realtime else []))
    log = (tmp_path / "controller.log").read_text()
    assert "took over a running plant 1 time(s)" in log, log[-2000:]
    s = truth.series(read(tmp_path))
    e1 = truth.internal_error(s, 1)
    before = float(e1[(s["cycle"] >= k - 500) & (s["cycle"] < k)].max())
    after = float(e1[(s["cycle"] >= k) & (s["cycle"] < k + 500)].max())
    assert after <= 2.0 * before, (after, before)
    assert truth.held(s, k * 1e-3)["object_held"]
    if realtime and transport_ == "can":
        assert "held -1 periods" in log
        assert truth.stop_taken(s, k) == "controlled"
