"""`dualarm-vdc`: one command, a subcommand per job. Each subcommand is a module's `main(argv)`;
`dualarm-vdc SUBCOMMAND --help` lists every option of that job."""
from __future__ import annotations

import importlib
import sys

# subcommand -> (module under dualarm_vdc, one line); the order is the order of `dualarm-vdc --help`
COMMANDS = {
    "run": ("jobs.run", "a scenario (the paper's by default, or the dual-Panda one), in-process lockstep: "
                        "logs, metrics, figures"),
    "batch": ("sweeps.batch", "one run without a log: its metrics and its stability verdict as JSON"),
    "sweep": ("sweeps.sweep", "a sweep of batch runs on Dask (a local cluster, or --scheduler)"),
    "hil": ("jobs.hil", "host-in-the-loop: the controller process and the plant host over LCM or CAN"),
    "dual-panda-hil": ("jobs.spatial_hil", "the dual-Panda scenario over LCM against the controller process"),
    "dual-panda-can": ("jobs.spatial_can", "the dual-Panda scenario over CAN FD (in-process or the controller "
                                           "process)"),
    "dual-panda-check": ("verify.spatial_check", "the dual-Panda plant against Pinocchio (and MuJoCo)"),
    "pil": ("target.pil", "processor-in-the-loop: a Cortex-M image in QEMU closes the loop over CAN"),
    "timing": ("target.timing", "the Cortex-M images: agreement with the host and the cost of a cycle"),
    "bench": ("perf.bench", "timings on this machine (runs/bench/bench.json)"),
    "hil-bench": ("perf.hil_bench", "the plant host measured: lockstep rates, the transport floor, real-time runs"),
    "robustness": ("suites.robustness", "faults, stalls, fuzzing, sanitizers, analysers, the soak, the board"),
    "safety": ("suites.safety_cases", "the safety cases, one host-in-the-loop run each"),
    "board": ("target.board", "the board's parameter path: device keys, provisioning, signed sets, store images"),
    "board-send": ("target.can_params", "a signed parameter set to a board over any python-can interface"),
    "board-store": ("target.board_store", "the record store on the image in PIL: resets and power cuts"),
    "persist-kill": ("suites.persist_kill", "the A/B state store killed in mid-write"),
    "franka-cell": ("franka.cell", "the robot cell: two FR3s on franky-sim, in lockstep with their libfranka clients"),
    "franka-reflex": ("franka.reflex_case", "a stalled controller process against franka-sim's communication "
                                            "constraints: the robot's reflex, reported"),
    "franka": ("franka.session", "two FR3s through libfranka against the cell (or real arms): runs/dual_fr3"),
    "replay": ("franka.replay", "a dual-FR3 or dual-Panda run in 3-D (MuJoCo offscreen): an animated GIF or one frame"),
    "live": ("franka.live", "a dual-FR3 or dual-Panda run in Foxglove's 3-D panel: over its WebSocket (127.0.0.1), or into MCAP"),
    "ranges": ("target.ranges", "the measured range of every scalar of the controller (double build, scenario and Monte Carlo) and the Q formats it calls for"),
    "export": ("jobs.export", "a run's LCM log or record (.npz) as MCAP with JSON schemas (Foxglove, PlotJuggler)"),
    "params": ("core.params", "the controller's parameter table (list, or write docs/parameters.md)"),
}

# these build firmware images, compile a benchmark or write the docs: they need a checkout's sources
NEEDS_CHECKOUT = {"pil", "timing", "bench", "hil-bench", "robustness", "safety", "board-store", "persist-kill"}


def usage() -> str:
    w = max(map(len, COMMANDS))
    lines = ["usage: dualarm-vdc SUBCOMMAND [OPTIONS]   (dualarm-vdc SUBCOMMAND --help lists its options)", "",
             "dual-arm VDC controller: runs, host- and processor-in-the-loop, sweeps, timing and robustness", "",
             "subcommands:"]
    lines += [f"  {name:<{w}}  {line}" for name, (_, line) in COMMANDS.items()]
    lines += ["", "options:", f"  {'-h, --help':<{w}}  this list", f"  {'--version':<{w}}  the package's version"]
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    if argv[0] == "--version":
        from .core.version import __version__
        print(__version__)
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"dualarm-vdc: unknown subcommand {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    if name in NEEDS_CHECKOUT and not {"-h", "--help"} & set(rest):
        from .core import paths
        try:
            paths.root()
        except paths.NoCheckout as e:
            print(f"dualarm-vdc {name}: {e}", file=sys.stderr)
            return 2
    mod = importlib.import_module(f"dualarm_vdc.{COMMANDS[name][0]}")
    sys.argv[0] = f"dualarm-vdc {name}"   # argparse's prog
    return int(mod.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
