"""The board's record store on the image in PIL (QEMU): what survives a reset and a power cut.

The image keeps the accepted signed set and the learnt state in two flash sectors (flash_store.h,
board_store.h; on MPS2 a NOR flash made of RAM at the STM32F405's datasheet times, flash_nor_ram.h) and
boots from the newest valid record. The cases here read the store out of QEMU's memory (QMP stop, then
pmemsave: nothing runs after the stop) and boot a new QEMU with it loaded where it was:

  - boot_from_store: a run takes a set (version 3); its store is read out; a new QEMU boots with it, says
    "BOOT set version 3", takes no set from the host, and sends commands bit-identical to the first run's.
    After that boot a replay of version 3 and an older version 2 are refused (the version survived).
  - boot_bad_tag: a record that the store takes (its CRC and commit right) holding a set under another key
    (a device re-provisioned, or a record written by someone else): the image refuses it at boot, runs
    nothing, and then takes the host's set as a first boot does.
  - state_at_rest: a run that takes a controlled stop and comes to rest keeps its learnt state once, at
    rest; the store read out boots with "STATE restored". The save's cost is the image's own count:
    its virtual time (QEMU -icount: instructions) and, within it, the flash's operation times.
  - power_cuts: QEMU stopped at a random moment of a save (after "SAVE begin": half the cuts anywhere in
    the first save's wall time, mostly in the sector's erase, half within the programming's wall time after
    the payload's first word lands, read from the running machine: the payload, header and commit), its store read
    out, its process killed; the next QEMU boots from that store. Every boot must run the newest record the host
    knows to be whole, the one before the cut save or the cut save's own, read by the host's independent
    reader (board.store_read) and by the image alike: anything else is a corrupt load.

    dualarm-vdc board-store [--target cortex-m4] [--cuts 20] [--out DIR] [--json FILE]
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import pathlib
import random
import re
import shutil
import sys
import tempfile
import threading
import time

from . import board, board_cases

CYCLES = 300


def _line(console, prefix):
    return next((ln.strip() for ln in console if ln.startswith(prefix)), None)


def _boot(console) -> dict:
    """What the image said of its store at boot."""
    v = _line(console, "BOOT set version")
    return {"booted_version": int(v.split()[-1]) if v else None,
            "boot_refused": _line(console, "BOOT refused"), "store_empty": _line(console, "STORE empty") is not None,
            "state": _line(console, "STATE")}


def _saves(console) -> list[dict]:
    out = []
    for ln in console:
        m = re.match(r"SAVE (set|state) (ok|failed) (\d+) (\d+) (\d+)", ln)
        if m:
            ns, wait = int(m.group(4)), int(m.group(5))
            out.append({"what": m.group(1), "ok": m.group(2) == "ok", "bytes": int(m.group(3)), "ns": ns,
                        "flash_wait_ns": wait, "work_instructions": ns - wait})
    return out


def boot_from_store(target: str, out: pathlib.Path, cycles: int = CYCLES, key: bytes | None = None) -> dict:
    from . import pil
    key = key or os.urandom(32)
    addr, size = board.STORE[target]
    ref = pil.closed_loop(target, cycles, out / "first", key=key, version=3, dump=True)
    rec = board.store_read(ref["store"], size)
    split = board.split_record(rec[2]) if rec else None
    kept_ok = split is not None and split[0] == board.sign(ref["data"], key, 3) and split[1] == b""
    store_file = out / "first" / "store.bin"

    def replays(q, kk, dd):
        ex = lambda text: pil.exchange(q, text, timeout=30)["code"]  # noqa: E731
        return [ex(board.maint_line()), ex(board.set_lines(board.sign(dd, kk, 3))),
                ex(board.set_lines(board.sign(dd, kk, 2))), ex(board.maint_line(False))]

    again = pil.closed_loop(target, cycles, out / "booted", key=key, preload=[(store_file, addr)], from_store=True,
                            at_boot=replays)
    same = board_cases._same_commands(ref["log"], again["log"])
    b = _boot(again["console"])
    ok = (kept_ok and b["booted_version"] == 3 and again["boot"] == [7, 6, 6, 10]
          and same["commands_differing"] == 0 and same["commands_compared"] >= cycles - 1)
    return {"name": "boot_from_store", "target": target, "saves": _saves(ref["console"]),
            "record_is_the_signed_set": kept_ok, **b, "answers_after_boot": again["boot"],
            "expected_answers": [7, 6, 6, 10], **same, "pass": bool(ok)}


def boot_bad_tag(target: str, out: pathlib.Path, cycles: int = CYCLES, key: bytes | None = None) -> dict:
    from . import pil
    key = key or os.urandom(32)
    addr, size = board.STORE[target]
    forged = board.sign(pil.params_file(out / "params.bin"), os.urandom(32), 9)
    img = out / "forged_store.bin"
    img.write_bytes(board.store_image(board.board_record(forged), size))
    r = pil.closed_loop(target, cycles, out / "run", key=key, version=1, preload=[(img, addr)])
    b = _boot(r["console"])
    refused = b["boot_refused"] or ""
    ok = b["booted_version"] is None and "tag" in refused and r["ack"]["code"] == 0 and len(r["answers"]) >= cycles - 1
    return {"name": "boot_bad_tag", "target": target, **b, "then_host_set": r["ack"]["code"],
            "cycles_answered": len(r["answers"]), "pass": bool(ok)}


def state_at_rest(target: str, out: pathlib.Path, key: bytes | None = None, cycles: int = 6000) -> dict:
    """the learnt state kept in a controlled stop at rest, restored at the next boot"""
    from . import pil
    key = key or os.urandom(32)
    addr, size = board.STORE[target]
    sets = ["safety.recover_cycles=0", "safety.f_contact_limit=12.0"]
    r = pil.closed_loop(target, cycles, out / "stop", sets=sets, key=key, dump=True)
    saves = _saves(r["console"])
    rec = board.store_read(r["store"], size)
    split = board.split_record(rec[2]) if rec else None
    q = pil.Qemu(target, pil.provisioned(target, out / "boot", key=key)[0], out / "boot",
                 preload=[(out / "stop" / "store.bin", addr)])
    try:
        q.wait_for("PIL ready", timeout=60)
        console = list(q.lines)
    finally:
        q.stop()
    b = _boot(console)
    state_saves = [s for s in saves if s["what"] == "state"]
    ok = (len(state_saves) == 1 and state_saves[0]["ok"] and split is not None and len(split[1]) > 0
          and b["booted_version"] == 1 and b["state"] == "STATE restored")
    return {"name": "state_at_rest", "target": target, "saves": saves, "state_bytes": len(split[1]) if split else 0,
            **b, "pass": bool(ok)}


def _phase(sector: bytes, payload: bytes) -> str:
    """where a save of payload into this sector was cut, from the sector as the cut left it: the erase runs
    from the sector's start, then the payload is programmed from its start, then the header, then the commit"""
    if board._sector_record(sector) is not None:
        return "after the commit"
    if sector[:board.FS_HEAD] != b"\xff" * board.FS_HEAD:
        return "header or commit"
    body = sector[board.FS_HEAD:]
    want = payload + b"\xff" * (-len(payload) % 4)
    n = 0
    while n < len(want) and body[n:n + 4] == want[n:n + 4]:
        n += 4
    if body[n:] == b"\xff" * (len(body) - n):
        if n == 0:
            return "erased, nothing programmed"   # the erase done, or past the words the old record had
        return "header or commit" if n >= len(want) else "payload"
    return "erase"


def power_cuts(target: str, out: pathlib.Path, cuts: int = 20, seed: int = 1, key: bytes | None = None) -> dict:
    """cuts power cuts, each at a random moment of a save of the next version's set, one device's store
    carried from boot to boot"""
    from . import pil
    rng = random.Random(seed)
    key = key or os.urandom(32)
    addr, size = board.STORE[target]
    data = pil.params_file(out / "params.bin")
    image = pil.provisioned(target, out, key=key)[0]
    records = {}                  # version -> the record the image writes for it
    whole = 0                     # the newest version whose save the store holds whole
    store = None
    rows, corrupt, walls = [], 0, {}
    for i in range(cuts + 1):     # the first save runs to its end: its wall time sets the cuts' range
        sock = pathlib.Path(tempfile.mkdtemp(prefix="pilqmp")) / "q"
        sf = out / f"store{i}.bin"
        q = pil.Qemu(target, image, out, qmp=sock, preload=[(out / f"store{i - 1}.bin", addr)] if store else [])
        try:
            q.wait_for("PIL ready", timeout=60)
            b = _boot(q.lines)
            want = board.store_read(store, size) if store else None
            # the image's boot against the host's reading of the same bytes, and the host's against what it wrote
            host_version = None
            if want is not None:
                host_version = next((v for v, r in records.items() if r == want[2]), None)
            # a record the host never wrote, an image that boots other than the store holds, or a whole save lost
            bad = ((want is not None and host_version is None) or b["booted_version"] != host_version
                   or (host_version or 0) < whole)
            corrupt += int(bad)
            v = (b["booted_version"] or 0) + 1
            signed = board.sign(data, key, v)
            records[v] = board.board_record(signed)
            m = pil.exchange(q, board.maint_line(True), timeout=30)
            if m["code"] != 7:
                raise pil.PilError(f"maintenance refused at boot: {m}")
            n0 = len(q.lines)
            qm = pil.Qmp(sock)
            th = threading.Thread(target=_send_quietly, args=(q, board.set_lines(signed)), daemon=True)
            th.start()
            t_begin = _wait_line(q, "SAVE begin set", n0, 120)
            tsec = 1 - want[0] if want else 0                 # the sector the save writes (flash_store_save)
            first = addr + tsec * size + board.FS_HEAD     # the payload's first word in that sector
            delay = _cut_when(i, rng, q, qm, n0, first, t_begin, walls)
            store = pil.dump_store(qm, target, sf)
            finished = any(ln.startswith("SAVE set ok") for ln in q.lines[n0:])
        finally:
            q.stop()
            shutil.rmtree(sock.parent, ignore_errors=True)
        th.join(30)                   # its exchange ends with the link (pil.exchange: the pseudo-terminal ended)
        got = board.store_read(store, size)
        if i == 0 or finished or (got is not None and got[2] == records[v]):
            whole = v if (got is not None and got[2] == records[v]) else whole
        rows.append({"boot": i, "booted_version": b["booted_version"], "host_reads_version": host_version,
                     "sent_version": v, "cut_after_s": None if delay is None else round(delay, 3),
                     "save_finished_before_the_cut": finished,
                     "cut_in": None if i == 0 else _phase(store[tsec * size:(tsec + 1) * size], records[v]),
                     "corrupt": bool(bad)})
    # the last store, booted once more
    q = pil.Qemu(target, image, out, preload=[(out / f"store{cuts}.bin", addr)])
    try:
        q.wait_for("PIL ready", timeout=60)
        b = _boot(q.lines)
    finally:
        q.stop()
    want = board.store_read(store, size)
    last = next((v for v, r in records.items() if want and r == want[2]), None)
    corrupt += int(b["booted_version"] != last or (last or 0) < whole)
    phases = collections.Counter(r["cut_in"] for r in rows[1:])
    return {"name": "power_cuts", "target": target, "cuts": cuts, "corrupt_loads": corrupt,
            "save_wall_s": round(walls["save"], 3), "program_wall_s": round(walls["program"], 3),
            "cuts_by_phase": phases, "boots": rows,
            "pass": corrupt == 0 and cuts > 0}


def _cut_when(i: int, rng, q, qm, n0: int, first: int, t_begin: float, walls: dict):
    """Wait for boot i's power cut: boot 0's save runs to its end and sets walls (the save's and its
    programming's wall times); an odd boot is cut anywhere in the save (mostly its erase), an even one in the
    programming: once the payload's first word has gone from erased to programmed (the sector's erase is most
    of a save's time), within boot 0's programming time. Returns the cut's delay after the save began (None:
    boot 0)."""
    if i == 0:
        t_prog = _programming_started(qm, first, t_begin, 120, q, n0)
        _wait_line(q, "SAVE set ", n0, 120)
        walls["save"], walls["program"] = time.time() - t_begin, time.time() - t_prog
        return None
    if i % 2:
        delay = rng.uniform(0.0, 1.05 * walls["save"])
        time.sleep(max(0.0, delay - (time.time() - t_begin)))
        return delay
    _programming_started(qm, first, t_begin, 120, q, n0)
    time.sleep(rng.uniform(0.0, 1.2 * walls["program"]))
    return time.time() - t_begin


def _programming_started(qm, first: int, t0: float, timeout: float, q, n0: int) -> float:
    """when the word at first went from erased to programmed, read from the running machine (QMP); or when
    the save ended, if the programming went by between two reads (a loaded machine)"""
    seen_erased = False
    while time.time() - t0 < timeout:
        if any(ln.startswith("SAVE set ") for ln in q.lines[n0:]):
            return time.time()
        w = qm.word(first)
        if w == 0xFFFFFFFF:
            seen_erased = True
        elif seen_erased:
            return time.time()
        time.sleep(0.005)
    from . import pil
    raise pil.PilError(f"the save programmed nothing at {first:#x} within {timeout:g} s")


def _send_quietly(q, text):
    try:
        from . import pil
        pil.exchange(q, text, timeout=120)
    except OSError:
        pass                      # QEMU killed under it: the power cut


def _wait_line(q, prefix, n0, timeout):
    t0 = time.time()
    while True:
        if any(ln.startswith(prefix) for ln in q.lines[n0:]):
            return time.time()
        if time.time() - t0 > timeout or q.p.poll() is not None:
            from . import pil
            raise pil.PilError(f"the image did not say {prefix!r}: {''.join(q.lines[n0:])[-400:]}")
        time.sleep(0.001)


def cases(target: str = "cortex-m4", out_root: pathlib.Path | None = None, cuts: int = 20, only=None) -> dict:
    from ..core.paths import ROOT
    out_root = pathlib.Path(out_root or ROOT / "runs" / "robustness" / "board-store")
    key = os.urandom(32)
    res = {}
    for name, fn in (("boot_from_store", lambda: boot_from_store(target, out_root / "boot", key=key)),
                     ("boot_bad_tag", lambda: boot_bad_tag(target, out_root / "bad-tag", key=key)),
                     ("state_at_rest", lambda: state_at_rest(target, out_root / "state", key=key)),
                     ("power_cuts", lambda: power_cuts(target, out_root / "cuts", cuts, key=key))):
        if only is None or name in only:
            try:
                res[name] = fn()
            except Exception as e:        # noqa: BLE001 - a case that cannot run is a failed case, reported
                res[name] = {"name": name, "target": target, "pass": False, "reported": f"{type(e).__name__}: {e}"}
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", default="cortex-m4", choices=sorted(board.STORE), help="the image")
    ap.add_argument("--cuts", type=int, default=20, help="power cuts during saves (default 20)")
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="output directory (default: runs/robustness/board-store)")
    ap.add_argument("--json", type=pathlib.Path, default=None, help="write the results here")
    a = ap.parse_args(argv)
    res = cases(a.target, a.out, a.cuts, set(filter(None, a.only.split(","))) or None)
    text = json.dumps(res, indent=1)
    if a.json:
        a.json.write_text(text)
    for r in res.values():
        print(f"{r['name']:16s} {'pass' if r['pass'] else 'FAIL'}")
    return 0 if all(r["pass"] for r in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
