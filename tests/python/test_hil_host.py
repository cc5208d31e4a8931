"""The C++ plant host (build/host/dp_hil) as such: the fault grammar on both
transports (refusals name the reason), every figure of transport.json counted
against the log, real time over CAN, both LCM receive paths, a SIGKILL of the
host, and the CAN log in the CAN tools' formats."""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dualarm_vdc.core import logs
from dualarm_vdc.core.paths import ROOT

PY = sys.executable
ENV = dict(os.environ)


def hil(out, transport, *args, ok=True):
    r = subprocess.run([PY, "-m", "dualarm_vdc.jobs.hil", "--transport", transport, "--out", str(out), "--no-figures",
                        "--quiet", *args], env=ENV, capture_output=True, text=True, timeout=600)
    if ok:
        assert r.returncode == 0, r.stderr[-3000:]
    return r


def read(out, *extra):
    return logs.read(pathlib.Path(out) / "algorithm_1.lcmlog", channels=list(logs.CHANNELS) + list(extra))


def transport(out):
    return json.loads((pathlib.Path(out) / "transport.json").read_text())


@pytest.mark.parametrize("transport_,spec,why", [
    ("can", "overlong@10", "at most 8 data bytes"),
    ("lcm", "explode@10", "KIND@CYCLE[:ARG] with KIND one of"),
    ("can", "drop@-3", "CYCLE must be a non-negative integer"),
    ("lcm", "pause@10:abc", "ARG must be a number"),
])
def test_a_fault_that_cannot_run_is_refused_with_the_reason(tmp_path, transport_, spec, why):
    r = hil(tmp_path, transport_, "--cycles", "50", "--fault", spec, ok=False)
    assert r.returncode == 2 and why in r.stderr, r.stderr


def test_restart_is_refused_when_the_host_does_not_own_the_controller(tmp_path):
    r = hil(tmp_path, "lcm", "--cycles", "50", "--external-controller", "--fault", "restart@10", ok=False)
    assert r.returncode == 2 and "did not start it" in r.stderr, r.stderr


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_every_fault_kind_runs(tmp_path, transport_):
    """The process and sensor kinds on both transports (an earlier CAN host ignored them), lockstep,
    each with its documented effect; the wire kinds have their own tests (test_hil_lcm, test_hil_can)."""
    faults = ["pause@100:300", "delay@500:30", "spike@700:400", "freeze@800:50", "bias@900:20",
              "restart@1000:200", "plant_restart@1300"]
    hil(tmp_path, transport_, "--cycles", "1600", *sum((["--fault", f] for f in faults), []))
    L, t = read(tmp_path, "HIL", "CAN"), transport(tmp_path)
    assert t["completed"] and t["faults_injected"] == {f.split("@")[0]: 1 for f in faults}
    ev = L["HIL"]
    assert sorted(ev["cycle"][ev["kind"] == 3].tolist()) == sorted(int(f.split("@")[1].split(":")[0]) for f in faults)
    lk, cm, st, tr = L["LINK"], L["COMMAND"], L["STATE"], L["TRUTH"]
    # pause: the controller times out while the plant stands still, sends safe commands, recovers
    if transport_ == "can":   # CMD frames with Mode 1
        fr = L["CAN"]
        mode = np.array([bytes(d).ljust(8, b"\0")[6] & 0x0F for d in fr["data"]])
        assert np.any((fr["direction"] == 1) & (fr["id"] == 0x110) & (mode == 1) & (fr["cycle"] == 100))
    else:                     # COMMAND with status -100 (APP_ERR_TIMEOUT), still for cycle 99
        assert np.count_nonzero((cm["cycle"] == 99) & (cm["status"] == -100)) >= 2
    assert lk["timeouts"].max() >= 1 and cm["status"][list(cm["cycle"]).index(101)] == 0
    # delay: the state of cycle 500 left at least 30 ms after that of 499
    first = {c: i for i, c in reversed(list(enumerate(st["cycle"].tolist())))}
    assert st["_log_utime"][first[500]] - st["_log_utime"][first[499]] >= 30000
    # spike: arm a's wrist f_x on the wire reads 400 N more than the truth at cycle 700
    assert st["wrench"][first[700], 0, 0] - tr["wrench"][700, 0, 0] > 350
    # freeze: 50 cycles of identical joint readings on the wire
    assert all(np.array_equal(st["q"][first[800 + i]], st["q"][first[800]]) for i in range(50))
    assert not np.array_equal(st["q"][first[850]], st["q"][first[800]])
    # bias: the contact force reads 20 N above the truth from 900 on (the sensor noise is 0.5 N)
    assert abs(st["f_contact"][first[950]] - tr["f_contact"][950] - 20.0) < 3.0
    # restart: a new controller process took over (its counters started again) and the run went on
    assert ev["kind"].tolist().count(5) == 1 and lk["rx_ok"][-1] < 1000
    # plant_restart: the wire's counter went back to 0 and the controller counted a restart
    assert lk["restarts"][-1] == 1 and st["cycle"][-1] == 299


def test_transport_json_is_counted_from_the_run(tmp_path):
    """Every count in transport.json against the log of the same run."""
    hil(tmp_path, "lcm", "--cycles", "1500", "--fault", "drop@100", "--fault", "duplicate@200",
        "--fault", "corrupt@300", "--loss", "0.01", "--random-faults", "0.01")
    L, t = read(tmp_path, "HIL"), transport(tmp_path)
    ev = L["HIL"]
    assert t["state_resends"] == int(np.sum(ev["kind"] == 4)) > 0
    assert sum(t["faults_injected"].values()) == int(np.sum(ev["kind"] == 3)) > 3
    assert t["messages_sent"] == len(L["STATE"]["cycle"]) + L["_undecodable"].get("STATE", 0) - t["states_lost_on_purpose"] \
        - t["faults_injected"].get("drop", 0)
    assert t["latency_samples"] == t["cycles"] == 1500 and t["deadline_misses"] == 0   # lockstep: none by definition
    assert t["log_events"] > 5 * 1500 and t["log_write_errors"] == 0


def test_realtime_over_can(tmp_path):
    """Real time at 1 kHz over CAN (an earlier CAN host stayed in lockstep): every cycle is either
    answered in time or a deadline miss, each miss is logged, and the figures are consistent."""
    hil(tmp_path, "can", "--realtime", "--cycles", "2000", "--floor-cycles", "500")
    L, t = read(tmp_path, "HIL"), transport(tmp_path)
    assert t["mode"] == "realtime" and t["completed"] and t["transport"] == "can"
    assert t["latency_samples"] + t["deadline_misses"] == 2000
    # a run without a miss (or any other host event) logs no HIL message at all: the channel is empty
    kinds = L["HIL"].get("kind", np.zeros(0, dtype=int))
    assert t["deadline_misses"] == int(np.sum(kinds == 1))
    assert np.array_equal(L["TRUTH"]["cycle"], np.arange(2000))
    assert t["floor"]["cycles"] == 500 and t["wake_lateness_us"]["n"] == 1999
    assert {"sched_fifo", "mlockall"} <= set(t) and t["scheduling"]["asked"] is True
    assert 0 < t["latency_us_p50"] <= t["latency_us_p99"] <= t["latency_us_p999"] <= t["latency_us_max"]
    # every per-cycle sample buffer was sized before the loop: one that doubled mid-run (2^17, 2^18 cycles)
    # stalled the cycle thread for 5 and 11 ms
    assert t["sample_buffers_regrown"] == 0


def test_both_lcm_receive_paths_give_the_same_run(tmp_path):
    """Each process's own socket (default) and liblcm's receive path (host and controller): lockstep is
    deterministic, so the same bits."""
    hil(tmp_path / "a", "lcm", "--cycles", "600")
    hil(tmp_path / "b", "lcm", "--cycles", "600", "--lcm-rx", "liblcm", "--ctrl-lcm-rx", "liblcm")
    assert "receives the states with liblcm" in (tmp_path / "b" / "controller.log").read_text()
    assert "receives the states directly" in (tmp_path / "a" / "controller.log").read_text()
    A, B = read(tmp_path / "a"), read(tmp_path / "b")
    assert transport(tmp_path / "b")["lcm_rx"] == "liblcm"
    assert np.array_equal(A["COMMAND"]["tau"], B["COMMAND"]["tau"]) and np.array_equal(A["TRUTH"]["q"], B["TRUTH"]["q"])


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_sigkill_of_the_host_leaves_a_readable_log(tmp_path, transport_):
    """dp_hil killed with SIGKILL mid-run: the log reads, its cycles are a contiguous prefix, and the
    controller it started does not outlive it."""
    p = subprocess.Popen([PY, "-m", "dualarm_vdc.jobs.hil", "--transport", transport_, "--out", str(tmp_path),
                          "--no-figures", "--quiet", "--cycles", "200000"], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = tmp_path / "algorithm_1.lcmlog"
    t_end = time.time() + 60
    while (not log.exists() or log.stat().st_size < 4_000_000) and time.time() < t_end:
        time.sleep(0.05)
    host = subprocess.run(["pgrep", "-f", f"dp_hil.*{tmp_path}"], capture_output=True, text=True).stdout.split()
    assert host, "dp_hil not running"
    for pid in host:
        os.kill(int(pid), signal.SIGKILL)
    p.wait(30)
    time.sleep(0.5)
    assert subprocess.run(["pgrep", "-f", f"vdc_ctrl_app.*{tmp_path}"], capture_output=True).returncode == 1
    L = read(tmp_path)
    cyc = L["TRUTH"]["cycle"]
    assert len(cyc) > 500 and np.array_equal(cyc, np.arange(len(cyc)))


def test_canlog_writes_asc_and_blf_that_python_can_reads(tmp_path):
    import can
    hil(tmp_path, "can", "--cycles", "300", "--fault", "corrupt@100")
    frames = read(tmp_path, "CAN")["CAN"]
    for suffix, reader in ((".asc", can.ASCReader), (".blf", can.BLFReader)):
        out = tmp_path / f"run{suffix}"
        r = subprocess.run([PY, str(ROOT / "tools" / "canlog.py"), "convert", str(tmp_path / "algorithm_1.lcmlog"),
                            str(out)], capture_output=True, text=True, check=True)
        assert "1 broken" in r.stdout
        msgs = list(reader(str(out)))
        assert len(msgs) == len(frames["id"])
        assert [m.arbitration_id for m in msgs] == frames["id"].tolist()
        assert bytes(msgs[5].data) == bytes(frames["data"][5]).ljust(8, b"\0")[:frames["dlc"][5]]


@pytest.mark.parametrize("transport_", ["lcm", "can"])
def test_stall_and_stall_burst(tmp_path, transport_):
    """stall@K:N: N cycles go by on the held command and no state leaves; stall_burst@K:N then sends the
    held-back states all at once before the next one (the gap that once diverged the loop, made reproducible)."""
    for kind in ("stall", "stall_burst"):
        out = tmp_path / kind
        hil(out, transport_, "--cycles", "3200", "--fault", f"{kind}@3000:50")
        L, t = read(out), transport(out)
        st, tr = L["STATE"]["cycle"], L["TRUTH"]
        assert t["completed"] and t["faults_injected"] == {kind: 1}
        assert np.array_equal(tr["cycle"], np.arange(3200))
        # the plant ran the stalled cycles on the command held from cycle 2999
        assert np.all(tr["tau_applied"][3000:3050] == tr["tau_applied"][2999])
        sent = np.count_nonzero((st >= 3000) & (st < 3050))
        if kind == "stall":
            assert sent == 0
        else:   # all 50 sent in a burst, then 3050, the whole burst within a few milliseconds (the first send of
            # each: the controller passes the burst over, 3050 with it when it came in the same wake-up, and the
            # lockstep plant then sends 3050 again)
            assert sent == 50
            cyc, first = np.unique(st, return_index=True)
            stamps = L["STATE"]["_log_utime"][first[(cyc >= 3000) & (cyc <= 3050)]]
            assert stamps.max() - stamps.min() < 20000
        assert (out / "metrics.json").exists()


def test_the_safe_state_status_is_the_controller_process_one():
    """hil_setup.APP_ERR_TIMEOUT, by which the Python side names the safe state's commands, is app.h's."""
    import re
    from dualarm_vdc.jobs.hil_setup import APP_ERR_TIMEOUT
    app_h = (ROOT / "firmware" / "platform" / "posix" / "app.h").read_text()
    assert int(re.search(r"#define APP_ERR_TIMEOUT \((-?\d+)\)", app_h).group(1)) == APP_ERR_TIMEOUT
