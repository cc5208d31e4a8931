"""The ranges of every scalar of the controller, measured, and the Q formats they call for.

    dualarm-vdc ranges [--samples 250] [--algorithms 1,2,3,4] [--workers 2] [--out docs/results/ranges.json]

The double build runs the paper's scenario and the Monte Carlo sweep (host/sweeps/monte_carlo.toml: seeds and
+-30 % model errors) in process, instrumented: after every cycle the in-process loop (dp_sim's range watch)
updates the minimum, the maximum and the smallest non-zero magnitude of every scalar of the controller's state
(`vdc_ctrl_t`: the learnt parameters, the filters, the integrators and the cycle's intermediates in its work
area `w`), of its output (`vdc_output_t`) and of its diagnostics (`vdc_diag_t`). A run that is not stable by
the batch criterion (docs/sweeps.md) is not part of the ranges (a diverging loop's values are no range to
design for); the report names them. The paper's own four runs are always part of them, algorithm 2's bounce
too: the paper's findings must hold on a fixed-point build.

Each field (the elements of an array together: one array, one format) gets a proposed Q format for a signed
32-bit word: I integer bits for HEADROOM times its largest magnitude, F = 31 - I fractional bits. The watch
also counts every value's binary magnitude, so the report gives, of the field's non-zero values, the share
below the format's resolution 2^-F (they become 0) and the share kept with fewer than SIGNIFICANT_BITS
significant bits (coarse); values below 2^-ROUNDOFF_BITS of the field's largest are the double build's
round-off of an exact zero (a rotation's off-plane entries of a planar arm) and counted apart. A field whose coarse share is above COARSE_LIMIT, or that needs more integer bits
than the word has, is not served by one Q format of 32 bits and is marked: it needs a wider word, a scale of
its own per element, or a change of variable. For the controller's state the watch also counts the
magnitude of each scalar's change from one cycle to the next: the share of those changes below the format's
resolution is what a state updated by increments (an integrator, an adaptation law) would lose per cycle.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np

from ..core import version
from ..core.paths import ROOT

HEADROOM = 4.0           # the format holds 4 times the largest magnitude seen (two bits)
WORD_BITS = 32
REGIONS = ("vdc_ctrl_t", "vdc_output_t", "vdc_diag_t")
BINS = 128               # dp_sim's magnitude bins: bin b holds 2^(b - 64) <= |v| < 2^(b - 63); bin 0 the zeros
SIGNIFICANT_BITS = 8     # a value kept with fewer significant bits than this is coarse
COARSE_LIMIT = 0.01      # one Q format fits a field when at most this fraction of its non-zero values is coarse
ROUNDOFF_BITS = 40       # |v| below 2^-40 of the field's largest: the double build's round-off of an exact zero
STATE = "vdc_ctrl_t."    # the region whose per-cycle changes the watch counts
OUT = ROOT / "docs" / "results" / "ranges.json"


def scalar_fields(ffi, ctype: str, real: str = "double") -> list[tuple[str, int]]:
    """(path, index in the struct viewed as an array of the scalar) of every scalar field of ctype, nested
    structs and arrays expanded: "kf.x[3]", "link[1].theta[0]"."""
    size = ffi.sizeof(real)
    out: list[tuple[str, int]] = []

    def walk(t, off: int, path: str) -> None:
        if t.kind == "struct":
            for name, f in t.fields:
                walk(f.type, off + f.offset, f"{path}.{name}" if path else name)
        elif t.kind == "array":
            for i in range(t.length):
                walk(t.item, off + i * ffi.sizeof(t.item), f"{path}[{i}]")
        elif t.kind == "primitive" and t.cname == real:
            if off % size:
                raise ValueError(f"{ctype}.{path}: not aligned to its scalar")
            out.append((path, off // size))
    walk(ffi.typeof(ctype), 0, "")
    return out


def field_of(path: str) -> str:
    """The field an element belongs to: its indices dropped ("link[1].theta[0]" -> "link[].theta[]")."""
    import re
    return re.sub(r"\[\d+\]", "[]", path)


class Watch:
    """The range watch's arrays for one run (dp_sim_opts_t.watch_*), over the watched scalars of REGIONS."""

    def __init__(self, vdc):
        self.fields = {r: scalar_fields(vdc.ffi, r) for r in REGIONS}
        self.names = [f"{r}.{p}" for r in REGIONS for p, _ in self.fields[r]]
        n = len(self.names)
        self.min = np.full(n, np.inf)
        self.max = np.full(n, -np.inf)
        self.hist = np.zeros((n, BINS), np.int64)
        self.dhist = np.zeros((len(self.fields[REGIONS[0]]), BINS), np.int64)   # the state's per-cycle changes
        self.nonfinite = np.zeros(1, np.int64)
        self.idx = [np.array([i for _, i in self.fields[r]], np.int32) for r in REGIONS]
        self._keep = []

    def attach(self, ffi, opts) -> None:
        """Point opts at this watch's arrays (they stay alive with it)."""
        def ptr(a, ty):
            return ffi.cast(ty, a.ctypes.data)
        for r, ix in enumerate(self.idx):
            opts.watch_idx[r] = ptr(ix, "int32_t *")
            opts.watch_n[r] = len(ix)
        opts.watch_min, opts.watch_max = ptr(self.min, "double *"), ptr(self.max, "double *")
        opts.watch_hist = ptr(self.hist, "int64_t *")
        opts.watch_dhist = ptr(self.dhist, "int64_t *")
        opts.watch_nonfinite = ptr(self.nonfinite, "int64_t *")
        self._keep.append(opts)


def run_one(sets: list[str], algorithm: int) -> dict:
    """One instrumented run of the double build: its extremes and whether it was stable."""
    from ..core.lib import load as load_vdc
    from ..model import scenario as S
    from ..model.sim import Sim
    from ..sweeps import batch
    sc = S.load(sets=sets)
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    w = Watch(load_vdc("d"))
    sim = Sim(sc, algorithm, None, variant="d", samples=n, watch=w)
    done = sim.run(n)
    st = sim.stats()
    r = sim.samples(done).copy()
    sim.close()
    stable, why = batch.stability(r, int(st["plant_status"]), sc["run"]["dt"])
    return {"min": w.min, "max": w.max, "hist": w.hist, "dhist": w.dhist, "nonfinite": int(w.nonfinite[0]),
            "stable": bool(stable and done == n), "why": why, "cycles": int(done), "names": w.names}


def runs(samples: int, algorithms: list[int]) -> list[tuple[str, list[str], int]]:
    """(label, sets, algorithm): the paper's scenario, then the Monte Carlo's first `samples` samples."""
    import tomllib
    from ..sweeps import sweep
    out = [(f"paper/alg{a}", [], a) for a in algorithms]
    if samples > 0:
        spec = tomllib.loads((ROOT / "host" / "sweeps" / "monte_carlo.toml").read_text())
        spec["sample"]["n"] = samples
        spec["sweep"]["algorithms"] = algorithms
        for r in sweep.expand(spec):
            out.append((f"mc/{r['id']}/alg{r['algorithm']}",
                        [f"{k}={json.dumps(v)}" for k, v in sorted(r["sets"].items())], r["algorithm"]))
    return out


def q_format(max_abs: float, headroom: float = HEADROOM) -> dict:
    """The signed 32-bit Q format for values up to max_abs with headroom: integer bits, fractional bits, the
    largest value and the resolution it gives."""
    need = max_abs * headroom
    i_bits = max(0, math.ceil(math.log2(need))) if need > 0 else 0
    f_bits = WORD_BITS - 1 - i_bits
    return {"q": f"Q{i_bits}.{f_bits}", "integer_bits": i_bits, "fraction_bits": f_bits,
            "largest": 2.0 ** i_bits - 2.0 ** -f_bits if f_bits >= 0 else 2.0 ** i_bits,
            "resolution": 2.0 ** -f_bits}


def report(results: list[tuple[str, dict]]) -> dict:
    """The stable runs' extremes and magnitudes, per field, with the proposed formats."""
    names = results[0][1]["names"]
    mn, mx = np.full(len(names), np.inf), np.full(len(names), -np.inf)
    hist = np.zeros((len(names), BINS), np.int64)
    dhist = np.zeros((len(names), BINS), np.int64)      # zero beyond the state's rows
    excluded, nonfinite = [], 0
    for label, r in results:
        if not r["stable"] and not label.startswith("paper/"):
            excluded.append({"run": label, "why": r["why"][:2]})
            continue
        mn, mx = np.minimum(mn, r["min"]), np.maximum(mx, r["max"])
        hist += r["hist"]
        if "dhist" in r:
            dhist[:len(r["dhist"])] += r["dhist"]
        nonfinite += r["nonfinite"]
    groups: dict[str, list[int]] = {}
    for k, name in enumerate(names):
        groups.setdefault(field_of(name), []).append(k)
    table = {}
    for name, ks in groups.items():
        h = hist[ks].sum(axis=0)
        nz = int(h[1:].sum())
        row = {"elements": len(ks), "values": int(h.sum()), "nonzero_values": nz}
        if nz == 0:
            table[name] = {**row, "always_zero": True}
            continue
        lo, hi = float(mn[ks].min()), float(mx[ks].max())
        big = max(abs(lo), abs(hi))
        q = q_format(big)
        F = q["fraction_bits"]
        # bin b's values lie below 2^(b - 63): the round-off zeros are the bins below big 2^-ROUNDOFF_BITS
        r0 = int(np.clip(math.floor(math.log2(big)) - ROUNDOFF_BITS + 63, 1, BINS))
        real = int(h[r0:].sum())
        cum = np.cumsum(h[r0:]) / max(real, 1)
        p1 = int(np.searchsorted(cum, 0.01)) + r0 if real else r0   # the bin of the 1st percentile of |v|
        lost = float(h[r0:max(r0, 64 - F)].sum() / max(real, 1))                       # |v| < 2^-F: become 0
        coarse = float(h[r0:max(r0, 64 + SIGNIFICANT_BITS - F)].sum() / max(real, 1))  # < SIGNIFICANT_BITS bits
        table[name] = {**row, "roundoff_zeros": nz - real, "min": lo, "max": hi, "max_abs": big, **q,
                       "magnitude_p1": 2.0 ** (p1 - 64), "below_resolution": round(lost, 6),
                       "coarse": round(coarse, 6),
                       "fits_one_q31": bool(F >= 0 and coarse <= COARSE_LIMIT)}
        if name.startswith(STATE):
            # the state's per-cycle changes, their round-off as the values' (below 2^-ROUNDOFF_BITS of the largest)
            dh = dhist[ks].sum(axis=0)
            moves = int(dh[r0:].sum())
            table[name]["changes"] = moves
            table[name]["changes_below_resolution"] = round(float(dh[r0:max(r0, 64 - F)].sum() / moves), 6) if moves else 0.0
    return {"headroom": HEADROOM, "word_bits": WORD_BITS, "significant_bits": SIGNIFICANT_BITS,
            "coarse_limit": COARSE_LIMIT, "roundoff_bits": ROUNDOFF_BITS,
            "runs": len(results), "runs_in_ranges": len(results) - len(excluded), "excluded": excluded,
            "cycles": int(sum(r["cycles"] for lb, r in results if r["stable"] or lb.startswith("paper/"))),
            "nonfinite_values": int(nonfinite), "scalars": len(names), "fields": len(table),
            "fields_not_one_q31": sorted(k for k, v in table.items() if not v.get("always_zero") and not v["fits_one_q31"]),
            "table": dict(sorted(table.items()))}


def measure(samples: int, algorithms: list[int], workers: int = 1, progress=None) -> dict:
    jobs = runs(samples, algorithms)
    t0 = time.perf_counter()
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(workers) as ex:
            futs = [ex.submit(run_one, sets, alg) for _, sets, alg in jobs]
            results = []
            for (label, _, _), fu in zip(jobs, futs):
                results.append((label, fu.result()))
                if progress:
                    progress(len(results), len(jobs))
    else:
        results = []
        for label, sets, alg in jobs:
            results.append((label, run_one(sets, alg)))
            if progress:
                progress(len(results), len(jobs))
    doc = report(results)
    doc["samples"], doc["algorithms"], doc["wall_s"] = samples, algorithms, round(time.perf_counter() - t0, 1)
    return version.stamp(doc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dualarm-vdc ranges", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("--samples", type=int, default=250, help="Monte Carlo samples after the paper's scenario (0: none)")
    ap.add_argument("--algorithms", default="1,2,3,4", help="the algorithms run on each (comma-separated)")
    ap.add_argument("--workers", type=int, default=2, help="processes running the runs")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="the report (JSON)")
    a = ap.parse_args(argv)
    try:
        algs = [int(x) for x in a.algorithms.split(",")]
    except ValueError:
        print(f"error: --algorithms {a.algorithms}: want e.g. 1,2,3,4", file=sys.stderr)
        return 2
    if a.samples < 0 or a.workers < 1 or not set(algs) <= {1, 2, 3, 4}:
        print("error: --samples >= 0, --workers >= 1, algorithms among 1-4", file=sys.stderr)
        return 2

    def progress(k, n):
        if k % 50 == 0 or k == n:
            print(f"ranges: {k}/{n} runs", file=sys.stderr, flush=True)
    doc = measure(a.samples, algs, a.workers, progress)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {a.out}: {doc['scalars']} scalars in {doc['fields']} fields over {doc['runs_in_ranges']} runs "
          f"({doc['cycles']} cycles; {len(doc['excluded'])} unstable runs left out); "
          f"{len(doc['fields_not_one_q31'])} fields need more than one Q format of {WORD_BITS} bits")
    return 0


if __name__ == "__main__":
    sys.exit(main())
