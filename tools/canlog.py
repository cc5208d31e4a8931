#!/usr/bin/env python3
"""CAN frames of a host-in-the-loop run in the CAN tools people already use.

    canlog.py convert RUN.lcmlog OUT.asc|OUT.blf|OUT.log|OUT.csv   the run's frames (DUALARM_CAN) to a CAN log
    canlog.py monitor --follow RUN.lcmlog [--log OUT.asc]          live: decode the frames of a running HIL run
    canlog.py monitor --interface socketcan --channel can0 [...]   live: a real bus, through python-can

Frames are decoded with the DBC (cantools, firmware/can/dualarm_vdc.dbc) and
written with python-can's loggers (Vector ASC, BLF, candump log, CSV), so a
run opens in CANalyzer, Busmaster, SavvyCAN, candump/canplayer or python-can
itself. Bus a is channel 0, bus b channel 1; the direction of each frame is
kept (plant -> controller: Tx, controller -> plant: Rx, seen from the plant
host). A frame the DBC cannot decode (bad CRC, short) is written as it was
and counted, not dropped.
"""
from __future__ import annotations

import argparse
import pathlib
import struct
import sys
import time


SYNC = 0xEDA1DA01


def lcm_events(f, follow: bool = False, idle_s: float = 2.0):
    """(timestamp_us, channel, data) of an LCM log file; follow: wait for more while it grows."""
    last = time.time()
    while True:
        pos = f.tell()
        head = f.read(28)
        if len(head) == 28:
            sync, _, ts, clen, dlen = struct.unpack(">IqqII", head)
            if sync != SYNC:
                raise ValueError(f"not an LCM log event at byte {pos}")
            body = f.read(clen + dlen)
            if len(body) == clen + dlen:
                last = time.time()
                yield ts, body[:clen].decode(), body[clen:]
                continue
        f.seek(pos)                       # a partial event: the writer is still at it (or was killed)
        if not follow or time.time() - last > idle_s:
            return
        time.sleep(0.01)


def frames(path: pathlib.Path, prefix: str, follow: bool):
    from dualarm_vdc.core import logs
    T = logs.can_frame_type()
    with open(path, "rb") as f:
        for _, ch, data in lcm_events(f, follow):
            if ch == prefix + "CAN":
                yield T.decode(data)


def to_message(fr):
    import can
    return can.Message(timestamp=fr.utime * 1e-6, arbitration_id=fr.id, is_extended_id=False,
                       data=bytes(fr.data[:fr.dlc]), dlc=fr.dlc, channel=int(fr.bus), is_rx=fr.direction == 1)


def describe(db, msg) -> str:
    from dualarm_vdc.links.can_codec import crc8
    try:
        m = db.get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        return "unknown id"
    if msg.dlc != 8 or crc8(msg.arbitration_id, bytes(msg.data)) != msg.data[7]:
        return f"{m.name}: broken (dlc {msg.dlc}, CRC)"
    v = m.decode(bytes(msg.data), decode_choices=False)
    return m.name + " " + " ".join(f"{k}={v[k]:.4g}" for k in v if k not in ("Crc",))


def convert(a) -> int:
    import can
    from dualarm_vdc.links.can_codec import database, crc8
    db = database()
    n = bad = 0
    with can.Logger(str(a.out)) as out:
        for fr in frames(pathlib.Path(a.log), a.prefix, follow=False):
            msg = to_message(fr)
            out.on_message_received(msg)
            n += 1
            bad += msg.dlc != 8 or crc8(msg.arbitration_id, bytes(msg.data)) != msg.data[7]
    del db
    print(f"{a.out}: {n} frames ({bad} broken on purpose or on the wire)")
    return 0 if n else 1


def monitor(a) -> int:
    import can
    from dualarm_vdc.links.can_codec import database
    db = database()
    out = can.Logger(str(a.log)) if a.log else None
    n = 0
    try:
        if a.follow:
            src = (to_message(fr) for fr in frames(pathlib.Path(a.follow), a.prefix, follow=True))
        else:
            bus = can.Bus(interface=a.interface, channel=a.channel, bitrate=1000000)
            src = iter(lambda: bus.recv(1.0), object())
        for msg in src:
            if msg is None:
                continue
            n += 1
            if out:
                out.on_message_received(msg)
            if not a.quiet:
                d = "Rx" if msg.is_rx else "Tx"
                print(f"{msg.timestamp:14.6f} {'ab'[int(msg.channel or 0)]} {d} {msg.arbitration_id:03X} "
                      f"[{msg.dlc}] {bytes(msg.data).hex(' ')}  {describe(db, msg)}")
            if a.count and n >= a.count:
                break
    except KeyboardInterrupt:
        pass
    finally:
        if out:
            out.stop()
    print(f"{n} frames", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("convert", help="a run's frames to ASC / BLF / candump log / CSV")
    c.add_argument("log")
    c.add_argument("out")
    c.add_argument("--prefix", default="DUALARM_")
    m = sub.add_parser("monitor", help="decode frames live")
    m.add_argument("--follow", help="an LCM log a HIL run is writing")
    m.add_argument("--interface", default="socketcan")
    m.add_argument("--channel", default="can0")
    m.add_argument("--log", help="also write the frames to this file (.asc, .blf, .log, .csv)")
    m.add_argument("--count", type=int, default=0, help="stop after this many frames")
    m.add_argument("--quiet", action="store_true")
    m.add_argument("--prefix", default="DUALARM_")
    a = ap.parse_args(argv)
    return convert(a) if a.cmd == "convert" else monitor(a)


if __name__ == "__main__":
    sys.exit(main())
