"""Host-in-the-loop of the spatial scenario over LCM: the dual-Panda plant
(spatial_plant) on this side, the controller process (build/host/vdc_ctrl_app, the float build, the
parameters of spatial_run.ctrl_params) on the other, in lockstep. The LCM types already carry two arms
of 7 joints and 6-D wrenches (lcm_types/). Every message goes into an LCM log as it is sent or received;
the torques of every cycle are compared with the in-process run's (spatial_run.run), which must be the
same bits.

    dualarm-vdc dual-panda-hil --cycles 2000 --out runs/dual_panda_hil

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

from ..links import loop
from ..model import scenario as S, spatial_run as sr
from .hil_setup import LCM_URL, LCM_URL_IN, NETNS_ENV, in_netns, netns_argv, stop_process, write_params
from ..links import faults as F
from ..core.paths import ROOT, native as build_dir
from ..core.lib import load as load_vdc
from ..links.lcm_link import LcmLink, LogWriter, Messages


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


def nan_fault(faults: dict):
    """The "nan" fault as a measurement filter: arm a's wrist force Fx is NaN in the cycles it is planned for
    (the LCM link's state and the in-process reference get the same)."""
    def apply(k, m):
        if faults.get(k) == "nan":
            m = dict(m, wrench=np.array(m["wrench"], float))
            m["wrench"][0, 0] = np.nan
        return m
    return apply


class LcmProcessLink(loop.Link):
    """The controller process (vdc_ctrl_app --transport lcm) on LCM: STATE out on the states' group, COMMAND,
    DIAG and LINK in on the other; every message into the run's LCM log. A fault acts on the cycle's first
    sending: "lose" the STATE is not sent (the resend carries it), "duplicate" it goes twice, "garbage" 64
    random bytes go on the STATE channel first (a message that does not decode), "stale" the cycle before's
    STATE goes first (answered again, not run), "nan" arm a's wrist force Fx is NaN (nan_fault)."""
    kinds = LCM_FAULTS

    def __init__(self, out: pathlib.Path, vdc, cp, params: pathlib.Path, dt: float, faults: dict, prefix: str):
        import lcm
        self.prefix, self.nan = prefix, nan_fault(faults)
        self.log = LogWriter(out / f"algorithm_{cp.algorithm}.lcmlog", prefix)
        self.msgs = Messages(vdc, cp, 7)
        self.rx = LcmLink(LCM_URL_IN, prefix, self.log)
        self.tx = lcm.LCM(LCM_URL)
        cmd = [str(build_dir() / "vdc_ctrl_app"), "--params", str(params), "--transport", "lcm",
               "--timeout-ms", "1000", "--timeout-stop", "hold", "--dt", str(dt), "--prefix", prefix,
               "--lcm-url", LCM_URL, "--lcm-url-out", LCM_URL_IN, "--lcm-rx", "direct"]
        self.ctrl_log_path = out / "controller.log"
        self.ctrl_log = open(self.ctrl_log_path, "w")
        self.ctrl = subprocess.Popen(cmd, stdout=self.ctrl_log, stderr=subprocess.STDOUT)
        time.sleep(0.3)
        self.dt, self.rng = dt, np.random.default_rng(7)
        self.state = self.prev_state = None
        self.tau_prev = None
        self.status: dict[int, int] = {}
        self.cycles = 0

    def _pub(self, data: bytes) -> None:
        self.tx.publish(self.prefix + "STATE", data)
        self.log.write(self.prefix + "STATE", data)

    def send(self, k, m, kind):
        m = self.nan(k, m)
        self.state = self.msgs.state(k, int(round(k * self.dt * 1e6)), m, self.tau_prev)
        if kind == "stale" and self.prev_state is None:
            kind = None                      # cycle 0 has no cycle before: nothing to inject
        if kind == "garbage":
            self._pub(self.rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
        elif kind == "stale":
            self._pub(self.prev_state)
        if kind != "lose":
            self._pub(self.state)
        if kind == "duplicate":
            self._pub(self.state)
        self.prev_state = self.state
        return kind is not None

    def answer(self, k, timeout_s):
        if k not in self.rx.commands:
            self.rx.poll(timeout_s)   # returns after one message (DIAG, LINK or COMMAND) or the timeout
        if k not in self.rx.commands:
            return None
        tau, st, _, _ = self.rx.commands.pop(k)
        for old in [c for c in self.rx.commands if c < k]:   # a stale state's second answer
            self.rx.commands.pop(old)
        if st:
            self.status[k] = int(st)
        self.tau_prev = np.asarray(tau, np.float32).reshape(2, 7)
        self.cycles = k + 1
        return self.tau_prev.astype(float)

    def resend(self, k):
        self._pub(self.state)

    def log_truth(self, k, g, m, tau):
        """The plant's ground truth of cycle k and the torques applied over it, into the run's log."""
        self.log.write(self.prefix + "TRUTH", self.msgs.truth(k, int(round(k * self.dt * 1e6)), g, tau))

    def gone(self):
        if self.ctrl.poll() is None:
            return None
        return f"the controller process exited ({self.ctrl.returncode}); see {self.ctrl_log_path}"

    def close(self):
        try:
            # the LINK status of the last cycle (the controller sends one after every DIAG)
            t_end = time.perf_counter() + 1.0
            while (self.rx.link_status is None or self.rx.link_status.cycle < self.cycles - 1) \
                    and time.perf_counter() < t_end and self.ctrl.poll() is None:
                self.rx.poll(0.05)
        finally:
            stop_process(self.ctrl)
            self.ctrl_log.close()
            self.log.close()
        ls = self.rx.link_status
        return {"controller_faults": len(self.status),
                "controller_status_cycles": {str(k): v for k, v in sorted(self.status.items())[:20]},
                "link_status": None if ls is None else {
                    f: int(getattr(ls, f)) for f in ("rx_ok", "rx_bad_decode", "rx_bad_dof", "rx_stale",
                                                     "ctrl_faults", "timeouts", "restarts", "rx_superseded")},
                "log_events": self.log.events}


def lockstep(sc: dict, out: pathlib.Path, cycles: int, prefix: str = "DUALARM_", resend_ms: float = 20.0,
             give_up_s: float = 10.0, faults: dict | None = None) -> dict:
    """The closed loop against the controller process over LCM (LcmProcessLink, faults {cycle: kind} of
    LCM_FAULTS): the controller counts each fault in its LINK status, and every torque must stay the in-process
    run's (the same NaN input included)."""
    faults = F.check(faults, LCM_FAULTS, "LCM")
    vdc, alg, cp, params, dt, plant = process_setup(sc, out)
    link = LcmProcessLink(out, vdc, cp, params, dt, faults, prefix)
    r = loop.lockstep(plant, link, cycles, dt, faults, resend_ms * 1e-3, give_up_s, answer=link.log_truth)
    ref = sr.run(sc, alg, cycles=cycles, variant="f", meas_filter=link.nan)
    res = {"cycles": cycles, "algorithm": alg, "transport": "lcm (udpm, loopback in a private network namespace)",
           **loop.same_bits(r.applied, ref["tau_applied"]), "state_resends": r.resends,
           "faults_injected": r.injected, **r.counts, "wall_time_s": round(r.wall_s, 2)}
    (out / "transport.json").write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(sr.DUAL_PANDA), help="scenario TOML (default: the dual-Panda one)")
    S.add_set_option(ap)
    ap.add_argument("--cycles", type=int, default=2000, help="cycles to run")
    ap.add_argument("--out", default=str(ROOT / "runs" / "dual_panda_hil"), help="output directory")
    ap.add_argument("--no-netns", action="store_true", help="already in a namespace with multicast on loopback")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@CYCLE",
                    help=f"damage that cycle's first sending; KIND one of {', '.join(LCM_FAULTS)}")
    args = ap.parse_args(argv)
    faults = parse_faults(ap, args.fault, LCM_FAULTS)
    if not args.no_netns and not in_netns():
        env = dict(os.environ, **{NETNS_ENV: "1"})
        argv2 = [sys.executable, "-m", "dualarm_vdc.jobs.spatial_hil"] + (argv if argv is not None else sys.argv[1:])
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
