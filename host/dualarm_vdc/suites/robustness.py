"""`make robustness`: fault injection over LCM and CAN, a SIGKILL of the host
mid-run, fuzzing (60 s per target), the sanitizer builds, the static
analysers and the real-time soak, summarised in runs/robustness/report.json.

    dualarm-vdc robustness [--fuzz-seconds 60] [--soak-seconds 600] [--skip soak,fuzz,...]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np

from ..core import logs
from ..verify import truth
from ..jobs.hil_setup import APP_ERR_TIMEOUT, hil_process as hil
from ..core.lib import load as _load
from ..core.paths import ROOT

OUT = ROOT / "runs" / "robustness"
ENV = dict(os.environ)
PY = sys.executable




def first(ch, cycle, key):
    idx = [i for i, c in enumerate(ch["cycle"]) if c == cycle]
    return [ch[key][i] for i in idx]


def link_at(lk, cycle):
    i = [j for j, c in enumerate(lk["cycle"]) if c == cycle][-1]
    return {k: (v[i].item() if hasattr(v[i], "item") else v[i]) for k, v in lk.items() if not k.startswith("_")}


def lcm_faults() -> dict:
    vdc = _load("f").lib   # the statuses by name
    faults = ["drop@100", "duplicate@150", "stale@200", "truncate@250", "corrupt@300", "overlong@320", "nan@350",
              "pause@400:300", "restart@600:200"]
    out = OUT / "faults-lcm"
    rc, _, err = hil("lcm", out, 800, faults)
    if rc != 0:
        return {f: {"pass": False, "reported": err[-500:]} for f in faults}
    L = logs.read(out / "algorithm_1.lcmlog")
    st, cm, lk = L["STATE"], L["COMMAND"], L["LINK"]
    complete = bool(np.array_equal(np.unique(L["TRUTH"]["cycle"]), np.arange(800)))
    res = {}
    d = lambda a, b, k: link_at(lk, b)[k] - link_at(lk, a)[k]  # noqa: E731
    res["drop@100"] = {"pass": len(first(st, 100, "cycle")) == 2 and 100 in set(cm["cycle"]),
                       "reported": "state re-sent after 20 ms; command for cycle 100 arrived"}
    n150 = len(first(cm, 150, "cycle"))
    # the copy is counted when it is read: with cycle 150's answer, or in the wake-up that also brings 151
    res["duplicate@150"] = {"pass": d(149, 151, "rx_stale") == 1 and n150 in (1, 2),
                            "reported": f"rx_stale +{d(149, 151, 'rx_stale')}, the command sent "
                                        f"{'twice' if n150 == 2 else 'once (both copies came in one wake-up)'}"}
    res["stale@200"] = {"pass": d(199, 200, "rx_stale") == 1, "reported": f"rx_stale +{d(199, 200, 'rx_stale')}"}
    res["truncate/corrupt/overlong@250-320"] = {"pass": d(249, 320, "rx_bad_decode") == 3 and
                                                L["_undecodable"].get("STATE") == 3,
                                                "reported": f"rx_bad_decode +{d(249, 320, 'rx_bad_decode')}"}
    s350 = first(cm, 350, "status")[0]
    res["nan@350"] = {"pass": s350 == vdc.VDC_ERR_INPUT_NONFINITE and first(cm, 350, "bad_index")[0] == 1 and first(cm, 351, "status")[0] == 0,
                      "reported": f"status {s350} (VDC_ERR_INPUT_NONFINITE), bad_index {first(cm, 350, 'bad_index')[0]}, "
                                  "safe output, next cycle normal"}
    safe = [s for s in first(cm, 399, "status") if s == APP_ERR_TIMEOUT]
    res["pause@400:300"] = {"pass": len(safe) >= 2 and link_at(lk, 400)["timeouts"] == 1 and link_at(lk, 400)["state"] == 0,
                            "reported": f"{len(safe)} safe-state commands (status -100) while the plant stood still, "
                                        "timeouts 1, running again at cycle 400"}
    res["restart@600:200"] = {"pass": link_at(lk, 600)["rx_ok"] == 1 and link_at(lk, 799)["rx_ok"] == 200,
                              "reported": "the new controller process took over at cycle 600"}
    for v in res.values():
        v["pass"] = bool(v["pass"] and complete)
    return res


def plant_restart() -> dict:
    out = OUT / "faults-plant-restart"
    rc, _, err = hil("lcm", out, 1200, ["plant_restart@600"])
    if rc != 0:
        return {"plant_restart@600": {"pass": False, "reported": err[-500:]}}
    L = logs.read(out / "algorithm_1.lcmlog")
    lk = L["LINK"]
    ok = bool(lk["restarts"][-1] == 1 and lk["rx_ok"][-1] == 1200 and
              np.array_equal(L["TRUTH"]["cycle"], np.arange(1200)))
    return {"plant_restart@600": {"pass": ok, "reported": f"controller restarts {int(lk['restarts'][-1])}, "
                                                          f"states accepted {int(lk['rx_ok'][-1])} of 1200"}}


def can_faults() -> dict:
    vdc = _load("f").lib   # the statuses by name
    faults = ["drop@100", "corrupt@200", "stale@300", "duplicate@400", "truncate@420", "nan@450"]
    out = OUT / "faults-can"
    rc, _, err = hil("can", out, 500, faults)
    if rc != 0:
        return {f: {"pass": False, "reported": err[-500:]} for f in faults}
    L = logs.read(out / "algorithm_1.lcmlog", channels=list(logs.CHANNELS) + ["CAN"])
    lk, cm, fr = L["LINK"], L["COMMAND"], L["CAN"]
    complete = bool(np.array_equal(np.unique(L["TRUTH"]["cycle"]), np.arange(500)))
    sent = np.bincount(fr["cycle"][fr["direction"] == 0], minlength=500)
    bad = lambda a, b: link_at(lk, b)["rx_bad_frame"] - link_at(lk, a)["rx_bad_frame"]  # noqa: E731
    res = {
        "drop@100": {"pass": sent[100] >= 16, "reported": f"{sent[100]} frames sent for cycle 100 (the set re-sent)"},
        "corrupt@200": {"pass": bad(199, 200) >= 1 and sent[200] >= 16, "reported": f"rx_bad_frame +{bad(199, 200)} (CRC)"},
        "stale@300": {"pass": bad(299, 300) >= 1, "reported": f"rx_bad_frame +{bad(299, 300)} (alive counter)"},
        "duplicate@400": {"pass": sent[400] >= 16 and 400 in set(cm["cycle"]), "reported": "duplicates absorbed"},
        "truncate@420": {"pass": bad(419, 420) >= 1, "reported": f"rx_bad_frame +{bad(419, 420)} (DLC 6)"},
        "nan@450": {"pass": first(cm, 450, "status")[0] == vdc.VDC_ERR_INPUT_NONFINITE and first(cm, 450, "bad_index")[0] == 1,
                    "reported": f"status {first(cm, 450, 'status')[0]}, bad_index {first(cm, 450, 'bad_index')[0]} "
                                "(sent as signal-not-available)"},
    }
    for v in res.values():
        v["pass"] = bool(v["pass"] and complete)
    return res


def random_faults() -> dict:
    """2 % of 3000 lockstep cycles hit by a random fault of every kind: the run completes, every
    cycle has its ground truth and a command, and the broken messages are all in the log."""
    out = OUT / "faults-random"
    rc, _, err = hil("lcm", out, 3000, [], extra=["--random-faults", "0.02"])
    if rc != 0:
        return {"pass": False, "reported": err[-500:]}
    L = logs.read(out / "algorithm_1.lcmlog")
    t = json.loads((out / "transport.json").read_text())
    ok = bool(np.array_equal(np.unique(L["TRUTH"]["cycle"]), np.arange(3000)) and
              set(range(3000)) <= set(L["COMMAND"]["cycle"].tolist()))
    return {"pass": ok, "injected": t["random_faults_injected"], "undecodable_in_log": L["_undecodable"],
            "controller_rejected": t["rejected_by_reason"], "controller_faults": t["controller_faults"]}


def scenario_fuzz() -> dict:
    """Mutated scenario files (3000) and hostile --set overrides (2000), counted: each loads or raises
    ScenarioError with a message."""
    import tempfile
    from .scenario_fuzz import hostile_overrides, mutated_files
    with tempfile.TemporaryDirectory() as tmp:
        files = mutated_files(3000, 2026, pathlib.Path(tmp))
    sets = hostile_overrides(2000, 7)
    return {"pass": files["escaped"] == 0 and sets["escaped"] == 0,
            "executions": files["executions"] + sets["executions"],
            "crashes": files["escaped"] + sets["escaped"],
            "files": files, "overrides": sets,
            "what": "mutated scenario files and hostile --set overrides: loads or ScenarioError with a message"}


def sigkill_host() -> dict:
    """The plant host killed with SIGKILL mid-run: the log stays readable and
    holds a contiguous prefix of cycles."""
    out = OUT / "sigkill"
    cmd = [PY, "-m", "dualarm_vdc.jobs.hil", "--transport", "lcm", "--out", str(out), "--no-figures", "--cycles", "20000"]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    time.sleep(4.0)
    os.killpg(p.pid, signal.SIGKILL)   # the plant host, its netns wrapper and the controller it started
    p.wait()
    try:
        L = logs.read(out / "algorithm_1.lcmlog")
        cyc = L["TRUTH"]["cycle"]
        ok = len(cyc) > 100 and np.array_equal(cyc, np.arange(len(cyc)))
        return {"pass": bool(ok), "reported": f"log readable after SIGKILL: {len(cyc)} cycles, contiguous; "
                                              f"undecodable tail events: {L['_undecodable']}"}
    except Exception as e:  # noqa: BLE001
        return {"pass": False, "reported": f"log not readable: {e}"}


def fuzz(seconds: int) -> dict:
    r = subprocess.run([str(ROOT / "tools" / "fuzz.sh"), str(seconds)], capture_output=True, text=True, cwd=ROOT)
    rep = json.loads((ROOT / "build" / "fuzz" / "report.json").read_text())
    return {"targets": rep, "pass": r.returncode == 0}


def sanitizers() -> dict:
    r = subprocess.run(["make", "-s", "test-sanitizers"], capture_output=True, text=True, cwd=ROOT)
    tail = (r.stdout + r.stderr).strip().splitlines()[-3:]
    findings = (r.stdout + r.stderr).count("ERROR: AddressSanitizer") + (r.stdout + r.stderr).count("runtime error:")
    return {"pass": r.returncode == 0, "findings": findings, "summary": tail}


def analysers() -> dict:
    r = subprocess.run([PY, str(ROOT / "tools" / "analyze.py")], capture_output=True, text=True, cwd=ROOT)
    return {"pass": r.returncode == 0, "findings": json.loads((ROOT / "build" / "analysis" / "summary.json").read_text()),
            "rationale": "docs/static-analysis.md", "output": r.stdout.strip().splitlines()[:1]}


def scan_soak_log(out: pathlib.Path) -> dict:
    """One pass over a soak's log (millions of events), read with fixed offsets into the fixed-size LCM
    types: the DIAG internal forces, the ground truth the verdict needs, the command statuses, the last
    LINK message."""
    import lcm
    T = logs.types()
    dsize = len(T["DIAG"]().encode())
    # diagnostics_t: fingerprint 8, utime 8, cycle 8, t 4, 3 x 3 floats, then f_int[2][6], f_ext, f_int_d
    off = 8 + 8 + 8 + 4 + 9 * 4
    # ground_truth_t: fingerprint 8, utime 8, cycle 8, t 8, q 14, qd 14, obj_p 3, obj_R 9, obj_v 3, obj_w 3,
    # wrench 12, f_contact 1 (doubles)
    o_qd = 32 + 112
    o_R = o_qd + 112 + 24
    o_v = o_R + 72
    o_W = o_v + 24 + 24
    o_fc = o_W + 96
    # command_t: fingerprint 8, utime 8, cycle 8, tau 14 x 4 floats, status int32
    o_st = 24 + 56
    k = {n: [] for n in ("f_int", "f_int_d", "cycle", "qd", "R", "v", "W", "fc", "cmd_cycle", "cmd_status")}
    lk_last = None
    log = lcm.EventLog(str(out / "algorithm_1.lcmlog"), "r")
    for ev in log:
        ch, b = ev.channel, ev.data
        if ch.endswith("DIAG") and len(b) == dsize:
            k["f_int"].append(np.frombuffer(b, ">f4", 12, off).reshape(2, 6)[:, :2].copy())
            k["f_int_d"].append(np.frombuffer(b, ">f4", 12, off + 2 * 12 * 4).reshape(2, 6)[:, :2].copy())
        elif ch.endswith("TRUTH"):
            k["cycle"].append(int.from_bytes(b[16:24], "big", signed=True))
            k["qd"].append(np.frombuffer(b, ">f8", 14, o_qd))
            k["R"].append(np.frombuffer(b, ">f8", 9, o_R))
            k["v"].append(np.frombuffer(b, ">f8", 3, o_v))
            k["W"].append(np.frombuffer(b, ">f8", 12, o_W))
            k["fc"].append(np.frombuffer(b, ">f8", 1, o_fc)[0])
        elif ch.endswith("COMMAND") and len(b) >= o_st + 4:
            k["cmd_cycle"].append(int.from_bytes(b[16:24], "big", signed=True))
            k["cmd_status"].append(int.from_bytes(b[o_st:o_st + 4], "big", signed=True))
        elif ch.endswith("LINK"):
            lk_last = b
    log.close()
    scan = {n: np.array(v) for n, v in k.items()}
    scan["link_last"] = T["LINK"].decode(lk_last) if lk_last else None
    return scan


def soak_summary(out: pathlib.Path, scan: dict) -> dict:
    """Figures of a soak run from its log (scan_soak_log)."""
    f_int, f_int_d = scan["f_int"], scan["f_int_d"]
    n_truth = len(scan["cycle"])
    gaps = int(np.count_nonzero(np.diff(np.r_[-1, scan["cycle"]]) != 1))
    err = np.abs(f_int - f_int_d)
    _soak_figure(out, f_int, err)
    t = json.loads((out / "transport.json").read_text())
    after = err[1000:] if len(err) > 1000 else err
    over = np.nonzero(after.max(axis=(1, 2)) > SOAK_F_INT_ERROR_MAX)[0]
    ls = scan["link_last"]
    return {
        "cycles": n_truth, "truth_cycles_contiguous": gaps == 0,
        "internal_force_error_max_N_after_1s": float(after.max()),
        "internal_force_error_rms_N": float(np.sqrt(np.mean(after ** 2))),
        "internal_force_error_first_over_cycle": int(over[0]) + (1000 if len(err) > 1000 else 0) if len(over) else None,
        "internal_force_max_N": float(np.linalg.norm(f_int, axis=2).max()),
        "object_grasped": bool(np.linalg.norm(f_int[1000:], axis=2).min() > 10.0),
        "states_lost_on_purpose": t.get("states_lost_on_purpose"), "deadline_misses": t["deadline_misses"],
        "round_trips_per_s": t["round_trips_per_s"], "latency_us_p50": t["latency_us_p50"],
        "latency_us_p99": t["latency_us_p99"], "latency_us_p999": t.get("latency_us_p999"),
        "latency_us_max": t["latency_us_max"], "late_commands": t.get("late_commands"),
        "sched_fifo": t.get("sched_fifo"), "mlockall": t.get("mlockall"), "host": t.get("host"),
        "controller_timeouts": int(ls.timeouts) if ls else None,
        "controller_safety_state": int(ls.state) if ls else None,
        "controller_rx_ok": int(ls.rx_ok) if ls else None,
    }


def _soak_figure(out: pathlib.Path, f_int: np.ndarray, err: np.ndarray) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.arange(len(err)) * 1e-3
    fig, ax = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
    step = max(1, len(err) // 20000)
    for k in range(2):
        ax[0].plot(t[::step], np.linalg.norm(f_int[::step, k], axis=1), lw=0.6, label=f"arm {'ab'[k]}")
        ax[1].plot(t[::step], err[::step, k].max(axis=1), lw=0.6, label=f"arm {'ab'[k]}")
    from ..model import scenario as S
    ax[0].axhline(float(S.load()["safety"]["f_int_max"]), color="r", ls="--", lw=0.8, label="safety bound f_int_max")
    ax[0].set_ylabel("|F_I| filtered [N]")
    ax[1].set_ylabel("max |F_I - F_Id| [N]")
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Soak: real-time HIL over {out.name[5:].upper()}, 1 % of the states lost, sensor noise (every {step}-th sample)")
    fig.tight_layout()
    fig.savefig(out / "soak_internal_force.png", dpi=100)
    plt.close(fig)


SOAK_F_INT_ERROR_MAX = 5.0   # [N] after the first second (the soak's bound)


def soak_truth(scan: dict) -> dict:
    """The soak from the plant's ground truth of every cycle and the commands sent (scan_soak_log). The
    true internal force is the force separation of the true constraint wrenches (truth.internal_force),
    averaged over 20 ms (truth.WINDOW: the rigid grasp's 250 Hz ringing is not what the object feels)."""
    from ..model import scenario as S
    sc = S.load()
    cyc, qd, R, W, fc = scan["cycle"], scan["qd"], scan["R"], scan["W"], scan["fc"]
    cmd_cycle, cmd_status = scan["cmd_cycle"], scan["cmd_status"]
    n = len(sc["arms"]["lengths"])
    fi = truth.internal_force(R, W.reshape(-1, 2, 6), sc)
    fid = np.zeros((len(cyc), 2, 3))
    fid[:] = np.asarray(sc["reference"]["f_int_d"], float)
    err = np.abs(truth.moving_average(fi[:, :, :2]) - fid[:, :, :2]).max(axis=(1, 2))
    qdm = np.abs(qd.reshape(-1, 2, 7)[:, :, :n]).max(axis=(1, 2))
    bad_cmd = cmd_cycle[cmd_status != 0]
    after = cyc >= 1000
    sf = sc["safety"]

    def first_over(mask):
        i = np.flatnonzero(mask)
        return int(cyc[i[0]]) if i.size else None
    return {
        "truth_internal_force_error_max_N_after_1s": float(err[after].max()) if after.any() else None,
        "truth_internal_force_error_first_over_cycle": first_over(after & (err > SOAK_F_INT_ERROR_MAX)),
        "truth_qd_max_rad_s": float(qdm.max()), "qd_limit_rad_s": float(sf["qd_limit"]),
        "truth_qd_first_over_cycle": first_over(qdm > float(sf["qd_limit"])),
        "truth_contact_force_max_N": float(fc.max()), "f_contact_limit_N": float(sf["f_contact_limit"]),
        "truth_contact_first_over_cycle": first_over(fc > float(sf["f_contact_limit"])),
        "commands_with_error_status": int(len(bad_cmd)),
        "first_error_status_cycle": int(bad_cmd.min()) if len(bad_cmd) else None,
    }


def res_verdict(s: dict, scan: dict) -> None:
    """The soak's verdict from the ground truth of every cycle (soak_truth) and every command: the
    ground truth is contiguous; no command carried an error status (any safety trip); no joint over
    its speed limit; the true internal-force error (20 ms average) under 5 N after the first second;
    the true contact force under its limit. Limits are read from the scenario. A failure names its
    first cycle."""
    from ..model import scenario as S
    bound = float(S.load()["safety"]["f_int_max"])
    tt = soak_truth(scan)
    s.update(tt)
    fails = []
    if not s["truth_cycles_contiguous"]:
        fails.append("ground truth not contiguous")
    if tt["commands_with_error_status"]:
        fails.append(f"{tt['commands_with_error_status']} commands with an error status (a safety trip or a rejected "
                     f"input), the first at cycle {tt['first_error_status_cycle']}")
    if tt["truth_qd_first_over_cycle"] is not None:
        fails.append(f"a joint over {tt['qd_limit_rad_s']:g} rad/s at cycle {tt['truth_qd_first_over_cycle']}")
    if tt["truth_internal_force_error_first_over_cycle"] is not None:
        fails.append(f"true internal-force error {tt['truth_internal_force_error_max_N_after_1s']:.1f} N after 1 s, first "
                     f"over {SOAK_F_INT_ERROR_MAX:g} N at cycle {tt['truth_internal_force_error_first_over_cycle']}")
    if tt["truth_contact_first_over_cycle"] is not None:
        fails.append(f"true contact force over {tt['f_contact_limit_N']:g} N at cycle {tt['truth_contact_first_over_cycle']}")
    s["internal_force_bound_N"] = bound
    s["fails"] = fails
    s["pass"] = not fails


SOAK_TRANSPORTS = ("lcm", "can")


def soak(seconds: int, repeats: int = 1, transports=SOAK_TRANSPORTS) -> dict:
    """The real-time soak on the C++ plant host, over LCM and over CAN (slcan), 1 % of the states lost,
    `repeats` times in a row per transport (each judged on its own; the soak passes if every run does)."""
    if repeats > 1:
        runs = [soak_once(seconds, f"-{i + 1}", transports) for i in range(repeats)]
        res = {tr: {"pass": all(r[tr]["pass"] for r in runs), "runs": [r[tr] for r in runs]} for tr in transports}
        res["repeats"] = repeats
        res["pass"] = all(r["pass"] for r in runs)
        return res
    return soak_once(seconds, transports=transports)


def soak_once(seconds: int, suffix: str = "", transports=SOAK_TRANSPORTS) -> dict:
    res = {}
    for tr in transports:
        out = OUT / f"soak-{tr}{suffix}"
        if seconds > 0:
            rc, _, err = hil(tr, out, int(seconds * 1000), [], extra=["--realtime", "--loss", "0.01", "--no-metrics",
                                                                      "--set", f"run.duration={float(max(seconds, 10))}",
                                                                      "--give-up-s", "30", "--quiet"])
            if rc != 0:
                res[tr] = {"pass": False, "reported": err[-500:]}
                continue
        if not (out / "transport.json").exists():
            res[tr] = {"pass": False, "reported": "no soak run"}
            continue
        scan = scan_soak_log(out)
        s = soak_summary(out, scan)
        res_verdict(s, scan)
        res[tr] = s
    res["pass"] = all(v["pass"] for v in res.values() if isinstance(v, dict))
    return res


def safety_matrix(cells: str = "") -> dict:
    """Every safety case (dualarm_vdc/suites/safety_cases.py) over LCM and CAN, in lockstep and in real time, each
    judged from ground truth."""
    from . import safety_cases as SC
    return SC.safety_matrix(cells=SC.parse_cells(cells))


def persistence(kills: int = 1000) -> dict:
    """The A/B store killed with SIGKILL in mid-write `kills` times (dualarm_vdc/suites/persist_kill.py)."""
    from . import persist_kill
    return persist_kill.run(kills=kills)


def stall_cases() -> dict:
    """stall@3000:N for N = 5, 10, 20, 50, 200, lockstep and real time, LCM and CAN."""
    from . import safety_cases as SC
    return SC.stall_cases()


def real_stall_cases() -> dict:
    """The controller process stopped with SIGSTOP for 5 ... 500 ms in real time, over LCM and CAN; QEMU running
    the PIL image stopped the same way, in lockstep."""
    from . import safety_cases as SC
    return SC.real_stall_cases()


def board(targets, parts=("param", "safety", "store")) -> dict:
    """The board: the parameter path's cases and the safety cases on each PIL image (QEMU), and the record
    store's cases."""
    from ..target import board_cases as B
    from . import safety_cases as SC
    pc, sc = {}, {}
    for t in targets:
        if "param" in parts:
            for n, r in B.param_cases(t, OUT / "board").items():
                pc[f"{n}@{t}"] = r
        if "safety" in parts:
            sc.update(SC.pil_safety_cases(OUT / "board", (t,)))
    return {"param_cases": pc, "pil_safety_cases": sc, "parts": list(parts),
            **(flash_store_cases() if "store" in parts else {})}


def flash_store_cases(pil_cuts: int = 20) -> dict:
    """The record store: power cuts at every poll and at 1,000 random polls of saves against the register-level
    fake of the STM32F405's flash controller (test_flash_store, its counts), and on the Cortex-M4F image in
    QEMU (board_store: a reset, a record under another key, the learnt state at rest, real power cuts)."""
    from ..target import board_store
    from ..core.paths import ROOT
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "flash_fake_cuts.json"
    path.unlink(missing_ok=True)
    exe = ROOT / "build" / "host" / "test_flash_store"
    r = subprocess.run([str(exe)], capture_output=True, text=True, env={**os.environ, "FLASH_CUTS_JSON": str(path)})
    fake = json.loads(path.read_text()) if path.exists() else {"cuts": 0, "corrupt_loads": None}
    fake["pass"] = r.returncode == 0 and fake.get("corrupt_loads") == 0
    store = board_store.cases("cortex-m4", OUT / "board-store", cuts=pil_cuts)
    pc = store.get("power_cuts", {})
    corrupt = None if fake.get("corrupt_loads") is None else fake["corrupt_loads"] + pc.get("corrupt_loads", 0)
    return {"flash_power_cuts": fake.get("cuts", 0) + pc.get("cuts", 0), "flash_corrupt_loads": corrupt,
            "flash_fake": fake, "store_cases": {f"{n}@cortex-m4": v for n, v in store.items()}}


def _f(v, nd=2):
    return "-" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))


def _real_stalls_md(rs: dict) -> list[str]:
    """The real stalls: the controller process (or QEMU) stopped with SIGSTOP."""
    out = ["## Real stalls: the controller process stopped with SIGSTOP (`real_stall_cases`)", "",
            "| case | stopped [ms] | states replayed | first law answer, cycles after the SIGCONT | stop | "
            "error while stopped (open loop) [N] | error after [N] | box held | pass |", "|" + " --- |" * 9]
    for n, c in rs.items():
        if "reported" in c:
            out.append(f"| {n} | - | - | - | - | - | - | - | no: {c['reported'][:80]} |")
            continue
        if "law_runs_max_per_cycle" in c:     # the PIL image, lockstep: the plant held still while it waited
            out.append(f"| {n} (lockstep; {c['answers_to_queued_copies_at_k']} queued copies answered without "
                       f"the law) | {_f(c['stopped_ms_measured'], 1)} | {c['law_runs_max_per_cycle'] - 1} | - | "
                       f"{c['stop']} | - | {_f(c['internal_force_error_peak_N'])} | "
                       f"{'yes' if c['object_held'] else 'no'} | {'yes' if c['pass'] else 'no'} |")
            continue
        lag = None if c["first_law_answer_after"] is None else c["first_law_answer_after"] - c["continued_at_cycle"]
        out.append(f"| {n} | {_f(c['stopped_ms_measured'], 1)} | {c['replayed_states']} | {_f(lag)} | {c['stop']} | "
                   f"{_f(c['open_loop_error_peak_N'])} | {_f(c['internal_force_error_peak_N'])} | "
                   f"{'yes' if c['object_held'] else 'no'} | {'yes' if c['pass'] else 'no'} |")
    out.append("")
    return out


def _board_md(b: dict) -> list[str]:
    """The board's cases: the parameter path, the safety cases and the record store on the images."""
    out = ["## The board (`board`): the parameter path, the safety cases and the record store on the PIL "
            "images", "", f"Parts run: {', '.join(b.get('parts', ['param', 'safety', 'store']))}.", ""]
    if b.get("param_cases"):
        out += ["| case | target | when | answers (PARAM_ACK codes) | expected | commands differing | pass |",
                "|" + " --- |" * 7]
        for n, c in b["param_cases"].items():
            out.append(f"| {n.split('@')[0]} | {c.get('target')} | {c.get('when', '-')} | {c.get('answers', c.get('reported'))} | "
                       f"{c.get('expected', '-')} | {_f(c.get('commands_differing'))} | {'yes' if c['pass'] else 'no'} |")
        out.append("")
    if b.get("pil_safety_cases"):
        out += ["| safety case | target | detected (cycles) | stop | box held | pass |", "|" + " --- |" * 6]
        for n, c in b["pil_safety_cases"].items():
            out.append(f"| {n.split('@')[0]} | {c.get('target')} | {_f(c.get('detection_cycles'))} | {c.get('stop')} | "
                       f"{'yes' if c.get('object_held') else 'no'} | {'yes' if c['pass'] else 'no: ' + str(c.get('reported', ''))[:60]} |")
        out.append("")
    if "flash_power_cuts" in b:
        fk = b.get("flash_fake", {})
        sc = b.get("store_cases", {})
        pcut = next((v for k, v in sc.items() if k.startswith("power_cuts")), {})
        out += ["### The record store: power cuts", "",
                f"{b['flash_power_cuts']} power cuts in all, {b['flash_corrupt_loads']} corrupt loads: "
                f"{fk.get('cuts_at_every_poll_of_a_64_byte_save')} at every poll of a 64-byte save and "
                f"{fk.get('random_cuts_of_6kB_saves')} at random polls of 6 kB saves ({fk.get('polls_per_6kB_save')} "
                f"polls a save; the next load gave the new record {fk.get('loads_of_the_new_record')} times, the old "
                f"one {fk.get('loads_of_the_old_record')}) against the register-level fake of the STM32F405's flash "
                f"controller; {pcut.get('cuts', 0)} on the Cortex-M4F image in QEMU (stopped in a save, its memory "
                f"read out, its process killed; where they fell: {pcut.get('cuts_by_phase')}; a save took "
                f"{pcut.get('save_wall_s')} s of wall time).", "",
                "| store case | target | booted version | state | save [ms of board time] | of it the flash's "
                "own [ms] | work [instructions] | pass |", "|" + " --- |" * 8]
        for n, c in sc.items():
            sv = c.get("saves") or [{}]
            last = sv[-1]
            out.append(f"| {n.split('@')[0]} | {c.get('target')} | {_f(c.get('booted_version'))} | "
                       f"{c.get('state') or '-'} | {_f(last.get('ns', 0) / 1e6 if last else None, 1)} | "
                       f"{_f(last.get('flash_wait_ns', 0) / 1e6 if last else None, 1)} | "
                       f"{_f(last.get('work_instructions'))} | {'yes' if c['pass'] else 'no'} |")
        out.append("")
    return out


def _matrix_md(m: dict) -> list[str]:
    """The safety matrix: pass, detection cycles and box held per case and cell."""
    cells = [c for c in next(iter(v for k, v in m.items() if k != "summary")).keys()]
    out = ["## The safety matrix (`safety_matrix`): pass, detection cycles, box held", "",
            "| case | " + " | ".join(cells) + " |", "|" + " --- |" * (len(cells) + 1)]
    for n, row in m.items():
        if n == "summary":
            continue
        out.append(f"| {n} | " + " | ".join(
            f"{'pass' if v.get('pass') else 'FAIL'}, {_f(v.get('detection_cycles'))}, "
            f"{'held' if v.get('object_held') else 'NOT held'}" for v in row.values()) + " |")
    s = m.get("summary", {})
    out += ["", f"{s.get('passed')} of {s.get('cells')} cells pass; the box held in {s.get('object_held')}.", ""]
    sp = m.get("spike", {}).get("lcm-lockstep", {})
    if "internal_force_error_peak_N" in sp:
        out += [f"The spike (400 N on one wrist reading) with the innovation gate: the true internal-force error "
                f"after it {_f(sp['internal_force_error_peak_N'])} N (20 ms average), detected "
                f"{_f(sp.get('detection_cycles'))} cycles after it, stop {sp.get('stop')}.", ""]
    return out


def _soak_md(so: dict) -> list[str]:
    """The soak: every run per transport."""
    out = ["## The soak (`soak`)", "", "| transport | run | cycles | deadline misses (states lost on purpose) | "
            "latency p99.9 [us] | true internal-force error after 1 s [N] | verdict |", "|" + " --- |" * 7]
    for tr in SOAK_TRANSPORTS:
        if tr not in so:
            continue
        v = so[tr]
        for i, run in enumerate(v.get("runs", [v])):
            out.append(f"| {tr} | {i + 1} | {_f(run.get('cycles'))} | {_f(run.get('deadline_misses'))} "
                       f"({_f(run.get('states_lost_on_purpose'))}) | {_f(run.get('latency_us_p999'), 1)} | "
                       f"{_f(run.get('truth_internal_force_error_max_N_after_1s'))} | "
                       f"{'pass' if run.get('pass') else 'fail: ' + '; '.join(run.get('fails', [run.get('reported', '')]))} |")
    out.append("")
    return out

def results_doc(r: dict, source: str, sources: dict | None = None) -> str:
    """The figures of a make robustness report as markdown tables (docs/robustness-results.md): nothing typed,
    every number from the report. sources: which report each step came from, when there are several."""
    out = ["# Robustness: the figures of `make robustness` runs", "",
           f"Generated by `dualarm-vdc robustness --doc-from {source.replace(', ', ' ')}` from the runs' "
           "reports; every figure", "below is a report's, and every verdict was computed from the plant's ground "
           "truth of every cycle.", ""]
    if sources:
        out += ["Each step from its own run's report: " + "; ".join(
            f"`{k}`: {v}" for k, v in sources.items() if k != "pass" and not k.endswith("_seconds")) + ".", ""]
    steps_run = [k for k in r if k != "pass" and not k.endswith("_seconds")]
    out += ["Steps in these reports: " + ", ".join(f"`{k}`" for k in steps_run) + ".", ""]
    rs = r.get("real_stall_cases")
    if rs:
        out += _real_stalls_md(rs)
    b = r.get("board")
    if b:
        out += _board_md(b)
    m = r.get("safety_matrix")
    if m:
        out += _matrix_md(m)
    so = r.get("soak")
    if so:
        out += _soak_md(so)
    return "\n".join(out) + "\n"


def doc_from(reports) -> str:
    """docs/robustness-results.md from kept reports: each step from the last report that has it, the soak per
    transport and the board's cases per target and part from every one."""
    merged, sources = {}, {}
    reports = [str(r) for r in reports]
    for src in reports:
        for step, v in json.loads(pathlib.Path(src).read_text()).items():
            if step == "soak" and isinstance(v, dict):
                # per transport: a report of one transport's soak keeps the other's from an earlier report
                so = merged.setdefault("soak", {})
                for tr in SOAK_TRANSPORTS:
                    if tr in v:
                        so[tr] = v[tr]
                        sources[f"soak ({tr})"] = src
                so["pass"] = all(so[tr].get("pass") for tr in SOAK_TRANSPORTS if tr in so)
                continue
            if step == "board" and isinstance(v, dict) and "board" in merged:
                # the board's cases per target and part: a report of some of them keeps the others'
                bo = merged["board"]
                for group in ("param_cases", "pil_safety_cases", "store_cases"):
                    bo.setdefault(group, {}).update(v.get(group, {}))
                bo.update({g: x for g, x in v.items() if g not in ("param_cases", "pil_safety_cases",
                                                                     "store_cases", "parts")})
                bo["parts"] = sorted(set(bo.get("parts", [])) | set(v.get("parts", [])))
                sources["board"] += f", {src}"
                continue
            merged[step] = v
            sources[step] = src
    return results_doc(merged, ", ".join(reports), sources if len(reports) > 1 else None)


def verdict(report: dict) -> bool:
    """Every case of every step in the report passed; each printed with its verdict."""
    ok = True
    if "safety_matrix" in report:
        for case, row in report["safety_matrix"].items():
            if case == "summary":
                continue
            for cell, v in row.items():
                ok &= v["pass"]
                print(f"  matrix {case + '@' + cell:36s} {'pass' if v['pass'] else 'FAIL'}: detected {v.get('detected')} "
                      f"({v.get('detection_cycles')} cycles), stop {v.get('stop')}, held {v.get('object_held')}")
    for name in ("stall_cases", "real_stall_cases"):
        if name in report:
            for case, v in report[name].items():
                if isinstance(v, dict):
                    ok &= v["pass"]
                    print(f"  {name[:6]} {case:30s} {'pass' if v['pass'] else 'FAIL'}: detected {v.get('detected')} "
                          f"({v.get('detection_cycles')} cycles), stop {v.get('stop')}, held {v.get('object_held')}")
    if "board" in report:
        for group in ("param_cases", "pil_safety_cases", "store_cases"):
            for case, v in report["board"].get(group, {}).items():
                ok &= v["pass"]
                print(f"  board {group[:5]} {case:30s} {'pass' if v['pass'] else 'FAIL'} ({v.get('target')})")
        if "flash_power_cuts" in report["board"]:
            fc = report["board"]["flash_corrupt_loads"]
            ok &= fc == 0 and report["board"]["flash_power_cuts"] >= 1000 and report["board"]["flash_fake"]["pass"]
            print(f"  board flash store: {report['board']['flash_power_cuts']} power cuts, {fc} corrupt loads")
    for name in ("faults",):
        if name in report:
            for tr, cases in report[name].items():
                for case, v in cases.items():
                    ok &= v["pass"]
                    print(f"  {tr:3s} {case:34s} {'pass' if v['pass'] else 'FAIL'}: {v['reported']}")
    for name in ("random_faults", "sigkill", "scenario_fuzz", "fuzz", "sanitizers", "analysers", "persistence", "soak"):
        if name in report:
            ok &= report[name]["pass"]
            print(f"  {name:38s} {'pass' if report[name]['pass'] else 'FAIL'}")
    return ok


def parser() -> argparse.ArgumentParser:
    """`dualarm-vdc robustness`'s options."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fuzz-seconds", type=int, default=60, help="seconds per fuzz target")
    ap.add_argument("--soak-seconds", type=int, default=600, help="0: summarise an existing soak run")
    ap.add_argument("--soak-repeats", type=int, default=1, help="run the soak this many times in a row per transport")
    ap.add_argument("--soak-transports", default="lcm,can", help="the soak's transports (lcm, can)")
    ap.add_argument("--report", default=str(OUT / "report.json"),
                    help="where the report goes (results.md beside it)")
    ap.add_argument("--doc-from", default=None, nargs="+", metavar="REPORT",
                    help="only write docs/robustness-results.md from this report.json (a make robustness run's); "
                         "several: each step's figures from the last report that has that step, each named (the "
                         "soak per transport and the board's cases per target from every report that has them)")
    ap.add_argument("--matrix-cells", default="", help="the safety matrix's cells (default all: lcm-lockstep,lcm-rt,"
                    "can-lockstep,can-rt); lcm-lockstep is always one")
    ap.add_argument("--skip", default="",
                    help="comma-separated: faults,random_faults,sigkill,scenario_fuzz,fuzz,sanitizers,analysers,"
                         "safety_matrix,stall_cases,real_stall_cases,board,persistence,soak")
    ap.add_argument("--board-targets", default="cortex-m4,stm32f405",
                    help="the PIL images the board's cases run on (board: param_cases, pil_safety_cases)")
    ap.add_argument("--board-parts", default="param,safety,store",
                    help="the board step's parts: param (param_cases), safety (pil_safety_cases), store (the record "
                         "store's power cuts and cases)")
    return ap


def main(argv=None) -> int:
    ap = parser()
    a = ap.parse_args(argv)
    if a.doc_from:
        doc = ROOT / "docs" / "robustness-results.md"
        doc.write_text(doc_from(a.doc_from))
        print(f"written: {doc}")
        return 0
    skip = set(filter(None, a.skip.split(",")))
    soak_transports = tuple(filter(None, a.soak_transports.split(",")))
    if not soak_transports or set(soak_transports) - set(SOAK_TRANSPORTS):
        ap.error(f"--soak-transports: one or more of {', '.join(SOAK_TRANSPORTS)}")
    rep_path = pathlib.Path(a.report)
    OUT.mkdir(parents=True, exist_ok=True)
    report = {}
    steps = [("faults", lambda: {"lcm": lcm_faults(), "can": can_faults(),
                                    "processes": plant_restart()}),
             ("random_faults", random_faults), ("sigkill", sigkill_host), ("scenario_fuzz", scenario_fuzz),
             ("fuzz", lambda: fuzz(a.fuzz_seconds)), ("sanitizers", sanitizers), ("analysers", analysers),
             ("safety_matrix", lambda: safety_matrix(a.matrix_cells)), ("stall_cases", stall_cases),
             ("real_stall_cases", real_stall_cases), ("board", lambda: board(a.board_targets.split(","), a.board_parts.split(","))),
             ("persistence", persistence),
             ("soak", lambda: soak(a.soak_seconds, a.soak_repeats, soak_transports))]
    for name, fn in steps:
        if name in skip:
            continue
        t0 = time.time()
        print(f"robustness: {name} ...", flush=True)
        report[name] = fn()
        report[name + "_seconds"] = round(time.time() - t0, 1)
        if name == "safety_matrix":   # its first column, LCM in lockstep, is the list of safety cases
            report["safety_cases"] = {n: row["lcm-lockstep"] for n, row in report[name].items() if n != "summary"}
    ok = verdict(report)
    report["pass"] = bool(ok)
    rep_path.parent.mkdir(parents=True, exist_ok=True)
    rep_path.write_text(json.dumps(report, indent=2, default=str) + "\n")
    (rep_path.parent / "results.md").write_text(results_doc(report, str(rep_path)))
    print(f"written: {rep_path} ({'all pass' if ok else 'FAILURES'})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
