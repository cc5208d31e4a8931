"""The A/B state store killed in mid-write, many times at random points.

A writer (build/host/persist_stress) stores slot after slot in 64-byte pieces
with 20 us between them, so that a kill lands inside a write most of the time;
it is killed with SIGKILL after a random delay, and a loader then restores
from the file as a restarted controller would and checks every byte of what it
restored against what the writer stored with that sequence number.

    dualarm-vdc persist-kill [--kills 1000] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time

from ..core.paths import native as build_dir


def run(kills: int = 1000, seed: int = 1, chunk: int = 64, pause_us: int = 20) -> dict:
    exe = str(build_dir() / "persist_stress")
    rng = random.Random(seed)
    res = {"kills": 0, "corrupt_loads": 0, "cold_starts": 0, "torn_or_corrupt_slots_refused": 0,
           "seq_went_back": 0, "loads": 0}
    last_seq = 0
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "state.bin")
        for i in range(kills):
            w = subprocess.Popen([exe, "write", path, str(chunk), str(pause_us)], stdout=subprocess.PIPE, text=True)
            w.stdout.readline()                                 # "ready N": the file is open, writing begins
            time.sleep(rng.uniform(0.0, 0.004))
            w.send_signal(signal.SIGKILL)
            w.wait()
            w.stdout.close()
            res["kills"] += 1
            r = subprocess.run([exe, "load", path], capture_output=True, text=True, check=True)
            out = json.loads(r.stdout)
            res["loads"] += 1
            res["torn_or_corrupt_slots_refused"] += out["refused"]
            if out["slot"] < 0:
                res["cold_starts"] += 1
                continue
            if not out["consistent"]:
                res["corrupt_loads"] += 1
            if out["seq"] < last_seq:
                res["seq_went_back"] += 1                    # an older state than one already restored
            last_seq = max(last_seq, out["seq"])
    res["last_seq"] = last_seq
    res["pass"] = res["corrupt_loads"] == 0 and res["seq_went_back"] == 0 and res["kills"] == kills
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kills", type=int, default=1000, help="kills of the writer in mid-write")
    ap.add_argument("--seed", type=int, default=1, help="the seed of the kill times")
    a = ap.parse_args(argv)
    r = run(a.kills, a.seed)
    print(json.dumps(r, indent=1))
    return 0 if r["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
