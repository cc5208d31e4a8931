"""Whether two runs' records are the same, field by field, but for the wall-clock timing (cycle_ns): the
check that a change of structure kept the behaviour. Reads the `.npz` records (the dual-Panda runs) and the
`.lcmlog` logs (the planar runs) of two output directories.

    .venv/bin/python tools/records_diff.py runs/before runs/after     # exit 0: the same
"""
import argparse
import pathlib
import sys

import numpy as np

from dualarm_vdc.core import logs

WALL_CLOCK = ("cycle_ns",)


def differences(a: pathlib.Path, b: pathlib.Path) -> dict:
    out = {}
    for f in sorted(a.glob("*.npz")):
        if not (b / f.name).exists():
            out[f.name] = ["missing"]
            continue
        x, y = np.load(f), np.load(b / f.name)
        out[f.name] = sorted(set(x.files) ^ set(y.files)) + [
            k for k in x.files if k in y.files and k not in WALL_CLOCK and x[k].tobytes() != y[k].tobytes()]
    for f in sorted(a.glob("*.lcmlog")):
        if not (b / f.name).exists():
            out[f.name] = ["missing"]
            continue
        x, y = logs.read(f), logs.read(b / f.name)
        out[f.name] = [f"{c}.{k}" for c in x if isinstance(x[c], dict) for k in x[c]
                       if k not in WALL_CLOCK and np.asarray(x[c][k]).tobytes() != np.asarray(y[c].get(k)).tobytes()]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before")
    ap.add_argument("after")
    a = ap.parse_args(argv)
    d = differences(pathlib.Path(a.before), pathlib.Path(a.after))
    if not d:
        print("records_diff: no records found", file=sys.stderr)
        return 2
    for name, fields in d.items():
        print(f"{name}: {'same' if not fields else 'differs: ' + ', '.join(fields)}")
    return 0 if not any(d.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
