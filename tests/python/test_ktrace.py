"""The late-cycle attribution of `dualarm_vdc.perf.ktrace` on a hand-written scheduler trace: each cycle's cause is
the process that held the CPU while a thread on the cycle's path waited for it."""
from __future__ import annotations

from dualarm_vdc.perf import ktrace


def _sw(t, cpu, prev, prev_pid, prev_prio, nxt, nxt_pid, nxt_prio, state="S"):
    return (f"{prev:>16}-{prev_pid:<6} [{cpu:03d}] d..2. {t:.6f}: sched_switch: prev_comm={prev} "
            f"prev_pid={prev_pid} prev_prio={prev_prio} prev_state={state} ==> next_comm={nxt} next_pid={nxt_pid} "
            f"next_prio={nxt_prio}")


def _wk(t, cpu, waker, waker_pid, comm, pid, prio, target):
    return f"{waker:>16}-{waker_pid:<6} [{cpu:03d}] dN.4. {t:.6f}: sched_wakeup: comm={comm} pid={pid} " \
           f"prio={prio} target_cpu={target:03d}"


def _trace(tmp_path):
    """Three cycles sent at 10.000, 10.001, 10.002 s. Cycle 1: the pty worker woken on CPU 0 waits 600 us behind
    a nice -10 daemon, answer after 700 us. Cycle 2: the controller computes 500 us of a 600 us answer. Cycle 3:
    missed; kdamond holds CPU 1 for the whole millisecond while the worker waits there."""
    L = ["# tracer: nop",
         _sw(9.999, 0, "swapper/0", 0, 120, "dp_hil", 10, 19),
         _sw(9.999, 1, "swapper/1", 0, 120, "swapper/1", 0, 120, "R"),
         # cycle 1
         _wk(10.000010, 0, "dp_hil", 10, "kworker/u8:2", 40, 120, 0),
         _sw(10.000020, 0, "dp_hil", 10, 19, "tokio-rt-worker", 348, 110),
         _sw(10.000620, 0, "tokio-rt-worker", 348, 110, "kworker/u8:2", 40, 120, "R"),
         _wk(10.000630, 0, "kworker/u8:2", 40, "vdc_ctrl_app", 11, 29, 1),
         _sw(10.000640, 1, "swapper/1", 0, 120, "vdc_ctrl_app", 11, 29, "R"),
         _sw(10.000650, 0, "kworker/u8:2", 40, 120, "swapper/0", 0, 120, "I"),
         _sw(10.000680, 1, "vdc_ctrl_app", 11, 29, "swapper/1", 0, 120),
         _wk(10.000690, 1, "swapper/1", 0, "dp_hil", 10, 19, 0),
         _sw(10.000700, 0, "swapper/0", 0, 120, "dp_hil", 10, 19, "R"),
         # cycle 2
         _wk(10.001010, 0, "dp_hil", 10, "vdc_ctrl_app", 11, 29, 1),
         _sw(10.001015, 1, "swapper/1", 0, 120, "vdc_ctrl_app", 11, 29, "R"),
         _sw(10.001515, 1, "vdc_ctrl_app", 11, 29, "swapper/1", 0, 120),
         _wk(10.001590, 1, "swapper/1", 0, "dp_hil", 10, 19, 0),
         # cycle 3
         _sw(10.001950, 1, "swapper/1", 0, 120, "kdamond.0", 77, 120, "R"),
         _wk(10.002010, 0, "dp_hil", 10, "kworker/u8:3", 41, 120, 1),
         _sw(10.003100, 1, "kdamond.0", 77, 120, "kworker/u8:3", 41, 120, "R"),
         _sw(10.003200, 1, "kworker/u8:3", 41, 120, "swapper/1", 0, 120, "I")]
    kt = tmp_path / "kernel_trace.txt"
    kt.write_text("\n".join(L) + "\n")
    ct = tmp_path / "cycles.txt"
    # k wake send latency misses work nvcsw nivcsw t_sent_ns on_purpose; cycle 4's state was lost on purpose
    ct.write_text("0 0 5 50 0 60 1 0 9999000000 0\n"
                  "1 5 5 700 0 710 2 0 10000000000 0\n"
                  "2 5 5 600 0 610 3 0 10001000000 0\n"
                  "3 5 5 600 1 1000 4 0 10002000000 0\n"
                  "4 5 5 600 2 1000 4 0 10003000000 1\n")
    return kt, ct


def test_each_late_cycle_gets_the_process_that_held_its_cpu(tmp_path):
    kt, ct = _trace(tmp_path)
    r = ktrace.late_cycles(kt, ct, late_us=200.0, excerpt=tmp_path / "late.txt")
    by = {x["cycle"]: x for x in r["worst"]}
    assert r["late_cycles"] == 3 and r["missed_cycles"] == 1 and r["missed_on_purpose"] == 1
    assert by[1]["cause"] == "tokio-rt-worker (prio 110)" and not by[1]["missed"]
    assert abs(by[1]["blocked_by_us"]["tokio-rt-worker (prio 110)"] - 600.0) < 1.0
    assert by[2]["cause"] == "the controller's own work"
    assert by[3]["missed"] and by[3]["cause"] == "kdamond.0 (prio 120)"
    assert {c["cause"]: c["missed_cycles"] for c in r["causes"]}["kdamond.0 (prio 120)"] == 1
    assert "kdamond.0" in (tmp_path / "late.txt").read_text()
    assert ktrace.summary(r).startswith("3 cycles over 200 us or missed: ")
    missed = ktrace.summary(r, "missed")
    assert missed.startswith("1 cycles missed") and "kdamond.0" in missed and "tokio" not in missed


def test_a_cycle_under_the_bound_is_not_late(tmp_path):
    kt, ct = _trace(tmp_path)
    r = ktrace.late_cycles(kt, ct, late_us=800.0)
    assert [x["cycle"] for x in r["worst"]] == [3]
