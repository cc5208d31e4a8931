"""Sweeps of batch runs (dualarm_vdc.sweeps.batch) on Dask.

    make sweep ARGS="--spec host/sweeps/<name>.toml [--out DIR] [--workers N] [--scheduler tcp://HOST:8786]"

A spec (TOML) names the scenario keys and their values:

    [sweep]
    name = "environment"                   # the output directory's name (default: the file's stem)
    scenario = "host/scenarios/paper.toml" # optional
    algorithms = [1, 3]                    # default [1]
    cycles = 10000                         # default: the scenario's duration
    seeds = [1, 2]                         # run.seed values (default: the scenario's)

    [grid]                                 # every combination of these
    "environment.stiffness" = {logspace = [1000.0, 100000.0, 8]}
    "controller.K_D" = [5.0, 20.0, 80.0]   # or {linspace = [lo, hi, n]}

    [sample]                               # n points drawn in a box, crossed with the grid
    method = "lhs"                         # or "random"
    n = 100
    seed = 3
    "controller.alpha" = [0.002, 0.02]     # uniform in [lo, hi]; {log = [lo, hi]} for log-uniform
    "run.seed" = {int = [1, 1000000]}      # an integer in [lo, hi]

Every run has an id: a hash of its algorithm, cycles and overrides. Its result is one row, written the
moment it arrives as its own Parquet file (`parts/<id>.parquet`, written to a temporary name and renamed),
so a killed client loses no finished run, and a rerun skips the ids already there: a sweep resumes and
never duplicates a row. A killed worker's runs are run again by Dask on another worker; only the client
writes rows, once per id. At the end the parts are merged into `runs/sweeps/NAME.parquet` (one row per run:
the overrides, the metrics, the status counts, the verdict, the versions and the git revision), beside the
directory `runs/sweeps/NAME/` that holds the parts, the spec and `summary.json`.

By default the sweep starts a `distributed.LocalCluster` with one worker process per core (one thread
each); `--scheduler` runs the same sweep on an existing cluster, unchanged.
"""
from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import os
import pathlib
import platform
import subprocess
import sys
import time
import tomllib

import numpy as np

from ..core.paths import ROOT

SKIP = {"contact_force_plateaus"}   # a list of dicts: kept as JSON in a column of its own


def _values(v) -> list:
    if isinstance(v, dict):
        if "linspace" in v:
            lo, hi, n = v["linspace"]
            return [float(x) for x in np.linspace(lo, hi, int(n))]
        if "logspace" in v:
            lo, hi, n = v["logspace"]
            return [float(x) for x in np.geomspace(lo, hi, int(n))]
        raise ValueError(f"a grid entry takes a list, {{linspace = [lo, hi, n]}} or {{logspace = [lo, hi, n]}}: {v}")
    return list(v) if isinstance(v, list) else [v]


def _sample(sec: dict) -> list[dict]:
    keys = [k for k in sec if k not in ("method", "n", "seed")]
    if not keys:
        return [{}]
    n, rng = int(sec.get("n", 10)), np.random.default_rng(int(sec.get("seed", 0)))
    method = sec.get("method", "lhs")
    if method == "lhs":   # one point in each of n strata per dimension, the strata paired at random
        u = (np.stack([rng.permutation(n) for _ in keys], axis=1) + rng.random((n, len(keys)))) / n
    elif method == "random":
        u = rng.random((n, len(keys)))
    else:
        raise ValueError(f"[sample] method must be lhs or random, not {method!r}")
    pts = []
    for row in u:
        p = {}
        for k, x in zip(keys, row):
            b = sec[k]
            if isinstance(b, dict) and "log" in b:
                lo, hi = b["log"]
                p[k] = float(np.exp(np.log(lo) + x * (np.log(hi) - np.log(lo))))
            elif isinstance(b, dict) and "int" in b:   # an integer in [lo, hi], each equally likely
                lo, hi = b["int"]
                p[k] = int(lo + min(int(x * (hi - lo + 1)), hi - lo))
            else:
                lo, hi = b
                p[k] = float(lo + x * (hi - lo))
        pts.append(p)
    return pts


def expand(spec: dict) -> list[dict]:
    """The runs of a spec, in a deterministic order: {id, algorithm, cycles, sets: {key: value}}."""
    sw = spec.get("sweep", {})
    grid = spec.get("grid", {})
    keys = sorted(grid)
    combos = [dict(zip(keys, c)) for c in itertools.product(*(_values(grid[k]) for k in keys))] if keys else [{}]
    samples = _sample(spec.get("sample", {}))
    seeds = sw.get("seeds", [None])
    runs = []
    for alg in sw.get("algorithms", [1]):
        for seed in seeds:
            for g in combos:
                for s in samples:
                    sets = {**g, **s}
                    if seed is not None:
                        sets["run.seed"] = int(seed)
                    key = json.dumps({"algorithm": alg, "cycles": sw.get("cycles"), "sets": sets}, sort_keys=True)
                    runs.append({"id": hashlib.sha1(key.encode()).hexdigest()[:16], "algorithm": int(alg),
                                 "cycles": sw.get("cycles"), "sets": sets})
    ids = [r["id"] for r in runs]
    if len(set(ids)) != len(ids):
        raise ValueError("the spec repeats a run (the same algorithm, cycles and values twice)")
    return runs


def run_one(run: dict, scenario: str | None) -> dict:
    """One run on a worker: the row of its result."""
    from . import batch
    from ..model import scenario as S
    t0 = time.perf_counter()
    try:
        sc = S.load(scenario, sets=[f"{k}={json.dumps(v)}" for k, v in sorted(run["sets"].items())])
        r = batch.run(sc, run["algorithm"], run["cycles"])
        err = None
    except Exception as e:   # a refused configuration is a result too (its row says why)
        r, err = None, f"{type(e).__name__}: {e}"
    row = {"id": run["id"], "algorithm": run["algorithm"], "worker_wall_s": time.perf_counter() - t0,
           **{f"set.{k}": v for k, v in run["sets"].items()}}
    if r is None:
        row.update({"status": "error", "error": err, "stable": False})
        return row
    m = r["metrics"]
    # the metrics under metrics.json's own names (the overrides carry "set.")
    row.update({k: v for k, v in m.items() if k not in SKIP})
    row.update({"status": "stable" if r["stable"] else "unstable",
                "contact_force_plateaus": json.dumps(m["contact_force_plateaus"]), "error": None,
                "status_counts": json.dumps(r["status_counts"]), "stable": bool(r["stable"]),
                "unstable_because": json.dumps(r["unstable_because"]), "run_wall_s": r["wall_s"]})
    return row


def versions() -> dict:
    import dask
    import distributed
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             timeout=10).stdout.strip() or None
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                    capture_output=True, text=True, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        rev, dirty = None, None
    return {"git_revision": rev, "git_dirty": dirty, "python": platform.python_version(),
            "numpy": np.__version__, "dask": dask.__version__, "distributed": distributed.__version__}


def write_part(parts: pathlib.Path, row: dict) -> None:
    import pandas as pd
    tmp = parts / f".{row['id']}.tmp"
    pd.DataFrame([row]).to_parquet(tmp, index=False)
    os.replace(tmp, parts / f"{row['id']}.parquet")   # atomic: a part is whole or absent


def results_path(out: pathlib.Path) -> pathlib.Path:
    """The merged results of the sweep whose working directory is out: out's sibling NAME.parquet."""
    return out.parent / (out.name + ".parquet")


def merge(out: pathlib.Path) -> "pd.DataFrame":
    """The parts merged into one table, sorted by id (pyarrow reads the small files in parallel: pandas'
    read_parquet one by one took 6.5 s for 1,000 of them)."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq
    from concurrent.futures import ThreadPoolExecutor
    files = sorted((out / "parts").glob("*.parquet"))
    if files:
        with ThreadPoolExecutor(max_workers=4) as ex:
            tables = list(ex.map(pq.read_table, files))
        df = pa.concat_tables(tables, promote_options="permissive").to_pandas()
        # parts written before the metric columns lost their "m." prefix
        legacy = [c for c in df.columns if c.startswith("m.")]
        if legacy:
            for c in legacy:
                df[c[2:]] = df[c] if c[2:] not in df.columns else df[c[2:]].fillna(df[c])
            df = df.drop(columns=legacy)
        # status follows from error and stable (run_one writes the same); older parts lack it
        df["status"] = np.where(df["error"].notna(), "error", np.where(df["stable"].astype(bool), "stable", "unstable"))
        df = df.sort_values("id", kind="stable").reset_index(drop=True)
    else:
        df = pd.DataFrame()
    tmp = out / ".results.tmp"
    df.to_parquet(tmp, index=False)
    os.replace(tmp, results_path(out))
    return df


def sweep(spec_path: pathlib.Path, out: pathlib.Path | None = None, workers: int | None = None,
          scheduler: str | None = None, progress: bool = True) -> dict:
    from distributed import Client, LocalCluster, as_completed
    spec = tomllib.loads(spec_path.read_text())
    sw = spec.get("sweep", {})
    out = out or ROOT / "runs" / "sweeps" / sw.get("name", spec_path.stem)
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    for t in parts.glob(".*.tmp"):   # a part a killed client left half written
        t.unlink()
    runs = expand(spec)
    done = {p.stem for p in parts.glob("*.parquet")}
    todo = [r for r in runs if r["id"] not in done]
    scenario = sw.get("scenario")
    if scenario:
        scenario = str((ROOT / scenario) if not pathlib.Path(scenario).is_absolute() else scenario)
    ver = versions()
    (out / "spec.toml").write_text(spec_path.read_text())
    t0 = time.perf_counter()
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               host="127.0.0.1")
        client = Client(cluster)
    n_workers = len(client.scheduler_info()["workers"])
    t_ready = time.perf_counter()
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="run", desc=f"sweep {out.name}", smoothing=0.1)
    worker_s = 0.0
    try:
        futures = [client.submit(run_one, r, scenario, key=f"run-{r['id']}", pure=False) for r in todo]
        for fut in as_completed(futures):
            row = fut.result()
            row.update(ver)
            write_part(parts, row)
            worker_s += row["worker_wall_s"]
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - t_ready
    df = merge(out)
    total = time.perf_counter() - t0
    summary = {"spec": spec_path.name, "cpus": os.cpu_count(), "runs": len(runs), "ran_now": len(todo), "skipped_done": len(runs) - len(todo), "rows": int(len(df)),
               "workers": n_workers, "wall_s": round(wall, 3), "cluster_start_s": round(t_ready - t0, 3),
               "total_s": round(total, 3),
               "runs_per_s": round(len(todo) / wall, 2) if todo and wall > 0 else None,
               "dask_overhead_per_run_s": round((wall * n_workers - worker_s) / len(todo), 4) if todo else None,
               "stable": int(df["stable"].sum()) if len(df) else 0, "results": str(results_path(out))}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spec", required=True, help="the sweep's spec TOML (host/sweeps/NAME.toml)")
    ap.add_argument("--out", default=None, help="working directory (default: runs/sweeps/NAME)")
    ap.add_argument("--workers", type=int, default=None, help="local cluster: worker processes (default: one per core)")
    ap.add_argument("--scheduler", default=None, help="run on an existing Dask cluster, e.g. tcp://HOST:8786")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    try:
        s = sweep(pathlib.Path(a.spec), pathlib.Path(a.out) if a.out else None, a.workers, a.scheduler,
                  not a.no_progress)
    except (ValueError, OSError) as e:
        print(f"sweep: {e}", file=sys.stderr)
        return 1
    print(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
