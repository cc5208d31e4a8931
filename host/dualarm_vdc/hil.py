"""Host-in-the-loop: the plant as a host process, the controller as its own
process (build/host/vdc_ctrl_app), over LCM (UDP multicast) or CAN.

    python -m dualarm_vdc.hil --transport lcm [--realtime] [--set key=value ...] [--out DIR]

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

import argparse
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time
import zlib

import numpy as np

from . import figures, logs, metrics
from . import scenario as S
from .lib import ROOT, build_dir, load as load_vdc
from .plant import Plant

APP = "vdc_ctrl_app"
NETNS_ENV = "DUALARM_IN_NETNS"
LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


# ------------------------------------------------------------------ set-up
def write_params(path: pathlib.Path, vdc, cp) -> None:
    """The controller's parameter file: header (magic, version, size, scalar size, CRC-32) + struct."""
    payload = bytes(vdc.ffi.buffer(cp))
    head = b"VDCP" + (1).to_bytes(4, "little") + len(payload).to_bytes(4, "little") + \
        np.dtype(vdc.dtype).itemsize.to_bytes(4, "little") + zlib.crc32(payload).to_bytes(4, "little") + bytes(4)
    path.write_bytes(head + payload)


def netns_argv(argv: list[str]) -> list[str]:
    """argv re-run inside a fresh network namespace with multicast on loopback."""
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 239.0.0.0/8 dev lo && exec \"$@\""
    base = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--net", "--map-root-user"]
    return base + ["--", "sh", "-c", setup, "sh"] + argv


def in_netns() -> bool:
    return os.environ.get(NETNS_ENV) == "1"


def lcm_types():
    return logs.types()


# ------------------------------------------------------------------ messages
class Messages:
    """Encoders of the plant side's messages (lcm-gen Python types)."""

    def __init__(self, vdc, cp, n_dof: int):
        ty = lcm_types()
        self.T = ty
        self.vdc, self.cp, self.n = vdc, cp, n_dof
        self.sp = vdc.new("vdc_setpoint_t")

    def state(self, k, utime, m) -> bytes:
        msg = self.T["STATE"]()
        msg.utime, msg.cycle, msg.n_dof = utime, k, self.n
        q, qd = np.zeros((2, 7)), np.zeros((2, 7))
        q[:, : self.n], qd[:, : self.n] = m["q"], m["qd"]
        msg.q, msg.qd = q.tolist(), qd.tolist()
        msg.wrench = m["wrench"].tolist()
        msg.f_contact = float(m["f_contact"])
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
        self.T = lcm_types()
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
def run(args, sc) -> int:
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    alg = sc["run"]["algorithms"][0]
    vdc = load_vdc("f")
    cp = S.ctrl_params(vdc, sc, alg)
    params = out / "ctrl_params.bin"
    write_params(params, vdc, cp)
    plant = Plant(sc)
    n = plant.n
    dt = sc["run"]["dt"]
    N = int(round(sc["run"]["duration"] / dt)) if args.cycles is None else args.cycles
    log = LogWriter(out / f"algorithm_{alg}.lcmlog")
    msgs = Messages(vdc, cp, n)
    link = LcmLink(args.lcm_url, args.prefix, log)
    app = str(build_dir() / APP)
    ctrl_cmd = [app, "--params", str(params), "--transport", "lcm", "--lcm-url", args.lcm_url, "--prefix",
                args.prefix, "--timeout-ms", str(args.timeout_ms), "--dt", str(dt)]
    ctrl_log = open(out / "controller.log", "w")
    ctrl = subprocess.Popen(ctrl_cmd, stdout=ctrl_log, stderr=subprocess.STDOUT)
    time.sleep(0.2)  # let it subscribe
    faults = parse_faults(args.fault)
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
            state = msgs.state(w, int(round(w * dt * 1e6)), m)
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
        ctrl.send_signal(signal.SIGTERM)
        try:
            ctrl.wait(5)
        except subprocess.TimeoutExpired:
            ctrl.kill()
        ctrl_log.close()
        log.close()
    if args.progress:
        sys.stderr.write("\n")
    ls = link.link_status
    lat = np.array(lat) if lat else np.zeros(1)
    transport = {
        "transport": "lcm", "mode": "realtime" if args.realtime else "lockstep", "cycles": N,
        "round_trips_per_s": round(N / wall, 1),
        "latency_us_p50": round(float(np.percentile(lat, 50)), 1),
        "latency_us_p99": round(float(np.percentile(lat, 99)), 1),
        "latency_us_max": round(float(lat.max()), 1),
        "rejected": int(ls.rx_bad_decode + ls.rx_bad_dof + ls.rx_stale + ls.rx_bad_frame) if ls else None,
        "rejected_by_reason": {"decode": ls.rx_bad_decode, "n_dof": ls.rx_bad_dof, "stale_or_repeated": ls.rx_stale,
                               "frame": ls.rx_bad_frame} if ls else None,
        "controller_faults": int(ls.ctrl_faults) if ls else None,
        "timeouts": int(ls.timeouts) if ls else None,
        "deadline_misses": misses,
        "state_resends": resends,
        "states_lost_on_purpose": lost,
        "random_faults_injected": random_counts,
        "controller_cycle_ns_max": int(ls.cycle_ns_max) if ls else None,
        "log_events": log.events,
        "lcm_url": args.lcm_url,
        "network_namespace": in_netns(),
    }
    (out / "transport.json").write_text(json.dumps(transport, indent=2) + "\n")
    finish(out, alg, sc, args)
    print(json.dumps(transport, indent=2))
    return 0


RANDOM_KINDS = ("drop", "duplicate", "stale", "truncate", "corrupt", "overlong", "nan", "spike")
FAULTS = ("drop", "duplicate", "stale", "truncate", "corrupt", "overlong", "nan", "pause", "restart",
          "spike", "freeze", "bias", "delay", "plant_restart")


def parse_faults(specs) -> dict:
    """['drop@100', 'pause@300:250'] -> {100: ('drop', 0), 300: ('pause', 250)}"""
    out = {}
    for spec in specs:
        try:
            kind, rest = spec.split("@")
            cyc, _, arg = rest.partition(":")
            if kind not in FAULTS:
                raise ValueError
            out[int(cyc)] = (kind, float(arg) if arg else 0.0)
        except ValueError:
            raise SystemExit(f"error: --fault {spec!r}: KIND@CYCLE[:ARG] with KIND one of {', '.join(FAULTS)}")
    return out


def finish(out: pathlib.Path, alg: int, sc: dict, args) -> None:
    """metrics.json and the figures, from the log, as `make run` does."""
    if getattr(args, "no_metrics", False):
        return
    L = logs.read(out / f"algorithm_{alg}.lcmlog", prefix=args.prefix)
    fill = bool(getattr(args, "realtime", False))   # real time: a cycle the controller never saw holds the last command
    if any(f.startswith("plant_restart") for f in getattr(args, "fault", [])):
        # two runs in one log (the wire's cycle counter started over): no scenario metrics
        (out / "metrics.json").write_text(json.dumps({"note": "plant restarted mid-run: two runs in one log"}) + "\n")
        return
    m = metrics.compute(L, sc["run"]["dt"], fill)
    (out / "metrics.json").write_text(json.dumps({f"algorithm_{alg}": m}, indent=2) + "\n")
    if not args.no_figures:
        figures.paper_figures(out, {alg: metrics.series(L, fill)})


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--transport", choices=("lcm", "can"), default="lcm")
    ap.add_argument("--realtime", action="store_true", help="1 kHz wall clock instead of lockstep")
    ap.add_argument("--scenario", default=str(S.PAPER))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default=None)
    ap.add_argument("--cycles", type=int, default=None, help="run only this many cycles")
    ap.add_argument("--lcm-url", default=LCM_URL)
    ap.add_argument("--prefix", default="DUALARM_")
    ap.add_argument("--timeout-ms", type=int, default=100, help="the controller's safe-state timeout")
    ap.add_argument("--resend-ms", type=float, default=20.0, help="lockstep: re-send a state after this wait")
    ap.add_argument("--give-up-s", type=float, default=10.0)
    ap.add_argument("--keep-waiting", action="store_true", help="keep waiting if the controller exits")
    ap.add_argument("--no-netns", action="store_true", help="use the host network as it is")
    ap.add_argument("--can-interface", default="slcan", help="python-can interface (slcan: the controller's pseudo-terminals)")
    ap.add_argument("--can-channels", default="can0,can1", help="channels of buses a and b for other interfaces")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--no-metrics", action="store_true", help="skip metrics.json (long soak runs: millions of events)")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--loss", type=float, default=0.0, help="drop this fraction of the state messages (LCM)")
    ap.add_argument("--loss-seed", type=int, default=7)
    ap.add_argument("--random-faults", type=float, default=0.0,
                    help="lockstep: inject one of " + ", ".join(RANDOM_KINDS) + " in this fraction of the cycles")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@CYCLE[:ARG]",
                    help="inject a fault (lockstep): " + ", ".join(FAULTS) +
                         "; pause:MS, restart:MS, spike:NEWTONS, freeze:CYCLES, bias:NEWTONS")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = str(ROOT / "runs" / f"hil-{args.transport}")
    if args.transport == "lcm" and not args.no_netns and not in_netns():
        if shutil.which("unshare") is None:
            print("error: unshare not found; run with --no-netns on a host where multicast is safe", file=sys.stderr)
            return 2
        env = dict(os.environ, **{NETNS_ENV: "1"})
        return subprocess.run(netns_argv([sys.executable, "-m", "dualarm_vdc.hil", *argv]), env=env).returncode
    try:
        sc = S.load(args.scenario, args.sets)
    except S.ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.transport == "can":
        from .hil_can import run_can
        return run_can(args, sc)
    return run(args, sc)


if __name__ == "__main__":
    sys.exit(main())
