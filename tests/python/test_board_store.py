"""The board's record store: the host's reader and writer of its format against each other and against the
firmware's (flash_store.c), and the store on the images in PIL: a reset, a record under another key, the
learnt state kept at rest, and real power cuts (QEMU stopped in the middle of a save, its memory read out,
its process killed, a new QEMU booted from that memory)."""
import os
import subprocess
import sys

from dualarm_vdc.target import board, board_store, pil
from dualarm_vdc.core.paths import ROOT

SIZE = 0x10000


def test_the_host_reads_what_it_writes_and_refuses_torn_records():
    rec = board.board_record(b"S" * 101, b"T" * 7)
    img = board.store_image(rec, SIZE, seq=5)
    assert board.store_read(img, SIZE) == (0, 5, rec)
    assert board.split_record(rec) == (b"S" * 101, b"T" * 7)
    newer = img[:SIZE] + board.store_sector(b"new", 6, SIZE)
    assert board.store_read(newer, SIZE) == (1, 6, b"new")
    # serial number arithmetic: seq 0 follows 0xFFFFFFFF
    wrapped = board.store_sector(b"a", 0xFFFFFFFF, SIZE) + board.store_sector(b"b", 0, SIZE)
    assert board.store_read(wrapped, SIZE)[2] == b"b"
    sec = bytearray(board.store_sector(rec, 7, SIZE))
    words = (len(rec) + 3) // 4
    for where in (0, 4, 8, 12, board.FS_HEAD + 3, board.FS_HEAD + 4 * words):   # magic, seq... payload, commit
        torn = bytearray(sec)
        torn[where] ^= 0x01
        got = board.store_read(bytes(torn) + img[:SIZE], SIZE)
        if where == 4:
            assert got[2] == rec                   # the seq is not under the CRC: still whole, another number
        else:
            assert got == (1, 5, rec), where        # the torn sector is passed over, the other one is newest
    assert board.store_read(b"\xff" * 2 * SIZE, SIZE) is None
    assert board.store_read(bytes(2 * SIZE), SIZE) is None                 # QEMU's zeroed RAM: no record
    assert board.split_record(b"\x10\0\0\0abc") is None


def _boot_console(elf, cwd, store):
    """the STM32F405 image's console up to "PIL ready", booted with store at its sectors 10 and 11"""
    q = pil.Qemu("stm32f405", elf, cwd, preload=[(store, board.STORE["stm32f405"][0])])
    try:
        q.wait_for("PIL ready", timeout=120)
        return list(q.lines)
    finally:
        q.stop()


def test_the_firmware_loads_what_the_host_writes(tmp_path):
    """A store image built by `board store-image` boots the STM32F405 image in QEMU (its flash preloaded at
    sectors 10 and 11): the flash-at-provisioning path."""
    key = os.urandom(32)
    (tmp_path / "k").write_bytes(key)
    pil.params_file(tmp_path / "p.bin")
    run = lambda *a: subprocess.run([sys.executable, "-m", "dualarm_vdc.target.board", *a], capture_output=True, text=True,
                                    cwd=ROOT, env={"PATH": "/usr/bin:/bin"})
    assert run("sign", str(tmp_path / "p.bin"), str(tmp_path / "k"), "--version", "5", "-o", str(tmp_path / "s")).returncode == 0
    r = run("store-image", str(tmp_path / "s"), "--target", "stm32f405", "-o", str(tmp_path / "store.bin"))
    assert r.returncode == 0, r.stderr
    r = run("store-image", str(tmp_path / "p.bin"), "--target", "stm32f405", "-o", str(tmp_path / "x"))  # unsigned
    assert r.returncode == 1 and "not a signed set" in r.stderr
    got = board.store_read((tmp_path / "store.bin").read_bytes(), 0x20000)
    assert board.split_record(got[2]) == ((tmp_path / "s").read_bytes(), b"")
    elf = pil.provisioned("stm32f405", tmp_path, key=key)[0]
    lines = _boot_console(elf, tmp_path, tmp_path / "store.bin")
    assert "BOOT set version 5\n" in lines, lines[-5:]
    # the same bytes under another key: refused at boot
    (tmp_path / "k2").write_bytes(os.urandom(32))
    assert run("sign", str(tmp_path / "p.bin"), str(tmp_path / "k2"), "--version", "5", "-o", str(tmp_path / "s2")).returncode == 0
    assert run("store-image", str(tmp_path / "s2"), "--target", "stm32f405", "-o", str(tmp_path / "store2.bin")).returncode == 0
    lines = _boot_console(elf, tmp_path, tmp_path / "store2.bin")
    assert any(ln.startswith("BOOT refused") and "tag" in ln for ln in lines), lines[-5:]


def test_a_reset_boots_the_kept_set_and_its_version(tmp_path):
    r = board_store.boot_from_store("cortex-m4", tmp_path, cycles=200)
    assert r["record_is_the_signed_set"] and r["booted_version"] == 3, r
    assert r["answers_after_boot"] == [7, 6, 6, 10], r          # version 3 and 2 are replays after the reset
    assert r["commands_compared"] >= 199 and r["commands_differing"] == 0, r
    save = r["saves"][0]
    assert save["ok"] and save["flash_wait_ns"] < save["ns"], save
    assert r["pass"]


def test_a_kept_set_under_another_key_is_refused_at_boot(tmp_path):
    r = board_store.boot_bad_tag("cortex-m4", tmp_path, cycles=100)
    assert r["booted_version"] is None and "tag" in r["boot_refused"], r
    assert r["then_host_set"] == 0 and r["pass"], r


def test_the_learnt_state_kept_at_rest_is_restored(tmp_path):
    r = board_store.state_at_rest("cortex-m4", tmp_path)
    states = [s for s in r["saves"] if s["what"] == "state"]
    assert len(states) == 1 and states[0]["ok"], r["saves"]      # once in the stop
    assert r["state_bytes"] > 0 and r["state"] == "STATE restored", r
    assert r["pass"]


def test_power_cuts_in_the_middle_of_saves_never_load_a_corrupt_record(tmp_path):
    r = board_store.power_cuts("cortex-m4", tmp_path, cuts=4, seed=3)
    assert len(r["boots"]) == 5 and sum(r["cuts_by_phase"].values()) == 4, r
    assert r["corrupt_loads"] == 0, r["boots"]
    assert r["pass"]
