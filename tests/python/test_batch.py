"""The batch runner without a log (dualarm_vdc/sweeps/batch.py, dp_sim_sample_t): a run's metrics
computed from its in-memory records equal, value for value, those computed from the LCM log of the same
run; the stability verdict comes from every cycle and fails when a cycle's status or the contact force
says so."""
import math

import numpy as np
import pytest

from dualarm_vdc.sweeps import batch
from dualarm_vdc.core import logs, metrics
from dualarm_vdc.model import scenario as S
from dualarm_vdc.model.sim import Sim


def same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b)


@pytest.mark.parametrize("algorithm,sets", [(1, []), (3, ["environment.stiffness=20000.0"]),
                                             (4, ["run.seed=7"])])
def test_the_records_give_the_logs_metrics(tmp_path, algorithm, sets):
    sc = S.load(sets=sets)
    n = int(round(sc["run"]["duration"] / sc["run"]["dt"]))
    log = tmp_path / "run.lcmlog"
    sim = Sim(sc, algorithm, log, samples=n)
    assert sim.run(n) == n
    rec = sim.samples(n).copy()
    sim.close()
    from_log = metrics.compute(logs.read(log), sc["run"]["dt"])
    from_rec = metrics.compute(batch.channels(rec), sc["run"]["dt"])
    assert same(from_log, from_rec), {k: (from_log[k], from_rec.get(k)) for k in from_log if not same(from_log[k], from_rec.get(k))}
    assert from_rec["cycles"] == n and len(from_rec["contact_force_plateaus"]) >= 2


def test_a_batch_run_reports_status_counts_and_stability():
    sc = S.load()
    r = batch.run(sc, 1)
    assert r["cycles"] == 10000 and r["status_counts"] == {0: 10000}
    assert r["stable"] and r["unstable_because"] == []
    assert r["metrics"]["controller_faults"] == 0


def test_the_verdict_fails_on_a_safety_trip():
    # an internal-force bound below the squeeze the reference demands: the monitor trips in contact
    sc = S.load(sets=["safety.f_int_max=5.0"])
    r = batch.run(sc, 1, cycles=4000)
    assert not r["stable"]
    assert any("controller status" in w for w in r["unstable_because"])
    assert sum(k for c, k in r["status_counts"].items() if c != 0) == r["metrics"]["controller_faults"] > 0


def test_the_verdict_reads_the_contact_force_of_every_cycle():
    rec = np.zeros(3000, dtype=batch.Sim(S.load(), 1, None, samples=1).samples(1).dtype)
    rec["cycle"] = np.arange(3000)
    rec["t"] = rec["cycle"] * 1e-3
    rec["f_env_d"] = np.where(rec["t"] >= 2.0, 10.0, 0.0)
    rec["f_contact"] = rec["f_env_d"]
    assert batch.stability(rec, 0, 1e-3) == (True, [])
    rec["f_contact"][2700] = 16.0                              # one cycle on the plateau's tail
    ok, why = batch.stability(rec, 0, 1e-3)
    assert not ok and "oscillates" in why[0]
    rec["f_contact"][2700] = 10.0
    rec["f_contact"][2000:] = 4.0 + 6.0 * (rec["t"][2000:] - 2.0)   # a slow settling is a trend: stable
    assert batch.stability(rec, 0, 1e-3)[0] is True
    rec["f_contact"][2000:] = 10.0 + 4.0 * np.sin(2 * np.pi * 8.0 * rec["t"][2000:])   # 8 Hz, 8 N peak to peak
    assert "oscillates" in batch.stability(rec, 0, 1e-3)[1][0]
    rec["f_contact"] = rec["f_env_d"]
    rec["status"][5] = -21
    assert batch.stability(rec, 0, 1e-3)[0] is False


def test_overshoot_and_contact_losses_are_counted_from_every_cycle():
    n = 9000
    rec = np.zeros(n, dtype=batch.Sim(S.load(), 1, None, samples=1).samples(1).dtype)
    rec["cycle"] = np.arange(n)
    rec["t"] = rec["cycle"] * 1e-3
    rec["f_env_d"] = np.where((rec["t"] >= 2.0) & (rec["t"] < 8.0), 10.0, 0.0)
    rec["f_contact"] = rec["f_env_d"]
    rec["f_contact"][2000:2050] = np.linspace(0.0, 9.9, 50)   # rising toward the demand ...
    rec["f_contact"][2100] = 13.5                      # ... then 3.5 N past it once
    rec["f_contact"][3000:3010] = 0.0                  # contact lost twice in the contact stage
    rec["f_contact"][5000:5003] = 0.0
    rec["f_contact"][8500:8600] = 0.0                  # after the stage: not counted
    m = metrics.compute(batch.channels(rec), 1e-3)
    assert m["contact_force_overshoot_N"] == pytest.approx(3.5)
    assert m["contact_losses"] == 2
    rec["f_contact"] = rec["f_env_d"] * 0.9            # never reaches its demand: overshoot 0
    assert metrics.compute(batch.channels(rec), 1e-3)["contact_force_overshoot_N"] == 0.0
    rec["f_env_d"] = np.where((rec["t"] >= 2.0) & (rec["t"] < 5.0), 15.0, rec["f_env_d"])
    rec["f_contact"] = rec["f_env_d"].copy()
    rec["f_contact"][5000:5100] = np.linspace(15.0, 10.5, 100)  # a step down from 15 N: coming from above
    rec["f_contact"][5150] = 8.0                                # 2 N past the 10 N demand, below it
    assert metrics.compute(batch.channels(rec), 1e-3)["contact_force_overshoot_N"] == pytest.approx(2.0)


def test_plateaus_match_a_sample_by_sample_scan():
    """metrics.plateaus (vectorised) against the plain scan it replaced: a stretch ends where F_d
    changes or the samples inside [lo, hi] stop being consecutive, and a stretch shorter than min_len (a
    ramped schedule's blend) is not a plateau; random piecewise-constant demands with zeros and NaN,
    regular and irregular times."""
    from dualarm_vdc.core import metrics

    def scan(t, f_d, lo, hi, min_len):
        out, idx = [], np.nonzero(metrics._mask(t, lo, hi))[0]
        if len(idx) == 0:
            return out
        start = 0
        for j in range(1, len(idx) + 1):
            if j == len(idx) or not (f_d[idx[j]] == f_d[idx[start]]) or idx[j] != idx[j - 1] + 1:
                if f_d[idx[start]] > 0 and t[idx[j - 1]] - t[idx[start]] >= min_len:
                    out.append((float(t[idx[start]]), float(t[idx[j - 1]]), float(f_d[idx[start]])))
                start = j
        return out

    rng = np.random.default_rng(1)
    for trial in range(300):
        n = int(rng.integers(1, 300))
        t = np.sort(rng.uniform(0, 10, n)) if trial % 3 else np.arange(n) * 0.05
        f = np.repeat(rng.choice([0.0, 10.0, 20.0, np.nan], (n + 4) // 5), 5)[:n]
        lo, hi = rng.uniform(0, 5), rng.uniform(5, 11)
        for min_len in (0.0, 0.1, 0.5):
            assert metrics.plateaus(t, f, lo, hi, min_len) == scan(t, f, lo, hi, min_len), (trial, min_len)
        assert metrics.plateaus(t, f, lo, hi) == scan(t, f, lo, hi, 0.1), trial
