"""A run as MCAP, the format Foxglove and PlotJuggler open.

    dualarm-vdc export RUN [RUN ...] [--out F.mcap | --out-dir DIR]

RUN is an LCM log of a run (`*.lcmlog`: `make run`'s planar runs, host-in-the-loop, PIL, the dual-Panda run's
`algorithm_N.lcmlog`) or a per-cycle record (`*.npz`: the dual-Panda run's `algorithm_N.npz`, the dual-FR3
link's and cell's records), or a directory holding such files (each is exported). The output is RUN with
`.mcap` for its suffix, next to it, unless --out or --out-dir says otherwise.

Every channel carries a JSON schema (schema encoding `jsonschema`, message encoding `json`), which Foxglove
reads:
- an LCM log: a channel per LCM channel of a type of ours (lcm_types/), the schema generated from the type's
  fields (lcm-gen's __typenames__ and __dimensions__), one message per event, at the event's timestamp (the
  simulated time of a lockstep run, the host's clock of a real-time one); an event that does not decode
  (a fault injected on the wire) goes to `/undecodable` with its channel and size;
- a record: `/record` with one message per cycle (every array whose first axis is the cycles, at its
  time `t`, or for the dual-FR3 link's record at arm a's message id `ids[:, 0]` in ms), `/record_static` with one message holding the rest at the first cycle's time.
A non-finite number is written as null (JSON has no NaN); the schema allows it. Byte arrays are base64
(`contentEncoding`). The file's metadata record `dualarm-vdc` names the version and the source.
"""
from __future__ import annotations

import argparse
import base64
import json
import math
import pathlib
import sys

import numpy as np

from ..core import logs, version

LCM_INT = {"int8_t", "int16_t", "int32_t", "int64_t"}
LCM_FLOAT = {"float", "double"}


def _scalar_schema(typename: str) -> dict:
    if typename in LCM_INT:
        return {"type": "integer"}
    if typename in LCM_FLOAT:
        return {"type": ["number", "null"]}
    if typename == "boolean":
        return {"type": "boolean"}
    if typename == "string":
        return {"type": "string"}
    raise ValueError(f"LCM type {typename} has no JSON schema here")


def lcm_schema(cls) -> dict:
    """The JSON schema of an lcm-gen Python type: a property per field, arrays nested per dimension (a
    byte array as one base64 string)."""
    props = {}
    for name, tn, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if tn == "byte" and dims:
            s = {"type": "string", "contentEncoding": "base64"}
            dims = dims[:-1]
        elif tn == "byte":
            s = {"type": "integer"}
        else:
            s = _scalar_schema(tn)
        for d in reversed(dims or []):
            s = {"type": "array", "items": s, **({"minItems": d, "maxItems": d} if isinstance(d, int) else {})}
        props[name] = s
    return {"title": f"dualarm.{cls.__name__}", "description": (cls.__doc__ or "").strip(), "type": "object",
            "properties": props, "required": list(cls.__slots__)}


def _finite(v):
    """JSON for a value: nested lists, NaN and infinities as None."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def lcm_message(msg) -> dict:
    out = {}
    for name, tn, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        v = getattr(msg, name)
        if tn == "byte" and dims:
            if len(dims) == 1:
                v = base64.b64encode(bytes(v)).decode()
            else:
                v = [base64.b64encode(bytes(x)).decode() for x in v]
        out[name] = _finite(v)
    return out


def _array_schema(a: np.ndarray) -> dict:
    if a.dtype.kind in "iu":
        s = {"type": "integer"}
    elif a.dtype.kind == "b":
        s = {"type": "boolean"}
    elif a.dtype.kind == "f":
        s = {"type": ["number", "null"]}
    else:
        s = {"type": "string"}
    for d in reversed(a.shape):
        s = {"type": "array", "items": s, "minItems": d, "maxItems": d}
    return s


def _json_value(a: np.ndarray):
    if a.dtype.kind == "f":
        return _finite(a.tolist())
    if a.dtype.kind in "iub":
        return a.tolist()
    return np.vectorize(str)(a).tolist() if a.ndim else str(a)


class _Out:
    """An MCAP writer with a JSON-schema channel per topic."""

    def __init__(self, path: pathlib.Path, source: pathlib.Path, kind: str):
        from mcap.writer import Writer
        path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(path, "wb")
        self.w = Writer(self.f)
        self.w.start(profile="", library=f"dualarm-vdc {version.__version__}")
        self.w.add_metadata("dualarm-vdc", {"version": version.__version__, "source": str(source), "kind": kind})
        self.channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}          # messages per topic so far: the next one's sequence number

    def channel(self, topic: str, schema: dict, metadata: dict | None = None) -> None:
        sid = self.w.register_schema(name=schema["title"], encoding="jsonschema",
                                     data=json.dumps(schema).encode())
        self.channels[topic] = self.w.register_channel(topic=topic, message_encoding="json", schema_id=sid,
                                                       metadata=metadata or {})
        self.counts[topic] = 0

    def message(self, topic: str, t_ns: int, doc: dict) -> None:
        self.w.add_message(channel_id=self.channels[topic], log_time=t_ns, publish_time=t_ns,
                           data=json.dumps(doc, allow_nan=False, separators=(",", ":")).encode(),
                           sequence=self.counts[topic])
        self.counts[topic] += 1

    def close(self) -> dict:
        self.w.finish()
        self.f.close()
        return dict(self.counts)


UNDECODABLE = {"title": "dualarm.undecodable", "description": "an LCM event of a known channel that did not decode",
               "type": "object", "properties": {"channel": {"type": "string"}, "bytes": {"type": "integer"},
                                                "error": {"type": "string"}},
               "required": ["channel", "bytes", "error"]}


def export_lcm(src: pathlib.Path, dst: pathlib.Path) -> dict:
    """{topic: messages} written. A channel is decoded as one of our types by its suffix (logs.CHANNELS,
    logs.EXTRA: DUALARM_STATE, ..._CAN, ..._HIL, any prefix); other channels are left out and counted."""
    import lcm
    import struct
    ty = logs.types()
    out = _Out(dst, src, "lcm-log")
    skipped: dict[str, int] = {}
    log = lcm.EventLog(str(src), "r")
    try:
        for ev in log:
            suffix = next((s for s in ty if ev.channel.endswith("_" + s) or ev.channel == s), None)
            if suffix is None:
                skipped[ev.channel] = skipped.get(ev.channel, 0) + 1
                continue
            cls = ty[suffix]
            t_ns = int(ev.timestamp) * 1000
            try:
                msg = cls.decode(ev.data)
            except (ValueError, struct.error) as e:
                if "/undecodable" not in out.channels:
                    out.channel("/undecodable", UNDECODABLE)
                out.message("/undecodable", t_ns, {"channel": ev.channel, "bytes": len(ev.data), "error": str(e)})
                continue
            if ev.channel not in out.channels:
                out.channel(ev.channel, lcm_schema(cls), {"lcm_type": f"dualarm.{cls.__name__}"})
            if suffix == "RUN":    # who wrote the log, in which version: also the file's metadata
                out.w.add_metadata("run_info", {"writer": msg.writer, "version": msg.version})
            out.message(ev.channel, t_ns, lcm_message(msg))
    finally:
        log.close()
    counts = out.close()
    if skipped:
        print(f"{src}: channels of no type of ours, left out: " +
              ", ".join(f"{c} ({n})" for c, n in sorted(skipped.items())), file=sys.stderr)
    return counts


def export_npz(src: pathlib.Path, dst: pathlib.Path) -> dict:
    """{topic: messages} written: `/record` a message per cycle (arrays whose first axis has len(t) entries),
    `/record_static` the rest, once."""
    with np.load(src, allow_pickle=False) as z:
        rec = {k: z[k] for k in z.files}
    if "t" in rec and rec["t"].ndim == 1:
        t = rec["t"]
    elif "ids" in rec and rec["ids"].ndim == 2:
        t = rec["ids"][:, 0] * 1e-3          # the dual-FR3 link's record: arm a's message id [ms]
    else:
        raise ValueError(f"{src}: no per-cycle time 't' (or a link record's 'ids'): not a record of ours")
    n = len(t)
    per = {k: v for k, v in rec.items() if v.ndim >= 1 and v.shape[0] == n}
    rest = {k: v for k, v in rec.items() if k not in per}
    out = _Out(dst, src, "record")
    out.channel("/record", {"title": f"dualarm.record.{src.stem}", "type": "object",
                            "description": f"one cycle of {src.name}", "required": list(per),
                            "properties": {k: _array_schema(v[0]) for k, v in per.items()}},
                {"cycles": str(n)})
    t_ns = np.round(np.nan_to_num(t) * 1e9).astype(np.int64)
    t_ns = np.maximum(t_ns, 0)
    for i in range(n):
        out.message("/record", int(t_ns[i]), {k: _json_value(v[i]) for k, v in per.items()})
    if rest:
        out.channel("/record_static", {"title": f"dualarm.record_static.{src.stem}", "type": "object",
                                       "description": f"what {src.name} holds that is not per cycle",
                                       "required": list(rest),
                                       "properties": {k: _array_schema(v) for k, v in rest.items()}})
        out.message("/record_static", int(t_ns[0]) if n else 0, {k: _json_value(v) for k, v in rest.items()})
    return out.close()


def export(src: pathlib.Path, dst: pathlib.Path) -> dict:
    if src.suffix == ".lcmlog" or src.suffix == ".lcm":
        return export_lcm(src, dst)
    if src.suffix == ".npz":
        return export_npz(src, dst)
    raise ValueError(f"{src}: not an LCM log (.lcmlog) or a record (.npz)")


def sources(paths_: list[pathlib.Path]) -> list[pathlib.Path]:
    out = []
    for p in paths_:
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.suffix in (".lcmlog", ".npz"))
        elif p.exists():
            out.append(p)
        else:
            raise FileNotFoundError(f"{p}: no such file or directory")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dualarm-vdc export", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("runs", nargs="+", type=pathlib.Path, help="LCM logs, records (.npz) or directories of them")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--out", type=pathlib.Path, help="the MCAP file (one RUN only)")
    g.add_argument("--out-dir", type=pathlib.Path, help="write each RUN's MCAP here")
    a = ap.parse_args(argv)
    try:
        srcs = sources(a.runs)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not srcs:
        print("error: no .lcmlog or .npz among " + ", ".join(map(str, a.runs)), file=sys.stderr)
        return 2
    if a.out is not None and len(srcs) != 1:
        print(f"error: --out takes one run; {len(srcs)} given (use --out-dir)", file=sys.stderr)
        return 2
    for src in srcs:
        dst = a.out or (a.out_dir / (src.stem + ".mcap") if a.out_dir else src.with_suffix(".mcap"))
        try:
            counts = export(src, dst)
        except (ValueError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"{dst}: " + ", ".join(f"{t} {n}" for t, n in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
