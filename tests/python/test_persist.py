"""The controller's learnt state in two slots (A/B) with header,
sequence number and CRC (vdc_persist.h, firmware/platform/posix/persist_file.c),
killed in mid-write, refused when torn, corrupt or foreign, and restored by a
restarted controller process."""
import json
import pathlib
import subprocess

import pytest

from dualarm_vdc.core import logs
from dualarm_vdc.suites import persist_kill
from dualarm_vdc.verify import truth
from dualarm_vdc.core.blocks import Ctrl
from dualarm_vdc.core.paths import ROOT, native as build_dir

EXE = build_dir() / "persist_stress"


def test_kills_in_mid_write_never_load_a_torn_slot():
    r = persist_kill.run(kills=200, seed=5)
    assert r["kills"] == 200 and r["loads"] == 200
    assert r["corrupt_loads"] == 0 and r["seq_went_back"] == 0
    # the kills did land inside writes (else the test proves nothing): most left one slot torn
    assert r["torn_or_corrupt_slots_refused"] >= 50
    assert r["cold_starts"] <= 3 and r["last_seq"] > 50


def test_a_flipped_byte_falls_back_to_the_other_slot(tmp_path):
    f = tmp_path / "state.bin"
    w = subprocess.Popen([str(EXE), "write", str(f)], stdout=subprocess.PIPE, text=True)
    w.stdout.readline()
    while f.stat().st_size < 2 * 700:
        pass
    w.kill()
    w.wait()
    w.stdout.close()
    first = json.loads(subprocess.run([str(EXE), "load", str(f)], capture_output=True, text=True, check=True).stdout)
    assert first["consistent"] and first["slot"] in (0, 1)
    data = bytearray(f.read_bytes())
    size = len(data) // 2
    data[first["slot"] * size + 100] ^= 0x10          # a bit of the newest slot's estimates
    f.write_bytes(bytes(data))
    second = json.loads(subprocess.run([str(EXE), "load", str(f)], capture_output=True, text=True, check=True).stdout)
    if second["slot"] >= 0:                           # the other slot, older, whole
        assert second["slot"] == 1 - first["slot"] and second["seq"] < first["seq"] and second["consistent"]
    assert second["refused"] >= 1 and "CRC" in second["message"]


@pytest.mark.parametrize("variant", ["d", "f"])
def test_slot_checks(variant, request):
    v = request.getfixturevalue("vd" if variant == "d" else "vf")
    c = Ctrl(v)
    s = v.new("vdc_persist_slot_t")
    v.lib.vdc_persist_capture(c.p, c.c, 7, s)
    assert v.lib.vdc_persist_check(c.p, s) == 0
    other = Ctrl(v, modify=lambda vv, p: vv.arr(p.link[0].KD, (7, 6)).__setitem__((0, 0), 81.0))
    assert v.lib.vdc_persist_check(other.p, s) == v.lib.VDC_ERR_PERSIST_CONFIG      # another configuration
    s.scalar = 2
    assert v.lib.vdc_persist_check(c.p, s) == v.lib.VDC_ERR_PERSIST_HEADER          # another build
    s.scalar = v.ffi.sizeof("vdc_real")
    assert v.lib.vdc_persist_check(c.p, s) == 0
    s.psi = 10.0                                                                    # unsealed change
    assert v.lib.vdc_persist_check(c.p, s) == v.lib.VDC_ERR_PERSIST_CRC
    # newest of two by sequence number, wrap-around aware
    a, b = v.new("vdc_persist_slot_t"), v.new("vdc_persist_slot_t")
    v.lib.vdc_persist_capture(c.p, c.c, 0xFFFFFFFF, a)
    v.lib.vdc_persist_capture(c.p, c.c, 2, b)
    assert v.lib.vdc_persist_newest(c.p, a, b) == 1
    b.crc ^= 1
    assert v.lib.vdc_persist_newest(c.p, a, b) == 0
    a.crc ^= 1
    assert v.lib.vdc_persist_newest(c.p, a, b) == -1


# The controller offers its state to the store once per second of its clock, on cycles 999, 1999, ...; the
# writer thread writes it while the loop goes on. The kill comes 500 cycles after the last offer (cycle 4999),
# not on the next cycle: a kill at 5000 raced the writer, and on a loaded machine the restart restored the
# state of a second earlier, which is worse than a cold start (a CI run: 0.692 against 0.503).
KILL = 5500


def _restart_run(out: pathlib.Path, persist):
    cmd = [str(ROOT / ".venv/bin/python"), "-m", "dualarm_vdc.jobs.hil", "--transport", "lcm", "--cycles", str(KILL + 100),
           "--out", str(out), "--no-figures", "--quiet", "--no-metrics", "--fault", f"restart@{KILL}:300"]
    if persist:
        cmd += ["--ctrl-persist", str(persist)]
    subprocess.run(cmd, check=True, cwd=ROOT, env={"PATH": "/usr/bin:/bin"},
                   capture_output=True, timeout=300)
    s = truth.series(logs.read(out / "algorithm_1.lcmlog", channels=["TRUTH", "SETPOINT", "COMMAND"]))
    m = (s["cycle"] >= KILL) & (s["cycle"] < KILL + 100)
    return float(truth.internal_error(s)[m].mean())


def test_restarted_controller_restores_and_does_better_than_a_cold_start(tmp_path):
    store = tmp_path / "state.bin"
    warm = _restart_run(tmp_path / "warm", store)
    log = (tmp_path / "warm" / "controller.log").read_text()
    assert "no valid stored state" in log and "restored slot" in log      # the first process starts cold, the second restores
    assert "stored at t = 5.000 s" in log                                  # the newest offer before the kill
    cold = _restart_run(tmp_path / "cold", None)
    assert warm < cold, (warm, cold)
