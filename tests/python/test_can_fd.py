"""The CAN FD layout of the dual-Panda cell: firmware/can/dualarm_vdc_fd.dbc, its codec,
round trips, the bus load at 1 kHz, and the closed loop over an FD bus."""
import json
import math
import subprocess

import numpy as np
import pytest

from dualarm_vdc.links import can_codec as C
from dualarm_vdc.core.paths import ROOT


@pytest.fixture(scope="module")
def codec():
    return C.FdCodec()


def test_the_dbc_is_a_can_fd_database_cantools_reads(codec):
    msgs = {m.name: m for m in codec.db.messages}
    assert set(msgs) == {"STATE_FD_A", "STATE_FD_B", "CMD_FD_A", "CMD_FD_B", "STATUS_FD"}
    assert all(m.is_fd for m in msgs.values())
    assert msgs["STATE_FD_A"].length == 64 and msgs["CMD_FD_A"].length == 16
    assert len([s for s in msgs["STATE_FD_B"].signals if s.name.startswith("Q")]) == 14   # Q1..Q7, Qd1..Qd7


def test_cantools_generates_c_that_compiles(tmp_path):
    # the firmware's codec would come from the same DBC, as the classic one does (make can-codec)
    subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "cantools", "generate_c_source", "--use-float",
                    str(C.DBC_FD), "-o", str(tmp_path)], check=True, capture_output=True)
    src = next(tmp_path.glob("*.c"))
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(src), "-o", str(tmp_path / "fd.o"),
                    f"-I{tmp_path}"], check=True)


def test_state_and_command_round_trip_to_half_a_quantum(codec):
    rng = np.random.default_rng(4)
    for k in range(200):
        m = {"q": rng.uniform(-3.9, 3.9, (2, 7)), "qd": rng.uniform(-15, 15, (2, 7)),
             "wrench": np.concatenate([rng.uniform(-600, 600, (2, 3)), rng.uniform(-160, 160, (2, 3))], axis=1),
             "f_contact": rng.uniform(-600, 600)}
        seen = C.as_seen_fd(codec, C.state_frames_fd(codec, k, m))
        assert np.all(np.abs(seen["q"] - m["q"]) <= 2 ** -15 + 1e-12)
        assert np.all(np.abs(seen["qd"] - m["qd"]) <= 2 ** -13 + 1e-12)
        assert np.all(np.abs(seen["wrench"][:, :3] - m["wrench"][:, :3]) <= 0.01 + 1e-9)
        assert np.all(np.abs(seen["wrench"][:, 3:] - m["wrench"][:, 3:]) <= 0.0025 + 1e-9)
        assert abs(seen["f_contact"] - m["f_contact"]) <= 0.01 + 1e-9
        tau = rng.uniform(-300, 300, (2, 7))
        assert np.all(np.abs(C.command_as_seen_fd(codec, C.command_frames_fd(codec, k, tau)) - tau) <= 0.005 + 1e-9)
    assert codec.saturated == 0 and codec.not_available == 0


def test_a_flipped_bit_a_short_frame_and_nan_are_caught(codec):
    m = {"q": np.zeros((2, 7)), "qd": np.zeros((2, 7)), "wrench": np.zeros((2, 6)), "f_contact": 1.0}
    (fid, data), _ = C.state_frames_fd(codec, 3, m)
    for i in (0, 20, 62):
        bad = bytearray(data)
        bad[i] ^= 0x04
        assert codec.decode(fid, bytes(bad)) == (None, False)
    assert codec.decode(fid, data[:48]) == (None, False)
    m["q"][0, 4] = math.nan
    seen = C.as_seen_fd(codec, C.state_frames_fd(codec, 4, m))
    assert math.isnan(seen["q"][0, 4]) and codec.not_available == 1


def test_two_arms_of_7_joints_fit_one_fd_bus_at_1_khz_and_not_classic_can():
    fd = C.fd_bus_load(C.FD_CYCLE)
    assert fd["nominal_bit_rate"] == 1_000_000 and fd["data_bit_rate"] == 5_000_000
    assert fd["load"] < 0.6                                   # worst-case stuffing: 48.6 %
    assert C.fd_bus_load(C.FD_CYCLE, rates=(500_000, 2_000_000))["load"] > 1.0
    assert C.classic_bus_load_2x7()["load"] > 1.0             # one arm alone overfills a 1 Mbit/s classic bus
    nb, db = C.fd_frame_bits(64)
    assert nb == 33 and 600 < db < 700


def test_the_closed_loop_over_the_fd_bus_is_the_in_process_run_through_the_codec(tmp_path):
    from dualarm_vdc.jobs import spatial_can
    assert spatial_can.main(["--cycles", "2500", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "transport.json").read_text())
    assert r["bit_identical_cycles_vs_in_process"] == 2500 and r["frames"] == 4 * 2500
    assert r["saturated"] == 0 and r["not_available"] == 0
    import can
    n = sum(1 for msg in can.ASCReader(str(tmp_path / "can_fd.asc")) if msg.is_fd)
    assert n == 4 * 2500


def test_the_closed_loop_over_can_fd_to_the_controller_process_is_bit_identical(tmp_path):
    """The controller process (vdc_ctrl_app --transport canfd) plays the FD adapter on a pseudo-terminal and
    python-can's slcan interface speaks FD lines to it: 2,500 cycles (free motion, then the contact at 2 s),
    every applied torque equal to the in-process run's through the process's single-precision codec."""
    from dualarm_vdc.jobs import spatial_can
    assert spatial_can.main(["--process", "--cycles", "2500", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "transport.json").read_text())
    assert r["bit_identical_cycles_vs_in_process"] == 2500 and r["controller_faults"] == 0
    assert r["fault_cycles_match_in_process"]                   # the process's Mode of every cycle is the reference's
    assert r["resends"] == 0 and r["controller_counts"]["accepted"] == 2500
    assert r["controller_counts"]["rejected"] == 0
    assert r["status_frames"] == 250                            # every 10th cycle, none for a fault
    import can
    seen = [msg for msg in can.ASCReader(str(tmp_path / "can_fd.asc"))]
    assert all(msg.is_fd and msg.bitrate_switch for msg in seen)
    assert sum(1 for msg in seen if len(msg.data) == 64) == 2 * 2500
    assert sum(1 for msg in seen if len(msg.data) == 16) == 2 * 2500


def test_can_fd_faults_are_rejected_counted_and_recovered(tmp_path):
    """A state frame lost, one with a flipped bit (CRC), a stale one (the cycle before's) and a duplicate: the
    controller process rejects the broken ones and counts them (a lost frame's resent partner is a second copy
    in the incomplete set: counted too; a stale frame is the copy of a set already answered: ignored), the plant
    sends the cycle again where no answer came, and every torque stays the run's without faults."""
    from dualarm_vdc.jobs import spatial_can
    faults = ["lose@100", "corrupt@200", "stale@300", "duplicate@400", "corrupt@450"]
    argv = ["--process", "--cycles", "500", "--out", str(tmp_path)]
    for f in faults:
        argv += ["--fault", f]
    assert spatial_can.main(argv) == 0
    r = json.loads((tmp_path / "transport.json").read_text())
    assert r["bit_identical_cycles_vs_in_process"] == 500
    assert r["controller_faults"] == 0 and r["fault_cycles_match_in_process"]
    assert r["faults_injected"] == {"lose": 1, "corrupt": 2, "stale": 1, "duplicate": 1}
    assert r["resends"] == 4                                     # all but the duplicate wait for a resend
    c = r["controller_counts"]
    assert c["accepted"] == 500 and c["rejected_frame"] == 4     # 2 CRC, the duplicate, the lost frame's partner
    with pytest.raises(SystemExit):
        spatial_can.main(["--process", "--fault", "melt@3"])
