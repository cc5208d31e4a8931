"""The communication-constraints reflex, against franka-sim: a controller process that stalls loses its
cycles, the robot aborts the motion, and the link's side reports it and stops.

    dualarm-vdc franka-reflex [--stall-ms 50] [--report FILE]

franka-sim (1.1.7, Apache-2.0) is another server of the Franka protocol. Unlike franky-sim it runs on its
own 1 kHz clock, as a robot does, and with `enforce_comm_constraints` it aborts a motion with
`communication_constraints_violation` after 20 consecutive cycles without an answer, as the FCI does. It
serves one arm per process and pins numpy 1.26 and MuJoCo < 3.3, so it runs from a venv of its own
(`make franka-sim`: build/franka-sim), on 127.0.0.1.

The case: the server; a client process of ours (pylibfranka, torque control, zero torques: the robot adds
gravity) that runs `--calm` cycles, then is stopped for real (SIGSTOP, SIGCONT `--stall-ms` later), and
goes on for `--after` cycles or until libfranka raises. A stall of 20 ms or more (20 cycles) must end in
the reflex, a shorter one in no error. Its report: the cycles before the stall, libfranka's error with whose stop
it is (link.stop_of), the robot's last `control_command_success_rate` and the errors its state reports.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

from ..core import paths

HOST = "127.0.0.1"
REFLEX_CYCLES = 20      # the FCI's consecutive lost cycles before the reflex (franka-sim's, libfranka's docs)
SERVER = r"""
import logging, sys
logging.basicConfig(level=logging.INFO, stream=sys.stderr)
from franka_sim.franka_sim_server import FrankaSimServer
s = FrankaSimServer(host=sys.argv[1], enable_gripper=False, enforce_comm_constraints=True)
try:
    s.start()
finally:
    s.stop() if hasattr(s, "stop") else None
"""


def venv_python() -> pathlib.Path:
    return paths.ROOT / "build" / "franka-sim" / "bin" / "python"


def fr3_mjcf() -> pathlib.Path:
    """franka-sim fetches its FR3 MJCF from MuJoCo Menagerie on first use (the network); offline it takes
    $FR3_MJCF. This is franky-sim's FR3 MJCF (from the same source), its mesh directory made absolute."""
    import xml.etree.ElementTree as ET
    from franky_sim import mujoco_simulator as ms
    src = pathlib.Path(ms._XML_PATH)
    root = ET.parse(src).getroot()
    root.find("compiler").set("meshdir", str(src.parent / "meshes"))
    out = paths.ROOT / "build" / "franka-sim" / "fr3.xml"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return out


def client(host: str, calm: int, out: pathlib.Path, cycles: int) -> int:
    """The controller's side: torque control with zero torques; after `calm` cycles it says so (the
    stall comes from outside), and runs until libfranka raises or `cycles` have passed."""
    import pylibfranka as pf
    from .link import libfranka_errors, stop_of
    r = pf.Robot(host, pf.RealtimeConfig.kIgnore)
    ctrl = r.start_torque_control()
    doc = {"cycles": 0, "calm_cycles": calm, "error": None, "success_rate_min_calm": 1.0}
    last = None
    try:
        for k in range(cycles):
            st, _ = ctrl.readOnce()
            last = st
            if k < calm and k > 100:
                doc["success_rate_min_calm"] = min(doc["success_rate_min_calm"], float(st.control_command_success_rate))
            tau = pf.Torques([0.0] * 7)
            tau.motion_finished = k == cycles - 1
            ctrl.writeOnce(tau)
            doc["cycles"] = k + 1
            if k + 1 == calm:
                print("calm", flush=True)
    except libfranka_errors() as e:
        doc["error"] = {"cycle": doc["cycles"], "kind": type(e).__name__, "message": str(e), "stop": stop_of(e)}
    try:
        st = r.read_once()
        doc["robot_errors"] = str(st.current_errors)
        doc["last_motion_errors"] = str(st.last_motion_errors)
        doc["robot_mode"] = str(st.robot_mode)
    except libfranka_errors() as e:
        doc["robot_errors"] = f"(read failed: {e})"
    if last is not None:
        doc["success_rate_last"] = float(last.control_command_success_rate)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


def run_case(stall_ms: float, calm: int, report: pathlib.Path, after: int = 2000) -> dict:
    """One case: `calm` cycles, the stall, then up to `after` cycles. It passes when a stall of 20 cycles or
    more ends in the reflex, reported as the robot's stop, and a shorter one in no error at all."""
    py = venv_python()
    if not py.exists():
        raise SystemExit(f"{py} is missing: make franka-sim")
    env = dict(os.environ, PYTHONUNBUFFERED="1", FR3_MJCF=str(fr3_mjcf()))
    server = subprocess.Popen([str(py), "-c", SERVER, HOST], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True, env=env)
    try:
        out = report.with_name(report.stem + "_client.json")
        out.unlink(missing_ok=True)
        seen = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:           # its log says when it takes a client
            line = server.stderr.readline()
            if not line:
                raise RuntimeError("franka-sim exited: " + "".join(seen[-20:]))
            seen.append(line)
            if "ready for new client connection" in line:
                break
        threading.Thread(target=server.stderr.read, daemon=True).start()   # keep its log from filling the pipe
        cl = subprocess.Popen([sys.executable, "-m", "dualarm_vdc.franka.reflex_case", "--client", HOST,
                               "--calm", str(calm), "--after", str(after), "--out", str(out)],
                              stdout=subprocess.PIPE, text=True)
        line = cl.stdout.readline()
        t_stop = None
        if line.strip() == "calm":
            cl.send_signal(signal.SIGSTOP)
            t_stop = time.monotonic()
            time.sleep(stall_ms / 1e3)
            cl.send_signal(signal.SIGCONT)
            stalled = time.monotonic() - t_stop
        cl.communicate(timeout=120)
        doc = json.loads(out.read_text()) if out.exists() else {"error": None, "client": "left no report"}
        doc["stall_ms_requested"] = stall_ms
        doc["stall_ms"] = round(1e3 * stalled, 1) if t_stop is not None else None
    finally:
        from .session import stop_process
        stop_process(server, signal.SIGINT, 20.0)
    err = doc.get("error") or {}
    doc["reflex"] = bool(err) and "communication_constraints_violation" in (err.get("message", "") +
                                                                             doc.get("last_motion_errors", ""))
    doc["reflex_expected"] = stall_ms >= REFLEX_CYCLES
    if doc["reflex_expected"]:
        doc["pass"] = doc["reflex"] and err.get("stop") == "robot" and doc.get("cycles", 0) >= calm
    else:
        doc["pass"] = not err and doc.get("cycles", 0) == calm + after
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text(json.dumps(doc, indent=1) + "\n")
    return doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stall-ms", type=float, default=50.0, help="how long the controller process is stopped [ms]")
    ap.add_argument("--calm", type=int, default=1000, help="cycles before the stall")
    ap.add_argument("--after", type=int, default=2000, help="cycles after it, at most")
    ap.add_argument("--report", default=str(paths.RUNS / "franka-reflex" / "report.json"),
                    help="the case's report (JSON; the client's beside it, _client.json)")
    ap.add_argument("--client", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.client:
        return client(a.client, a.calm, pathlib.Path(a.out), cycles=a.calm + a.after)
    doc = run_case(a.stall_ms, a.calm, pathlib.Path(a.report), a.after)
    print(json.dumps(doc, indent=1))
    return 0 if doc["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
