"""The CAN frames of firmware/can/dualarm_vdc.dbc on the Python side
(cantools): encode and decode with range checks, the signal-not-available
value, alive counter and CRC-8; the frame set of a cycle. The plant host
itself is C++ (host/hil); this module serves the tests, tools/canlog.py and
the Python comparison host (pyhost.py)."""
from __future__ import annotations

import numpy as np

from .lib import ROOT

DBC = ROOT / "firmware" / "can" / "dualarm_vdc.dbc"
BASE = (0x100, 0x200)
ID_SYNC, ID_CMD, ID_JQ, ID_JQD, ID_WRIST, ID_STATUS = 0x00, 0x10, 0x20, 0x21, 0x30, 0x1F0
BITS_NOMINAL, BITS_WORST = 111, 135   # classic CAN, 11-bit ID, 8 data bytes (with worst-case stuffing)


def crc8(frame_id: int, data: bytes) -> int:
    """CRC-8 SAE J1850 over the identifier (2 bytes, little-endian) and data bytes 0-6."""
    crc = 0xFF
    for byte in bytes([frame_id & 0xFF, (frame_id >> 8) & 0xFF]) + bytes(data[:7]):
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def database():
    import cantools
    return cantools.database.load_file(str(DBC))


class Codec:
    """Encode / decode the DBC's frames with range checks, alive counter and CRC."""

    def __init__(self):
        self.db = database()
        self.saturated = 0
        self.not_available = 0

    def _clip(self, msg, values: dict) -> dict:
        """Range checks before encoding. A signed physical signal's most negative
        raw value means "signal not available" (SNA): NaN and Inf are sent as
        SNA; a finite value outside the range is saturated to the range without
        the SNA value, and counted."""
        out = {}
        for s in msg.signals:
            v = values.get(s.name, 0)
            sna_ok = s.is_signed and s.name not in ("Status", "BadIndex")
            if not np.isfinite(v):
                if not sna_ok:
                    raise ValueError(f"{msg.name}.{s.name} is not finite and has no SNA value")
                v, self.not_available = s.minimum, self.not_available + 1
            else:
                lo = s.minimum + (s.scale if sna_ok else 0)
                if s.minimum is not None and v < lo:
                    v, self.saturated = lo, self.saturated + 1
                elif s.maximum is not None and v > s.maximum:
                    v, self.saturated = s.maximum, self.saturated + 1
            out[s.name] = v
        return out

    def encode(self, frame_id: int, values: dict, alive: int) -> bytes:
        msg = self.db.get_message_by_frame_id(frame_id)
        v = self._clip(msg, dict(values, Alive=alive, Crc=0))
        data = bytearray(msg.encode(v, strict=True))
        data[7] = crc8(frame_id, data)
        return bytes(data)

    def decode(self, frame_id: int, data: bytes):
        """(values, ok): ok is False for a CRC mismatch or an unknown ID."""
        try:
            msg = self.db.get_message_by_frame_id(frame_id)
        except KeyError:
            return None, False
        if len(data) != 8 or crc8(frame_id, data) != data[7]:
            return None, False
        v = msg.decode(bytes(data), decode_choices=False)
        for s in msg.signals:     # SNA -> NaN
            if s.is_signed and s.name not in ("Status", "BadIndex") and v[s.name] <= s.minimum + s.scale / 2:
                v[s.name] = float("nan")
        return v, True


def state_frames(codec: Codec, k: int, m: dict) -> list[tuple[int, int, bytes]]:
    """(bus, id, data) of cycle k: SYNC, JQ, JQD, WRIST on each bus."""
    out, alive = [], k & 0xF
    for b in range(2):
        base = BASE[b]
        q, qd, w = m["q"][b], m["qd"][b], m["wrench"][b]
        out.append((b, base + ID_SYNC, codec.encode(base + ID_SYNC, {"Cycle": k, "ContactForce": m["f_contact"] if b == 0 else 0.0}, alive)))
        out.append((b, base + ID_JQ, codec.encode(base + ID_JQ, {f"Q{j + 1}": q[j] for j in range(3)}, alive)))
        out.append((b, base + ID_JQD, codec.encode(base + ID_JQD, {f"Qd{j + 1}": qd[j] for j in range(3)}, alive)))
        out.append((b, base + ID_WRIST, codec.encode(base + ID_WRIST, {"Fx": w[0], "Fy": w[1], "Mz": w[5]}, alive)))
    return out


def as_seen(codec: Codec, frames) -> dict:
    """What the controller decodes from these frames (the quantised state)."""
    m = {"q": np.zeros((2, 3)), "qd": np.zeros((2, 3)), "wrench": np.zeros((2, 6)), "f_contact": 0.0}
    for b, fid, data in frames:
        v, ok = codec.decode(fid, data)
        off = fid - BASE[b]
        if off == ID_SYNC and b == 0:
            m["f_contact"] = v["ContactForce"]
        elif off == ID_JQ:
            m["q"][b] = [v["Q1"], v["Q2"], v["Q3"]]
        elif off == ID_JQD:
            m["qd"][b] = [v["Qd1"], v["Qd2"], v["Qd3"]]
        elif off == ID_WRIST:
            m["wrench"][b, [0, 1, 5]] = [v["Fx"], v["Fy"], v["Mz"]]
    return m
