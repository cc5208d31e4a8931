"""The dual-Panda scenario over CAN FD (issue 14, item 5): the frames of firmware/can/dualarm_vdc_fd.dbc on
a python-can bus with FD frames and bit-rate switching, the plant on one end and the controller (the float
library, through cffi) on the other, in lockstep. Every frame goes into a Vector ASC log (python-can's
writer, FD records). The torques the plant applies at every cycle are compared with the in-process run's
through the same codec (spatial_run.run with the codec as its transport), which must be the same bits.

Where the link allows it: python-can's virtual bus carries FD frames, so this run uses it. The link to the
controller *process* of the classic runs (slcan over a pseudo-terminal, host/hil, the firmware's posix
transport) and the STM32F405's bxCAN carry classic frames only; an FD controller needs an FDCAN peripheral
(docs/spatial.md).

    python -m dualarm_vdc.spatial_can --cycles 2000 --out runs/dual_panda_canfd
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

from . import can_codec as C
from . import spatial_plant as sp
from . import spatial_run as sr
from .lib import ROOT
from .lib import load as load_vdc


def lockstep_fd(sc: dict, out: pathlib.Path, cycles: int, channel: str = "dualarm_fd") -> dict:
    import can
    out.mkdir(parents=True, exist_ok=True)
    codec = C.FdCodec()
    s = sr.setup(sc)
    vdc = load_vdc("f")
    alg = sc["run"]["algorithms"][0]
    ctl = sr.Controller(vdc, sr.ctrl_params(vdc, sc, alg, s))
    plant = sp.SpatialPlant(sr.plant_params(sc, s))
    dt = sc["run"]["dt"]
    bus_p = can.Bus(interface="virtual", channel=channel, fd=True)
    bus_c = can.Bus(interface="virtual", channel=channel, fd=True)
    asc = can.Logger(str(out / "can_fd.asc"))
    applied = np.zeros((cycles, 2, 7))
    faults = frames = 0
    t0 = time.perf_counter()

    def send(bus, fid, data):
        nonlocal frames
        msg = can.Message(arbitration_id=fid, data=data, is_fd=True, bitrate_switch=True, is_extended_id=False,
                          timestamp=time.time())
        bus.send(msg)
        asc(msg)
        frames += 1

    def recv(bus, want: int):
        got = []
        while len(got) < want:
            m = bus.recv(timeout=2.0)
            if m is None:
                raise RuntimeError("a frame did not arrive")
            got.append((m.arbitration_id, bytes(m.data)))
        return got

    try:
        for k in range(cycles):
            for fid, data in C.state_frames_fd(codec, k, plant.measure()):
                send(bus_p, fid, data)
            seen = C.as_seen_fd(codec, recv(bus_c, 2))            # the controller's end
            faults += ctl.step(k, seen, dt, diag=False) != 0
            for fid, data in C.command_frames_fd(codec, k, ctl.tau):
                send(bus_c, fid, data)
            applied[k] = C.command_as_seen_fd(codec, recv(bus_p, 2))   # the plant's end
            plant.step(applied[k], dt)
    finally:
        asc.stop()
        bus_p.shutdown()
        bus_c.shutdown()
    wall = time.perf_counter() - t0
    ref = sr.run(sc, alg, cycles=cycles, variant="f",
                 meas_filter=lambda k, m: C.as_seen_fd(codec, C.state_frames_fd(codec, k, m)),
                 tau_filter=lambda k, tau: C.command_as_seen_fd(codec, C.command_frames_fd(codec, k, tau)))
    same = np.all(applied == ref["tau_applied"], axis=(1, 2))
    load = C.fd_bus_load(C.FD_CYCLE)
    res = {"cycles": cycles, "algorithm": alg, "transport": "CAN FD frames with bit-rate switching on python-can's "
           "virtual bus (firmware/can/dualarm_vdc_fd.dbc)", "frames": frames,
           "bit_identical_cycles_vs_in_process": int(same.sum()),
           "first_differing_cycle": None if same.all() else int(np.argmin(same)),
           "controller_faults": int(faults), "saturated": codec.saturated, "not_available": codec.not_available,
           "bus_load_worst_case": load, "wall_time_s": round(wall, 2)}
    (out / "transport.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(sr.DUAL_PANDA))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--out", default=str(ROOT / "runs" / "dual_panda_canfd"))
    args = ap.parse_args(argv)
    res = lockstep_fd(sr.load(args.scenario, args.sets), pathlib.Path(args.out), args.cycles)
    print(json.dumps(res, indent=2))
    return 0 if res["bit_identical_cycles_vs_in_process"] == res["cycles"] and res["controller_faults"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
