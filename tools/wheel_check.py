"""make wheel-check: the package as a real cluster's worker sees it.

Builds the wheel of this checkout (pip wheel: scikit-build-core runs host/CMakeLists.txt with DP_WHEEL=ON),
installs it into a new venv outside the checkout that holds nothing else (the wheel and its pinned
dependencies), starts `dask scheduler` and `dask worker` from that venv in a directory outside the checkout
with an environment that names no path of the checkout, and runs the smoke sweep against them from the checkout's `make sweep ... --scheduler`.

It fails unless: the worker imports dualarm_vdc from the venv's site-packages (not from this checkout),
the wheel's `dualarm-vdc --help` lists the subcommands, and every run of the sweep has a row with no error.

    .venv/bin/python tools/wheel_check.py [--work DIR] [--keep]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import socket
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def sh(cmd, **kw):
    print("wheel-check: " + " ".join(map(str, cmd)), flush=True)
    return subprocess.run([str(c) for c in cmd], check=True, **kw)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", default=None, help="working directory (default: a new temporary one)")
    ap.add_argument("--keep", action="store_true", help="keep the working directory")
    a = ap.parse_args(argv)
    work = pathlib.Path(a.work or tempfile.mkdtemp(prefix="dualarm-wheel-"))
    work.mkdir(parents=True, exist_ok=True)
    # the environment of a fresh shell: the pip settings of this machine (index, certificates), nothing that
    # points Python at this checkout
    env = {k: v for k, v in os.environ.items() if k in ("PATH", "HOME", "LANG", "TMPDIR") or k.startswith("PIP_")}
    procs = []
    try:
        wheels = work / "wheels"
        sh([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--disable-pip-version-check", "-w", wheels, ROOT],
           env=env)
        whl = sorted(wheels.glob("dualarm_vdc-*.whl"))[-1]
        venv = work / "venv"
        base = os.environ.get("PYTHON", shutil.which("python3"))
        sh([base, "-m", "venv", venv], env=env, cwd=work)
        sh([venv / "bin/pip", "install", "-q", "--disable-pip-version-check", whl], env=env, cwd=work)
        out = subprocess.run([venv / "bin/dualarm-vdc", "--help"], cwd=work, env=env, capture_output=True, text=True)
        if out.returncode != 0 or "sweep" not in out.stdout or "dual-panda-hil" not in out.stdout:
            raise SystemExit(f"wheel-check: FAILED: the wheel's dualarm-vdc --help:\n{out.stdout}{out.stderr}")
        where = subprocess.run([venv / "bin/python", "-c", "import dualarm_vdc, dualarm_vdc.core.paths as p; "
                                "print(dualarm_vdc.__file__); print(p.INSTALLED, p.CHECKOUT)"],
                               cwd=work, env=env, capture_output=True, text=True, check=True).stdout.split("\n")
        if not where[0].startswith(str(venv)) or where[1] != "True None":
            raise SystemExit(f"wheel-check: FAILED: the venv's package is not the wheel's: {where}")
        port = free_port()
        addr = f"tcp://127.0.0.1:{port}"
        log = work / "cluster.log"
        with open(log, "w") as f:
            procs.append(subprocess.Popen([venv / "bin/dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                           "--no-dashboard"], cwd=work, env=env, stdout=f, stderr=f))
            time.sleep(2)
            procs.append(subprocess.Popen([venv / "bin/dask", "worker", addr, "--nworkers", "1", "--nthreads", "1",
                                           "--no-dashboard"], cwd=work, env=env, stdout=f, stderr=f))
        from distributed import Client
        with Client(addr, timeout=60) as c:
            c.wait_for_workers(1, timeout=60)
            seen = c.run(lambda: __import__("dualarm_vdc").__file__)
        files = list(seen.values())
        if not files or not all(x.startswith(str(venv)) for x in files):
            raise SystemExit(f"wheel-check: FAILED: a worker imports dualarm_vdc from {files}")
        sweep_out = work / "sweep"
        sh(["make", "-s", "-C", ROOT, "sweep",
            f"ARGS=--spec host/sweeps/smoke.toml --out {sweep_out} --scheduler {addr} --no-progress"], env=env)
        summary = json.loads((sweep_out / "summary.json").read_text())
        import pandas as pd
        df = pd.read_parquet(summary["results"])
        errors = int(df["error"].notna().sum()) if "error" in df else 0
        print(json.dumps({"wheel": whl.name, "worker_package": files[0], "runs": int(len(df)), "errors": errors,
                          "stable": int(df["stable"].sum())}, indent=1))
        if len(df) == 0 or errors:
            raise SystemExit(f"wheel-check: FAILED: {errors} of {len(df)} runs failed on the wheel's worker")
        (ROOT / "runs").mkdir(exist_ok=True)
        (ROOT / "runs" / "wheel-check.json").write_text(json.dumps(
            {"wheel": whl.name, "worker_package": files[0], "runs": int(len(df)), "errors": errors}, indent=1) + "\n")
        print("wheel-check: ok")
        return 0
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        if not a.keep and not a.work:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
