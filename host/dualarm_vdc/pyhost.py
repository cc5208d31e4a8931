"""The plant host in Python (the project's first plant host), kept only as the
comparison of `make hil-bench`: `python -m dualarm_vdc.hil --host python`.
The plant host of every other run is C++ (host/hil, build/host/dp_hil).
Lockstep only; faults on LCM as before; no faults on CAN (refused in hil.py).

Lockstep (default): the plant publishes the state of cycle k and waits for
the command of cycle k before it integrates to k + 1, re-sending the state
every `resend_ms` while it waits, so a lost message costs time, not the run.
Real time (--realtime): the plant steps on a 1 kHz wall clock and applies
the newest command it has; a command that has not arrived by the next tick
is a deadline miss.

Every message the plant host sends or receives goes into an LCM log (the
lcm-logger format) as it happens; metrics and figures come from that log,
exactly as for `make run`. Multicast stays inside a network namespace that
this command makes (`unshare --net`, loopback only) unless --no-netns.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from . import logs
from .can_codec import BASE, BITS_NOMINAL, BITS_WORST, ID_CMD, ID_STATUS, Codec, as_seen, state_frames
from .hil_setup import RunSetup, in_netns, stop_process
from . import faults as F
from .paths import native as build_dir
from .plant import Plant

APP = "vdc_ctrl_app"


# ------------------------------------------------------------------ messages
class Messages:
    """Encoders of the plant side's messages (lcm-gen Python types)."""

    def __init__(self, vdc, cp, n_dof: int):
        ty = logs.types()
        self.T = ty
        self.vdc, self.cp, self.n = vdc, cp, n_dof
        self.sp = vdc.new("vdc_setpoint_t")

    def state(self, k, utime, m, tau=None) -> bytes:
        """tau: the torque the plant applied over the last period (the command of cycle k - 1), (2, n) [N m]."""
        msg = self.T["STATE"]()
        msg.utime, msg.cycle, msg.n_dof = utime, k, self.n
        q, qd = np.zeros((2, 7)), np.zeros((2, 7))
        q[:, : self.n], qd[:, : self.n] = m["q"], m["qd"]
        msg.q, msg.qd = q.tolist(), qd.tolist()
        msg.wrench = m["wrench"].tolist()
        msg.f_contact = float(m["f_contact"])
        msg.applied_cycle = k - 1          # lockstep: the plant applied the answer to the cycle before
        if tau is not None and k > 0:
            t = np.zeros((2, 7))
            t[:, : self.n] = np.asarray(tau, float)[:, : self.n]
            msg.tau_applied = t.tolist()
        return msg.encode()

    def truth(self, k, utime, g, tau) -> bytes:
        msg = self.T["TRUTH"]()
        msg.utime, msg.cycle, msg.t = utime, k, g["t"]
        pad = lambda a: np.pad(a, ((0, 0), (0, 7 - a.shape[1]))).tolist()  # noqa: E731
        msg.q, msg.qd = pad(g["q"]), pad(g["qd"])
        msg.obj_p, msg.obj_R = g["obj_p"].tolist(), g["obj_R"].ravel().tolist()
        msg.obj_v, msg.obj_w = g["obj_v"].tolist(), g["obj_w"].tolist()
        msg.wrench = g["wrench"].tolist()
        msg.f_contact = g["f_contact"]
        msg.tau_applied = pad(np.asarray(tau, float)[:, : self.n])
        msg.tau_disturbance = pad(g["tau_disturbance"])
        msg.f_disturbance = g["f_disturbance"].tolist()
        msg.constraint_violation = g["violation_pos"]
        return msg.encode()

    def setpoint(self, k, utime, t) -> bytes:
        v = self.vdc
        v.lib.vdc_ctrl_internal_setpoint(self.cp, t, self.sp)
        msg = self.T["SETPOINT"]()
        msg.utime, msg.cycle = utime, k
        for f in ("p", "v", "a", "R", "w", "wd"):
            setattr(msg, f, v.arr(getattr(self.sp, f)).astype(float).tolist())
        msg.f_env_d = float(self.sp.f_env_d)
        msg.f_int_d = v.arr(self.sp.f_int_d, (2, 6)).astype(float).tolist()
        return msg.encode()


class LogWriter:
    """Every message, as it is sent or received, into an LCM log."""

    def __init__(self, path):
        import lcm
        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        self.events = 0

    @staticmethod
    def now_us() -> int:
        """CLOCK_MONOTONIC [us]: the clock the controller process stamps its own log with."""
        return time.monotonic_ns() // 1000

    def write(self, channel: str, data: bytes, utime: int | None = None):
        self.log.write_event(self.now_us(), channel, data)
        self.events += 1

    def close(self):
        self.log.close()


# ------------------------------------------------------------------ LCM link
class LcmLink:
    def __init__(self, url, prefix, log: LogWriter):
        import lcm
        self.lc = lcm.LCM(url)
        self.prefix, self.log = prefix, log
        self.T = logs.types()
        self.commands: dict[int, tuple] = {}
        self.link_status = None
        self.rx_time: dict[int, float] = {}
        for suffix in ("COMMAND", "DIAG", "LINK"):
            self.lc.subscribe(prefix + suffix, self._on)

    def _on(self, channel, data):
        self.log.write(channel, data)
        suffix = channel[len(self.prefix):]
        if suffix == "COMMAND":
            try:
                c = self.T["COMMAND"].decode(data)
            except ValueError:
                return
            if c.cycle not in self.commands:
                self.rx_time[c.cycle] = time.perf_counter()
            self.commands[c.cycle] = (np.array(c.tau), c.status, c.flags, c.bad_index)
        elif suffix == "LINK":
            try:
                self.link_status = self.T["LINK"].decode(data)
            except ValueError:
                pass

    def send(self, suffix, data):
        ch = self.prefix + suffix
        self.lc.publish(ch, data)
        self.log.write(ch, data)

    def poll(self, timeout_s: float):
        self.lc.handle_timeout(max(0, int(timeout_s * 1000)))


# ------------------------------------------------------------------ the run
def run_lcm(args, sc) -> int:
    r = RunSetup(args, sc)
    out, alg, vdc, cp, params, dt, N = r.out, r.alg, r.vdc, r.cp, r.params, r.dt, r.N
    plant = Plant(sc)
    n = plant.n
    log = LogWriter(out / f"algorithm_{alg}.lcmlog")
    msgs = Messages(vdc, cp, n)
    link = LcmLink(args.lcm_url, args.prefix, log)
    app = str(build_dir() / APP)
    ctrl_cmd = [app, "--params", str(params), "--transport", "lcm", "--lcm-url", args.lcm_url, "--prefix",
                args.prefix, "--timeout-ms", str(args.timeout_ms), "--dt", str(dt)]
    ctrl_log = open(out / "controller.log", "w")
    ctrl = subprocess.Popen(ctrl_cmd, stdout=ctrl_log, stderr=subprocess.STDOUT)
    time.sleep(0.2)  # let it subscribe
    faults = parse_faults(args.fault, F.PYTHON_HOST["lcm"])
    history: dict[int, bytes] = {}
    loss_rng = np.random.default_rng(args.loss_seed)
    lost = 0
    frozen, frozen_until, bias = None, -1, 0.0
    offset = 0
    fault_rng = np.random.default_rng(args.loss_seed + 1)
    random_counts: dict[str, int] = {}
    tau = np.zeros((2, n))
    lat, misses, resends, waits = [], 0, 0, 0
    t_start = time.perf_counter()
    try:
        if args.realtime:
            next_tick = time.perf_counter()
        for k in range(N):
            utime = int(round(k * dt * 1e6))
            m, g = plant.measure(), plant.truth()
            f = faults.get(k)
            if f is None and args.random_faults > 0 and k > 0 and fault_rng.random() < args.random_faults:
                f = (RANDOM_KINDS[int(fault_rng.integers(len(RANDOM_KINDS)))], 0.0)   # at a configurable rate
                random_counts[f[0]] = random_counts.get(f[0], 0) + 1
            if f and f[0] == "nan":          # a valid message with NaN in a field
                m = dict(m)
                m["q"] = m["q"].copy()
                m["q"][0, 1] = float("nan")
            if f and f[0] == "spike":        # one reading of arm a's wrist f_x off by ARG newtons (random: 300 N)
                m = dict(m)
                m["wrench"] = m["wrench"].copy()
                m["wrench"][0, 0] += f[1] if f[1] else 300.0
            if f and f[0] == "freeze":       # every sensor stuck at this cycle's values for ARG cycles
                frozen_until, frozen = k + int(f[1]), m
            if frozen is not None and k < frozen_until:
                m = dict(frozen)
            if f and f[0] == "bias":         # the contact-force sensor reads ARG newtons too much from now on
                bias += f[1]
            if bias:
                m = dict(m)
                m["f_contact"] = m["f_contact"] + bias
            if f and f[0] == "plant_restart":   # the plant process starts over: initial state, cycle counter 0
                plant.reset()
                m, g = plant.measure(), plant.truth()
                offset = k
                link.commands.clear()
            w = k - offset                        # the cycle counter on the wire
            state = msgs.state(w, int(round(w * dt * 1e6)), m, tau)
            history[k] = state
            if f and f[0] in ("pause", "delay"):   # the plant stops for a while / the state leaves late
                t_end = time.perf_counter() + f[1] * 1e-3
                while time.perf_counter() < t_end:
                    link.poll(0.01)
            if f and f[0] == "restart":      # the controller dies and comes back
                ctrl.kill()
                ctrl.wait()
                time.sleep(f[1] * 1e-3 if f[1] else 0.3)
                ctrl = subprocess.Popen(ctrl_cmd, stdout=ctrl_log, stderr=subprocess.STDOUT)
                time.sleep(0.2)
            t_sent = time.perf_counter()
            if (f and f[0] == "drop") or (args.loss > 0 and loss_rng.random() < args.loss):
                log.write(args.prefix + "STATE", state)   # lost on the wire: sent (logged), never delivered
                lost += 1
            elif f and f[0] == "duplicate":
                link.send("STATE", state)
                link.send("STATE", state)
            elif f and f[0] == "stale":      # an old state arrives late, then the right one
                link.send("STATE", history[max(0, k - 3)])
                link.send("STATE", state)
            elif f and f[0] == "truncate":
                link.send("STATE", state[:-7])
            elif f and f[0] == "corrupt":    # a bit flipped in the fingerprint
                link.send("STATE", bytes([state[0] ^ 0x10]) + state[1:])
            elif f and f[0] == "overlong":
                link.send("STATE", state + b"\0\0\0\0")
            else:
                link.send("STATE", state)
            if args.realtime:
                next_tick += dt
                while time.perf_counter() < next_tick:
                    link.poll(max(0.0, next_tick - time.perf_counter()))
                if w in link.commands:
                    tau = link.commands[w][0][:, :n]
                    lat.append((link.rx_time[w] - t_sent) * 1e6)
                else:
                    misses += 1
            else:
                deadline = t_sent + args.resend_ms * 1e-3
                while w not in link.commands:
                    if ctrl.poll() is not None and not args.keep_waiting:
                        raise RuntimeError(f"the controller process exited ({ctrl.returncode}) at cycle {k}")
                    link.poll(max(0.0, deadline - time.perf_counter()))
                    if w not in link.commands and time.perf_counter() >= deadline:
                        link.send("STATE", state)   # lost on the way, or the controller is away: again
                        resends += 1
                        deadline = time.perf_counter() + args.resend_ms * 1e-3
                        waits += 1
                        if waits * args.resend_ms * 1e-3 > args.give_up_s:
                            raise RuntimeError(f"no command for cycle {k} after {args.give_up_s} s")
                waits = 0
                lat.append((link.rx_time[w] - t_sent) * 1e6)
                tau = link.commands[w][0][:, :n]
                link.poll(0.0)   # the diagnostics that follow the command
            log.write(args.prefix + "TRUTH", msgs.truth(k, utime, g, tau), None)
            log.write(args.prefix + "SETPOINT", msgs.setpoint(k, utime, k * dt), None)
            st = plant.step(tau, dt)
            if st != 0:
                raise RuntimeError(f"the plant failed at cycle {k}: {plant.pl.status_str(st)}")
            if args.progress and k % 500 == 0:
                sys.stderr.write(f"\r{args.transport}: cycle {k}/{N}")
                sys.stderr.flush()
        wall = time.perf_counter() - t_start
        # the last diagnostics
        t_end = time.perf_counter() + 0.05   # shorter than the controller's timeout
        while time.perf_counter() < t_end:
            link.poll(0.02)
    finally:
        stop_process(ctrl)
        ctrl_log.close()
        log.close()
    if args.progress:
        sys.stderr.write("\n")
    ls = link.link_status
    lat = np.array(lat) if lat else np.zeros(1)
    transport = {
        "transport": "lcm", "host": "python", "mode": "realtime" if args.realtime else "lockstep", "cycles": N,
        "round_trips_per_s": round(N / wall, 1),
        "latency_us_p50": round(float(np.percentile(lat, 50)), 1),
        "latency_us_p99": round(float(np.percentile(lat, 99)), 1),
        "latency_us_max": round(float(lat.max()), 1),
        "rejected": int(ls.rx_bad_decode + ls.rx_bad_dof + ls.rx_stale + ls.rx_bad_frame) if ls else None,
        "rejected_by_reason": {"decode": ls.rx_bad_decode, "n_dof": ls.rx_bad_dof, "stale_or_repeated": ls.rx_stale,
                               "frame": ls.rx_bad_frame} if ls else None,
        "controller_faults": int(ls.ctrl_faults) if ls else None,
        "timeouts": int(ls.timeouts) if ls else None,
        "deadline_misses": misses if args.realtime else None,   # lockstep has no deadline
        "state_resends": resends,
        "states_lost_on_purpose": lost,
        "random_faults_injected": random_counts,
        "controller_cycle_ns_max": int(ls.cycle_ns_max) if ls else None,
        "log_events": log.events,
        "lcm_url": args.lcm_url,
        "network_namespace": in_netns(),
    }
    (out / "transport.json").write_text(json.dumps(transport, indent=2) + "\n")
    print(json.dumps(transport, indent=2))
    return 0


RANDOM_KINDS = ("drop", "duplicate", "stale", "truncate", "corrupt", "overlong", "nan", "spike")
def parse_faults(specs, kinds) -> dict:
    """['drop@100', 'pause@300:250'] -> {100: ('drop', 0.0), 300: ('pause', 250.0)}"""
    try:
        return {k: (f.kind, 0.0 if f.arg is None else f.arg) for k, f in F.plan(specs, kinds).items()}
    except F.FaultError as e:
        raise SystemExit(f"error: {e}") from None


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
    r = RunSetup(args, sc)
    out, alg, vdc, cp, params, dt, N = r.out, r.alg, r.vdc, r.cp, r.params, r.dt, r.N
    plant = Plant(sc)
    if plant.n != 3:
        raise SystemExit("error: the DBC's frame set carries 3 joints per arm")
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
    faults = parse_faults(args.fault, F.PYTHON_HOST["can"])
    tau, status, bad_index = np.zeros((2, 3)), 0, -1
    lat, resends = [], 0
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
                    if v["Cycle"] == (k & 0xFFFF):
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
        stop_process(ctrl)
        ctrl_log.close()
        log.close()
    if args.progress:
        sys.stderr.write("\n")
    # the controller's diagnostics (its own LCM log) join the run's log, in time order
    from .hil_setup import merge_logs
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
        "transport": "can", "host": "python", "interface": args.can_interface, "channels": channels, "mode": "lockstep", "cycles": N,
        "round_trips_per_s": round(N / wall, 1),
        "latency_us_p50": round(float(np.percentile(lat, 50)), 1),
        "latency_us_p99": round(float(np.percentile(lat, 99)), 1),
        "latency_us_max": round(float(lat.max()), 1),
        "rejected": int(ls["rx_bad_decode"] + ls["rx_bad_dof"] + ls["rx_stale"] + ls["rx_bad_frame"]) if ls else None,
        "rejected_by_reason": {"decode": int(ls["rx_bad_decode"]), "stale_or_repeated": int(ls["rx_stale"]),
                               "frame": int(ls["rx_bad_frame"])} if ls else None,
        "rejected_by_host": rejected_host,
        "timeouts": int(ls["timeouts"]) if ls else None,
        "deadline_misses": None,   # lockstep only: no deadline
        "state_resends": resends,
        "saturated_on_encode": codec.saturated,
        "sent_as_not_available": codec.not_available,
        "bus_load": load,
        "bits_per_frame": {"nominal": BITS_NOMINAL, "worst_case_stuffing": BITS_WORST},
    }
    (out / "transport.json").write_text(json.dumps(transport, indent=2) + "\n")
    print(json.dumps(transport, indent=2))
    return 0
