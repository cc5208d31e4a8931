"""The CAN frames of firmware/can/dualarm_vdc.dbc on the Python side
(cantools): encode and decode with range checks, the signal-not-available
value, alive counter and CRC-8; the frame set of a cycle. The plant host
itself is C++ (host/hil); this module serves the tests, tools/canlog.py and
the plant host's report (bits per frame) and the CAN FD runs."""
from __future__ import annotations

import numpy as np

from ..core import paths

DBC = paths.data("can", "dualarm_vdc.dbc")
BASE = (0x100, 0x200)
ID_SYNC, ID_CMD, ID_JQ, ID_JQD, ID_WRIST, ID_STATUS = 0x00, 0x10, 0x20, 0x21, 0x30, 0x1F0
BITS_NOMINAL, BITS_WORST = 111, 135   # classic CAN, 11-bit ID, 8 data bytes (with worst-case stuffing)


def crc8(frame_id: int, data: bytes) -> int:
    """CRC-8 SAE J1850 over the identifier (2 bytes, little-endian) and every data byte but the last, which
    holds it: bytes 0-6 of a classic frame, 0-62 of a 64-byte FD frame."""
    crc = 0xFF
    for byte in bytes([frame_id & 0xFF, (frame_id >> 8) & 0xFF]) + bytes(data[:-1]):
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def database(path=DBC):
    import cantools
    return cantools.database.load_file(str(path))


class Codec:
    """Encode / decode a DBC's frames (the classic buses' by default) with range checks, alive counter and
    CRC (in the last data byte)."""

    def __init__(self, dbc=DBC):
        self.db = database(dbc)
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
        data[-1] = crc8(frame_id, data)
        return bytes(data)

    def decode(self, frame_id: int, data: bytes):
        """(values, ok): ok is False for a wrong length, a CRC mismatch or an unknown ID."""
        try:
            msg = self.db.get_message_by_frame_id(frame_id)
        except KeyError:
            return None, False
        if len(data) != msg.length or crc8(frame_id, data) != data[-1]:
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


# ------------------------------------------------------------------ CAN FD: two arms of 7 joints
DBC_FD = paths.data("can", "dualarm_vdc_fd.dbc")
ID_STATE_FD, ID_CMD_FD, ID_STATUS_FD = 0x40, 0x50, 0x1F0
FD_BITRATES = (1_000_000, 5_000_000)   # nominal (arbitration) and data phase [bit/s]: ASSUMPTION, a common pairing


class FdCodec(Codec):
    """Codec of the CAN FD bus (firmware/can/dualarm_vdc_fd.dbc): one bus for both arms, a 64-byte state and a
    16-byte command frame per arm and cycle; the classic frames' range checks, SNA value, alive counter and
    CRC-8."""

    def __init__(self):
        super().__init__(DBC_FD)


WRENCH_FD = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def state_frames_fd(codec: FdCodec, k: int, m: dict) -> list[tuple[int, bytes]]:
    """(id, data) of cycle k on the FD bus: STATE_FD_A, STATE_FD_B."""
    out, alive = [], k & 0xF
    for b in range(2):
        fid = BASE[b] + ID_STATE_FD
        v = {"Cycle": k, "ContactForce": m["f_contact"] if b == 0 else 0.0}
        v.update({f"Q{j + 1}": m["q"][b][j] for j in range(7)})
        v.update({f"Qd{j + 1}": m["qd"][b][j] for j in range(7)})
        v.update({n: m["wrench"][b][i] for i, n in enumerate(WRENCH_FD)})
        out.append((fid, codec.encode(fid, v, alive)))
    return out


def _fd_state(frames, values_of) -> dict:
    """The measurement dict from the FD state frames, each frame's signal values by values_of(fid, data)."""
    m = {"q": np.zeros((2, 7)), "qd": np.zeros((2, 7)), "wrench": np.zeros((2, 6)), "f_contact": 0.0}
    for fid, data in frames:
        v = values_of(fid, data)
        b = 0 if fid < BASE[1] else 1
        m["q"][b] = [v[f"Q{j + 1}"] for j in range(7)]
        m["qd"][b] = [v[f"Qd{j + 1}"] for j in range(7)]
        m["wrench"][b] = [v[n] for n in WRENCH_FD]
        if b == 0:
            m["f_contact"] = v["ContactForce"]
    return m


def as_seen_fd(codec: FdCodec, frames) -> dict:
    """What the controller decodes from the FD state frames."""
    def values(fid, data):
        v, ok = codec.decode(fid, data)
        if not ok:
            raise ValueError(f"frame {fid:#x} does not decode")
        return v
    return _fd_state(frames, values)


def as_seen_fd_float(codec: FdCodec, frames) -> dict:
    """What the controller *process* decodes from the FD state frames: the raw values scaled in single
    precision, as the C code cantools generates with --use-float does ((float)raw * scale_f; can_fd.c), the SNA
    value as NaN. as_seen_fd scales in double, which can differ from it in the last bit of a float."""
    def values(fid, data):
        msg = codec.db.get_message_by_frame_id(fid)
        if len(data) != msg.length or crc8(fid, data) != data[-1]:
            raise ValueError(f"frame {fid:#x} does not decode")
        raw = msg.decode(bytes(data), decode_choices=False, scaling=False)
        return {s.name: float("nan") if s.is_signed and s.name not in ("Status", "BadIndex")
                and raw[s.name] == -(1 << (s.length - 1)) else float(np.float32(raw[s.name]) * np.float32(s.scale))
                for s in msg.signals}
    return _fd_state(frames, values)


def command_raw_float(tau) -> np.ndarray:
    """The torques' raw values as the controller process encodes them (can_fd.c: NaN as 0, saturated inside
    +-327.67 N m, rounded to nearest in single precision, then the generated encoder's (int16_t)(v / 0.01f))."""
    t = np.asarray(tau, dtype=np.float32).copy()
    t[np.isnan(t)] = 0.0
    hi, lo = np.float32(327.67), np.float32(-327.675)
    bad = (t > hi) | (t <= lo)
    t[bad] = np.where(t[bad] > 0, hi, -hi)
    half = np.where(t >= 0, np.float32(0.5), np.float32(-0.5)).astype(np.float32) * np.float32(0.01)
    r = (t + half) / np.float32(0.01)          # float32 throughout, as can_round and the generated encoder
    return np.trunc(r).astype(np.int64)


def command_as_applied_fd(tau) -> np.ndarray:
    """The torques the plant applies after the controller process's CMD_FD frames: its raw values times the
    DBC's 0.01 N m, as the plant's decoder (cantools, double) reads them."""
    return command_raw_float(tau).astype(float) * 0.01


def command_frames_fd(codec: FdCodec, k: int, tau, mode: int = 0) -> list[tuple[int, bytes]]:
    out = []
    for b in range(2):
        fid = BASE[b] + ID_CMD_FD
        out.append((fid, codec.encode(fid, dict({f"Tau{j + 1}": float(tau[b][j]) for j in range(7)}, Mode=mode), k & 0xF)))
    return out


def command_as_seen_fd(codec: FdCodec, frames) -> np.ndarray:
    tau = np.zeros((2, 7))
    for fid, data in frames:
        v, ok = codec.decode(fid, data)
        if not ok:
            raise ValueError(f"frame {fid:#x} does not decode")
        tau[0 if fid < BASE[1] else 1] = [v[f"Tau{j + 1}"] for j in range(7)]
    return tau


def fd_frame_bits(n_bytes: int) -> tuple[int, int]:
    """(bits at the nominal rate, bits at the data rate) of one CAN FD frame with an 11-bit identifier and
    bit-rate switching, worst-case bit stuffing (ISO 11898-1:2015). Nominal phase: SOF, 11-bit ID, RRS, IDE, FDF,
    res, BRS (17 bits, stuffed: up to 3 more), then after the data phase the CRC delimiter, ACK, ACK delimiter,
    EOF and intermission (1 + 1 + 1 + 7 + 3). Data phase: ESI, DLC (5), the data, the stuff count (4), the
    CRC (17 bits up to 16 data bytes, 21 above) with its fixed stuff bits (one every 4 bits), and dynamic
    stuffing of ESI..data worst case one bit every 4."""
    crc = 17 if n_bytes <= 16 else 21
    dyn = 5 + 8 * n_bytes
    data_bits = dyn + (dyn - 1) // 4 + 4 + crc + (4 + crc + 3) // 4
    nominal_bits = 17 + 3 + 13
    return nominal_bits, data_bits


def fd_bus_load(frames, cycle_s: float = 1e-3, rates=FD_BITRATES) -> dict:
    """The bus's worst-case occupancy: frames is a list of (data bytes, frames per cycle)."""
    t = 0.0
    for n, per_cycle in frames:
        nb, db_ = fd_frame_bits(n)
        t += per_cycle * (nb / rates[0] + db_ / rates[1])
    return {"frames": [list(f) for f in frames], "busy_us_per_cycle": round(t * 1e6, 2),
            "load": round(t / cycle_s, 4), "nominal_bit_rate": rates[0], "data_bit_rate": rates[1]}


# a cycle of the FD bus: two 64-byte states, two 16-byte commands, STATUS_FD every 10th cycle
FD_CYCLE = ((64, 2), (16, 2), (8, 0.1))


def classic_bus_load_2x7(cycle_s: float = 1e-3, rate: int = 1_000_000) -> dict:
    """Classic CAN for one arm of 7 joints at the classic frames' resolutions (17-bit q and qd, 16-bit wrench
    rows and torques, 4-bit alive and 8-bit CRC a frame: 52 payload bits a frame): q 3 frames (3 x 17 bits a
    frame), qd 3, the 6-D wrench 2 (3 x 16), the sync 1, the command 3 (3 x 16); each 8-byte frame 135 bits worst
    case."""
    frames = 3 + 3 + 2 + 1 + 3
    t = frames * BITS_WORST / rate
    return {"frames_per_arm_and_cycle": frames, "busy_us_per_cycle": round(t * 1e6, 1), "load": round(t / cycle_s, 3),
            "bit_rate": rate}
