"""The fault grammar of every link: `--fault KIND@CYCLE[:ARG]`, parsed here and nowhere else on the Python
side. Each link injects a set of kinds (its damage to the messages or frames it carries, or to the
controller process); a kind outside a link's set, a malformed cycle or argument, or two faults on one
cycle is an error that names the spec.

The C++ plant host (host/hil/faults.cpp) parses the same grammar for its own command line; its table of
kinds is checked against PLANT_HOST by tests/python/test_faults.py, and `dualarm-vdc hil` parses every
spec here before it starts a process.
"""
from __future__ import annotations

import dataclasses

# kind -> (the unit of its ARG, or None when it takes none; whether ARG may be negative; what it does)
KINDS = {
    "drop": (None, False, "the cycle's state (or one frame of its set) is not sent; the re-send carries it"),
    "duplicate": (None, False, "the cycle's state goes twice"),
    "stale": (None, False, "the previous cycle's state goes first (answered again, not run)"),
    "truncate": (None, False, "a short message or frame goes first"),
    "corrupt": (None, False, "a message or frame with a wrong checksum or fingerprint goes first"),
    "overlong": (None, False, "a message longer than its type goes first (no classic CAN frame can be)"),
    "nan": (None, False, "arm a's wrist force Fx is NaN"),
    "pause": ("ms", False, "the plant host stops sending for ARG ms"),
    "restart": ("ms", False, "the controller process is killed and started again after ARG ms"),
    "spike": ("N", True, "one wrist force sample is off by ARG N"),
    "freeze": ("cycles", False, "the wrist sensor repeats its value for ARG cycles"),
    "bias": ("N", True, "the wrist force is offset by ARG N from this cycle on"),
    "delay": ("ms", False, "the state is sent ARG ms late"),
    "plant_restart": (None, False, "the plant host restarts its link"),
    "stall": ("cycles", False, "no state for ARG cycles"),
    "stall_burst": ("cycles", False, "no state for ARG cycles, then the missed states at once"),
    "drift": ("N/s", True, "the wrist force drifts by ARG N/s from this cycle on"),
    "sigstop": ("ms", False, "the controller process itself is stopped (SIGSTOP) for ARG ms"),
    "hold": ("cycles", False, "the drive holds its last command for ARG cycles"),
    # the spatial links' own wire faults
    "lose": (None, False, "the cycle's first state (frame) is not sent; the re-send carries it"),
    "garbage": (None, False, "64 random bytes go on the state channel first"),
}

# the kinds each link injects
PLANT_HOST = ("drop", "duplicate", "stale", "truncate", "corrupt", "overlong", "nan", "pause", "restart",
              "spike", "freeze", "bias", "delay", "plant_restart", "stall", "stall_burst", "drift", "sigstop", "hold")
SPATIAL_LCM = ("lose", "duplicate", "garbage", "stale", "nan")
SPATIAL_CAN_FD = ("lose", "corrupt", "stale", "duplicate")


class FaultError(ValueError):
    pass


@dataclasses.dataclass(frozen=True)
class Fault:
    kind: str
    cycle: int
    arg: float | None = None


def parse(spec: str, kinds=PLANT_HOST) -> Fault:
    """One `KIND@CYCLE[:ARG]`."""
    kind, at, rest = spec.partition("@")
    cyc, colon, arg = rest.partition(":")
    if not at or kind not in kinds:
        raise FaultError(f"--fault {spec!r}: KIND@CYCLE[:ARG] with KIND one of {', '.join(kinds)}")
    if not cyc.isdigit():
        raise FaultError(f"--fault {spec!r}: CYCLE must be a non-negative integer")
    unit, signed, _ = KINDS[kind]
    if not colon:
        return Fault(kind, int(cyc))
    if unit is None:
        raise FaultError(f"--fault {spec!r}: {kind} takes no argument")
    try:
        x = float(arg)
    except ValueError:
        raise FaultError(f"--fault {spec!r}: ARG must be a number ({unit})") from None
    if x != x or x in (float("inf"), float("-inf")) or (x < 0 and not signed):
        raise FaultError(f"--fault {spec!r}: ARG must be a finite{'' if signed else ', non-negative'} number ({unit})")
    return Fault(kind, int(cyc), x)


def plan(specs, kinds=PLANT_HOST) -> dict[int, Fault]:
    """Every spec, by cycle; one fault per cycle."""
    out: dict[int, Fault] = {}
    for spec in specs:
        f = parse(spec, kinds)
        if f.cycle in out:
            raise FaultError(f"--fault {spec!r}: cycle {f.cycle} already has a fault")
        out[f.cycle] = f
    return out


def check(by_cycle: dict | None, kinds, what: str) -> dict[int, str]:
    """A programmatic plan {cycle: kind} (None: none), each kind one of kinds."""
    by_cycle = dict(by_cycle or {})
    bad = [k for k in by_cycle.values() if k not in kinds]
    if bad:
        raise FaultError(f"unknown {what} fault {bad[0]!r} (one of {', '.join(kinds)})")
    return by_cycle


def help_text(kinds=PLANT_HOST) -> str:
    """The kinds of a link, with their arguments, for an option's help."""
    return "; ".join(f"{k}:{KINDS[k][0].upper()}" if KINDS[k][0] else k for k in kinds)
