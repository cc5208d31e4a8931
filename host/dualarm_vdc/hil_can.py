"""Host-in-the-loop over CAN: the plant host on python-can, the frames of
firmware/can/dualarm_vdc.dbc (cantools), two buses (a: arm a + contact force,
b: arm b). Here the controller process plays the CAN adapter and offers each
bus as an slcan pseudo-terminal (DIR/can0, DIR/can1); on a bench, pass
--can-interface socketcan --can-channels can0,can1 (or pcan, ...) instead and
run the controller on its board. See docs/hil.md."""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np

from . import logs
from .hil import LogWriter, Messages, finish, parse_faults, write_params
from . import scenario as S
from .lib import ROOT, build_dir, load as load_vdc
from .plant import Plant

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


class CanLink:
    def __init__(self, interface: str, channels: list[str], log: LogWriter, prefix: str, types):
        import can
        self.can = can
        kw = dict(bitrate=1000000)
        if interface == "slcan":
            kw["sleep_after_open"] = 0.0
        self.buses = [can.Bus(interface=interface, channel=ch, **kw) for ch in channels]
        self.log, self.prefix, self.T = log, prefix, types
        self.count = [0, 0]
        self.cycle = 0

    def _log(self, b, direction, fid, data):
        f = self.T["CAN"]()
        f.utime = self.log.now_us()
        f.cycle, f.bus, f.direction, f.id, f.dlc = self.cycle, b, direction, fid, len(data)
        f.data = bytes(data[:8]).ljust(8, b"\0")   # dlc says how many bytes were on the wire
        self.log.write(self.prefix + "CAN", f.encode(), f.utime)

    def send(self, b, fid, data, deliver=True):
        self._log(b, 0, fid, data)
        self.count[b] += 1
        if deliver:
            self.buses[b].send(self.can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def recv(self, timeout):
        """The next frame from either bus: (bus, id, data) or None."""
        t_end = time.perf_counter() + timeout
        while True:
            for b, bus in enumerate(self.buses):
                msg = bus.recv(0.0)
                if msg is not None:
                    self._log(b, 1, msg.arbitration_id, bytes(msg.data))
                    self.count[b] += 1
                    return b, msg.arbitration_id, bytes(msg.data)
            if time.perf_counter() >= t_end:
                return None
            time.sleep(50e-6)

    def close(self):
        for bus in self.buses:
            bus.shutdown()


def run_can(args, sc) -> int:
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    alg = sc["run"]["algorithms"][0]
    vdc = load_vdc("f")
    cp = S.ctrl_params(vdc, sc, alg)
    params = out / "ctrl_params.bin"
    write_params(params, vdc, cp)
    plant = Plant(sc)
    if plant.n != 3:
        raise SystemExit("error: the DBC's frame set carries 3 joints per arm")
    dt = sc["run"]["dt"]
    N = int(round(sc["run"]["duration"] / dt)) if args.cycles is None else args.cycles
    types = dict(logs.types())
    types["CAN"] = logs.can_frame_type()
    log = LogWriter(out / f"algorithm_{alg}.lcmlog")
    msgs = Messages(vdc, cp, plant.n)
    codec = Codec()
    linkdir = out / "can"
    linkdir.mkdir(exist_ok=True)
    diag_log = out / "controller_diag.lcmlog"
    ctrl = None
    ctrl_log = open(out / "controller.log", "w")

    def start_controller():
        cmd = [str(build_dir() / "vdc_ctrl_app"), "--params", str(params), "--transport", "can", "--can-link",
               str(linkdir), "--timeout-ms", str(args.timeout_ms), "--dt", str(dt), "--diag-log", str(diag_log)]
        p = subprocess.Popen(cmd, stdout=ctrl_log, stderr=subprocess.STDOUT)
        t_end = time.time() + 5
        while not all((linkdir / f"can{b}").exists() for b in range(2)):
            if time.time() > t_end or p.poll() is not None:
                raise RuntimeError("the controller did not offer its CAN links")
            time.sleep(0.01)
        return p

    if args.can_interface == "slcan":
        ctrl = start_controller()
        channels = [os.path.realpath(linkdir / f"can{b}") for b in range(2)]
    else:
        channels = args.can_channels.split(",")
    link = CanLink(args.can_interface, channels, log, args.prefix, types)
    faults = parse_faults(args.fault)
    tau, status, bad_index = np.zeros((2, 3)), 0, -1
    lat, resends, misses = [], 0, 0
    rejected_host = 0
    t0 = time.perf_counter()
    try:
        for k in range(N):
            link.cycle = k
            utime = int(round(k * dt * 1e6))
            m, g = plant.measure(), plant.truth()
            f = faults.get(k)
            if f and f[0] == "nan":                                   # a sensor gives NaN: sent as SNA
                m = dict(m)
                m["q"] = m["q"].copy()
                m["q"][0, 1] = float("nan")
            frames = state_frames(codec, k, m)
            seen = as_seen(codec, frames)
            log.write(args.prefix + "STATE", msgs.state(k, utime, seen))
            t_sent = time.perf_counter()
            for i, (b, fid, data) in enumerate(frames):
                if f and f[0] == "truncate" and i == 0:
                    link.send(b, fid, data[:6])                       # a short frame (DLC 6)
                elif f and f[0] == "drop" and i == 2:
                    link.send(b, fid, data, deliver=False)          # lost on the bus
                elif f and f[0] == "corrupt" and i == 1:
                    link.send(b, fid, bytes([data[0] ^ 0x04]) + data[1:])   # a bit flipped: CRC fails
                elif f and f[0] == "stale" and i == 3:
                    old = state_frames(codec, max(0, k - 5), m)[3]  # a frame of an older cycle
                    link.send(b, fid, old[2])
                    link.send(b, fid, data)
                elif f and f[0] == "duplicate":
                    link.send(b, fid, data)
                    link.send(b, fid, data)
                else:
                    link.send(b, fid, data)
            got, status_k = {}, None
            deadline = t_sent + args.resend_ms * 1e-3
            waits = 0

            def complete():
                # both commands; and STATUS_A when the controller sends it (every 10th cycle, or not running)
                if len(got) < 2:
                    return False
                needs_status = k % 10 == 0 or any(int(got[b]["Mode"]) != 0 for b in got)
                return status_k is not None or not needs_status
            while not complete():
                r = link.recv(max(0.0, deadline - time.perf_counter()))
                if r is None:
                    if ctrl is not None and ctrl.poll() is not None:
                        raise RuntimeError(f"the controller process exited ({ctrl.returncode}) at cycle {k}")
                    for b, fid, data in frames:                      # lost or broken: the whole set again
                        link.send(b, fid, data)
                    resends += 1
                    waits += 1
                    deadline = time.perf_counter() + args.resend_ms * 1e-3
                    if waits * args.resend_ms * 1e-3 > args.give_up_s:
                        raise RuntimeError(f"no command for cycle {k} after {args.give_up_s} s")
                    continue
                b, fid, data = r
                v, ok = codec.decode(fid, data)
                if not ok:
                    rejected_host += 1
                    continue
                if fid == ID_STATUS:
                    if v["Cycle"] == (k & 0xFFFFFF):
                        status_k = (int(v["Status"]), int(v["BadIndex"]))
                    continue
                if fid - BASE[b] == ID_CMD and v["Alive"] == (k & 0xF):
                    got[b] = v
            lat.append((time.perf_counter() - t_sent) * 1e6)
            tau = np.array([[got[b][f"Tau{j + 1}"] for j in range(3)] for b in range(2)])
            status, bad_index = status_k if status_k is not None else (0, -1)
            cm = types["COMMAND"]()
            cm.utime, cm.cycle = utime, k
            t7 = np.zeros((2, 7))
            t7[:, :3] = tau
            cm.tau, cm.status, cm.flags, cm.bad_index = t7.tolist(), status, 0, bad_index
            log.write(args.prefix + "COMMAND", cm.encode())
            log.write(args.prefix + "TRUTH", msgs.truth(k, utime, g, tau))
            log.write(args.prefix + "SETPOINT", msgs.setpoint(k, utime, k * dt))
            st = plant.step(tau, dt)
            if st != 0:
                raise RuntimeError(f"the plant failed at cycle {k}: {plant.pl.status_str(st)}")
            if args.progress and k % 500 == 0:
                sys.stderr.write(f"\rcan: cycle {k}/{N}")
                sys.stderr.flush()
        wall = time.perf_counter() - t0
    finally:
        link.close()
        if ctrl is not None:
            ctrl.send_signal(signal.SIGTERM)
            try:
                ctrl.wait(5)
            except subprocess.TimeoutExpired:
                ctrl.kill()
        ctrl_log.close()
        log.close()
    if args.progress:
        sys.stderr.write("\n")
    # the controller's diagnostics (its own LCM log) join the run's log, in time order
    merge_logs(out / f"algorithm_{alg}.lcmlog", diag_log)
    L = logs.read(out / f"algorithm_{alg}.lcmlog", channels=["LINK"])
    ls = {k: v[-1] for k, v in L["LINK"].items()} if L["LINK"] else None
    lat = np.array(lat)
    load = {}
    for b in range(2):
        per_cycle = link.count[b] / max(1, N)
        load[f"bus_{'ab'[b]}"] = {
            "frames_per_cycle": round(per_cycle, 3),
            "load_at_1kHz_nominal": round(per_cycle * 1000 * BITS_NOMINAL / 1e6, 3),
            "load_at_1kHz_worst_case_stuffing": round(per_cycle * 1000 * BITS_WORST / 1e6, 3),
        }
    transport = {
        "transport": "can", "interface": args.can_interface, "channels": channels, "mode": "lockstep", "cycles": N,
        "round_trips_per_s": round(N / wall, 1),
        "latency_us_p50": round(float(np.percentile(lat, 50)), 1),
        "latency_us_p99": round(float(np.percentile(lat, 99)), 1),
        "latency_us_max": round(float(lat.max()), 1),
        "rejected": int(ls["rx_bad_decode"] + ls["rx_bad_dof"] + ls["rx_stale"] + ls["rx_bad_frame"]) if ls else None,
        "rejected_by_reason": {"decode": int(ls["rx_bad_decode"]), "stale_or_repeated": int(ls["rx_stale"]),
                               "frame": int(ls["rx_bad_frame"])} if ls else None,
        "rejected_by_host": rejected_host,
        "timeouts": int(ls["timeouts"]) if ls else None,
        "deadline_misses": misses,
        "state_resends": resends,
        "saturated_on_encode": codec.saturated,
        "sent_as_not_available": codec.not_available,
        "bus_load": load,
        "bits_per_frame": {"nominal": BITS_NOMINAL, "worst_case_stuffing": BITS_WORST},
    }
    (out / "transport.json").write_text(json.dumps(transport, indent=2) + "\n")
    finish(out, alg, sc, args)
    print(json.dumps(transport, indent=2))
    return 0


def merge_logs(main_path: pathlib.Path, other: pathlib.Path) -> None:
    import lcm
    if not other.exists():
        return
    events = []
    for p in (main_path, other):
        lg = lcm.EventLog(str(p), "r")
        events += [(ev.timestamp, ev.channel, ev.data) for ev in lg]
        lg.close()
    events.sort(key=lambda e: e[0])
    out = lcm.EventLog(str(main_path), "w", overwrite=True)
    for ts, ch, data in events:
        out.write_event(ts, ch, data)
    out.close()
