"""`dualarm-vdc ranges` (target.ranges): the controller's scalars found by their layout, watched by the
in-process loop every cycle, and the Q formats proposed from what was seen."""
import math

import numpy as np
import pytest

from dualarm_vdc.core.lib import load as load_vdc
from dualarm_vdc.model import scenario as S
from dualarm_vdc.model.sim import Sim, SimError
from dualarm_vdc.target import ranges as R


def test_every_scalar_field_is_found_at_its_place():
    vdc = load_vdc("d")
    fields = dict(R.scalar_fields(vdc.ffi, "vdc_ctrl_t"))
    c = vdc.new("vdc_ctrl_t")
    c.kf.x[3][1] = 1.25
    c.outer.psi = -7.5
    c.link[1].theta[2][4] = 3.0
    view = np.frombuffer(vdc.ffi.buffer(c), dtype=np.float64)
    assert view[fields["kf.x[3][1]"]] == 1.25 and view[fields["outer.psi"]] == -7.5
    assert view[fields["link[1].theta[2][4]"]] == 3.0
    assert "t_us" not in fields and "safety_latched" not in fields          # integers are not scalars of the law
    assert len(set(fields.values())) == len(fields)                          # no two names for one place
    assert R.field_of("link[1].theta[2]") == "link[].theta[]"


def test_the_watch_sees_what_the_run_records(tmp_path):
    """The extremes the C loop keeps of DIAG's f_int are those of the cycles it records (as float)."""
    sc = S.load(sets=["run.duration=1.0"])
    w = R.Watch(load_vdc("d"))
    sim = Sim(sc, 1, None, variant="d", samples=1000, watch=w)
    assert sim.run(1000) == 1000
    rec = sim.samples(1000).copy()
    sim.close()
    for a in range(2):
        for i in range(6):
            k = w.names.index(f"vdc_diag_t.f_int[{a}][{i}]")
            seen = rec["f_int"][:, a, i].astype(float)
            assert math.isclose(w.min[k], seen.min(), rel_tol=1e-6, abs_tol=1e-6)
            assert math.isclose(w.max[k], seen.max(), rel_tol=1e-6, abs_tol=1e-6)
            assert w.hist[k].sum() == 1000                       # every cycle counted once
    assert w.nonfinite[0] == 0
    seen_any = w.hist.sum(axis=1) == 1000
    assert seen_any.all()
    assert np.all(w.min[np.isfinite(w.min)] <= w.max[np.isfinite(w.max)])


def test_a_watch_outside_the_state_is_refused():
    sc = S.load(sets=["run.duration=0.1"])
    w = R.Watch(load_vdc("d"))
    w.idx[0][0] = 10 ** 6                                        # far beyond vdc_ctrl_t
    with pytest.raises(SimError):
        Sim(sc, 1, None, variant="d", samples=10, watch=w)


def test_q_formats_from_the_largest_magnitude():
    assert R.q_format(1.0)["q"] == "Q2.29"          # 4 x 1.0 needs 2 integer bits
    assert R.q_format(0.1)["q"] == "Q0.31"
    assert R.q_format(100.0)["q"] == "Q9.22"         # 400 < 512
    q = R.q_format(3.0)
    assert q["largest"] >= 3.0 * R.HEADROOM and q["resolution"] == 2.0 ** -q["fraction_bits"]


def _result(mn, mx, bins, stable=True):
    h = np.zeros((1, R.BINS), np.int64)
    for b, n in bins.items():
        h[0, b] = n
    return {"names": ["vdc_ctrl_t.x"], "min": np.array([mn]), "max": np.array([mx]), "hist": h,
            "nonfinite": 0, "stable": stable, "why": ["test"], "cycles": int(h.sum())}


def test_the_report_counts_coarse_values_and_leaves_out_unstable_samples():
    # a field up to 1.0 (Q2.29): 98 values near 0.5 (bin 63), 2 values near 2^-27 (bin 37: 2 bits in Q2.29)
    ok = _result(-1.0, 1.0, {63: 98, 37: 2})
    d = R.report([("paper/alg1", ok)])
    row = d["table"]["vdc_ctrl_t.x"]
    assert row["q"] == "Q2.29" and row["coarse"] == pytest.approx(0.02) and row["below_resolution"] == 0
    assert not row["fits_one_q31"] and d["fields_not_one_q31"] == ["vdc_ctrl_t.x"]
    # a diverged Monte Carlo sample is left out; the paper's own runs never are
    wild = _result(-1e6, 1e6, {80: 10}, stable=False)
    d = R.report([("paper/alg2", _result(-1.0, 1.0, {63: 100}, stable=False)), ("mc/x/alg1", wild)])
    assert d["table"]["vdc_ctrl_t.x"]["max_abs"] == 1.0 and [e["run"] for e in d["excluded"]] == ["mc/x/alg1"]
    # values at the double build's round-off of a zero are not coarse
    d = R.report([("paper/alg1", _result(-1.0, 1.0, {63: 90, 64 - 50: 10}))])
    assert d["table"]["vdc_ctrl_t.x"]["roundoff_zeros"] == 10 and d["table"]["vdc_ctrl_t.x"]["coarse"] == 0
