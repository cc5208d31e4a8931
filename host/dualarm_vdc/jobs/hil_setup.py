"""What every host-in-the-loop run needs around its plant host: the
parameter files of the controller and the plant, the private network
namespace for LCM multicast, merging the controller's own log into the run's,
and metrics and figures from the log (as `make run`)."""
from __future__ import annotations

import json
import os
import pathlib
import zlib

import numpy as np

from . import figures
from ..core import logs, metrics, version

# the status of the commands the controller process sends in its safe state (firmware/platform/posix/app.h:
# APP_ERR_TIMEOUT; tests/python/test_hil_host.py checks the two agree)
APP_ERR_TIMEOUT = -100

NETNS_ENV = "DUALARM_IN_NETNS"
LCM_URL = "udpm://239.255.76.67:7667?ttl=0"       # plant -> controller (STATE)
LCM_URL_IN = "udpm://239.255.76.68:7668?ttl=0"    # controller -> plant (COMMAND, DIAG, LINK)


def _header(magic: bytes, payload: bytes, scalar: int) -> bytes:
    return magic + (1).to_bytes(4, "little") + len(payload).to_bytes(4, "little") + scalar.to_bytes(4, "little") + \
        zlib.crc32(payload).to_bytes(4, "little") + bytes(4)


SCALAR_FIXED = 0x108   # vdc_config.h's VDC_SCALAR_CODE of the fixed-point build (8-byte Q31.32 words)


def write_params(path: pathlib.Path, vdc, cp) -> None:
    """The controller's parameter file: header (magic, version, size, scalar code, CRC-32) + struct. The scalar
    code is the scalar's size (4 float, 8 double); for the fixed-point build (cp: its bytes, qreal.to_q) 0x108."""
    if isinstance(cp, (bytes, bytearray)):
        payload, code = bytes(cp), SCALAR_FIXED
    else:
        payload, code = bytes(vdc.ffi.buffer(cp)), np.dtype(vdc.dtype).itemsize
    path.write_bytes(_header(b"VDCP", payload, code) + payload)


def stop_process(proc, timeout_s: float = 5.0) -> None:
    """SIGTERM to the controller process (it prints its counts and exits), SIGKILL if it has not within
    timeout_s."""
    import signal
    import subprocess
    if proc is None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()


def write_plant_params(path: pathlib.Path, pl, pp) -> None:
    """The plant's parameter file for dp_hil: the same header ("DPPP") + dp_plant_params_t."""
    payload = bytes(pl.ffi.buffer(pp))
    path.write_bytes(_header(b"DPPP", payload, 8) + payload)


class RunSetup:
    """What every host-in-the-loop run starts from: its folder, algorithm, period and length, and the
    controller's parameters (float build) written to ctrl_params.bin."""

    def __init__(self, args, sc: dict):
        from ..model import scenario as S
        from ..core.lib import load as load_vdc
        self.out = pathlib.Path(args.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.alg = sc["run"]["algorithms"][0]
        self.dt = sc["run"]["dt"]
        self.N = int(round(sc["run"]["duration"] / self.dt)) if args.cycles is None else args.cycles
        self.vdc = load_vdc("f")
        self.cp = S.ctrl_params(self.vdc, sc, self.alg)
        self.params = self.out / "ctrl_params.bin"
        write_params(self.params, self.vdc, self.cp)
        # the controller process: the float build's (vdc_ctrl_app, these parameters), or with run.controller_scalar
        # = "fixed" the fixed-point build's (vdc_ctrl_app_q3, its parameters written by the double planar3 build and
        # converted: docs/fixed-point.md); the plant host reads the float file either way
        self.app, self.ctrl_params = "vdc_ctrl_app", self.params
        if sc["run"]["controller_scalar"] == "fixed":
            from ..core import qreal
            d3 = load_vdc("d3")
            self.app, self.ctrl_params = "vdc_ctrl_app_q3", self.out / "ctrl_params_q3.bin"
            write_params(self.ctrl_params, d3, qreal.to_q(d3, S.ctrl_params(d3, sc, self.alg), "vdc_ctrl_params_t"))


def netns_argv(argv: list[str]) -> list[str]:
    """argv re-run inside a fresh network namespace with multicast on loopback."""
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 239.0.0.0/8 dev lo && exec \"$@\""
    base = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--net", "--map-root-user"]
    return base + ["--", "sh", "-c", setup, "sh"] + argv


def in_netns() -> bool:
    return os.environ.get(NETNS_ENV) == "1"


def merge_logs(main_path: pathlib.Path, other: pathlib.Path) -> None:
    """The controller's own log (CAN runs: DIAG and LINK) joins the run's, in time order."""
    import lcm
    if not other.exists():
        return
    events = []
    for p in (main_path, other):
        lg = lcm.EventLog(str(p), "r")
        events += [(ev.timestamp, ev.channel, ev.data) for ev in lg]
        lg.close()
    events.sort(key=lambda e: e[0])
    tmp = main_path.with_suffix(".merging")
    out = lcm.EventLog(str(tmp), "w", overwrite=True)
    for ts, ch, data in events:
        out.write_event(ts, ch, data)
    out.close()
    tmp.replace(main_path)


def finish(out: pathlib.Path, alg: int, sc: dict, args) -> None:
    """metrics.json and the figures, from the log, as `make run` does."""
    if getattr(args, "no_metrics", False):
        return
    L = logs.read(out / f"algorithm_{alg}.lcmlog", prefix=args.prefix)
    # real time, or a stall: a cycle the controller never saw (or answered late) holds the last command; a
    # controller killed on purpose (restart) between its COMMAND and its DIAG of a cycle takes that DIAG with it
    # (seen once in the sanitizer run, where the window is wide): the cycle shows the last earlier one
    fill = bool(getattr(args, "realtime", False)) or any(f.startswith(("stall", "restart")) for f in getattr(args, "fault", []))
    if any(f.startswith("plant_restart") for f in getattr(args, "fault", [])):
        # two runs in one log (the wire's cycle counter started over): no scenario metrics
        (out / "metrics.json").write_text(json.dumps(version.stamp({"note": "plant restarted mid-run: two runs in one log"})) + "\n")
        return
    from ..model import scenario as S
    s = metrics.series(L, fill, grasp_r=S.grasp(sc)[2])
    m = metrics.compute_series(s, sc["run"]["dt"])
    (out / "metrics.json").write_text(json.dumps(version.stamp({f"algorithm_{alg}": m}), indent=2) + "\n")
    if not args.no_figures:
        figures.paper_figures(out, {alg: s})


def hil_process(transport, out, cycles, faults, extra=()):
    """One `dualarm-vdc hil` run as a process (no figures): (return code, stdout, stderr)."""
    import subprocess
    import sys
    cmd = [sys.executable, "-m", "dualarm_vdc.jobs.hil", "--transport", transport, "--out", str(out), "--no-figures",
           "--cycles", str(cycles), *extra, *sum((["--fault", f] for f in faults), [])]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    return r.returncode, r.stdout, r.stderr
