"""The dual-Panda scenario over CAN FD: the frames of firmware/can/dualarm_vdc_fd.dbc on
a python-can bus with FD frames and bit-rate switching, the plant on one end and the controller (the float
library, through cffi) on the other, in lockstep. Every frame goes into a Vector ASC log (python-can's
writer, FD records). The torques the plant applies at every cycle are compared with the in-process run's
through the same codec (spatial_run.run with the codec as its transport), which must be the same bits.

Two links:
- in-process (the default): python-can's virtual bus carries the FD frames between the plant and the float
  library called through cffi;
- `--process`: the controller process (build/host/vdc_ctrl_app --transport canfd, the firmware's posix
  platform layer, can_fd.c) plays the CAN FD adapter on a pseudo-terminal and speaks slcan's FD lines ('b':
  FD with bit-rate switch), and the plant attaches with python-can's slcan interface (1 / 5 Mbit/s). The
  reference is then the in-process run through the process's own single-precision decoding and encoding
  (can_codec.as_seen_fd_float, command_as_applied_fd).
The STM32F405's bxCAN carries classic frames only; an FD target needs an FDCAN peripheral (docs/spatial.md).

    dualarm-vdc dual-panda-can --cycles 2000 --out runs/dual_panda_canfd
    dualarm-vdc dual-panda-can --process --cycles 2000 --out runs/dual_panda_canfd_process
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys
import time

import numpy as np

from ..links import can_codec as C
from ..links import loop
from ..model import scenario as S, spatial_run as sr
from ..core.paths import ROOT
from ..links import faults as F
from ..core.lib import load as load_vdc


def _send_fd(bus, asc, fid: int, data: bytes) -> None:
    """One FD frame with bit-rate switching onto the bus and into the ASC log."""
    import can
    msg = can.Message(arbitration_id=fid, data=data, is_fd=True, bitrate_switch=True, is_extended_id=False,
                      timestamp=time.time())
    bus.send(msg)
    asc(msg)


class VirtualFdLink(loop.Link):
    """The in-process controller behind python-can's virtual bus: the plant's end sends the state frames, the
    controller's end decodes them, steps the controller and sends its command frames, and the plant's end
    decodes those; every frame goes into the ASC log."""
    kinds = ()

    def __init__(self, ctl, codec, dt: float, out: pathlib.Path, channel: str):
        import can
        self.ctl, self.codec, self.dt = ctl, codec, dt
        self.bus_p = can.Bus(interface="virtual", channel=channel, fd=True)
        self.bus_c = can.Bus(interface="virtual", channel=channel, fd=True)
        self.asc = can.Logger(str(out / "can_fd.asc"))
        self.frames = self.faults = 0

    def _send(self, bus, fid, data):
        _send_fd(bus, self.asc, fid, data)
        self.frames += 1

    @staticmethod
    def _recv(bus, want: int):
        got = []
        while len(got) < want:
            m = bus.recv(timeout=2.0)
            if m is None:
                raise loop.LinkError("a frame did not arrive")
            got.append((m.arbitration_id, bytes(m.data)))
        return got

    def send(self, k, m, kind):
        for fid, data in C.state_frames_fd(self.codec, k, m):
            self._send(self.bus_p, fid, data)
        seen = C.as_seen_fd(self.codec, self._recv(self.bus_c, 2))            # the controller's end
        self.faults += self.ctl.step(k, seen, self.dt, diag=False) != 0
        for fid, data in C.command_frames_fd(self.codec, k, self.ctl.tau):
            self._send(self.bus_c, fid, data)
        return False

    def answer(self, k, timeout_s):
        return C.command_as_seen_fd(self.codec, self._recv(self.bus_p, 2))   # the plant's end

    def resend(self, k):
        raise loop.LinkError("the virtual bus loses no frame")

    def close(self):
        self.asc.stop()
        self.bus_p.shutdown()
        self.bus_c.shutdown()
        return {"frames": self.frames, "controller_faults": int(self.faults)}


def lockstep_fd(sc: dict, out: pathlib.Path, cycles: int, channel: str = "dualarm_fd") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    codec = C.FdCodec()
    s = sr.setup(sc)
    vdc = load_vdc("f")
    alg = sc["run"]["algorithms"][0]
    ctl = sr.Controller(vdc, sr.ctrl_params(vdc, sc, alg, s))
    dt = sc["run"]["dt"]
    r = loop.lockstep(sr.make_plant(sc, s), VirtualFdLink(ctl, codec, dt, out, channel), cycles, dt)
    ref = sr.run(sc, alg, cycles=cycles, variant="f",
                 meas_filter=lambda k, m: C.as_seen_fd(codec, C.state_frames_fd(codec, k, m)),
                 tau_filter=lambda k, tau: C.command_as_seen_fd(codec, C.command_frames_fd(codec, k, tau)))
    res = {"cycles": cycles, "algorithm": alg, "transport": "CAN FD frames with bit-rate switching on python-can's "
           "virtual bus (firmware/can/dualarm_vdc_fd.dbc)", **r.counts,
           **loop.same_bits(r.applied, ref["tau_applied"]),
           "saturated": codec.saturated, "not_available": codec.not_available,
           "bus_load_worst_case": C.fd_bus_load(C.FD_CYCLE), "wall_time_s": round(r.wall_s, 2)}
    (out / "transport.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


FD_FAULTS = F.SPATIAL_CAN_FD


class ProcessFdLink(loop.Link):
    """The controller process (vdc_ctrl_app --transport canfd) as the CAN FD adapter on a pseudo-terminal,
    spoken to with python-can's slcan interface: each cycle STATE_FD_A and STATE_FD_B out, that cycle's CMD_FD_A
    and CMD_FD_B in (their alive counter); STATUS_FD frames are read and counted; every frame into the ASC log.
    A fault damages the cycle's first sending: "lose" STATE_FD_B is not sent, "corrupt" one bit of STATE_FD_A
    is flipped (its CRC fails), "stale" STATE_FD_A of the cycle before is sent instead (another alive counter),
    "duplicate" STATE_FD_A goes twice."""
    kinds = FD_FAULTS

    def __init__(self, out: pathlib.Path, params: pathlib.Path, dt: float, codec):
        import subprocess
        import can
        from ..core.paths import native as build_dir
        self.codec, self.out = codec, out
        link_dir = out / "link"
        link_dir.mkdir(exist_ok=True)
        cmd = [str(build_dir() / "vdc_ctrl_app"), "--params", str(params), "--transport", "canfd", "--can-link",
               str(link_dir), "--timeout-ms", "1000", "--timeout-stop", "hold", "--dt", str(dt)]
        self.ctrl_log = open(out / "controller.log", "w")
        self.ctrl = subprocess.Popen(cmd, stdout=self.ctrl_log, stderr=subprocess.STDOUT)
        t_end = time.perf_counter() + 5.0
        while not (link_dir / "can0").exists():
            if self.ctrl.poll() is not None or time.perf_counter() > t_end:
                self._stop()
                raise loop.LinkError("the controller process did not open its CAN FD link: "
                                     + (out / "controller.log").read_text())
            time.sleep(0.01)
        self.bus = can.Bus(interface="slcan", channel=str(link_dir / "can0"), sleep_after_open=0.0)
        self.bus.set_bitrate(C.FD_BITRATES[0], C.FD_BITRATES[1])   # "S8", "Y5": nominal and data bit rates
        self.asc = can.Logger(str(out / "can_fd.asc"))
        self.modes: dict[int, int] = {}   # the process's own verdict of each cycle: its command frames' Mode
        self.status_frames = self.frames = 0
        self.sf = self.prev = None
        self.got: dict[int, bytes] = {}

    def _stop(self):
        from .hil_setup import stop_process
        stop_process(self.ctrl)
        self.ctrl_log.close()

    def _send(self, fid, data):
        _send_fd(self.bus, self.asc, fid, data)
        self.frames += 1

    def send(self, k, m, kind):
        self.sf = C.state_frames_fd(self.codec, k, m)
        first = list(self.sf)
        if kind == "stale" and self.prev is None:
            kind = None                      # cycle 0 has no cycle before: nothing to inject
        if kind == "lose":
            first = first[:1]
        elif kind == "corrupt":
            d = bytearray(first[0][1])
            d[10] ^= 0x04
            first[0] = (first[0][0], bytes(d))
        elif kind == "stale":
            first[0] = self.prev[0]
        elif kind == "duplicate":
            first = [first[0]] + first
        for fid, data in first:
            self._send(fid, data)
        self.prev, self.got = self.sf, {}
        return kind is not None

    def answer(self, k, timeout_s):
        t_end = time.perf_counter() + timeout_s
        while len(self.got) < 2 and time.perf_counter() < t_end:
            m = self.bus.recv(timeout=0.002)
            if m is None:
                continue
            m.timestamp = time.time()
            self.asc(m)
            self.frames += 1
            fid, data = m.arbitration_id, bytes(m.data)
            if fid == C.ID_STATUS_FD:
                self.status_frames += 1
                continue
            v, ok = self.codec.decode(fid, data)
            if not ok:
                raise loop.LinkError(f"cycle {k}: a broken command frame {fid:#x}")
            if v["Alive"] == (k & 0xF):
                self.got[fid] = data
                self.modes[k] = max(self.modes.get(k, 0), int(v["Mode"]))
        return C.command_as_seen_fd(self.codec, list(self.got.items())) if len(self.got) == 2 else None

    def resend(self, k):
        for fid, data in self.sf:
            self._send(fid, data)

    def gone(self):
        return None if self.ctrl.poll() is None else "no command from the controller process (it exited)"

    def close(self):
        self.asc.stop()
        self.bus.shutdown()
        self._stop()
        return {"frames": self.frames, "status_frames": self.status_frames}


def lockstep_fd_process(sc: dict, out: pathlib.Path, cycles: int, give_up_s: float = 10.0, resend_s: float = 0.02,
                        faults: dict | None = None) -> dict:
    """The closed loop with the controller process over slcan's CAN FD lines (ProcessFdLink, faults {cycle:
    kind} of FD_FAULTS), in lockstep: the controller must reject what is broken and count it, the resent frames
    complete the cycle, and the torques stay those of the run without faults. The reference is the in-process
    run through the process's own single-precision decoding and encoding."""
    from .spatial_hil import process_setup
    faults = F.check(faults, FD_FAULTS, "CAN FD")
    codec = C.FdCodec()
    _, alg, _, params, dt, plant = process_setup(sc, out)
    link = ProcessFdLink(out, params, dt, codec)
    r = loop.lockstep(plant, link, cycles, dt, faults, resend_s, give_up_s)
    ref = sr.run(sc, alg, cycles=cycles, variant="f",
                 meas_filter=lambda k, m: C.as_seen_fd_float(codec, C.state_frames_fd(codec, k, m)),
                 tau_filter=lambda k, tau: C.command_as_applied_fd(tau))
    modes = np.array([link.modes.get(k, 0) for k in range(cycles)])
    log = (out / "controller.log").read_text()
    counts = re.search(r"accepted (\d+) states, rejected (\d+) \(decode (\d+), dof (\d+), stale (\d+), frame (\d+)\)", log)
    res = {"cycles": cycles, "algorithm": alg, "transport": "CAN FD frames with bit-rate switching as slcan lines on a "
           "pseudo-terminal to the controller process (vdc_ctrl_app --transport canfd; firmware/can/dualarm_vdc_fd.dbc)",
           **r.counts, "resends": r.resends, "faults_injected": r.injected,
           "controller_counts": None if counts is None else dict(zip(
               ("accepted", "rejected", "rejected_decode", "rejected_dof", "rejected_stale", "rejected_frame"),
               map(int, counts.groups()))),
           **loop.same_bits(r.applied, ref["tau_applied"]),
           # the faults the process reported in its command frames, cycle by cycle, and whether they are the
           # in-process run's
           "controller_faults": int(np.count_nonzero(modes)),
           "fault_cycles_match_in_process": bool(np.array_equal(modes != 0, ref["status"] != 0)),
           "controller_log": log.strip().splitlines()[-1:],
           "bus_load_worst_case": C.fd_bus_load(C.FD_CYCLE), "wall_time_s": round(r.wall_s, 2)}
    (out / "transport.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(sr.DUAL_PANDA), help="scenario TOML (default: the dual-Panda one)")
    S.add_set_option(ap)
    ap.add_argument("--cycles", type=int, default=2000, help="cycles to run")
    ap.add_argument("--out", default=None, help="default runs/dual_panda_canfd (with --process: ..._process)")
    ap.add_argument("--process", action="store_true",
                    help="the controller process (vdc_ctrl_app --transport canfd) over slcan FD lines on a pseudo-terminal")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@CYCLE",
                    help=f"with --process: damage that cycle's first sending; KIND one of {', '.join(FD_FAULTS)}")
    args = ap.parse_args(argv)
    from .spatial_hil import parse_faults
    faults = parse_faults(ap, args.fault, FD_FAULTS)
    if faults and not args.process:
        ap.error("--fault needs --process")
    out = pathlib.Path(args.out or ROOT / "runs" / ("dual_panda_canfd_process" if args.process else "dual_panda_canfd"))
    sc = sr.load(args.scenario, args.sets)
    res = lockstep_fd_process(sc, out, args.cycles, faults=faults) if args.process else lockstep_fd(sc, out, args.cycles)
    print(json.dumps(res, indent=2))
    ok = res["bit_identical_cycles_vs_in_process"] == res["cycles"] and res["controller_faults"] == 0
    return 0 if ok and res.get("fault_cycles_match_in_process", True) else 1


if __name__ == "__main__":
    sys.exit(main())
