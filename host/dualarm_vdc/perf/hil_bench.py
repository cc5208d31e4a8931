"""`make hil-bench`: the host-in-the-loop plant host measured on this machine
-> runs/hil-bench/bench.json.

- lockstep cycles/s over LCM and over CAN-slcan (median of --repeats runs of
  --cycles cycles);
- the LCM transport's own floor: a bare two-process ping-pong (no plant, no
  controller, no log);
- real time at 1 kHz over both transports for --seconds (SOAK_SECONDS): the
  deadline misses and the latency (state sent -> command in) p50 / p99 /
  p99.9 / max, and, measured by the same process under the same scheduling
  just before, the machine's floor: an empty loop with absolute deadlines,
  its wake-ups later than one period ("misses") and its lateness p99.9.

- the goals, each computed from the same run (`goals` in bench.json):
  real-time misses <= 2 x the floor's + 10 per 100k and latency p99.9 <=
  1.5 x the floor's, on each transport; LCM lockstep >= 0.9 x the bare
  liblcm ping-pong;
- the CPU time the hypervisor took from this VM while each real-time run
  ran (the steal column of /proc/stat);
- with --kernel-trace (on by default where tracefs is writable), the kernel's
  scheduler trace of each real-time run: every cycle answered later than the
  latency goal's bound, or missed, with what its path waited for
  (`dualarm_vdc.perf.ktrace`; `kernel_trace` in bench.json).

    dualarm-vdc hil-bench [--cycles 10000] [--repeats 3] [--seconds 60] [--floor-seconds 30]
                                    [--kernel-trace auto|on|off] [--keep-kernel-trace]
    dualarm-vdc hil-bench --doc-from runs/hil-bench/bench.json   # -> docs/hil-bench-results.md
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

from . import ktrace
from ..jobs.hil_setup import LCM_URL, netns_argv
from ..core.paths import ROOT, native as build_dir

OUT = ROOT / "runs" / "hil-bench"
DOC = ROOT / "docs" / "hil-bench-results.md"
ENV = dict(os.environ)


def hil(transport: str, out: pathlib.Path, *extra: str, env: dict | None = None) -> dict:
    cmd = [sys.executable, "-m", "dualarm_vdc.jobs.hil", "--transport", transport, "--out", str(out), "--no-figures",
           "--no-metrics", "--quiet", *extra]
    r = subprocess.run(cmd, env=env or ENV, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-2000:]}")
    return json.loads((out / "transport.json").read_text())


def lockstep(transport: str, cycles: int, repeats: int) -> dict:
    rates = []
    for i in range(repeats):
        t = hil(transport, OUT / f"{transport}-lockstep", "--cycles", str(cycles))
        rates.append(t["round_trips_per_s"])
    return {"median": round(statistics.median(rates), 1), "runs": rates, "cycles": cycles}


def lcm_floor(n: int) -> dict:
    pp = str(build_dir() / "lcm_pingpong")
    script = f"{pp} echo '{LCM_URL}' & P=$!; {pp} ping '{LCM_URL}' {n} 300; kill $P"
    r = subprocess.run(netns_argv(["sh", "-c", script]), capture_output=True, text=True, timeout=300)
    rate, p50, p99 = (float(x) for x in r.stdout.split()[:3])
    return {"round_trips_per_s": rate, "round_trip_us_p50": p50, "round_trip_us_p99": p99, "round_trips": n,
            "message_bytes": 300}


def cpu_times() -> dict:
    """The summed CPU times of /proc/stat [jiffies]: user ... steal (steal: time the hypervisor ran another guest
    while this VM had work), and the jiffy length [s]."""
    f = pathlib.Path("/proc/stat").read_text().splitlines()[0].split()
    names = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")
    return {"jiffies": dict(zip(names, (int(x) for x in f[1:9]))), "hz": os.sysconf("SC_CLK_TCK")}


def steal_between(a: dict, b: dict, seconds: float) -> dict:
    d = {k: b["jiffies"][k] - a["jiffies"][k] for k in a["jiffies"]}
    total = max(1, sum(d.values()))
    return {"steal_ms": round(d["steal"] * 1000.0 / a["hz"], 1),
            "steal_ms_per_s": round(d["steal"] * 1000.0 / a["hz"] / max(seconds, 1e-9), 2),
            "steal_share": round(d["steal"] / total, 5)}


def latency_figure(transport: str, cycle_trace: pathlib.Path, r: dict, path: pathlib.Path) -> pathlib.Path | None:
    """The real-time run's latency histogram (state sent -> command in, every cycle of the plant host's cycle
    trace, DP_HIL_TRACE) and its wake-up lateness, with the machine's floor beside them: the empty loop's
    wake-up lateness, measured just before (its p50, p99, p99.9 and max: the floor keeps no samples). None
    when the run wrote no trace."""
    if not cycle_trace.is_file():
        return None
    a = np.loadtxt(cycle_trace, ndmin=2)
    if a.size == 0:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    lat, wake = a[1:, 3], a[1:, 1]          # the first cycle (the start) is not a real-time one
    fl = r.get("floor_lateness_us") or {}
    top = max(float(lat.max()), float(wake.max()), float(fl.get("max") or 0.0))
    bins = np.linspace(0.0, top * 1.02 + 1.0, 120)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    ax[0].hist(lat, bins=bins, color="C0", label=f"latency, {len(lat):,} cycles")
    ax[1].hist(wake, bins=bins, color="C2", label="the run's wake-up lateness")
    for a_ in ax:
        for q, ls in (("p50", "-"), ("p99", "--"), ("p999", "-."), ("max", ":")):
            if fl.get(q) is not None:
                a_.axvline(fl[q], color="k", ls=ls, lw=1.0, label=f"floor {q}: {fl[q]:.0f} us")
        a_.set_yscale("log")
        a_.set_xlabel("[us]")
        a_.grid(alpha=0.3)
        a_.legend(fontsize=8)
    ax[0].set_ylabel("cycles")
    ax[0].set_title(f"{transport}: state sent -> command in (p99.9 {r['latency_us_p999']:.0f} us)")
    ax[1].set_title(f"wake-up lateness (the floor: {fl.get('n', r.get('floor_cycles'))} cycles of an empty loop)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def realtime(transport: str, seconds: float, floor_seconds: float, trace: bool = False, keep_trace: bool = False) -> dict:
    cycles, floor_cycles = int(seconds * 1000), int(floor_seconds * 1000)
    out = OUT / f"{transport}-realtime"
    out.mkdir(parents=True, exist_ok=True)
    cycle_trace, kernel_trace = out / "cycles.txt", out / "kernel_trace.txt"
    argv = (transport, out, "--realtime", "--cycles", str(cycles), "--floor-cycles", str(floor_cycles), "--floor-load",
            "--set", f"run.duration={max(seconds, 10.0)}")
    c0, w0 = cpu_times(), time.time()
    env = dict(ENV, DP_HIL_TRACE=str(cycle_trace))     # the cycle trace: the latency histogram, the kernel trace's key
    if trace:
        with ktrace.KernelTrace(kernel_trace) as kt:
            t = hil(*argv, env=env)
    else:
        t = hil(*argv, env=env)
    r_steal = steal_between(c0, cpu_times(), time.time() - w0)
    fl = t.get("floor", {})
    r = {k: t[k] for k in ("cycles", "deadline_misses", "latency_us_p50", "latency_us_p99", "latency_us_p999",
                           "latency_us_max", "sched_fifo", "mlockall", "floor_deadline_misses", "floor_latency_us_p999")}
    r["late_commands"] = t.get("late_commands")
    r["wake_lateness_us"] = t["wake_lateness_us"]
    r["floor_cycles"] = fl.get("cycles")
    r["floor_lateness_us"] = fl.get("lateness_us")
    r["scheduling"] = t["scheduling"]
    r["controller_timeouts"] = t.get("timeouts")
    r["completed"] = t["completed"]
    per100k = lambda m, c: round(m * 1e5 / max(1, c), 2)   # noqa: E731
    r["misses_per_100k"] = per100k(t["deadline_misses"], t["cycles"])
    r["floor_misses_per_100k"] = per100k(fl.get("misses", 0), fl.get("cycles", 1))
    fb = t.get("floor_loaded", {})
    r["floor_loaded"] = {"cycles": fb.get("cycles"), "misses": fb.get("misses"),
                         "misses_per_100k": per100k(fb.get("misses", 0), fb.get("cycles", 1)),
                         "lateness_us": fb.get("lateness_us"), "involuntary_switches": fb.get("involuntary_switches")}
    # the host's own share: what it adds above the machine's floor
    r["host_share"] = {
        "misses_per_100k_above_floor": round(r["misses_per_100k"] - r["floor_misses_per_100k"], 2),
        "latency_us_p999_above_floor": round(t["latency_us_p999"] - t["floor_latency_us_p999"], 1),
    }
    r["hypervisor_steal"] = r_steal
    fig = latency_figure(transport, cycle_trace, r, out / "latency.png")
    r["latency_figure"] = str(fig) if fig else None
    if trace:
        r["kernel_trace"] = ktrace.late_cycles(kernel_trace, cycle_trace, 1.5 * t["floor_latency_us_p999"],
                                               overrun=kt.overrun, excerpt=out / "kernel_trace_late.txt")
        if not keep_trace:
            kernel_trace.unlink()
    return r


def goals(res: dict) -> list[dict]:
    """The real-time and lockstep goals, each with its measured value, its bound and whether it is met, from the
    figures of one run."""
    out = []
    for tr in ("lcm", "can"):
        rt = res.get(tr, {}).get("realtime")
        if not rt:
            continue
        bound = 2.0 * rt["floor_misses_per_100k"] + 10.0
        out.append({"goal": f"{tr}: real-time misses per 100k <= 2 x floor + 10", "value": rt["misses_per_100k"],
                    "bound": round(bound, 2), "met": rt["misses_per_100k"] <= bound})
        bound = 1.5 * rt["floor_latency_us_p999"]
        out.append({"goal": f"{tr}: latency p99.9 [us] <= 1.5 x floor", "value": rt["latency_us_p999"],
                    "bound": round(bound, 1), "met": rt["latency_us_p999"] <= bound})
        if "kernel_trace" in rt:   # a goal missed: its measured cause, from the run's scheduler trace
            for g, what in zip(out[-2:], ("missed", "late")):
                if not g["met"]:
                    g["cause"] = ktrace.summary(rt["kernel_trace"], what)
    lcm = res.get("lcm", {})
    if "transport_floor" in lcm and "lockstep_cycles_per_s" in lcm:
        bound = 0.9 * lcm["transport_floor"]["round_trips_per_s"]
        out.append({"goal": "lcm: lockstep cycles/s >= 0.9 x liblcm ping-pong", "value": lcm["lockstep_cycles_per_s"],
                    "bound": round(bound, 1), "met": lcm["lockstep_cycles_per_s"] >= bound})
    return out


def _n(v, nd=0) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    return f"{v:,.{nd}f}" if isinstance(v, float) and nd else f"{round(v):,}" if isinstance(v, (int, float)) else str(v)


def results_doc(res: dict, source: str) -> str:
    """The bench's figures and goals as markdown, every number from `res` (a bench.json)."""
    L, C = res["lcm"], res["can"]
    rows = [("lockstep, C++ host (`dp_hil`) [cycles/s, median]", lambda t: _n(t["lockstep_cycles_per_s"])),
            ("real time: cycles", lambda t: _n(t["realtime"]["cycles"])),
            ("real time: deadline misses (per 100k)",
             lambda t: f'{_n(t["realtime"]["deadline_misses"])} ({_n(t["realtime"]["misses_per_100k"], 1)})'),
            ("the floor: wake-ups > 1 ms late (per 100k)",
             lambda t: f'{_n(t["realtime"]["floor_deadline_misses"])} of {_n(t["realtime"]["floor_cycles"])} '
                       f'({_n(t["realtime"]["floor_misses_per_100k"], 1)})'),
            ("latency p50 / p99 / p99.9 / max [us]",
             lambda t: " / ".join(_n(t["realtime"][k]) for k in ("latency_us_p50", "latency_us_p99", "latency_us_p999",
                                                                  "latency_us_max"))),
            ("the floor's wake-up lateness p99.9 [us]", lambda t: _n(t["realtime"]["floor_latency_us_p999"])),
            ("hypervisor steal during the run [ms] (share of CPU time)",
             lambda t: (f'{_n(t["realtime"]["hypervisor_steal"]["steal_ms"], 1)} '
                        f'({100 * t["realtime"]["hypervisor_steal"]["steal_share"]:.2f} %)')
             if "hypervisor_steal" in t["realtime"] else "-"),
            ("SCHED_FIFO / mlockall granted", lambda t: f'{t["realtime"]["sched_fifo"]} / {t["realtime"]["mlockall"]}')]
    out = ["# `make hil-bench`: measured", "",
           f"Generated by `dualarm-vdc hil-bench --doc-from {source}` from one run of `make hil-bench` "
           f"({_n(res.get('seconds'))} s on {res.get('machine', {}).get('uname', '?')}, "
           f"{res.get('machine', {}).get('cpus', '?')} CPUs). What the figures mean: `docs/hil.md`.", "",
           "| | LCM | CAN (slcan) |", "| --- | --- | --- |"]
    out += [f"| {name} | {f(L)} | {f(C)} |" for name, f in rows]
    tf = L.get("transport_floor", {})
    out += ["", f"The bare liblcm ping-pong in the same run (two processes, {_n(tf.get('message_bytes'))} B, no plant): "
            f"{_n(tf.get('round_trips_per_s'))} round trips/s.", "", "## The goals", "",
            "| goal | measured | bound | met |", "| --- | --- | --- | --- |"]
    gs = res.get("goals", goals(res))
    out += [f"| {g['goal']} | {_n(g['value'], 1)} | {_n(g['bound'], 1)} | {'yes' if g['met'] else '**no**'} |"
            for g in gs]
    missed = [g for g in gs if not g["met"]]
    if missed:
        out += ["", "The cause of each goal not met, from the run's own scheduler trace (next section):", ""]
        out += [f"- {g['goal']}: {g.get('cause', 'no kernel trace was recorded')}" for g in missed]
    traced = [(name, res[tr]["realtime"]["kernel_trace"]) for tr, name in (("lcm", "LCM"), ("can", "CAN"))
              if "kernel_trace" in res.get(tr, {}).get("realtime", {})]
    if traced:
        out += ["", "## Late cycles and what they waited for", "",
                "Every real-time cycle answered later than the latency goal's bound, or not by its deadline, "
                "with its cause from the kernel's scheduler trace of the same run (`dualarm_vdc.perf.ktrace`): the "
                "process that held the CPU longest while a thread on the cycle's path (the plant host, the "
                "controller, the kernel workers that move a pseudo-terminal's bytes, the soft-interrupt threads) "
                "was woken and waiting for it. prio is the kernel's: 120 is nice 0, 110 nice -10, below 100 real "
                "time.", ""]
        for name, kt in traced:
            pw = kt["path_wait_us"]
            out += [f"**{name}**: {_n(kt['late_cycles'])} cycles over {_n(kt['late_threshold_us'], 1)} us, "
                    f"{_n(kt['missed_cycles'])} of them missed (and {_n(kt.get('missed_on_purpose', 0))} states lost on "
                    f"purpose, not counted here); {_n(kt['events'])} trace events "
                    f"({_n(kt['overrun'])} lost). The path's threads were woken {_n(pw['n'])} times and waited for "
                    f"a CPU p50 / p99 / p99.9 {_n(pw['p50'], 1)} / {_n(pw['p99'], 1)} / {_n(pw['p999'], 1)} us.", "",
                    "| cause | late cycles | of them missed |", "| --- | --- | --- |"]
            out += [f"| {c['cause']} | {_n(c['late_cycles'])} | {_n(c['missed_cycles'])} |" for c in kt["causes"]]
            out += [""]
        out.pop()
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=10000, help="lockstep cycles per run")
    ap.add_argument("--repeats", type=int, default=3, help="lockstep runs per transport")
    ap.add_argument("--seconds", type=float, default=60.0, help="length of each real-time run")
    ap.add_argument("--floor-seconds", type=float, default=30.0, help="length of each floor measurement")
    ap.add_argument("--kernel-trace", choices=("auto", "on", "off"), default="auto",
                    help="record the kernel's scheduler trace of each real-time run and the cause of each late cycle "
                         "(auto: where tracefs is writable)")
    ap.add_argument("--keep-kernel-trace", action="store_true",
                    help="keep the whole trace (runs/hil-bench/<transport>-realtime/kernel_trace.txt, ~100 MB)")
    ap.add_argument("--doc-from", metavar="BENCH_JSON", default=None,
                    help=f"only write {DOC.relative_to(ROOT)} from this bench.json (a make hil-bench run's)")
    a = ap.parse_args(argv)
    if a.doc_from:
        src = pathlib.Path(a.doc_from)
        try:
            res = json.loads(src.read_text())
        except (OSError, ValueError) as e:
            ap.error(f"--doc-from {src}: {e}")
        try:
            shown = src.resolve().relative_to(ROOT)
        except ValueError:
            shown = src
        res["goals"] = goals(res)   # computed again from the run's figures, by the current rules
        DOC.write_text(results_doc(res, str(shown)))
        print(f"written: {DOC}")
        return 0
    trace = False
    if a.kernel_trace != "off":
        trace, why = ktrace.available()
        if not trace:
            if a.kernel_trace == "on":
                ap.error(f"--kernel-trace on: {why}")
            print(f"hil-bench: no kernel trace ({why})", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    res: dict = {}
    for tr in ("lcm", "can"):
        print(f"hil-bench: {tr} lockstep ...", flush=True)
        cpp = lockstep(tr, a.cycles, a.repeats)
        res[tr] = {"lockstep_cycles_per_s": cpp["median"], "lockstep_runs": cpp["runs"]}
    print("hil-bench: lcm ping-pong floor ...", flush=True)
    res["lcm"]["transport_floor"] = lcm_floor(max(2000, a.cycles))
    for tr in ("lcm", "can"):
        print(f"hil-bench: {tr} real time, {a.seconds:g} s (floor {a.floor_seconds:g} s first) ...", flush=True)
        res[tr]["realtime"] = realtime(tr, a.seconds, a.floor_seconds, trace, a.keep_kernel_trace)
    res["machine"] = {"uname": subprocess.run(["uname", "-srm"], capture_output=True, text=True).stdout.strip(),
                      "cpus": os.cpu_count()}
    res["seconds"] = round(time.time() - t0, 1)
    res["goals"] = goals(res)
    (OUT / "bench.json").write_text(json.dumps(res, indent=2) + "\n")
    (OUT / "results.md").write_text(results_doc(res, str((OUT / "bench.json").relative_to(ROOT))))
    print(f"{'':26s}{'lcm':>14s}{'can':>14s}")
    rows = [("lockstep cycles/s (C++)", lambda t: t["lockstep_cycles_per_s"]),
            ("real time: cycles", lambda t: t["realtime"]["cycles"]),
            ("  deadline misses", lambda t: t["realtime"]["deadline_misses"]),
            ("  floor misses", lambda t: f'{t["realtime"]["floor_deadline_misses"]} / {t["realtime"]["floor_cycles"]}'),
            ("  latency p50 [us]", lambda t: t["realtime"]["latency_us_p50"]),
            ("  latency p99.9 [us]", lambda t: t["realtime"]["latency_us_p999"]),
            ("  floor p99.9 [us]", lambda t: t["realtime"]["floor_latency_us_p999"]),
            ("  latency max [us]", lambda t: t["realtime"]["latency_us_max"])]
    for name, f in rows:
        print(f"{name:26s}{str(f(res['lcm'])):>14s}{str(f(res['can'])):>14s}")
    print(f"LCM ping-pong floor: {res['lcm']['transport_floor']['round_trips_per_s']:.0f} round trips/s")
    for g in res["goals"]:
        print(f"goal {'met    ' if g['met'] else 'NOT met'}  {g['goal']}: {g['value']} (bound {g['bound']})")
        if "cause" in g:
            print(f"    cause: {g['cause']}")
    print(f"written: {OUT / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
