"""Host-in-the-loop over LCM: the controller as its own process
(build/host/vdc_ctrl_app), the plant host (dualarm_vdc.jobs.hil), multicast inside
a private network namespace. Agreement with the in-process loop, faults, the
parameter file, and the log's readability by LCM's own tools."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from dualarm_vdc.core import logs
from dualarm_vdc.model import scenario as S
from dualarm_vdc.jobs.hil_setup import write_params
from dualarm_vdc.core.lib import load
from dualarm_vdc.core.paths import ROOT, native as build_dir
from dualarm_vdc.model.sim import Sim

PY = sys.executable
APP = build_dir() / "vdc_ctrl_app"
ENV = dict(os.environ)
# a receive buffer large enough for a burst of a whole cycle's messages at playback
URL = "'udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304'"


def hil(out, *args):
    r = subprocess.run([PY, "-m", "dualarm_vdc.jobs.hil", "--transport", "lcm", "--out", str(out), "--no-figures", *args],
                       env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return logs.read(pathlib.Path(out) / "algorithm_1.lcmlog")


def by_cycle(ch, cycle):
    return [i for i, c in enumerate(ch["cycle"]) if c == cycle]


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory):
    out = tmp_path_factory.mktemp("hil")
    return hil(out, "--cycles", "2000"), out


def test_lcm_lockstep_equals_the_in_process_run(lockstep, tmp_path):
    """Same scenario, same seed, 2000 cycles (through the first contact).
    Tolerance zero: the wire carries float, the in-process loop hands the
    float controller the same float values, and the plant is the same library,
    so every torque and every state is bit-identical."""
    H, _ = lockstep
    sim = Sim(S.load(), 1, tmp_path / "in.lcmlog")
    sim.run(2000)
    sim.close()
    P = logs.read(tmp_path / "in.lcmlog")
    for ch, fields in (("COMMAND", ("tau", "status", "flags")), ("STATE", ("q", "qd", "wrench", "f_contact")),
                       ("TRUTH", ("q", "qd", "obj_p", "f_contact", "wrench")), ("DIAG", ("f_int", "psi", "x_obj"))):
        assert np.array_equal(H[ch]["cycle"][:2000], np.arange(2000)), ch
        for f in fields:
            assert np.array_equal(H[ch][f][:2000], P[ch][f]), (ch, f)


def test_transport_json(lockstep):
    import json
    _, out = lockstep
    t = json.loads((out / "transport.json").read_text())
    for k in ("round_trips_per_s", "latency_us_p50", "latency_us_p99", "latency_us_max", "rejected",
              "deadline_misses"):
        assert t[k] is not None
    assert t["rejected"] == 0 and t["timeouts"] == 0 and t["network_namespace"] is True
    assert t["latency_us_p50"] <= t["latency_us_p99"] <= t["latency_us_max"]


def test_lcm_faults(tmp_path):
    """Every fault of the issue in one lockstep run; each gives its documented
    behaviour (docs/hil.md), both processes keep running (the plant host
    finishes the run; the controller only stops when it is killed on purpose),
    and the log holds every message that was sent, including the dropped,
    broken and repeated ones."""
    faults = ["drop@100", "duplicate@150", "stale@200", "truncate@250", "corrupt@300", "overlong@320", "nan@350",
              "pause@400:300", "restart@600:200"]
    L = hil(tmp_path, "--cycles", "800", *sum((["--fault", f] for f in faults), []))
    st, cm, lk, tr = L["STATE"], L["COMMAND"], L["LINK"], L["TRUTH"]
    # the run completed: ground truth of every cycle, a command for every cycle
    assert np.array_equal(tr["cycle"], np.arange(800))
    assert set(range(800)) <= set(cm["cycle"].tolist())
    # every STATE message that was sent is in the log: 800 + drop's resend + duplicate + stale's old one
    # + the 3 broken ones (undecodable, counted apart) and their resends
    assert L["_undecodable"] == {"STATE": 3}
    assert len(by_cycle(st, 100)) == 2            # dropped on the wire, then re-sent
    assert len(by_cycle(st, 150)) == 2            # duplicated
    assert len(by_cycle(st, 197)) == 2            # the stale copy of 197 sent at 200
    for k in (250, 300, 320):
        assert len(by_cycle(st, k)) == 1          # the broken copy is undecodable; the re-sent one decodes
    # 800 + duplicate + stale's old copy + drop's resend; the broken ones' resends are the 3 above. A resend beyond
    # those 4 (the plant host's 20 ms timer, when a slow run, a sanitizer build or a loaded machine answers late)
    # is logged too: one more message each
    t = json.loads((tmp_path / "transport.json").read_text())
    assert t["state_resends"] >= 4 and len(st["cycle"]) == 800 + 3 + (t["state_resends"] - 4)

    def link_at(cycle):
        i = [j for j, c in enumerate(lk["cycle"]) if c == cycle][-1]
        return {k: v[i] for k, v in lk.items()}
    before = link_at(149)
    # the duplicate: counted when it is read (with 150's answer, or in the wake-up that brings 151 too), not run twice
    assert link_at(151)["rx_stale"] - before["rx_stale"] == 1
    # answered again if the copy came in a wake-up of its own; passed over if both came in one (app_offer)
    c150 = by_cycle(cm, 150)
    assert len(c150) in (1, 2) and all(np.array_equal(cm["tau"][c150[0]], cm["tau"][j]) for j in c150)
    assert link_at(200)["rx_stale"] - link_at(199)["rx_stale"] == 1   # 197 after 199: rejected
    assert link_at(320)["rx_bad_decode"] - link_at(249)["rx_bad_decode"] == 3   # truncated, fingerprint, over-long
    # NaN in q[a][1]: the control law answers with its safe output and names the field
    i = by_cycle(cm, 350)[0]
    assert cm["status"][i] == load("f").lib.VDC_ERR_INPUT_NONFINITE and cm["bad_index"][i] == 1
    assert np.all(np.isfinite(cm["tau"][i]))
    assert cm["status"][by_cycle(cm, 351)[0]] == 0 and link_at(350)["ctrl_faults"] == 1
    # the plant stops for 300 ms before cycle 400: the controller times out (100 ms), holds the last torque
    # (--timeout-stop hold, the default: what a drive does with a missed command), says so, recovers
    safe = [j for j, c in enumerate(cm["cycle"]) if c == 399 and cm["status"][j] == -100]
    assert len(safe) >= 2
    last = [j for j, c in enumerate(cm["cycle"]) if c == 399 and cm["status"][j] == 0][0]
    assert all(np.array_equal(cm["tau"][j], cm["tau"][last]) for j in safe)   # held, not ramped
    assert link_at(400)["state"] == 0 and link_at(400)["timeouts"] == 1
    assert cm["status"][by_cycle(cm, 400)[0]] == 0
    # the controller is killed before 600 and started again: the new one picks up at 600
    new = link_at(600)
    assert new["rx_ok"] == 1 and new["timeouts"] == 0
    assert link_at(799)["rx_ok"] == 200


def test_controller_refuses_a_bad_parameter_file(tmp_path):
    vdc = load("f")
    from dualarm_vdc.model.scenario import ctrl_params
    good = tmp_path / "p.bin"
    write_params(good, vdc, ctrl_params(vdc, S.load(), 1))
    data = good.read_bytes()
    cases = {"truncated": data[:-100], "corrupted": data[:40] + bytes([data[40] ^ 1]) + data[41:],
             "not a parameter file": b"hello" * 10, "wrong size": data[:8] + (12).to_bytes(4, "little") + data[12:]}
    for name, blob in cases.items():
        p = tmp_path / "bad.bin"
        p.write_bytes(blob)
        r = subprocess.run([str(APP), "--params", str(p)], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2, name
        assert {"truncated": "truncated", "corrupted": "CRC-32", "not a parameter file": "not a version-1",
                "wrong size": "this build needs"}[name] in r.stderr, (name, r.stderr)
    # a configuration the control law refuses: alpha beyond (66)
    write_params(good, vdc, ctrl_params(vdc, S.load(sets=["controller.alpha=0.03"]), 1))
    r = subprocess.run([str(APP), "--params", str(good)], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "Eq. (66)" in r.stderr


def test_lcm_logplayer_replays_the_log(lockstep, tmp_path):
    """lcm-logplayer publishes the HIL log and lcm-logger records it again,
    inside a private network namespace. UDP multicast is best effort (a
    replay of the whole run at full speed lost from 1 to 350 of 2000 states
    here, depending on the machine's load), so: the first 0.1 s of the log
    (500-1500 cycles: the C++ host runs lockstep at 5-15 kHz), at a fiftieth of
    its speed (100-300 cycles/s); at least 99 % of each channel comes back, and what comes back
    is identical to the original. (The run's own log does not depend on the network: the plant
    host writes every message it sends or receives.)"""
    _, out = lockstep
    bindir = ROOT / ".venv" / "bin"
    import lcm
    native = pathlib.Path(lcm.__file__).parents[1] / "bin"   # the logger itself (.venv/bin's is a wrapper that a
    # SIGINT does not stop with its child)
    src = tmp_path / "first.lcmlog"   # the first 0.1 s of the run, replayed at a fiftieth of the speed
    subprocess.run([str(bindir / "lcm-logfilter"), "-c", ".*", "-e", "0.1", str(out / "algorithm_1.lcmlog"), str(src)],
                   check=True, capture_output=True)
    dst = tmp_path / "replayed.lcmlog"
    script = (f"ip link set lo up && ip link set lo multicast on && ip route add 239.0.0.0/8 dev lo && "
              f"({native}/lcm-logger -q -l {URL} -f {dst} & echo $! > {tmp_path}/pid) && sleep 0.5 && "
              f"{bindir}/lcm-logplayer -s 0.02 -l {URL} {src}; rc=$?; sleep 0.5; kill -INT $(cat {tmp_path}/pid); "
              f"sleep 0.3; exit $rc")       # the logger stopped whatever the player did
    base = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--net", "--map-root-user"]
    subprocess.run(base + ["sh", "-c", script], check=True, timeout=120)
    A, B = logs.read(src), logs.read(dst)
    for ch in ("STATE", "COMMAND", "DIAG", "LINK", "TRUTH", "SETPOINT"):
        assert len(A[ch]["cycle"]) > 100, ch
        assert len(B[ch]["cycle"]) >= 0.99 * len(A[ch]["cycle"]), ch
        first = {c: i for i, c in reversed(list(enumerate(A[ch]["cycle"].tolist())))}
        for f in ("utime", "cycle"):
            idx = [first[c] for c in B[ch]["cycle"].tolist()]
            assert np.array_equal(B[ch][f], A[ch][f][idx]), (ch, f)


def test_realtime_mode_runs_and_reports(tmp_path):
    """The 1 kHz wall-clock variant: the run completes and reports its latency
    and deadline misses (their number depends on the machine; no bound here)."""
    import json
    L = hil(tmp_path, "--realtime", "--cycles", "500")
    t = json.loads((tmp_path / "transport.json").read_text())
    assert t["mode"] == "realtime" and t["cycles"] == 500 and t["deadline_misses"] >= 0
    assert np.array_equal(L["TRUTH"]["cycle"], np.arange(500))
    assert t["latency_us_p50"] > 0


def test_plant_restart(tmp_path):
    """The plant process starts over mid-run (initial state, cycle counter 0): the
    controller sees the counter jump back to 0, starts over too (estimates,
    integrators, clock) and counts a restart; the run goes on."""
    L = hil(tmp_path, "--cycles", "1200", "--fault", "plant_restart@600")
    lk = L["LINK"]
    i = int(np.nonzero(lk["restarts"] > 0)[0][0])
    assert lk["cycle"][i] == 0 and lk["restarts"][-1] == 1 and lk["rx_ok"][-1] == 1200
    assert np.array_equal(L["TRUTH"]["cycle"], np.arange(1200))
    assert np.count_nonzero(L["COMMAND"]["status"]) == 0


def test_the_fixed_point_controller_process_over_lcm_equals_its_in_process_run(tmp_path):
    """The controller process on the fixed-point build (vdc_ctrl_app_q3: Q31.32, docs/fixed-point.md) over LCM,
    run.controller_scalar = "fixed", 1000 cycles. Tolerance zero, as for the float process: the in-process loop
    hands the fixed-point controller what the wire carries (STATE's floats, then Q31.32) and the plant what COMMAND
    carries (the torques as floats), so every torque and every state is the same bit for bit."""
    fixed = 'run.controller_scalar="fixed"'
    H = hil(tmp_path / "hil", "--cycles", "1000", "--set", fixed)
    assert (tmp_path / "hil" / "ctrl_params_q3.bin").is_file()
    sim = Sim(S.load(sets=[fixed]), 1, tmp_path / "in.lcmlog")
    sim.run(1000)
    sim.close()
    P = logs.read(tmp_path / "in.lcmlog")
    for ch, fields in (("COMMAND", ("tau", "status", "flags")), ("STATE", ("q", "qd", "wrench", "f_contact")),
                       ("TRUTH", ("q", "qd", "obj_p", "f_contact")), ("DIAG", ("f_int", "psi", "x_obj", "q_sat"))):
        assert np.array_equal(H[ch]["cycle"][:1000], np.arange(1000)), ch
        for f in fields:
            assert np.array_equal(H[ch][f][:1000], P[ch][f]), (ch, f)
    assert np.count_nonzero(H["COMMAND"]["status"]) == 0 and H["DIAG"]["q_sat"].max() == 0
