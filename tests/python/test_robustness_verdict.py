"""The robustness report's verdict (`suites.robustness.verdict`), on the reports kept from real runs
(docs/results/robustness/): each passed as it was written, and one failing case of any step, or a flash
store under 1,000 cuts or with a corrupt load, fails it."""
import copy
import json

import pytest

from dualarm_vdc.core import paths
from dualarm_vdc.suites.robustness import verdict

KEPT = sorted((paths.root() / "docs" / "results" / "robustness").glob("*.json"))


def reports():
    return {p.stem: json.loads(p.read_text()) for p in KEPT}


def cases(r: dict):
    """Every case of the report that carries its own pass: (path of keys, the case)."""
    for step in ("stall_cases", "real_stall_cases"):
        for n, v in r.get(step, {}).items():
            if isinstance(v, dict):
                yield (step, n), v
    for case, row in r.get("safety_matrix", {}).items():
        if case != "summary":
            for cell, v in row.items():
                yield ("safety_matrix", case, cell), v
    for group in ("param_cases", "pil_safety_cases", "store_cases"):
        for n, v in r.get("board", {}).get(group, {}).items():
            yield ("board", group, n), v
    for tr, cs in r.get("faults", {}).items():
        for n, v in cs.items():
            yield ("faults", tr, n), v
    for step in ("random_faults", "sigkill", "scenario_fuzz", "fuzz", "sanitizers", "analysers", "persistence",
                 "soak"):
        if step in r:
            yield (step,), r[step]


def at(r: dict, path):
    for k in path:
        r = r[k]
    return r


def test_the_kept_reports_are_real_and_pass(capsys):
    assert len(KEPT) >= 4
    for name, r in reports().items():
        assert r["pass"] is True and verdict(r) is True, name
        assert any(True for _ in cases(r)), name


@pytest.mark.parametrize("name", [p.stem for p in KEPT])
def test_one_failing_case_of_any_step_fails_the_report(name, capsys):
    r0 = reports()[name]
    paths_ = [p for p, _ in cases(r0)]
    # the first and the last case of every step the report has
    by_step = {}
    for p in paths_:
        by_step.setdefault(p[0], []).append(p)
    for step, ps in by_step.items():
        for p in {ps[0], ps[-1]}:
            r = copy.deepcopy(r0)
            at(r, p)["pass"] = False
            assert verdict(r) is False, (name, p)


def test_the_flash_store_needs_1000_cuts_and_no_corrupt_load(capsys):
    r0 = next(r for r in reports().values() if "flash_power_cuts" in r.get("board", {}))
    assert r0["board"]["flash_power_cuts"] >= 1000 and verdict(copy.deepcopy(r0)) is True
    r = copy.deepcopy(r0)
    r["board"]["flash_power_cuts"] = 999
    assert verdict(r) is False
    r = copy.deepcopy(r0)
    r["board"]["flash_corrupt_loads"] = 1
    assert verdict(r) is False
