"""The kernel's scheduler trace of a real-time run, and what each late cycle waited for.

`KernelTrace` records, through tracefs (root only), every context switch, every wake-up and every work item a
kernel worker starts, on CLOCK_MONOTONIC: the clock `dp_hil` stamps its per-cycle trace with (`DP_HIL_TRACE`,
its 9th column the time the state went out [ns]). `late_cycles` then takes every cycle whose answer came later
than a bound, or not at all, and looks at that cycle's window (state out -> answer in, or the 1 ms deadline):

- the threads on the path of a cycle: the plant host (`dp_hil`), the controller (`vdc_ctrl_app`), the kernel's
  unbound workers (`kworker/u*`, which move a pseudo-terminal's bytes to its reader: `flush_to_ldisc`) and the
  soft-interrupt threads (`ksoftirqd/*`, loopback UDP);
- each time one of them was woken and not yet running, the processes that ran on its CPU meanwhile;
- the cause of the cycle: the process that held the CPU longest while a path thread waited for it, when those
  waits add up to at least a quarter of the window; otherwise the controller's own work if it ran for more than
  half of the window; otherwise "unattributed".
"""
from __future__ import annotations

import bisect
import collections
import os
import pathlib
import re
import shutil

import numpy as np

TRACEFS = pathlib.Path("/sys/kernel/tracing")
EVENTS = ("sched:sched_switch", "sched:sched_wakeup", "workqueue:workqueue_execute_start")
PATH_COMMS = ("dp_hil", "vdc_ctrl_app")
PATH_PREFIXES = ("kworker/u", "ksoftirqd/")

_LINE = re.compile(r"^\s*(.+)-(\d+)\s+\[(\d+)\]\s+\S+\s+(\d+\.\d+): (\w+): (.*)$")
_SWITCH = re.compile(r"prev_comm=(.*) prev_pid=(\d+) prev_prio=(\d+) prev_state=\S+ ==> "
                     r"next_comm=(.*) next_pid=(\d+) next_prio=(\d+)")
_WAKE = re.compile(r"comm=(.*) pid=(\d+) prio=(\d+) target_cpu=(\d+)")


def on_path(comm: str) -> bool:
    return comm in PATH_COMMS or comm.startswith(PATH_PREFIXES)


def available() -> tuple[bool, str]:
    """Whether this process can record a trace, and why not."""
    if not TRACEFS.joinpath("trace").exists():
        if TRACEFS.is_dir():
            import subprocess
            subprocess.run(["mount", "-t", "tracefs", "nodev", str(TRACEFS)], capture_output=True)
        if not TRACEFS.joinpath("trace").exists():
            return False, f"no tracefs at {TRACEFS}"
    try:
        with open(TRACEFS / "tracing_on", "r+"):
            pass
    except OSError as e:
        return False, f"tracefs not writable ({e.strerror})"
    return True, ""


class KernelTrace:
    """Context manager: the scheduler trace while the block runs, copied to `out`; tracefs's settings are
    restored after."""

    def __init__(self, out: pathlib.Path, buffer_kb: int = 250_000):
        self.out, self.buffer_kb = pathlib.Path(out), buffer_kb
        self.overrun = 0
        self._saved: dict[str, str] = {}

    def _w(self, name: str, value: str, append: bool = False) -> None:
        # os.open: tracefs files do not seek, and Python's append mode seeks to the end
        fd = os.open(TRACEFS / name, os.O_WRONLY | (os.O_APPEND if append else os.O_TRUNC))
        try:
            os.write(fd, value.encode() or b"\n")
        finally:
            os.close(fd)

    def __enter__(self) -> "KernelTrace":
        for name in ("trace_clock", "buffer_size_kb", "set_event", "tracing_on"):
            self._saved[name] = (TRACEFS / name).read_text()
        self._w("tracing_on", "0")
        self._w("trace_clock", "mono")
        self._w("buffer_size_kb", str(self.buffer_kb))
        self._w("set_event", "")
        for e in EVENTS:
            self._w("set_event", e, append=True)
        self._w("trace", "")
        self._w("tracing_on", "1")
        return self

    def __exit__(self, *exc) -> None:
        self._w("tracing_on", "0")
        for stats in sorted(TRACEFS.glob("per_cpu/cpu*/stats")):
            for line in stats.read_text().splitlines():
                if line.startswith("overrun:"):
                    self.overrun += int(line.split()[1])
        self.out.parent.mkdir(parents=True, exist_ok=True)
        with open(TRACEFS / "trace") as src, open(self.out, "w") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)
        self._w("trace", "")
        clock = re.search(r"\[(\w+)\]", self._saved["trace_clock"])
        self._w("trace_clock", clock.group(1) if clock else "local")
        self._w("set_event", "")
        for e in self._saved["set_event"].split():
            self._w("set_event", e, append=True)
        self._w("buffer_size_kb", self._saved["buffer_size_kb"].split()[0])
        self._w("tracing_on", self._saved["tracing_on"].strip())


class Sched:
    """Per-CPU run intervals and the path threads' waits for a CPU, from a trace file."""

    def __init__(self, path: pathlib.Path):
        self.events = 0
        runs: dict[int, list] = collections.defaultdict(list)   # cpu -> [(start, end, comm, prio)]
        current: dict[int, tuple] = {}                          # cpu -> (start, comm, prio)
        woken: dict[int, tuple] = {}                            # pid -> (t, cpu, comm)
        self.waits: list[tuple] = []                            # (t_wake, t_run, cpu, comm)
        with open(path) as f:
            for line in f:
                m = _LINE.match(line)
                if not m:
                    continue
                self.events += 1
                t, ev, rest = float(m.group(4)), m.group(5), m.group(6)
                if ev == "sched_wakeup":
                    w = _WAKE.match(rest)
                    if w and on_path(w.group(1)) and int(w.group(2)) not in woken:
                        woken[int(w.group(2))] = (t, int(w.group(4)), w.group(1))
                elif ev == "sched_switch":
                    s = _SWITCH.match(rest)
                    if not s:
                        continue
                    cpu = int(m.group(3))
                    if cpu in current:
                        t0, comm, prio = current[cpu]
                        runs[cpu].append((t0, t, comm, prio))
                    current[cpu] = (t, s.group(4), int(s.group(6)))
                    pid = int(s.group(5))
                    if pid in woken:
                        tw, wcpu, comm = woken.pop(pid)
                        self.waits.append((tw, t, wcpu, comm))
        self.runs = {cpu: sorted(r) for cpu, r in runs.items()}
        self._starts = {cpu: [r[0] for r in rs] for cpu, rs in self.runs.items()}
        self.waits.sort()
        self._wait_starts = [w[0] for w in self.waits]

    def ran(self, cpu: int, a: float, b: float) -> dict[tuple, float]:
        """Seconds each (comm, prio) ran on `cpu` within [a, b]."""
        out: dict[tuple, float] = collections.defaultdict(float)
        rs, starts = self.runs.get(cpu, []), self._starts.get(cpu, [])
        i = max(0, bisect.bisect_right(starts, a) - 1)
        while i < len(rs) and rs[i][0] < b:
            s, e, comm, prio = rs[i]
            ov = min(e, b) - max(s, a)
            if ov > 0:
                out[(comm, prio)] += ov
            i += 1
        return out

    def window(self, a: float, b: float) -> dict:
        """What happened in [a, b]: the path threads' waits for a CPU [s], who held those CPUs meanwhile, and how
        long the controller ran."""
        waited, blocked = 0.0, collections.defaultdict(float)
        i = max(0, bisect.bisect_left(self._wait_starts, a - 0.05))
        while i < len(self.waits) and self.waits[i][0] < b:
            tw, tr, cpu, _ = self.waits[i]
            lo, hi = max(tw, a), min(tr, b)
            if hi > lo:
                waited += hi - lo
                for (comm, prio), s in self.ran(cpu, lo, hi).items():
                    if not comm.startswith("swapper") and not on_path(comm):
                        blocked[(comm, prio)] += s
            i += 1
        ctrl = sum(s for cpu in self.runs for (comm, _), s in self.ran(cpu, a, b).items() if comm == "vdc_ctrl_app")
        return {"waited": waited, "blocked": dict(blocked), "controller": ctrl}


def cause_of(w: dict, span: float) -> str:
    if w["blocked"] and w["waited"] >= 0.25 * span:
        (comm, prio), _ = max(w["blocked"].items(), key=lambda kv: kv[1])
        return f"{comm} (prio {prio})"
    if w["controller"] > 0.5 * span:
        return "the controller's own work"
    return "unattributed"


def late_cycles(kernel_trace: pathlib.Path, cycle_trace: pathlib.Path, late_us: float, overrun: int = 0,
                excerpt: pathlib.Path | None = None, period_us: float = 1000.0) -> dict:
    """Every cycle of `cycle_trace` (DP_HIL_TRACE) answered later than `late_us` or missed, but for those whose
    state was lost or faulted on purpose (counted apart), with its cause from
    `kernel_trace`; the path threads' waits for a CPU over the whole run; the kernel trace lines of the five
    latest cycles' windows into `excerpt`."""
    sched = Sched(kernel_trace)
    ct = np.loadtxt(cycle_trace, ndmin=2)
    if ct.shape[1] < 9:
        raise ValueError(f"{cycle_trace}: no send time column (an older dp_hil)")
    k, lat, misses, t_sent = ct[:, 0].astype(int), ct[:, 3], ct[:, 4].astype(int), ct[:, 8] * 1e-9
    on_purpose = ct[:, 9] > 0 if ct.shape[1] > 9 else np.zeros(len(k), bool)
    missed = np.diff(np.concatenate(([0], misses))) > 0
    late = []
    for i in np.nonzero((missed | (lat > late_us)) & ~on_purpose)[0]:
        if k[i] == 0:
            continue
        span = period_us * 1e-6 if missed[i] else lat[i] * 1e-6
        w = sched.window(t_sent[i], t_sent[i] + span)
        late.append({"cycle": int(k[i]), "missed": bool(missed[i]), "latency_us": None if missed[i] else
                     round(float(lat[i]), 1), "cause": cause_of(w, span), "waited_us": round(w["waited"] * 1e6, 1),
                     "controller_us": round(w["controller"] * 1e6, 1),
                     "blocked_by_us": {f"{c} (prio {p})": round(s * 1e6, 1) for (c, p), s in
                                       sorted(w["blocked"].items(), key=lambda kv: -kv[1])[:4]},
                     "_window": (t_sent[i], t_sent[i] + span)})
    causes = collections.Counter(x["cause"] for x in late)
    causes_missed = collections.Counter(x["cause"] for x in late if x["missed"])
    waits = np.array([(tr - tw) * 1e6 for tw, tr, _, _ in sched.waits]) if sched.waits else np.zeros(1)
    worst = sorted(late, key=lambda x: (not x["missed"], -(x["latency_us"] or 0.0)))[:10]
    if excerpt is not None:
        spans = [x["_window"] for x in worst[:5]]
        with open(kernel_trace) as src, open(excerpt, "w") as dst:
            for line in src:
                m = _LINE.match(line)
                if m and any(a - 2e-4 <= float(m.group(4)) <= b for a, b in spans):
                    dst.write(line)
    for x in late:
        x.pop("_window")
    return {"events": sched.events, "overrun": overrun, "late_threshold_us": round(late_us, 1),
            "late_cycles": len(late), "missed_cycles": int((missed & ~on_purpose).sum()),
            "missed_on_purpose": int((missed & on_purpose).sum()),
            "causes": [{"cause": c, "late_cycles": n, "missed_cycles": causes_missed.get(c, 0)}
                       for c, n in causes.most_common()],
            "path_wait_us": {"n": int(len(sched.waits)), "p50": round(float(np.percentile(waits, 50)), 1),
                             "p99": round(float(np.percentile(waits, 99)), 1),
                             "p999": round(float(np.percentile(waits, 99.9)), 1), "max": round(float(waits.max()), 1)},
            "worst": worst}


def summary(kt: dict, what: str = "late") -> str:
    """One line: how many cycles were late (what="late": over the threshold or missed) or missed (what="missed"),
    and their causes, most cycles first."""
    if what == "missed":
        causes = sorted((c for c in kt["causes"] if c["missed_cycles"]), key=lambda c: -c["missed_cycles"])
        parts = ", ".join(f"{c['cause']} {c['missed_cycles']}" for c in causes)
        return f"{kt['missed_cycles']} cycles missed (not counting states lost on purpose): {parts or 'none'}"
    parts = ", ".join(f"{c['cause']} {c['late_cycles']}" + (f" ({c['missed_cycles']} missed)" if c["missed_cycles"]
                                                            else "") for c in kt["causes"])
    return f"{kt['late_cycles']} cycles over {kt['late_threshold_us']:g} us or missed: {parts or 'none'}"