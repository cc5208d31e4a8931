"""Host-in-the-loop: the controller as its own process (build/host/vdc_ctrl_app,
or a board), the plant host as another (build/host/dp_hil, C++), over LCM (UDP
multicast) or CAN (two buses: slcan or SocketCAN).

    dualarm-vdc hil --transport lcm|can [--realtime] [--set key=value ...] [--out DIR]
                              [--fault KIND@CYCLE[:ARG] ...] [--loss RATE] [--random-faults RATE]

This module resolves the scenario, writes the parameter files of the
controller and the plant, and starts dp_hil, which starts the controller,
steps the plant in lockstep or on a 1 kHz wall clock with absolute deadlines,
injects the faults and writes the log and transport.json. Afterwards it turns
the log into metrics and figures exactly as `make run` does. LCM multicast
stays inside a network namespace this command makes (`unshare --net`,
loopback only) unless --no-netns. See docs/hil.md.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys

from ..core import logs
from ..model import scenario as S
from ..links.can_codec import BITS_NOMINAL, BITS_WORST
from .hil_setup import LCM_URL, LCM_URL_IN, NETNS_ENV, RunSetup, finish, in_netns, merge_logs, netns_argv, write_plant_params
from ..links import faults as F
from ..core.paths import ROOT, native as build_dir

def controller_argv(args, params: pathlib.Path, dt: float, out: pathlib.Path, app: str = "vdc_ctrl_app") -> list[str]:
    cmd = [str(build_dir() / app), "--params", str(params), "--transport", args.transport,
           "--timeout-ms", str(args.timeout_ms), "--timeout-stop", args.timeout_stop, "--dt", str(dt), "--prefix", args.prefix]
    if args.transport == "lcm":
        cmd += ["--lcm-url", args.lcm_url, "--lcm-url-out", args.lcm_url_in, "--lcm-rx", args.ctrl_lcm_rx]
    else:
        cmd += ["--can-link", str(out / "can"), "--diag-log", str(out / "controller_diag.lcmlog")]
    if args.ctrl_persist:
        cmd += ["--persist", str(pathlib.Path(args.ctrl_persist).resolve())]
    if args.realtime:
        cmd += ["--rt-priority", str(args.ctrl_rt_priority), "--cpu", str(args.ctrl_cpu)]
        if args.transport == "lcm" and args.ctrl_lcm_rx == "direct":
            # the spin shortens LCM's latency; CAN's is the pseudo-terminal's (docs/hil.md), so not there
            cmd += ["--expect-spin-us", str(args.ctrl_expect_spin_us)]
    return cmd


def can_figures(log: pathlib.Path, prefix: str, t: dict) -> dict:
    """A CAN run's figures besides dp_hil's report t: what the controller rejected and why (its last LINK
    status in the log), and the load of each bus at 1 kHz."""
    f = {}
    lk = logs.read(log, prefix=prefix, channels=["LINK"])["LINK"]
    if lk:
        last = {k: int(v[-1]) for k, v in lk.items() if not k.startswith("_")}
        f["rejected"] = last["rx_bad_decode"] + last["rx_bad_dof"] + last["rx_stale"] + last["rx_bad_frame"]
        f["rejected_by_reason"] = {"decode": last["rx_bad_decode"], "stale_or_repeated": last["rx_stale"],
                                   "frame": last["rx_bad_frame"]}
        f["controller_faults"], f["timeouts"] = last["ctrl_faults"], last["timeouts"]
    cyc = max(1, t["cycles"])
    f["bus_load"] = {}
    for b in "ab":
        per = t[f"frames_bus_{b}"] / cyc
        f["bus_load"][f"bus_{b}"] = {"frames_per_cycle": round(per, 3),
                                     "load_at_1kHz_nominal": round(per * 1000 * BITS_NOMINAL / 1e6, 3),
                                     "load_at_1kHz_worst_case_stuffing": round(per * 1000 * BITS_WORST / 1e6, 3)}
    f["bits_per_frame"] = {"nominal": BITS_NOMINAL, "worst_case_stuffing": BITS_WORST}
    return f


def run_cpp(args, sc) -> int:
    r = RunSetup(args, sc)
    out, alg, dt, N = r.out, r.alg, r.dt, r.N
    from ..model.plant import load as load_plant
    pl = load_plant()
    write_plant_params(out / "plant_params.bin", pl, S.plant_params(pl, sc))
    log = out / f"algorithm_{alg}.lcmlog"
    report = out / "transport.json"
    for p in (report, out / "controller_diag.lcmlog"):
        p.unlink(missing_ok=True)
    cmd = [str(build_dir() / "dp_hil"), "--plant", str(out / "plant_params.bin"), "--ctrl", str(out / "ctrl_params.bin"),
           "--transport", args.transport, "--log", str(log), "--report", str(report), "--cycles", str(N),
           "--dt", str(dt), "--prefix", args.prefix, "--resend-ms", str(args.resend_ms), "--give-up-s", str(args.give_up_s),
           "--seed", str(args.loss_seed), "--loss", str(args.loss), "--random-faults", str(args.random_faults),
           "--controller-log", str(out / "controller.log"), "--lcm-url", args.lcm_url, "--lcm-url-in", args.lcm_url_in,
           "--floor-cycles", str(args.floor_cycles)]
    if args.realtime:
        cmd += ["--realtime", "--rt-priority", str(args.rt_priority), "--cpu", str(args.cpu)]
    if args.keep_waiting:
        cmd.append("--keep-waiting")
    if args.no_applied_cycle:
        cmd.append("--no-applied-cycle")
    if args.floor_load:
        cmd.append("--floor-load")
    if args.stop_pid:
        cmd += ["--stop-pid", str(args.stop_pid)]
    for x in args.inject:
        cmd += ["--inject", x]
    if args.transport == "lcm":
        cmd += ["--lcm-rx", args.lcm_rx]
    if args.spin_us is not None:
        cmd += ["--spin-us", str(args.spin_us)]
    if args.progress:
        cmd.append("--progress")
    for f in args.fault:
        cmd += ["--fault", f]
    own_controller = not args.external_controller
    if args.transport == "can":
        cmd += ["--can-interface", args.can_interface]
        if args.can_channels:
            cmd += ["--can-channels", args.can_channels]
            own_controller = False         # an adapter or a board: the controller runs there
        elif args.can_interface == "slcan":
            (out / "can").mkdir(exist_ok=True)
            cmd += ["--can-channels", f"{out / 'can' / 'can0'},{out / 'can' / 'can1'}"]
        else:
            cmd += ["--can-channels", "can0,can1"]
            own_controller = False
    (out / "controller.log").write_text("")
    if own_controller:
        cmd += ["--", *controller_argv(args, r.ctrl_params, dt, out, r.app)]
    r = subprocess.run(cmd)
    if not report.exists():
        print(f"error: dp_hil stopped before it wrote {report} (exit code {r.returncode})", file=sys.stderr)
        return r.returncode or 1
    t = json.loads(report.read_text())
    t["network_namespace"] = in_netns()
    if args.transport == "can":
        merge_logs(log, out / "controller_diag.lcmlog")
        t.update(can_figures(log, args.prefix, t))
    report.write_text(json.dumps(t, indent=2) + "\n")
    if r.returncode != 0:
        print(f"error: {t.get('error', f'dp_hil exit code {r.returncode}')}", file=sys.stderr)
        return r.returncode
    finish(out, alg, sc, args)
    if not args.quiet:
        print(json.dumps(t, indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    """`dualarm-vdc hil`'s options."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--transport", choices=("lcm", "can"), default="lcm",
                    help="the link: LCM (UDP multicast in a private network namespace) or CAN (two buses)")
    ap.add_argument("--realtime", action="store_true",
                    help="1 kHz wall clock with absolute deadlines instead of lockstep")
    ap.add_argument("--rt-priority", type=int, default=80,
                    help="real time: SCHED_FIFO priority of the plant host (0: none)")
    ap.add_argument("--cpu", type=int, default=0, help="real time: pin the plant host to this CPU (-1: no)")
    ap.add_argument("--ctrl-rt-priority", type=int, default=70, help="real time: SCHED_FIFO priority of the controller")
    ap.add_argument("--ctrl-cpu", type=int, default=1, help="real time: pin the controller to this CPU (-1: no)")
    ap.add_argument("--floor-cycles", type=int, default=0,
                    help="measure the machine's floor: an empty loop of this many cycles under the same scheduling, "
                         "half before the run and half after it")
    ap.add_argument("--floor-load", action="store_true",
                    help="also measure the floor with every other CPU kept busy (after the run): the load a run puts on "
                         "the machine besides the plant host's cycle thread")
    ap.add_argument("--scenario", default=str(S.PAPER), help="scenario TOML (default: the paper's)")
    S.add_set_option(ap)
    ap.add_argument("--out", default=None, help="output directory (default: runs/hil-TRANSPORT)")
    ap.add_argument("--cycles", type=int, default=None, help="run only this many cycles")
    ap.add_argument("--lcm-url", default=LCM_URL, help="LCM group of the states (plant -> controller)")
    ap.add_argument("--lcm-url-in", default=LCM_URL_IN,
                    help="LCM group of commands, DIAG and LINK (controller -> plant); the same as --lcm-url for one group")
    ap.add_argument("--lcm-rx", choices=("direct", "liblcm"), default="direct",
                    help="how the plant host receives LCM: its own socket in the cycle thread, or liblcm's lcm_handle")
    ap.add_argument("--ctrl-lcm-rx", choices=("direct", "liblcm"), default="direct",
                    help="how the controller receives the states: its own socket, or liblcm's receive thread")
    ap.add_argument("--ctrl-expect-spin-us", type=int, default=150,
                    help="real time, LCM: the controller spins this long either side of the next state's expected arrival")
    ap.add_argument("--spin-us", type=float, default=None,
                    help="wait for an answer spinning this long before sleeping (100)")
    ap.add_argument("--prefix", default="DUALARM_", help="the LCM channels' prefix")
    ap.add_argument("--timeout-ms", type=int, default=100, help="the controller's safe-state timeout")
    ap.add_argument("--ctrl-persist", default=None, metavar="FILE",
                    help="the controller keeps its adapted estimates in this A/B store and restores them at start")
    ap.add_argument("--timeout-stop", choices=("hold", "ramp", "zero"), default="hold",
                    help="what the controller's watchdog sends while no state comes (docs/safety.md)")
    ap.add_argument("--resend-ms", type=float, default=20.0, help="lockstep: re-send a state after this wait")
    ap.add_argument("--give-up-s", type=float, default=10.0,
                    help="lockstep: end the run when no command came for this long [s]")
    ap.add_argument("--keep-waiting", action="store_true", help="keep waiting if the controller exits")
    ap.add_argument("--no-applied-cycle", action="store_true",
                    help="the plant does not say whose command it applied (a drive without that field): the controller "
                         "cannot see a command it held")
    ap.add_argument("--external-controller", action="store_true",
                    help="do not start vdc_ctrl_app: the controller runs elsewhere (another terminal, a board)")
    ap.add_argument("--inject", action="append", default=[], metavar="CYCLE:FILE",
                    help="CAN: another node's frames (the file's slcan lines) onto bus a at that cycle")
    ap.add_argument("--stop-pid", type=int, default=None,
                    help="the process of an external controller on this machine (QEMU running the image): the sigstop "
                         "fault stops and continues it; it is never killed")
    ap.add_argument("--no-netns", action="store_true", help="use the host network as it is")
    ap.add_argument("--can-interface", default="slcan", choices=("slcan", "socketcan"),
                    help="slcan (the controller's pseudo-terminals, or an adapter's serial ports) or socketcan")
    ap.add_argument("--can-channels", default=None,
                    help="channels of buses a and b: serial ports for slcan, interfaces for socketcan (can0,can1); "
                         "given, the controller is not started here")
    ap.add_argument("--no-figures", action="store_true", help="write no figures")
    ap.add_argument("--no-metrics", action="store_true", help="skip metrics.json (long soak runs: millions of events)")
    ap.add_argument("--progress", action="store_true", help="a progress line on stderr")
    ap.add_argument("--quiet", action="store_true", help="do not print transport.json")
    ap.add_argument("--loss", type=float, default=0.0,
                    help="lose this fraction of the states (CAN: one frame of the set)")
    ap.add_argument("--loss-seed", type=int, default=7, help="the seed of --loss and --random-faults")
    ap.add_argument("--random-faults", type=float, default=0.0,
                    help="inject a random wire or sensor fault in this fraction of the cycles")
    ap.add_argument("--fault", action="append", default=[], metavar="KIND@CYCLE[:ARG]",
                    help="inject a fault (repeatable), KIND one of: " + F.help_text(F.PLANT_HOST) +
                         " (sigstop: the controller process itself stopped; hold: the drive holds its command)")
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = parser()
    args = ap.parse_args(argv)
    try:
        F.plan(args.fault, F.PLANT_HOST)
    except F.FaultError as e:
        ap.error(str(e))
    if args.out is None:
        args.out = str(ROOT / "runs" / f"hil-{args.transport}")
    if args.transport == "lcm" and not args.no_netns and not in_netns():
        if shutil.which("unshare") is None:
            print("error: unshare not found; run with --no-netns on a host where multicast is safe", file=sys.stderr)
            return 2
        env = dict(os.environ, **{NETNS_ENV: "1"})
        return subprocess.run(netns_argv([sys.executable, "-m", "dualarm_vdc.jobs.hil", *argv]), env=env).returncode
    try:
        sc = S.load(args.scenario, args.sets)
    except S.ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return run_cpp(args, sc)


if __name__ == "__main__":
    sys.exit(main())
