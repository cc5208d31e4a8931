"""A signed parameter set to a board over any python-can interface, in the DBC's frames.

    dualarm-vdc board-send SIGNED --interface slcan --channel /dev/ttyACM0 [--bitrate 1000000] [--timeout 10]
    dualarm-vdc board-send PARAMS --key KEYFILE --version N --interface socketcan --channel can0

SIGNED is a set made by `dualarm-vdc board sign`; with --key and --version, PARAMS is a parameter file that is
signed first. The board's parameter path on bus a (firmware/can/dualarm_vdc.dbc, docs/targets.md):
1. PARAM_MAINT (Enter = 1): the maintenance request. The board grants it (PARAM_ACK Code 7) only in a stop with
   the arms at rest, or before its first set; anything else is refused, with the reason in PARAM_MSG frames;
2. PARAM_DATA frames (Index, 6 bytes each) and PARAM_END (Length): the set. The board checks the chunks, the
   tag under its device key, the version (above the one it runs) and the configuration, and answers
   PARAM_ACK: Code 0 accepted, else refused, PARAM_MSG's text saying why.
A refusal that names a parameter by index (an image without the names says "parameter #N") is named from the
host's copy of the same table. Exit status: 0 accepted, 1 refused, 2 no answer or bad input.

Every frame is built by cantools from the DBC and every answer decoded by it, so the sender works on any
interface python-can has (socketcan, slcan, pcan, kvaser, vector, virtual, ...).
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

from . import board
from ..core import paths

OK_CODES = (0, 7, 10)           # accepted, maintenance granted, maintenance left: no reason follows


def database():
    import cantools
    return cantools.database.load_file(str(paths.data("can", "dualarm_vdc.dbc")))


def frames(db, signed: bytes, maintenance: bool = True) -> tuple[list, list]:
    """(the maintenance request, the set's frames) as python-can messages."""
    import can

    def msg(name, **sig):
        m = db.get_message_by_name(name)
        return can.Message(arbitration_id=m.frame_id, data=m.encode(sig), is_extended_id=False)
    req = [msg("PARAM_MAINT", Enter=1)] if maintenance else []
    body = [msg("PARAM_DATA", Index=k // board.CHUNK,
                Data=int.from_bytes(signed[k:k + board.CHUNK].ljust(board.CHUNK, b"\0"), "little"))
            for k in range(0, len(signed), board.CHUNK)]
    body.append(msg("PARAM_END", Length=len(signed)))
    return req, body


def answer(bus, db, timeout: float) -> dict:
    """The board's next PARAM_ACK on bus (and the PARAM_MSG text after a refusal, up to its NUL):
    {code, meaning, detail, message, seconds}; code None when none came within timeout."""
    ack, txt = db.get_message_by_name("PARAM_ACK"), db.get_message_by_name("PARAM_MSG")
    t0 = time.monotonic()
    got, text = None, b""
    while True:
        left = timeout - (time.monotonic() - t0)
        if left <= 0:
            break
        m = bus.recv(timeout=min(left, 0.5))
        if m is None or m.is_error_frame:
            continue
        if got is None and m.arbitration_id == ack.frame_id:
            d = ack.decode(bytes(m.data), decode_choices=False)
            got = {"code": int(d["Code"]), "detail": int(d["Detail"])}
            if got["code"] in OK_CODES:
                break
        elif got is not None and m.arbitration_id == txt.frame_id:
            text += int(txt.decode(bytes(m.data))["Text"]).to_bytes(8, "little")
            if b"\0" in text:
                break
    seconds = round(time.monotonic() - t0, 3)
    if got is None:
        return {"code": None, "meaning": "no answer", "detail": None,
                "message": f"no PARAM_ACK within {timeout:g} s", "seconds": seconds}
    from ..core.params import name_parameter
    msg = text.split(b"\0")[0].decode(errors="replace")
    meaning = board.CODES.get(got["code"], "?")
    return {**got, "meaning": meaning, "message": name_parameter(msg) if msg else meaning, "seconds": seconds}


def send(bus, signed: bytes, timeout: float = 10.0, maintenance: bool = True, db=None) -> dict:
    """The maintenance request, then the set: {"maintenance": answer or None, "set": answer or None}. The
    set goes only after maintenance was granted (or with maintenance=False: a board already in it)."""
    db = db or database()
    req, body = frames(db, signed, maintenance)
    out = {"maintenance": None, "set": None}
    if req:
        bus.send(req[0])
        out["maintenance"] = answer(bus, db, timeout)
        if out["maintenance"]["code"] != 7:
            return out
    for m in body:
        bus.send(m)
    out["set"] = answer(bus, db, timeout)
    return out


def run(a) -> int:
    import can
    data = pathlib.Path(a.file).read_bytes()
    if a.key:
        if a.version is None:
            print("board-send: --key signs the file and needs --version", file=sys.stderr)
            return 2
        signed = board.sign(data, board.read_key(a.key), a.version)
    else:
        if len(data) < board.HEAD + board.TAG or int.from_bytes(data[:4], "little") != board.MAGIC:
            print(f"board-send: {a.file} is not a signed set (board sign); give --key and --version to sign "
                  "a parameter file", file=sys.stderr)
            return 2
        signed = data
    kw = {"bitrate": a.bitrate} if a.bitrate else {}
    try:
        bus = can.Bus(interface=a.interface, channel=a.channel, **kw)
    except (can.CanError, OSError, ValueError, ImportError) as e:
        print(f"board-send: cannot open {a.interface} {a.channel}: {e}", file=sys.stderr)
        return 2
    try:
        res = send(bus, signed, a.timeout, maintenance=not a.no_maintenance)
    finally:
        bus.shutdown()
    for step in ("maintenance", "set"):
        r = res[step]
        if r is not None:
            print(f"{step}: code {r['code']} ({r['meaning']}): {r['message']} [{r['seconds']} s]")
    last = res["set"] or res["maintenance"]
    if last is None or last["code"] is None:
        return 2
    return 0 if res["set"] is not None and res["set"]["code"] == 0 else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="dualarm-vdc board-send", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    p.add_argument("file", help="a signed set (board sign), or a parameter file with --key and --version")
    p.add_argument("--key", help="sign the file with this device key first")
    p.add_argument("--version", type=int, help="the version to sign it with (above the one the board runs)")
    p.add_argument("--interface", required=True, help="python-can's interface: socketcan, slcan, pcan, virtual, ...")
    p.add_argument("--channel", required=True, help="the interface's channel: can0, /dev/ttyACM0, PCAN_USBBUS1, ...")
    p.add_argument("--bitrate", type=int, default=None, help="the bus's bit rate (the board's: 1000000), where the "
                   "interface sets it")
    p.add_argument("--timeout", type=float, default=10.0, help="how long to wait for each answer [s]")
    p.add_argument("--no-maintenance", action="store_true", help="send no maintenance request (the board is in it)")
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
