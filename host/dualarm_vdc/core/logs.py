"""Read an LCM log file of a run (in-process or host-in-the-loop) back into
numpy arrays: one dict of stacked fields per channel."""
from __future__ import annotations

import importlib
import struct

import numpy as np

from . import paths

CHANNELS = {  # suffix -> type
    "STATE": "plant_state_t",
    "COMMAND": "command_t",
    "SETPOINT": "setpoint_t",
    "DIAG": "diagnostics_t",
    "TRUTH": "ground_truth_t",
    "LINK": "link_status_t",
}


EXTRA = {"CAN": "can_frame_t", "HIL": "hil_event_t", "RUN": "run_info_t"}   # read when asked for by name
VARIABLE = {"RUN"}      # types with strings: no one encoded size


def run_info_event(writer: str, utime: int = 0) -> bytes:
    """The encoded RUN event a log starts with: this package's version, and who writes the log; utime: the
    log's clock at its start (0 in a log of simulated time)."""
    from .version import __version__
    m = types()["RUN"]()
    m.utime, m.version, m.writer = utime, __version__, writer
    return m.encode()


def run_info(path, prefix: str = "DUALARM_") -> list[dict]:
    """Every RUN event of a log, in order: [{"writer", "version"}] (one per program that wrote to it)."""
    import lcm
    T = types()["RUN"]
    out = []
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel == prefix + "RUN":
                m = T.decode(ev.data)
                out.append({"writer": m.writer, "version": m.version})
    finally:
        log.close()
    return out


def types():
    paths.lcm_types_package()
    return {k: getattr(importlib.import_module(f"dualarm.{v}"), v) for k, v in {**CHANNELS, **EXTRA}.items()}


def can_frame_type():
    types()
    return importlib.import_module("dualarm.can_frame_t").can_frame_t


class LogError(RuntimeError):
    pass


def read(path, prefix: str = "DUALARM_", channels=None, strict: bool = False) -> dict:
    """{suffix: {field: ndarray}} plus {suffix: {'_log_utime': ...}}. An event of a
    known channel that does not decode (wrong fingerprint, truncated: a fault that
    was injected or happened on the wire) is counted in out['_undecodable'][suffix],
    or raises LogError when strict."""
    import lcm
    ty = types()
    want = set(channels or CHANNELS)
    rows: dict[str, list] = {k: [] for k in want}
    bad: dict[str, int] = {}
    size: dict[str, int] = {}
    stamps: dict[str, list] = {k: [] for k in want}
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if not ev.channel.startswith(prefix):
                continue
            suffix = ev.channel[len(prefix):]
            if suffix not in want:
                continue
            try:
                msg = ty[suffix].decode(ev.data)
                if suffix not in size:   # fixed-size types: one encoded size per type
                    size[suffix] = len(msg.encode())
                if suffix not in VARIABLE and len(ev.data) != size[suffix]:
                    raise ValueError(f"{len(ev.data)} bytes, the type has {size[suffix]}")
            except (ValueError, struct.error) as e:
                if strict:
                    raise LogError(f"{path}: event {ev.eventnum} on {ev.channel}: {e}") from e
                bad[suffix] = bad.get(suffix, 0) + 1
                continue
            rows[suffix].append(msg)
            stamps[suffix].append(ev.timestamp)
    finally:
        log.close()
    out = {}
    for k, msgs in rows.items():
        if not msgs:
            out[k] = {}
            continue
        fields = msgs[0].__slots__
        out[k] = {f: np.array([getattr(m, f) for m in msgs]) for f in fields}
        out[k]["_log_utime"] = np.array(stamps[k], dtype=np.int64)
    out["_undecodable"] = bad
    return out
