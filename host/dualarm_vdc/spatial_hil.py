"""Host-in-the-loop of the spatial scenario over LCM: the dual-Panda plant
(spatial_plant) on this side, the controller process (build/host/vdc_ctrl_app, the float build, the
parameters of spatial_run.ctrl_params) on the other, in lockstep. The LCM types already carry two arms
of 7 joints and 6-D wrenches (lcm_types/). Every message goes into an LCM log as it is sent or received;
the torques of every cycle are compared with the in-process run's (spatial_run.run), which must be the
same bits.

    python -m dualarm_vdc.spatial_hil --cycles 2000 --out runs/dual_panda_hil

Multicast stays inside a network namespace this command makes (unshare --net, loopback only).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

from . import spatial_run as sr
from .hil_setup import LCM_URL, LCM_URL_IN, NETNS_ENV, in_netns, netns_argv, stop_process, write_params
from . import faults as F
from .paths import ROOT, native as build_dir
from .lib import load as load_vdc
from .pyhost import LcmLink, LogWriter, Messages


LCM_FAULTS = F.SPATIAL_LCM


def process_setup(sc: dict, out: pathlib.Path):
    """What a run against the controller process starts from: (vdc, algorithm, its parameters, the parameter
    file written for the process, dt, the spatial plant)."""
    out.mkdir(parents=True, exist_ok=True)
    s = sr.setup(sc)
    vdc = load_vdc("f")
    alg = sc["run"]["algorithms"][0]
    cp = sr.ctrl_params(vdc, sc, alg, s)
    params = out / "ctrl_params.bin"
    write_params(params, vdc, cp)
    return vdc, alg, cp, params, sc["run"]["dt"], sr.make_plant(sc, s)


def parse_faults(ap, specs, kinds) -> dict:
    """--fault KIND@CYCLE options as {cycle: kind}; a bad one is the parser's error."""
    try:
        return {k: f.kind for k, f in F.plan(specs, kinds).items()}
    except F.FaultError as e:
        ap.error(str(e))


def lockstep(sc: dict, out: pathlib.Path, cycles: int, prefix: str = "DUALARM_", resend_ms: float = 20.0,
             give_up_s: float = 10.0, faults: dict | None = None) -> dict:
    """faults {cycle: kind} (LCM_FAULTS) act on the cycle's first sending: "lose" the STATE is not sent (the
    resend after resend_ms carries it), "duplicate" it goes twice, "garbage" 64 random bytes go on the STATE
    channel first (a message that does not decode), "stale" the cycle before's STATE goes first (answered
    again, not run), "nan" arm a's wrist force Fx is NaN (the controller refuses the input and answers with its
    safe output; the in-process reference gets the same NaN). The controller counts each in its LINK status,
    and every torque must stay the in-process run's."""
    faults = F.check(faults, LCM_FAULTS, "LCM")
    vdc, alg, cp, params, dt, plant = process_setup(sc, out)
    log = LogWriter(out / f"algorithm_{alg}.lcmlog")
    msgs = Messages(vdc, cp, 7)
    link = LcmLink(LCM_URL_IN, prefix, log)
    import lcm
    tx = lcm.LCM(LCM_URL)
    ctrl_cmd = [str(build_dir() / "vdc_ctrl_app"), "--params", str(params), "--transport", "lcm",
                "--timeout-ms", "1000", "--timeout-stop", "hold", "--dt", str(dt), "--prefix", prefix,
                "--lcm-url", LCM_URL, "--lcm-url-out", LCM_URL_IN, "--lcm-rx", "direct"]
    ctrl_log = open(out / "controller.log", "w")
    ctrl = subprocess.Popen(ctrl_cmd, stdout=ctrl_log, stderr=subprocess.STDOUT)
    time.sleep(0.3)
    taus = np.zeros((cycles, 2, 7), np.float32)
    status = np.zeros(cycles, np.int32)
    resends = 0
    injected = {kind: 0 for kind in LCM_FAULTS}
    rng = np.random.default_rng(7)
    prev_state = None

    def nan_input(k, m):
        if faults.get(k) == "nan":
            m = dict(m, wrench=np.array(m["wrench"], float))
            m["wrench"][0, 0] = np.nan
        return m

    t0 = time.perf_counter()
    try:
        for k in range(cycles):
            utime = int(round(k * dt * 1e6))
            m, g = nan_input(k, plant.measure()), plant.truth()
            state = msgs.state(k, utime, m, taus[k - 1] if k > 0 else None)
            kind = faults.get(k)
            if kind == "stale" and prev_state is None:
                kind = None                      # cycle 0 has no cycle before: nothing to inject
            if kind is not None:
                injected[kind] += 1
            if kind == "garbage":
                junk = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
                tx.publish(prefix + "STATE", junk)
                log.write(prefix + "STATE", junk)
            elif kind == "stale":
                tx.publish(prefix + "STATE", prev_state)
                log.write(prefix + "STATE", prev_state)
            if kind != "lose":
                tx.publish(prefix + "STATE", state)
                log.write(prefix + "STATE", state)
            if kind == "duplicate":
                tx.publish(prefix + "STATE", state)
                log.write(prefix + "STATE", state)
            prev_state = state
            t_sent = t_last = time.perf_counter()
            while k not in link.commands:
                link.poll(resend_ms * 1e-3)   # returns after one message (DIAG, LINK or COMMAND) or the timeout
                if k in link.commands:
                    break
                if ctrl.poll() is not None:
                    raise RuntimeError(f"the controller process exited ({ctrl.returncode}); see {out / 'controller.log'}")
                now = time.perf_counter()
                if now - t_sent > give_up_s:
                    raise RuntimeError(f"no command for cycle {k} in {give_up_s} s")
                if now - t_last >= resend_ms * 1e-3:   # lost or late: the same state again
                    tx.publish(prefix + "STATE", state)
                    log.write(prefix + "STATE", state)
                    resends += 1
                    t_last = now
            tau, st, _, _ = link.commands.pop(k)
            for old in [c for c in link.commands if c < k]:   # a stale state's second answer
                link.commands.pop(old)
            taus[k] = np.asarray(tau, np.float32).reshape(2, 7)
            status[k] = st
            log.write(prefix + "TRUTH", msgs.truth(k, utime, g, taus[k].astype(float)))
            plant.step(taus[k].astype(float), dt)
        # the LINK status of the last cycle (the controller sends one after every DIAG)
        t_end = time.perf_counter() + 1.0
        while (link.link_status is None or link.link_status.cycle < cycles - 1) and time.perf_counter() < t_end:
            link.poll(0.05)
    finally:
        stop_process(ctrl)
        ctrl_log.close()
        log.close()
    wall = time.perf_counter() - t0
    ref = sr.run(sc, alg, cycles=cycles, variant="f", meas_filter=nan_input)
    ref_tau = ref["tau"].astype(np.float32)
    same = np.all(taus.view(np.uint32) == ref_tau.view(np.uint32), axis=(1, 2))
    res = {"cycles": cycles, "algorithm": alg, "transport": "lcm (udpm, loopback in a private network namespace)",
           "bit_identical_cycles_vs_in_process": int(same.sum()),
           "first_differing_cycle": int(np.argmin(same)) if not same.all() else None,
           "max_abs_tau_difference_Nm": float(np.max(np.abs(taus.astype(float) - ref_tau.astype(float)))),
           "controller_faults": int(np.count_nonzero(status)), "state_resends": resends,
           "faults_injected": injected,
           "controller_status_cycles": {str(k): int(status[k]) for k in np.flatnonzero(status)[:20]},
           "link_status": None if link.link_status is None else {
               f: int(getattr(link.link_status, f)) for f in ("rx_ok", "rx_bad_decode", "rx_bad_dof", "rx_stale",
                                                              "ctrl_faults", "timeouts", "restarts", "rx_superseded")},
           "log_events": log.events, "wall_time_s": round(wall, 2)}
    (out / "transport.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(sr.DUAL_PANDA), help="scenario TOML (default: the dual-Panda one)")
    ap.add_argument("--set", dest="sets", action="append", default=[],
                    help="override a scenario value, KEY=VALUE (repeatable)")
    ap.add_argument("--cycles", type=int, default=2000, help="cycles to run")
    ap.add_argument("--out", default=str(ROOT / "runs" / "dual_panda_hil"), help="output directory")
    ap.add_argument("--no-netns", action="store_true", help="already in a namespace with multicast on loopback")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@CYCLE",
                    help=f"damage that cycle's first sending; KIND one of {', '.join(LCM_FAULTS)}")
    args = ap.parse_args(argv)
    faults = parse_faults(ap, args.fault, LCM_FAULTS)
    if not args.no_netns and not in_netns():
        env = dict(os.environ, **{NETNS_ENV: "1"})
        argv2 = [sys.executable, "-m", "dualarm_vdc.spatial_hil"] + (argv if argv is not None else sys.argv[1:])
        return subprocess.run(netns_argv(argv2), env=env).returncode
    sc = sr.load(args.scenario, args.sets)
    res = lockstep(sc, pathlib.Path(args.out), args.cycles, faults=faults)
    print(json.dumps(res, indent=2))
    # a "nan" fault's cycle is refused by the controller on purpose: its safe output is part of the comparison.
    # The cycles with a fault status must be exactly those (every cycle's status, not a count)
    expected = sorted(str(k) for k, kind in faults.items() if kind == "nan" and k < args.cycles)
    ok = (res["bit_identical_cycles_vs_in_process"] == res["cycles"]
          and sorted(res["controller_status_cycles"]) == expected and res["controller_faults"] == len(expected))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
