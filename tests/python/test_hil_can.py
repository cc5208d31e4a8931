"""Host-in-the-loop over CAN: the DBC, its C codec (cantools-generated)
against the Python side (cantools + python-can), the slcan link the
controller process offers, agreement with the in-process loop, and faults."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from dualarm_vdc.core import logs
from dualarm_vdc.model import scenario as S
from dualarm_vdc.links.can_codec import Codec, crc8, database
from dualarm_vdc.core.paths import native as build_dir
from dualarm_vdc.core.metrics import _align
from dualarm_vdc.model.sim import Sim

TOOL = build_dir() / "can_codec_tool"
ENV = dict(os.environ)
Q_LSB, QD_LSB = 2.0 ** -14, 2.0 ** -12


def tool(*args):
    return subprocess.run([str(TOOL), *map(str, args)], check=True, capture_output=True, text=True).stdout.split()


def hil(out, *args):
    r = subprocess.run([sys.executable, "-m", "dualarm_vdc.jobs.hil", "--transport", "can", "--out", str(out),
                        "--no-figures", *args], env=ENV, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return logs.read(pathlib.Path(out) / "algorithm_1.lcmlog", channels=list(logs.CHANNELS)), \
        json.loads((pathlib.Path(out) / "transport.json").read_text())


def test_dbc_is_readable_and_fits_classic_can():
    db = database()
    names = sorted(m.name for m in db.messages)
    # the parameter path (maintenance, the signed set, the answers)
    startup = ["PARAM_DATA", "PARAM_END", "PARAM_ACK", "PARAM_MSG", "PARAM_MAINT"]
    assert names == sorted([f"{n}_{a}" for n in ("SYNC", "CMD", "JQ", "JQD", "WRIST", "TAU") for a in "AB"] + ["STATUS_A"]
                           + startup)
    for m in db.messages:
        assert m.length == 8 and not m.is_extended_frame and m.frame_id < 0x800
        if m.name in startup:                        # the set carries its own tag; no alive counter on this path
            assert sum(s.length for s in m.signals) <= 64
            continue
        sig = {s.name: s for s in m.signals}
        assert sig["Alive"].start == 52 and sig["Alive"].length == 4 and sig["Crc"].start == 56
        assert sum(s.length for s in m.signals) <= 64


PY_CASES = [(0x100, {"Cycle": 123456, "ContactForce": 12.3437}), (0x210, {"Tau1": 299.99, "Tau2": -150.0037, "Tau3": 0.0, "Mode": 2}),
            (0x120, {"Q1": 1.0471975, "Q2": -2.0943951, "Q3": 3.99}), (0x221, {"Qd1": 9.9, "Qd2": -0.0001, "Qd3": 15.9}),
            (0x130, {"Fx": 25.013, "Fy": -4.907, "Mz": -0.6113}), (0x1F0, {"Cycle": 9999, "Status": -20, "Flags": 0x81, "BadIndex": 1})]


@pytest.mark.parametrize("fid,values", PY_CASES, ids=[hex(c[0]) for c in PY_CASES])
def test_round_trips_python_c_and_across(fid, values):
    """Python encodes, Python and C decode; C encodes, Python decodes; both
    encoders give the same bytes. Decoded values are within half an LSB."""
    codec = Codec()
    data = codec.encode(fid, values, alive=7)
    v, ok = codec.decode(fid, data)
    assert ok and v["Alive"] == 7
    msg = codec.db.get_message_by_frame_id(fid)
    for s in msg.signals:
        if s.name in values:
            assert abs(v[s.name] - values[s.name]) <= s.scale / 2 + 1e-9, s.name
    args = [values[s.name] for s in msg.signals if s.name in values] + [7]
    c_hex = tool("pack", hex(fid), *args)[0]
    # same bytes from C and from Python (the C side rounds half away from zero, cantools half to even:
    # they can differ by one LSB exactly at a tie, which these values are not)
    assert c_hex == data.hex().upper()
    out = tool("unpack", hex(fid), data.hex())
    assert out[0] == "ok"
    c_vals = [float(x) for x in out[1:]]
    py_vals = [v[s.name] for s in msg.signals if s.name in values] + [7]
    assert np.allclose(c_vals, py_vals, atol=1e-6), (c_vals, py_vals)
    v2, ok2 = codec.decode(fid, bytes.fromhex(c_hex))      # C encodes, Python decodes
    assert ok2 and v2 == v


def test_crc_and_alive_catch_damage():
    codec = Codec()
    data = codec.encode(0x120, {"Q1": 0.5, "Q2": -0.5, "Q3": 1.0}, alive=3)
    for byte in range(8):
        for bit in range(8):
            bad = bytearray(data)
            bad[byte] ^= 1 << bit
            assert codec.decode(0x120, bytes(bad))[1] is False       # every single-bit error
            assert tool("unpack", "0x120", bytes(bad).hex())[0] == "crc"
    assert codec.decode(0x220, data)[1] is False                      # the right bytes under the wrong ID
    assert crc8(0x120, data) == data[7]


def test_dbc_range_limits():
    """Range checks come before encoding: cantools refuses out-of-range values
    (strict), our encoder saturates and counts them, the C side reports them."""
    import cantools
    db = database()
    with pytest.raises(cantools.database.EncodeError):
        db.encode_message("CMD_A", {"Tau1": 400.0, "Tau2": 0, "Tau3": 0, "Mode": 0, "Alive": 0, "Crc": 0}, strict=True)
    codec = Codec()
    v, ok = codec.decode(0x110, codec.encode(0x110, {"Tau1": 400.0, "Tau2": -1000.0, "Tau3": 1.0}, 0))
    # saturated to the range, never onto the most negative raw value, which means "not available"
    assert ok and v["Tau1"] == pytest.approx(327.67) and v["Tau2"] == pytest.approx(-327.67) and codec.saturated == 2
    v, ok = codec.decode(0x120, codec.encode(0x120, {"Q1": float("nan"), "Q2": 1.0, "Q3": 0.0}, 0))
    assert ok and np.isnan(v["Q1"]) and v["Q2"] == pytest.approx(1.0) and codec.not_available == 1
    with pytest.raises(ValueError, match="no SNA"):
        codec.encode(0x100, {"Cycle": float("nan")}, 0)
    assert tool("inrange", "0x110", 300, -300, 0) == ["1"] and tool("inrange", "0x110", 400, 0, 0) == ["0"]
    assert tool("inrange", "0x120", 3.9, 0, 0) == ["1"] and tool("inrange", "0x120", 4.5, 0, 0) == ["0"]


def test_bus_load_below_70_percent():
    """Per bus and cycle: SYNC, JQ, JQD, WRIST and CMD, plus STATUS_A on bus a
    every 10th cycle: 5.1 and 5 frames of 111 bits (135 with worst-case
    stuffing) at 1 kHz."""
    for frames in (5.1, 5.0):
        assert frames * 1000 * 135 / 1e6 < 0.70


def agrees_within_quantisation(H, tmp_path, sets, n=1000):
    """H (a CAN run's log, n cycles) against the in-process run of the same scenario (sets): the true joints within
    one q LSB, the object within 50 um, the torques within 3 N m RMS (the bounds and their reasons:
    test_can_lockstep_agrees_with_the_in_process_run_within_quantisation). The COMMAND rows it compared."""
    sim = Sim(S.load(sets=sets), 1, tmp_path / "in.lcmlog")
    sim.run(n)
    sim.close()
    P = logs.read(tmp_path / "in.lcmlog")
    cyc = np.arange(n)
    ih, ip = _align(H["TRUTH"], cyc, "TRUTH"), _align(P["TRUTH"], cyc, "TRUTH")
    assert np.abs(H["TRUTH"]["q"][ih] - P["TRUTH"]["q"][ip]).max() <= Q_LSB
    assert np.abs(H["TRUTH"]["obj_p"][ih] - P["TRUTH"]["obj_p"][ip]).max() <= 50e-6
    ch, cp = _align(H["COMMAND"], cyc, "COMMAND"), _align(P["COMMAND"], cyc, "COMMAND")
    dtau = H["COMMAND"]["tau"][ch][:, :, :3] - P["COMMAND"]["tau"][cp][:, :, :3]
    assert np.sqrt(np.mean(dtau ** 2)) <= 3.0
    return ch


@pytest.fixture(scope="module")
def can_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("can")


@pytest.fixture(scope="module")
def can_run(can_dir):
    return hil(can_dir, "--cycles", "1000")


def test_the_log_says_who_wrote_it_in_which_version(can_run, can_dir):
    """The plant host's log, with the controller process's own log merged into it: a RUN event from each."""
    from dualarm_vdc import __version__
    info = logs.run_info(can_dir / "algorithm_1.lcmlog")
    assert sorted(i["writer"] for i in info) == ["dp_hil", "vdc_ctrl_app"]
    assert all(i["version"] == __version__ for i in info)


def test_can_lockstep_agrees_with_the_in_process_run_within_quantisation(can_run, tmp_path):
    """Same scenario and seed, 1000 cycles. The CAN run sees its state through
    the DBC's scaling (q in 2^-14 rad, qd in 2^-12 rad/s, forces in 0.02 N);
    the true joint angles stay within one q LSB of the in-process run
    (measured 2e-5 rad), the object within 50 um (5 um). The commanded
    torques differ by 1.6 N m RMS (of torques around 50-100 N m): the
    low-level gains turn one q LSB into about 0.2 N m (Lambda K_D |J| 6e-5),
    and the stiff closed chain turns the small state differences into wrench
    differences of a few newtons; bound 3 N m."""
    H, transport = can_run
    agrees_within_quantisation(H, tmp_path, [])
    # what the controller saw is the truth quantised: within half an LSB of the plant's own reading
    assert np.abs(H["STATE"]["q"][:, :, :3] - np.round(H["STATE"]["q"][:, :, :3] / Q_LSB) * Q_LSB).max() < 1e-9
    assert transport["rejected"] == 0 and transport["saturated_on_encode"] == 0
    assert transport["bus_load"]["bus_a"]["load_at_1kHz_worst_case_stuffing"] < 0.70


def test_can_faults(tmp_path):
    """A frame lost on the bus, a corrupted frame (CRC), a frame of an older
    cycle (alive counter), duplicated frames: the controller rejects what is
    broken and counts it, the plant re-sends the set, the run completes, and
    the log holds every frame that was sent (DUALARM_CAN)."""
    faults = ["drop@100", "corrupt@200", "stale@300", "duplicate@400", "truncate@420", "nan@450"]
    H, transport = hil(tmp_path, "--cycles", "500", *sum((["--fault", f] for f in faults), []))
    assert np.array_equal(np.unique(H["TRUTH"]["cycle"]), np.arange(500))
    lk = H["LINK"]
    assert lk["rx_bad_frame"][-1] >= 3 and lk["rx_ok"][-1] == 500
    assert transport["state_resends"] >= 2       # drop and corrupt leave a set incomplete until it is re-sent
    frames = logs.read(tmp_path / "algorithm_1.lcmlog", channels=["CAN"])["CAN"]
    sent = frames["direction"] == 0
    per_cycle = np.bincount(frames["cycle"][sent], minlength=500)
    assert per_cycle.min() >= 8                  # every set of 8 frames, plus the extra ones of the faults
    assert per_cycle[100] >= 16 and per_cycle[200] >= 16 and per_cycle[300] >= 9 and per_cycle[400] >= 16
    assert per_cycle[420] >= 16 and lk["rx_bad_frame"][-1] >= 4       # the short frame (DLC 6) as well
    # NaN in q[a][1] travels as "not available"; the control law answers with its safe output and names it
    cm = H["COMMAND"]
    i = list(cm["cycle"]).index(450)
    assert cm["status"][i] == -20 and cm["bad_index"][i] == 1 and cm["status"][list(cm["cycle"]).index(451)] == 0
    assert transport["sent_as_not_available"] == 1


def test_a_stall_after_an_old_hold_blends_from_the_command_the_plant_holds(tmp_path):
    """CAN says only "16 or more cycles old" of a long hold. A drive that held a late command once (hold@1500)
    and later goes 20 cycles without a state (stall@3000): the plant holds the controller's last command, so the
    first command after the stall starts from it. The controller used to take the command of the earlier, long
    ended hold as the one held and blended from it: a step of 14 N m on arm a's joint 2 in this run (then held
    through the next stall, the soak's failure). The bound, 2 N m, is four times the same step without the
    earlier hold (0.46 N m: the law's own change over the gap, 1/20 of it per cycle)."""
    k, n = 3000, 20
    L, t = hil(tmp_path, "--cycles", str(k + 200), "--fault", "hold@1500:3", "--fault", f"stall@{k}:{n}")
    assert t["faults_injected"] == {"hold": 1, "stall": 1}
    C = L["COMMAND"]
    before = C["tau"][np.nonzero(C["cycle"] == k - 1)[0][-1]]
    after = C["tau"][np.nonzero(C["cycle"] == k + n)[0][0]]
    assert np.abs(after - before).max() < 2.0, after - before


def test_the_fixed_point_controller_process_closes_the_loop_over_can(tmp_path):
    """The controller process on the fixed-point build (vdc_ctrl_app_q3: Q31.32, the planar3 preset,
    docs/fixed-point.md) against the plant host over CAN, run.controller_scalar = "fixed". Against the in-process
    loop on the same build it keeps the float process's bounds (the DBC's quantisation: joints within one q LSB,
    the object within 50 um, torques within 3 N m RMS), with no saturation. Broken frames are rejected and
    counted as the float process does. A NaN travels as "not available" and reaches the controller as the
    format's limit (fixed point has no NaN), which the input check refuses as out of range and names."""
    fixed = ["--set", 'run.controller_scalar="fixed"']
    H, transport = hil(tmp_path / "clean", "--cycles", "1000", *fixed)
    assert sorted(i["writer"] for i in logs.run_info(tmp_path / "clean" / "algorithm_1.lcmlog")) == \
        ["dp_hil", "vdc_ctrl_app"]
    assert (tmp_path / "clean" / "ctrl_params_q3.bin").is_file()
    ch = agrees_within_quantisation(H, tmp_path, ['run.controller_scalar="fixed"'])
    assert np.count_nonzero(H["COMMAND"]["status"][ch]) == 0
    assert H["DIAG"]["q_sat"].max() == 0 and transport["rejected"] == 0
    faults = ["drop@100", "corrupt@200", "stale@300", "nan@450"]
    H, transport = hil(tmp_path / "faults", "--cycles", "500", *fixed, *sum((["--fault", f] for f in faults), []))
    assert np.array_equal(np.unique(H["TRUTH"]["cycle"]), np.arange(500))
    assert H["LINK"]["rx_bad_frame"][-1] >= 3 and H["LINK"]["rx_ok"][-1] == 500
    cm = H["COMMAND"]
    i = list(cm["cycle"]).index(450)
    assert cm["status"][i] == -21 and cm["bad_index"][i] == 1 and cm["status"][list(cm["cycle"]).index(451)] == 0
    assert transport["sent_as_not_available"] == 1
