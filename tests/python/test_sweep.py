"""Sweeps on Dask (dualarm_vdc.sweeps.sweep). The spec's runs and their ids; a row equals the batch
run it stands for; a rerun resumes (runs nothing twice); a killed worker and a killed client lose no
finished row and duplicate none."""
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from dualarm_vdc.sweeps import batch, sweep
from dualarm_vdc.model import scenario as S
from dualarm_vdc.core.paths import ROOT


def load_tool(name: str):
    """A script of tools/, imported from its file."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod

SPEC = """
[sweep]
algorithms = [1, 3]
cycles = {cycles}

[grid]
"environment.stiffness" = {{logspace = [2000.0, 50000.0, {n}]}}
"""


def spec(tmp_path, n=2, cycles=1500) -> pathlib.Path:
    p = tmp_path / "spec.toml"
    p.write_text(SPEC.format(n=n, cycles=cycles))
    return p


def test_the_spec_gives_its_runs():
    import tomllib
    s = tomllib.loads(SPEC.format(n=3, cycles=100) + """
[sample]
method = "lhs"
n = 4
seed = 2
"controller.K_D" = [5.0, 80.0]
"controller.alpha" = {log = [0.001, 0.01]}
""")
    runs = sweep.expand(s)
    assert len(runs) == 2 * 3 * 4 and len({r["id"] for r in runs}) == len(runs)
    assert runs == sweep.expand(s)                                   # deterministic, ids included
    kd = sorted({r["sets"]["controller.K_D"] for r in runs})
    assert len(kd) == 4 and all(5.0 <= x <= 80.0 for x in kd)
    # Latin hypercube: one point in each quarter of each range
    assert sorted(int((x - 5.0) / 75.0 * 4) for x in kd) == [0, 1, 2, 3]
    st = sorted({r["sets"]["environment.stiffness"] for r in runs})
    assert st[0] == pytest.approx(2000.0) and st[-1] == pytest.approx(50000.0)


def test_a_sweep_writes_one_row_per_run_equal_to_the_batch_run(tmp_path):
    out = tmp_path / "out"
    s = sweep.sweep(spec(tmp_path), out, workers=2, progress=False)
    assert s["runs"] == s["ran_now"] == s["rows"] == 4 and s["workers"] == 2
    df = pd.read_parquet(sweep.results_path(out))
    assert len(df) == 4 and df["id"].is_unique and df["git_revision"].notna().all()
    row = df[(df["algorithm"] == 3)].sort_values("set.environment.stiffness").iloc[-1]
    sc = S.load(sets=[f"environment.stiffness={float(row['set.environment.stiffness'])!r}"])
    direct = batch.run(sc, 3, 1500)
    for k, v in direct["metrics"].items():   # all but the wall-clock cycle time, which no two runs share
        if k not in ("contact_force_plateaus", "controller_cycle_ns_median") and v is not None:
            assert row[k] == v, k
    assert json.loads(row["contact_force_plateaus"]) == direct["metrics"]["contact_force_plateaus"]
    assert json.loads(row["status_counts"]) == {str(c): n for c, n in direct["status_counts"].items()}
    # the sweep's columns: every row has status and metrics.json's metrics under their own names
    assert set(direct["metrics"]) <= set(df.columns)
    assert set(df["status"]) <= {"stable", "unstable", "error"} and df["status"].notna().all()
    assert (df["status"] == "stable").tolist() == df["stable"].tolist()
    # resumed: nothing runs again
    again = sweep.sweep(spec(tmp_path), out, workers=1, progress=False)
    assert again["ran_now"] == 0 and again["skipped_done"] == 4 and again["rows"] == 4


def test_a_killed_worker_loses_and_duplicates_nothing(tmp_path):
    """A sweep of 8 runs on a local cluster of 2 workers, one worker SIGKILLed
    as soon as the first row is written; the sweep completes with 8 rows, each id once."""
    from distributed import Client, LocalCluster
    out = tmp_path / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cluster, Client(cluster) as client:
        import threading
        res = {}
        th = threading.Thread(target=lambda: res.update(sweep.sweep(spec(tmp_path, n=4, cycles=6000), out,
                                                                    scheduler=cluster.scheduler_address,
                                                                    progress=False)))
        th.start()
        while not list((out / "parts").glob("*.parquet")) and th.is_alive():
            time.sleep(0.01)
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        os.kill(victim, signal.SIGKILL)                              # a worker dies mid-sweep
        at_kill = len(list((out / "parts").glob("*.parquet")))
        th.join(timeout=300)
        assert victim not in client.run(os.getpid).values()         # it was gone (its nanny started another)
    assert at_kill < 8
    assert res["runs"] == 8 and res["rows"] == 8
    n_before_kill = res["ran_now"]
    assert n_before_kill == 8
    df = pd.read_parquet(sweep.results_path(out))
    assert len(df) == 8 and df["id"].is_unique
    assert sorted(df["id"]) == sorted(r["id"] for r in sweep.expand(__import__("tomllib").loads(
        (tmp_path / "spec.toml").read_text())))


def test_a_killed_client_loses_and_duplicates_nothing(tmp_path):
    out = tmp_path / "out"
    sp = spec(tmp_path, n=8, cycles=6000)
    env = dict(os.environ)
    p = subprocess.Popen([sys.executable, "-m", "dualarm_vdc.sweeps.sweep", "--spec", str(sp), "--out", str(out),
                          "--workers", "2", "--no-progress"], env=env, start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while len(list((out / "parts").glob("*.parquet"))) < 3 and time.time() - t0 < 120:
        time.sleep(0.01)
    os.killpg(p.pid, signal.SIGKILL)                                 # the client and its cluster die
    p.wait()
    before = {f.name: f.stat().st_mtime_ns for f in (out / "parts").glob("*.parquet")}
    assert 3 <= len(before) < 16
    s = sweep.sweep(sp, out, workers=2, progress=False)
    assert s["skipped_done"] == len(before) and s["ran_now"] == 16 - len(before) and s["rows"] == 16
    after = {f.name: f.stat().st_mtime_ns for f in (out / "parts").glob("*.parquet")}
    assert all(after[k] == v for k, v in before.items())             # the finished rows were kept, not redone
    df = pd.read_parquet(sweep.results_path(out))
    assert len(df) == 16 and df["id"].is_unique
    assert not list((out / "parts").glob(".*.tmp"))


def test_the_figures_of_a_sweep_and_the_bound_of_eq_66(tmp_path):
    """tools/sweep_figures.py: a heatmap over a 2-D grid with the unstable runs crossed out, the 1-D plot, and
    Eq. (66)'s bound taken from the firmware, checked here against the formula written out."""
    sweep_figures = load_tool("sweep_figures")
    sp = tmp_path / "spec.toml"
    sp.write_text('''
[sweep]
algorithms = [1, 4]
cycles = 1200
[grid]
"environment.stiffness" = [3000.0, 30000.0]
"controller.alpha" = [0.005, 0.01]
''')
    out = tmp_path / "out"
    assert sweep.sweep(sp, out, workers=2, progress=False)["rows"] == 8
    res = sweep.results_path(out)
    assert sweep_figures.main([str(res), "--x", "environment.stiffness", "--y", "controller.alpha",
                               "--metric", "internal_force_max_error_N", "--bound", "alpha", "--out", str(tmp_path / "f")]) == 0
    assert sweep_figures.main([str(res), "--x", "environment.stiffness", "--where", "controller.alpha=0.01",
                               "--out", str(tmp_path / "f")]) == 0
    pngs = sorted(p.name for p in (tmp_path / "f").glob("*.png"))
    assert len(pngs) == 4 and all((tmp_path / "f" / p).stat().st_size > 10_000 for p in pngs)
    b = json.loads((tmp_path / "f" / "boundary_environment.stiffness_controller.alpha_alg1.json").read_text())
    assert [r["x"] for r in b["rows"]] == [3000.0, 30000.0] and all(r["bound"] > 0 for r in b["rows"])
    assert sweep_figures.main([str(res), "--x", "environment.stiffness", "--y", "controller.alpha", "--ratio-to", "1",
                               "--metric", "internal_force_max_error_N", "--out", str(tmp_path / "r")]) == 0
    df = pd.read_parquet(res)
    m = "internal_force_max_error_N"
    one = df[(df["algorithm"] == 1) & (df["set.controller.alpha"] == 0.01) & (df["set.environment.stiffness"] == 3000.0)][m]
    four = df[(df["algorithm"] == 4) & (df["set.controller.alpha"] == 0.01) & (df["set.environment.stiffness"] == 3000.0)][m]
    assert float(four.iloc[0]) / float(one.iloc[0]) > 0 and len(list((tmp_path / "r").glob("ratio_*.png"))) == 1
    assert sweep_figures.main([str(res), "--x", "environment.stiffness", "--out", str(tmp_path / "f")]) == 1  # alpha varies
    sc = S.load()
    c = sc["controller"]
    k = np.array([1000.0, 8000.0, 100000.0])
    cc = 2.0 * sc["run"]["dt"] * np.sqrt(c["K_o"] * c["H_o"])
    want = cc * (c["K_o"] + k) / ((c["H_o"] + cc) * k)                        # (66)
    assert np.allclose(sweep_figures.alpha_bound(k, {}), want, rtol=1e-12)


def test_model_errors_change_the_plant_not_the_controllers_model():
    from dualarm_vdc.core.lib import load
    from dualarm_vdc.model.plant import load as load_plant
    pl, v = load_plant(), load("d")
    nominal = S.load()
    sc = S.load(sets=["model_error.arm_mass=1.3", "model_error.arm_inertia=0.8", "model_error.object_mass=0.7",
                      "model_error.object_izz=1.2"])
    p0, p1 = S.plant_params(pl, nominal), S.plant_params(pl, sc)
    assert p1.obj_mass == pytest.approx(0.7 * p0.obj_mass) and p1.obj_izz == pytest.approx(1.2 * p0.obj_izz)
    m0, m1 = pl.arr(p0.arm[0].mass)[:3], pl.arr(p1.arm[0].mass)[:3]
    assert np.allclose(m1, 1.3 * m0)
    I0, I1 = pl.arr(p0.arm[1].inertia_c)[:27], pl.arr(p1.arm[1].inertia_c)[:27]
    assert np.allclose(I1, 1.3 * 0.8 * I0)
    c0, c1 = S.ctrl_params(v, nominal, 1), S.ctrl_params(v, sc, 1)     # the controller's model: nominal
    assert bytes(v.ffi.buffer(c0)) == bytes(v.ffi.buffer(c1))
    with pytest.raises(S.ScenarioError, match="model_error.arm_mass"):
        S.check(S.load(sets=["model_error.arm_mass=0.0"]))


def test_the_monte_carlo_report_judges_every_sample_on_its_four_runs(tmp_path):
    mc = load_tool("monte_carlo_report")
    sp = tmp_path / "mc.toml"
    sp.write_text('''
[sweep]
algorithms = [1, 2, 3, 4]
[sample]
method = "random"
n = 3
seed = 15
"run.seed" = {int = [1, 1000000]}
"model_error.arm_mass" = [0.7, 1.3]
"model_error.object_mass" = [0.7, 1.3]
''')
    out = tmp_path / "out"
    assert sweep.sweep(sp, out, workers=2, progress=False)["rows"] == 12
    df = pd.read_parquet(sweep.results_path(out))
    r = mc.report(df)
    assert r["runs"] == 12 and r["samples_judged"] == 3 and r["samples_apart"] == 0
    for f, v in r["findings"].items():
        assert v["samples"] == r["samples_judged"] and 0 <= v["held"] <= v["samples"]
    # F1 by hand on the first judged sample
    g = next(g for _, g in df.groupby(sorted(c for c in df.columns if c.startswith("set."))))
    rip = {int(a): float(x) for a, x in zip(g["algorithm"], g["contact_force_ripple_N"])}
    assert mc.FINDINGS["F1"][1]({a: {"contact_force_ripple_N": rip[a]} for a in rip}) == (rip[1] < 0.5 * rip[2])
    assert mc.main([str(sweep.results_path(out)), "--json", str(tmp_path / "mc.json")]) == 0
    assert json.loads((tmp_path / "mc.json").read_text())["runs"] == 12


def test_a_refused_configuration_is_a_row_with_status_error():
    """A run whose configuration the controller refuses (here an outer-loop inertia of 0, whose range
    is (0, 1e9]) or whose key does not exist is a row like any other: status "error", the reason in
    "error", no metrics; the sweep goes on."""
    bad = sweep.run_one({"id": "x", "algorithm": 1, "cycles": 100, "sets": {"controller.H_o": 0.0}}, None)
    assert bad["status"] == "error" and bad["stable"] is False and "outer.H" in bad["error"], bad
    unknown = sweep.run_one({"id": "y", "algorithm": 1, "cycles": 100, "sets": {"controller.no_such_key": 1.0}}, None)
    assert unknown["status"] == "error" and "no_such_key" in unknown["error"], unknown
    good = sweep.run_one({"id": "z", "algorithm": 1, "cycles": 100, "sets": {}}, None)
    assert good["status"] in ("stable", "unstable") and good["error"] is None and "contact_force_rmse_N" in good
