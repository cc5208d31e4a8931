"""Processor-in-the-loop: the controller image
(firmware/targets/common/main_pil.c) closes the loop in QEMU against the CAN
plant host of `make hil-can`, over two UARTs carrying the DBC's two buses as
slcan text: the MPS2 boards' CMSDK UARTs, or the STM32F405's USART1/USART2.

    dualarm-vdc pil [--target cortex-m4|cortex-m7|stm32f405] [--cycles N] [--out DIR]
                              [--tick] [--set KEY=VALUE ...]

Steps: build the image; start QEMU (-icount shift=0: one instruction per ns of
virtual time, so the image's counter counts instructions: SysTick on MPS2,
40 a tick; TIM5 on the STM32F405, 1 a tick) with a pseudo-terminal per UART;
write a new device key into a copy of the image (board.py); send the
controller's parameter file over bus a as the board takes it (a maintenance
request, then the set signed under that key in PARAM_DATA / PARAM_END,
docs/targets.md) and read the image's answer (PARAM_ACK, and the reason as
PARAM_MSG text when it refuses); run the CAN plant host in lockstep on the two
pseudo-terminals; read the image's per-cycle instruction counts (control law,
link) from its semihosting output, and its DIAG and LINK messages from the
host file it writes over semihosting (pil_diag.bin), which join the log as
`make hil-can`'s controller log does; write metrics.json and the figures from
that log; run the same cycles with the POSIX controller (the host's float
build) and compare every command and the metrics. Writes DIR/timing.json.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import select
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import tty

import types

import numpy as np

from . import board
from .timing import float_in_image
from ..core import logs, version
from ..core.params import name_parameter
from ..model import scenario as S
from ..jobs.hil_setup import finish, merge_logs, write_params
from ..core.lib import load
from ..core.paths import ROOT

TARGETS = {"cortex-m4": {"board": "mps2-an386", "cpu": "cortex-m4", "dir": "cortex-m"},
           "cortex-m7": {"board": "mps2-an500", "cpu": "cortex-m7", "dir": "cortex-m"},
           "stm32f405": {"board": "netduinoplus2", "cpu": None, "dir": "stm32f405"},
           # the Cortex-M3 with no FPU: the fixed-point build (Q31.32, the planar3 preset, docs/fixed-point.md),
           # against the host's fixed-point controller process (vdc_ctrl_app_q3)
           "cortex-m3": {"board": "mps2-an385", "cpu": "cortex-m3", "dir": "cortex-m", "scalar": "fixed",
                         "make": ["SCALAR=fixed", "PRESET=planar3"], "out": "cortex-m3-fixed-pil"}}
PREFIX = "DUALARM_"
# metrics that are the image's own by nature, not the law's: the POSIX controller's wall time per cycle
# against the image's virtual nanoseconds (instructions); every other metric must be equal
OWN_METRICS = {"controller_cycle_ns_median"}
BUDGET = ROOT / "firmware" / "targets" / "cortex-m" / "pil_budget.json"


class PilError(RuntimeError):
    pass


def build(target: str, tick: bool = False) -> pathlib.Path:
    t = TARGETS[target]
    out = ROOT / "build" / "fw" / t.get("out", target)
    if tick and t["dir"] != "stm32f405":
        raise PilError("--tick: the cycle tick (TIM2) is the STM32F405 port's")
    goal = "pil-tick" if tick else "pil"
    r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware" / "targets" / t["dir"]),
                        f"BOARD={t['board']}", f"OUT={out}", *t.get("make", []), goal], capture_output=True, text=True)
    if r.returncode != 0:
        raise PilError(f"building the {target} PIL image failed:\n{r.stdout}{r.stderr}")
    return out / ("pil_tick.elf" if tick else "pil.elf")


def provisioned(target: str, out: pathlib.Path, tick: bool = False, key: bytes | None = None) -> tuple[pathlib.Path, bytes]:
    """The PIL image with a device key in its .device_key section (board.provision): a new random key for the
    run unless one is given, kept in out/device.key (mode 0600). Returns the image and the key."""
    image = build(target, tick)
    out.mkdir(parents=True, exist_ok=True)
    kf = out / "device.key"
    kf.unlink(missing_ok=True)
    if key is None:
        key = board.new_key(kf)
    else:
        kf.write_bytes(key)
    elf = out / f"{image.stem}_provisioned.elf"
    board.provision(image, key, elf)
    return elf, key


class Qemu:
    """The image in QEMU with a pseudo-terminal per UART; its console lines collected."""

    def __init__(self, target: str, image: pathlib.Path, cwd: pathlib.Path, qmp: pathlib.Path | None = None,
                 preload=()):
        """qmp: a QMP socket to stop QEMU and read its memory (power cuts); preload: (file, address) pairs
        loaded into memory before the image runs (a board's flash as a power cut left it)."""
        t = TARGETS[target]
        extra = ["-qmp", f"unix:{qmp},server=on,wait=off"] if qmp is not None else []
        for f, addr in preload:
            extra += ["-device", f"loader,file={f},addr={addr:#x},force-raw=on"]
        cmd = ["qemu-system-arm", "-M", t["board"], *(["-cpu", t["cpu"]] if t["cpu"] else []), "-nographic",
               "-monitor", "none", *extra,
               "-chardev", "pty,id=a", "-serial", "chardev:a", "-chardev", "pty,id=b", "-serial", "chardev:b",
               "-semihosting-config", "enable=on,target=native", "-icount", "shift=0,align=off", "-kernel", str(image)]
        # cwd: where the image's semihosting file (pil_diag.bin) lands
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=cwd)
        self.lines: list[str] = []
        self.ptys: dict[str, str] = {}
        t0 = time.time()
        while len(self.ptys) < 2:
            line = self.p.stdout.readline()
            if not line:
                raise PilError(f"QEMU exited before it opened its serial ports: {''.join(self.lines)[-500:]}")
            self.lines.append(line)
            m = re.search(r"(/dev/pts/\d+) \(label (\w)\)", line)
            if m:
                self.ptys[m.group(2)] = m.group(1)
            if time.time() - t0 > 30:
                raise PilError("QEMU opened no serial ports within 30 s")
        self.th = threading.Thread(target=self._read, daemon=True)
        self.th.start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.append(line)

    def wait_for(self, text: str, timeout: float = 30.0):
        t0 = time.time()
        while not any(text in ln for ln in self.lines):
            if time.time() - t0 > timeout or self.p.poll() is not None:
                raise PilError(f"the image did not say {text!r}: {''.join(self.lines)[-500:]}")
            time.sleep(0.01)

    def stop(self):
        self.p.kill()
        self.p.wait()


class Qmp:
    """QEMU's machine protocol on a unix socket: stop the machine, save its memory."""

    def __init__(self, path: pathlib.Path, timeout: float = 10.0):
        import json
        import socket
        self._json = json
        t0 = time.time()
        while True:
            try:
                self.s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                self.s.connect(str(path))
                break
            except OSError:
                self.s.close()
                if time.time() - t0 > timeout:
                    raise PilError(f"no QMP socket at {path} within {timeout:g} s")
                time.sleep(0.02)
        self.f = self.s.makefile("rw")
        self.f.readline()           # the greeting
        self.cmd("qmp_capabilities")

    def cmd(self, name: str, **args):
        self.f.write(self._json.dumps({"execute": name, **({"arguments": args} if args else {})}) + "\n")
        self.f.flush()
        while True:
            line = self.f.readline()
            if not line:
                raise PilError(f"QMP closed during {name}")
            m = self._json.loads(line)
            if "return" in m:
                return m["return"]
            if "error" in m:
                raise PilError(f"QMP {name}: {m['error']}")

    def word(self, addr: int) -> int:
        """One 32-bit word of guest memory, read while the machine runs (the monitor's xp)."""
        r = self.cmd("human-monitor-command", **{"command-line": f"xp /1wx {addr:#x}"})
        return int(r.split(":")[1].split()[0], 16)

    def close(self):
        self.s.close()


def exchange(q: Qemu, lines: str, timeout: float = 60.0) -> dict:
    """slcan lines onto bus a; the image's answer to the last of them: {code, detail, message, ...} (the first
    PARAM_ACK, with the PARAM_MSG text that follows it when it carries a reason), or code None when none came."""
    fd = os.open(q.ptys["a"], os.O_RDWR | os.O_NOCTTY)
    fdb = os.open(q.ptys["b"], os.O_RDWR | os.O_NOCTTY)
    try:
        tty.setraw(fd)
        tty.setraw(fdb)           # host ptys must be raw (or QEMU's serial echoes and translates)
        t0 = time.time()
        data = lines.encode()
        os.write(fd, data)
        acc = ""
        ack = re.compile(rf"t{board.ID_PARAM_ACK:03X}8([0-9A-F]{{16}})\r")
        msgs = re.compile(rf"t{board.ID_PARAM_MSG:03X}8([0-9A-F]{{16}})\r")
        while True:
            m = ack.search(acc)
            if m and int(m.group(1)[:2], 16) in (0, 7, 10):
                break               # accepted, granted, left: no reason follows
            if m and b"\0" in b"".join(bytes.fromhex(x) for x in msgs.findall(acc[m.end():])):
                break               # refused, and the reason complete (up to its NUL)
            r, _, _ = select.select([fd], [], [], max(0.0, timeout - (time.time() - t0)))
            chunk = os.read(fd, 4096) if r else b""
            if not chunk:             # the time is up, or QEMU is gone (its pseudo-terminal reads as ended)
                if m:
                    break
                why = f"no answer within {timeout:g} s" if not r else "the link closed (QEMU ended)"
                return {"code": None, "message": why, "seconds": round(time.time() - t0, 3)}
            acc += chunk.decode(errors="replace")
        d = bytes.fromhex(m.group(1))
        msg = b"".join(bytes.fromhex(x) for x in msgs.findall(acc[m.end():]))
        return {"code": d[0], "detail": int.from_bytes(d[1:3], "little", signed=True),
                "message": msg.split(b"\0")[0].decode(errors="replace") or board.CODES.get(d[0], "?"),
                "seconds": round(time.time() - t0, 3), "bytes": len(data)}
    finally:
        os.close(fd)
        os.close(fdb)


def send_params(q: Qemu, data: bytes, key: bytes, version: int = 1, timeout: float = 60.0) -> dict:
    """The parameter file over bus a as the board takes it: a maintenance request, then the file signed under
    the device key with this version. Returns the image's answer to the set (or to the request, if refused)."""
    m = exchange(q, board.maint_line(True), timeout)
    if m["code"] != 7:
        return m
    return exchange(q, board.set_lines(board.sign(data, key, version)), timeout)


def hil_can(out: pathlib.Path, cycles: int, sets, channels: str | None, resend_ms: float = 20.0, extra=()) -> None:
    cmd = [sys.executable, "-m", "dualarm_vdc.jobs.hil", "--transport", "can", "--cycles", str(cycles), "--out", str(out),
           "--no-figures", "--quiet", "--resend-ms", f"{resend_ms:g}", *sum((["--set", s] for s in sets), []), *extra]
    if channels:
        cmd.append("--no-metrics")    # the image's DIAG joins the log afterwards (diag_log); then the metrics
    if channels:
        cmd += ["--external-controller", "--can-channels", channels, "--give-up-s", "30"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True,
                       text=True, timeout=3600)
    if r.returncode != 0:
        raise PilError(f"the CAN plant host failed ({r.returncode}): {r.stderr[-800:]}")


def dist(x: np.ndarray, cycles: np.ndarray) -> dict:
    i = int(np.argmax(x))
    return {"mean": round(float(x.mean()), 1), "p99": float(np.percentile(x, 99)), "max": int(x.max()),
            "max_cycle": int(cycles[i])}


def diag_log(out: pathlib.Path, log: pathlib.Path, C: dict) -> dict:
    """The image's DIAG and LINK records (pil_diag.bin: kind 'D' or 'L', 0, length u16 LE, the lcm-gen encoding)
    as an LCM log beside the run's (out/controller_diag.lcmlog), each event stamped with the log time of the
    plant's COMMAND event of its cycle, then merged into the run's log, as `make hil-can` merges the POSIX
    controller's. C: the run's COMMAND channel (logs.read). Returns the counts."""
    import lcm
    ty = logs.types()
    diagnostics_t, link_status_t = ty["DIAG"], ty["LINK"]
    raw = (out / "pil_diag.bin").read_bytes() if (out / "pil_diag.bin").exists() else b""
    stamp = {}
    for c, ts in zip(C["cycle"], C["_log_utime"]):
        stamp.setdefault(int(c), int(ts))
    path = out / "controller_diag.lcmlog"
    w = lcm.EventLog(str(path), "w", overwrite=True)
    n = {"D": 0, "L": 0, "bad": 0, "unstamped": 0}
    i = 0
    last_ts = 0
    while i + 4 <= len(raw):
        kind, ln = chr(raw[i]), int.from_bytes(raw[i + 2:i + 4], "little")
        body = raw[i + 4:i + 4 + ln]
        i += 4 + ln
        if kind not in "DL" or len(body) != ln:
            n["bad"] += 1
            continue
        msg = (diagnostics_t if kind == "D" else link_status_t).decode(body)
        cyc = int(msg.cycle)
        ts = stamp.get(cyc)
        if ts is None:
            n["unstamped"] += 1
            ts = last_ts
        last_ts = ts
        w.write_event(ts, PREFIX + ("DIAG" if kind == "D" else "LINK"), body)
        n[kind] += 1
    if i != len(raw):
        n["bad"] += 1     # a torn last record (QEMU killed mid-write)
    w.close()
    merge_logs(log, path)
    return {"diag": n["D"], "link": n["L"], "bad_records": n["bad"], "unstamped": n["unstamped"]}


INJECT_PER_CYCLE = 16


def scalar_sets(target: str, sets=()) -> list[str]:
    """The scenario's overrides for a target: a fixed-point image's run compares with the host's fixed-point
    controller (run.controller_scalar = fixed), unless the overrides choose already."""
    sets = list(sets)
    if TARGETS[target].get("scalar") == "fixed" and not any(s.startswith("run.controller_scalar=") for s in sets):
        sets.append("run.controller_scalar=fixed")
    return sets


def params_file(path: pathlib.Path, sets=(), scalar: str = "float") -> bytes:
    """The parameter file of the scenario's first algorithm (with `sets`: KEY=VALUE overrides) for the image of
    `scalar`, written at path; its bytes. fixed: written by the double planar3 build, range-checked by it
    (vdc_ctrl_init: the parameter table's ranges) and converted to Q31.32 (core/qreal.py, scalar code 0x108), as the
    host's fixed-point controller process takes it."""
    sc = S.load(sets=list(sets))
    path.parent.mkdir(parents=True, exist_ok=True)
    if scalar == "fixed":
        from ..core import qreal
        d3 = load("d3")
        cp = S.ctrl_params(d3, sc, sc["run"]["algorithms"][0])
        c = d3.new("vdc_ctrl_t")
        st = d3.lib.vdc_ctrl_init(cp, c, d3.ffi.new("vdc_real *"))
        if st != 0:
            name = d3.ffi.string(c.param_error).decode() if c.param_error != d3.ffi.NULL else None
            raise PilError(f"the parameters are refused by the double planar3 build: {d3.status_str(st)}"
                           + (f": {name} must lie in [{c.param_lo:g}, {c.param_hi:g}]" if name else ""))
        write_params(path, d3, qreal.to_q(d3, cp, "vdc_ctrl_params_t"))
    else:
        vdc = load("f")
        write_params(path, vdc, S.ctrl_params(vdc, sc, sc["run"]["algorithms"][0]))
    return path.read_bytes()


def closed_loop(target: str, cycles: int, out: pathlib.Path, sets=(), faults=(), injects=(), at_boot=None,
                version: int = 1, resend_ms: float = 20.0, stop_pid: bool = False, key: bytes | None = None,
                preload=(), from_store: bool = False, dump: bool = False, tick: bool = False) -> dict:
    """The image in QEMU closing the loop in lockstep with the CAN plant host, for the fault and parameter-path
    cases: the scenario with `sets`, dp_hil faults (`faults`: KIND@CYCLE[:ARG]; with stop_pid the sigstop fault
    stops QEMU's process), another node's frames on bus a (`injects`: (cycle, slcan text)). at_boot(q, key, data):
    called once the image is up and before the run's own set (version `version`) goes in, for exchanges at boot.
    preload: (file, address) pairs in memory at boot (board_store: the record store as a run left it);
    from_store: the image runs the set it booted from its store (it must say "BOOT set version"), none is sent;
    dump: the store's sectors read from QEMU's memory at the end of the run (QMP), into out/store.bin.
    tick: the STM32F405 image that runs the law at TIM2's tick.
    Returns {log, commands (the log's COMMAND channel), diag, answers (the cycles of the image's T lines), boot
    (what at_boot returned), ack, key, data, console, store (the dumped bytes, or None), wall_s (the closed loop's
    wall time)}."""
    out.mkdir(parents=True, exist_ok=True)
    sets = scalar_sets(target, sets)
    scalar = TARGETS[target].get("scalar", "float")
    # the file the image takes: the float controller's (the plant host's too), or the fixed-point one's
    data = params_file(out / ("ctrl_params_q3.bin" if scalar == "fixed" else "ctrl_params.bin"), sets, scalar)
    alg = S.load(sets=list(sets))["run"]["algorithms"][0]
    (out / "pil_diag.bin").unlink(missing_ok=True)
    image, key = provisioned(target, out, tick, key=key)
    extra = [*sum((["--fault", f] for f in faults), [])]
    n_file = 0
    for k, text in injects:
        # INJECT_PER_CYCLE lines a cycle from k on: what the pseudo-terminal takes between two states, so that
        # the plant host's bounded transmit queue loses none of them
        lines = [ln + "\r" for ln in text.split("\r") if ln]
        for j in range(0, len(lines), INJECT_PER_CYCLE):
            f = out / f"inject{n_file}.slcan"
            f.write_text("".join(lines[j:j + INJECT_PER_CYCLE]))
            extra += ["--inject", f"{k + j // INJECT_PER_CYCLE}:{f}"]
            n_file += 1
    sock = pathlib.Path(tempfile.mkdtemp(prefix="pilqmp")) / "q" if dump else None
    q = Qemu(target, image, out, qmp=sock, preload=preload)
    boot = None
    store = None
    try:
        q.wait_for("PIL ready")
        if at_boot is not None:
            boot = at_boot(q, key, data)
        if from_store:
            if not any(ln.startswith("BOOT set version") for ln in q.lines):
                raise PilError(f"the image did not boot a set from its store: {''.join(q.lines)[-400:]}")
            ack = {"code": 0, "message": "from the store"}
        else:
            ack = send_params(q, data, key, version)
        if ack["code"] != 0:
            raise PilError(f"the image refused the parameters: {name_parameter(ack['message'])}")
        if stop_pid:
            extra += ["--stop-pid", str(q.p.pid)]
        t0 = time.time()
        hil_can(out, cycles, sets, f"{q.ptys['a']},{q.ptys['b']}", resend_ms, extra=extra)
        wall = time.time() - t0
        if dump:
            store = dump_store(sock, target, out / "store.bin")
    finally:
        q.stop()
        if sock is not None:
            shutil.rmtree(sock.parent, ignore_errors=True)
    log = out / f"algorithm_{alg}.lcmlog"
    A = logs.read(log, channels=["COMMAND"])["COMMAND"]
    counts = diag_log(out, log, A)
    answers = [int(ln.split()[1]) for ln in q.lines if len(ln.split()) == 5 and ln.split()[0] == "T"]
    return {"log": log, "image": image, "commands": A, "diag": counts, "answers": answers, "boot": boot, "ack": ack, "key": key,
            "data": data, "console": list(q.lines), "store": store, "wall_s": wall}


def dump_store(sock, target: str, path: pathlib.Path) -> bytes:
    """QEMU stopped where it is (QMP stop: no instruction after it runs) and the record store's two sectors
    saved from its memory: a power cut's flash, as the next boot finds it. sock: the QMP socket's path, or an
    open Qmp (closed here)."""
    addr, size = board.STORE[target]
    qm = sock if isinstance(sock, Qmp) else Qmp(sock)
    try:
        qm.cmd("stop")
        path.unlink(missing_ok=True)
        qm.cmd("pmemsave", val=addr, size=2 * size, filename=str(path.resolve()))
    finally:
        qm.close()
    return path.read_bytes()


def stalled(target: str, cycles: int, out: pathlib.Path, k: int, ms: float, resend_ms: float = 20.0) -> dict:
    """The image in QEMU, with QEMU's process itself stopped (SIGSTOP) for `ms` ms of wall time at cycle k
    and then continued (dp_hil's sigstop fault on --stop-pid), in a lockstep run: the plant holds still while
    it waits and re-sends the state of cycle k every resend_ms, so the image's UART has every copy queued when
    it resumes. The image's DIAG records say how often the law ran on each cycle (one per law run; an answer to
    a re-sent state has none)."""
    return closed_loop(target, cycles, out, faults=[f"sigstop@{k}:{ms:g}"], resend_ms=resend_ms, stop_pid=True)


def image_counts(lines, per_tick: int) -> dict:
    """The image's counts from its T lines (T cycle law link resent, in ticks): the first answer to each cycle
    (a re-sent state is answered again without the law); the link's work on the host's re-sent states is apart,
    summed over every answer."""
    seen, law, link, cyc, resent, again = set(), [], [], [], 0, 0
    for ln in lines:
        f = ln.split()
        if len(f) != 5 or f[0] != "T":
            continue
        resent += int(f[4]) * per_tick
        if int(f[1]) in seen:
            again += 1
            continue
        seen.add(int(f[1]))
        cyc.append(int(f[1]))
        law.append(int(f[2]) * per_tick)
        link.append(int(f[3]) * per_tick)
    return {"cycles": np.array(cyc), "law": np.array(law), "link": np.array(link), "resent": resent, "again": again}


def against_host(out: pathlib.Path, cycles: int, sets, alg: int, A: dict) -> dict:
    """The host's build of the image's scalar on the same cycles (out/host: the float controller process, or with
    run.controller_scalar = fixed the fixed-point one), every command and metric compared with the image's (A:
    the image run's COMMAND channel)."""
    ref = out / "host"
    hil_can(ref, cycles, sets, None)
    B = logs.read(ref / f"algorithm_{alg}.lcmlog", channels=["COMMAND"])["COMMAND"]

    def first(c):
        _, i = np.unique(c["cycle"], return_index=True)
        return {k: v[i] for k, v in c.items()}
    A, B = first(A), first(B)
    n = min(len(A["cycle"]), len(B["cycle"]))
    same = np.all(A["tau"][:n] == B["tau"][:n], axis=(1, 2)) & (A["cycle"][:n] == B["cycle"][:n])
    mine = json.loads((out / "metrics.json").read_text())[f"algorithm_{alg}"]
    theirs = json.loads((ref / "metrics.json").read_text())[f"algorithm_{alg}"]
    differing = sorted(k for k in set(mine) | set(theirs) if k not in OWN_METRICS and mine.get(k) != theirs.get(k))
    return {"metrics_differing_from_host": differing, "metrics_not_compared": sorted(OWN_METRICS),
            "commands_compared": int(n), "commands_differing_from_host": int(np.count_nonzero(~same)),
            "first_differing_cycle": int(A["cycle"][:n][~same][0]) if (~same).any() else None}


def over_budget(doc: dict, budget: dict) -> list[str]:
    """The in-loop budget's entries the run exceeds."""
    over = []
    for key, val in (("law_mean", doc["instructions_per_cycle"]["mean"]),
                     ("law_max", doc["instructions_per_cycle"]["max"]),
                     ("link_mean", doc["link_instructions_per_cycle"]["mean"]),
                     ("link_p99", doc["link_instructions_per_cycle"]["p99"])):
        if budget.get(key) is not None and val > budget[key]:
            over.append(f"{key} {val} > {budget[key]}")
    return over


TIMING_NOTE = ("instructions: QEMU -icount shift=0 counts one per ns of virtual time; the image's ticks x "
               "instructions_per_tick (SysTick on MPS2: 40; TIM5 on the STM32F405: 1). Control law: app_run_pending "
               "(vdc_ctrl_step and the core around it); link: slcan line parsing, frame-set assembly (CRC, alive, "
               "SNA), command encoding and formatting, not the waits on the UART; the link's work on the host's "
               "re-sent states (frames of the cycle answered last, and the answers again) is "
               "link_resent_instructions, apart from the cycles' (how often the host re-sends depends on its "
               "timing, not on the image)")


def run(target: str, cycles: int, out: pathlib.Path, sets=(), tick: bool = False, figures: bool = True,
        resend_ms: float = 20.0) -> dict:
    """`dualarm-vdc pil`: the closed loop on the image, its cycle cost from the image's counter, every command
    compared with the host's float build, and the budget; out/timing.json."""
    sets = scalar_sets(target, sets)
    sc = S.load(sets=list(sets))
    alg = sc["run"]["algorithms"][0]
    r = closed_loop(target, cycles, out, sets, resend_ms=resend_ms, tick=tick)
    head = {ln.split()[0]: ln.split()[1] for ln in r["console"] if len(ln.split()) == 2 and ln.split()[0] in
            ("COUNTER", "INSNS_PER_TICK", "CLOCK", "SYSCLK_HZ", "MODE")}
    per_tick = int(head.get("INSNS_PER_TICK", "0"))
    if per_tick <= 0:
        raise PilError(f"the image's counter ({head.get('COUNTER')}) does not count instructions in QEMU")
    c = image_counts(r["console"], per_tick)
    stack = [int(ln.split()[1]) for ln in r["console"] if ln.startswith("STACK ")]
    finish(out, alg, sc, types.SimpleNamespace(prefix=PREFIX, no_metrics=False, no_figures=not figures,
                                               realtime=False, fault=[]))
    doc = {
        "target": target, "board": TARGETS[target]["board"], "cycles": int(len(c["cycles"])),
        "scalar": TARGETS[target].get("scalar", "float"),
        "float_in_image": float_in_image(r["image"]),
        "mode": head.get("MODE"), "counter": head.get("COUNTER"), "instructions_per_tick": per_tick,
        "clock": head.get("CLOCK"), "sysclk_hz": int(head["SYSCLK_HZ"]) if "SYSCLK_HZ" in head else None,
        **against_host(out, cycles, sets, alg, r["commands"]),
        "diag_records": r["diag"],
        "instructions_per_cycle": dist(c["law"], c["cycles"]),
        "link_instructions_per_cycle": dist(c["link"], c["cycles"]),
        "link_resent_instructions": c["resent"], "answers_to_resent_states": c["again"],
        "cycles_per_s_wall": round(len(c["cycles"]) / r["wall_s"], 1), "wall_s": round(r["wall_s"], 2),
        "stack_bytes": max(stack) if stack else None,
        "stack_note": "high-water mark of the painted stack, read every 1000 cycles (None: a run under 1000 cycles)",
        "parameters": r["ack"],
        "note": TIMING_NOTE,
    }
    doc["budget"] = json.loads(BUDGET.read_text())[target + ("-tick" if tick else "")]
    doc["over_budget"] = over_budget(doc, doc["budget"])
    (out / "timing.json").write_text(json.dumps(version.stamp(doc), indent=2) + "\n")
    return doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", choices=sorted(TARGETS), default="cortex-m4",
                    help="the image: Cortex-M4F (mps2-an386), Cortex-M7 (mps2-an500), the STM32F405 port (netduinoplus2) "
                         "or the fixed-point build on the Cortex-M3 with no FPU (mps2-an385)")
    ap.add_argument("--cycles", type=int, default=10000, help="closed-loop cycles")
    ap.add_argument("--out", default=None, help="output directory (default: runs/pil/TARGET)")
    ap.add_argument("--tick", action="store_true", help="STM32F405: the law at TIM2's 1 kHz tick (real-time mode)")
    ap.add_argument("--no-figures", action="store_true", help="write no figures")
    S.add_set_option(ap)
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out) if a.out else ROOT / "runs" / "pil" / (a.target + ("-tick" if a.tick else ""))
    try:
        doc = run(a.target, a.cycles, out, a.sets, a.tick, not a.no_figures)
    except PilError as e:
        print(f"pil: {e}", file=sys.stderr)
        return 1
    print(json.dumps({k: doc[k] for k in ("target", "mode", "cycles", "commands_differing_from_host",
                                          "metrics_differing_from_host",
                                          "instructions_per_cycle", "link_instructions_per_cycle",
                                          "cycles_per_s_wall")}, indent=1))
    for o in doc["over_budget"]:
        print(f"pil: {a.target}: over the in-loop budget: {o}", file=sys.stderr)
    if doc["commands_differing_from_host"]:
        print(f"pil: {a.target}: {doc['commands_differing_from_host']} commands differ from the host's, the first at "
              f"cycle {doc['first_differing_cycle']}", file=sys.stderr)
    if doc["metrics_differing_from_host"]:
        print(f"pil: {a.target}: metrics differ from the host's: {', '.join(doc['metrics_differing_from_host'])}",
              file=sys.stderr)
    fl = doc["float_in_image"]
    has_float = doc["scalar"] == "fixed" and (fl["soft_float_call_sites"] or fl["vfp_instructions"])
    if has_float:
        print(f"pil: {a.target}: the fixed-point image holds floating point: {fl}", file=sys.stderr)
    ok = (doc["commands_differing_from_host"] == 0 and not doc["over_budget"] and not doc["metrics_differing_from_host"]
          and not has_float)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
