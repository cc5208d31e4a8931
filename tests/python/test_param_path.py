"""The board's parameter path from the host's side: the C tag against Python's hmac, the signer and the
provisioning tool, and the path's cases on the Cortex-M4F image in PIL (another node's frames on bus a while
the law runs; refusals at boot)."""
import hashlib
import hmac
import random
import stat
import subprocess
import sys

import pytest

from dualarm_vdc.target import board, board_cases
from dualarm_vdc.core.paths import ROOT

PRX_TAG = ROOT / "build" / "host" / "prx_tag"


def test_the_c_tag_is_hmac_sha256_on_random_inputs(tmp_path):
    """param_rx_tag (sha256.c) against Python's hmac/hashlib: keys of 1 ... 150 bytes (beyond a block:
    hashed first), messages across the 55/56/64-byte padding boundaries and several blocks."""
    rng = random.Random(11)
    sizes = [0, 1, 55, 56, 63, 64, 65, 119, 120, 128, 1000, 16456]
    for i in range(40):
        key = bytes(rng.randrange(256) for _ in range(rng.choice([1, 16, 32, 63, 64, 65, 150])))
        msg = bytes(rng.randrange(256) for _ in range(sizes[i % len(sizes)] + rng.randrange(3)))
        kf = tmp_path / "k"
        kf.write_bytes(key)
        got = subprocess.run([str(PRX_TAG), str(kf)], input=msg, capture_output=True, check=True).stdout.decode().strip()
        assert got == hmac.new(key, msg, hashlib.sha256).hexdigest(), (len(key), len(msg))


def test_a_signed_set_is_header_file_and_tag():
    key = bytes(range(32))
    s = board.sign(b"PARAMS" * 10, key, 7, key_id=3)
    assert s[:4] == b"VDCS" and int.from_bytes(s[4:6], "little") == 1 and int.from_bytes(s[6:8], "little") == 3
    assert int.from_bytes(s[8:12], "little") == 7 and int.from_bytes(s[12:16], "little") == 60
    assert s[16:76] == b"PARAMS" * 10 and s[76:] == hmac.new(key, s[:76], hashlib.sha256).digest()
    with pytest.raises(ValueError):
        board.sign(b"x", key, 0)          # 0 is the board's "none accepted": never a set's version


def test_the_tool_makes_keys_signs_and_provisions(tmp_path):
    from dualarm_vdc.target import pil
    run = lambda *a: subprocess.run([sys.executable, "-m", "dualarm_vdc.target.board", *a], capture_output=True, text=True,
                                    cwd=ROOT, env={"PATH": "/usr/bin:/bin"})
    assert run("--help").returncode == 0
    kf = tmp_path / "dev.key"
    assert run("new-key", str(kf)).returncode == 0
    assert len(kf.read_bytes()) == 32 and stat.S_IMODE(kf.stat().st_mode) == 0o600
    r = run("new-key", str(kf))
    assert r.returncode == 1 and "never overwritten" in r.stderr
    (tmp_path / "p.bin").write_bytes(b"\1" * 40)
    assert run("sign", str(tmp_path / "p.bin"), str(kf), "--version", "5", "-o", str(tmp_path / "p.signed")).returncode == 0
    assert (tmp_path / "p.signed").read_bytes() == board.sign(b"\1" * 40, kf.read_bytes(), 5)
    (tmp_path / "short.key").write_bytes(b"\0" * 8)
    r = run("sign", str(tmp_path / "p.bin"), str(tmp_path / "short.key"), "--version", "5", "-o", str(tmp_path / "x"))
    assert r.returncode == 1 and "16 to 64 bytes" in r.stderr
    elf = pil.build("cortex-m4")
    assert run("provision", str(elf), str(kf), "-o", str(tmp_path / "p.elf")).returncode == 0
    dump = subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "--only-section=.device_key", str(tmp_path / "p.elf"),
                           str(tmp_path / "sec.bin")], capture_output=True)
    assert dump.returncode == 0
    assert (tmp_path / "sec.bin").read_bytes() == board.key_blob(kf.read_bytes())
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "--only-section=.device_key", str(elf),
                    str(tmp_path / "erased.bin")], check=True)
    assert (tmp_path / "erased.bin").read_bytes() == b"\xff" * 72      # as built: erased flash, no key


def test_frames_from_another_node_change_nothing_while_the_law_runs(tmp_path):
    """At cycle 300 of a PIL run another node puts on bus a: a whole valid newer set with no maintenance; a
    maintenance request then a set; a replay of the running set; a set under another key. Each is refused
    (4: not in maintenance; 8: maintenance refused), and every command is bit-identical to the run without
    those frames."""
    r = board_cases.param_cases("cortex-m4", tmp_path, k=300, cycles=500,
                          only={"end_mid_motion", "maintenance_in_motion", "replay", "wrong_tag"})
    assert set(r) == {"end_mid_motion", "maintenance_in_motion", "replay", "wrong_tag"}
    for name, c in r.items():
        assert c["answers"] == c["expected"], (name, c)
        assert c["commands_differing"] == 0 and c["commands_compared"] == 500, (name, c)
        assert c["sets_accepted"] == 1 and c["pass"], (name, c)


def test_refusals_at_boot_and_an_image_without_a_key(tmp_path):
    r = board_cases.param_cases("cortex-m4", tmp_path, cycles=200, only={"boot_replay", "boot_wrong_tag", "boot_no_key"})
    assert r["boot_replay"]["answers"] == [7, 0, 7, 6, 6]        # granted, v2 taken, granted, v2 and v1 replays refused
    assert r["boot_wrong_tag"]["answers"] == [7, 5]
    assert r["boot_no_key"]["answers"] == [7, 9]
    assert all(c["pass"] for c in r.values()), r
