#!/usr/bin/env python3
"""Read dualarm-vdc LCM logs (any run: in-process or host-in-the-loop).

  tools/logtool.py npz LOG OUT.npz          every channel's fields as numpy arrays (CHANNEL.field)
  tools/logtool.py metrics LOG [LOG ...]    the metrics of `make run`, as JSON
  tools/logtool.py figures OUTDIR LOG1 [LOG2 LOG3 LOG4]   Figures 4-10 from the logs of algorithms 1..4
  tools/logtool.py summary LOG              channels, event counts, first/last cycle
"""
import json
import pathlib
import sys


import numpy as np  # noqa: E402

from dualarm_vdc.jobs import figures  # noqa: E402
from dualarm_vdc.core import logs, metrics  # noqa: E402


def main(argv):
    if len(argv) < 2 or argv[0] not in ("npz", "metrics", "figures", "summary"):
        print(__doc__, file=sys.stderr)
        return 2
    cmd, args = argv[0], argv[1:]
    if cmd == "npz":
        if len(args) != 2:
            print(__doc__, file=sys.stderr)
            return 2
        L = logs.read(args[0])
        np.savez_compressed(args[1], **{f"{ch}.{k}": v for ch, d in L.items() if not ch.startswith("_") for k, v in d.items()})
        print(f"wrote {args[1]}: {sum(len(d) for ch, d in L.items() if not ch.startswith('_'))} arrays")
    elif cmd == "metrics":
        out = {pathlib.Path(a).stem: metrics.compute(logs.read(a)) for a in args}
        print(json.dumps(out, indent=2))
    elif cmd == "figures":
        outdir = pathlib.Path(args[0])
        outdir.mkdir(parents=True, exist_ok=True)
        S = {i + 1: metrics.series(logs.read(a)) for i, a in enumerate(args[1:])}
        for f in figures.paper_figures(outdir, S):
            print(f)
    else:
        L = logs.read(args[0])
        for ch, d in L.items():
            if ch.startswith("_"):
                if d:
                    print(f"undecodable events: {d}")
                continue
            if d:
                print(f"{ch:<9s} {len(d['cycle']):7d} events, cycles {d['cycle'][0]}..{d['cycle'][-1]}")
            else:
                print(f"{ch:<9s}       0 events")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
