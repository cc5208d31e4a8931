"""The measured figures of the docs agree with the artefacts of this commit: the README's table is the
paper's scenario run now (deterministic for its seed), and each page generated from kept reports is what
its generator writes from them."""
import importlib.util
import re

import pytest

from dualarm_vdc.core import paths
from dualarm_vdc.suites import robustness
from dualarm_vdc.jobs import run

ROOT = paths.root()


def load_tool(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def fresh_timing():
    """build/timing of the current sources (make timing's JSON), remade when an input is newer."""
    from dualarm_vdc.target import timing
    out = ROOT / "build" / "timing"
    if any(timing.stale(out / f"{t}.json") for t in [*timing.TARGETS, "cortex-m3"]):
        timing.timing()          # remade from the current sources, not an earlier run's
    return out


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The paper's scenario run now (deterministic for its seed), once for the tests of this module."""
    out = tmp_path_factory.mktemp("paper")
    assert run.main(["--out", str(out), "--no-figures", "--progress", "never"]) == 0
    return out


def test_the_readme_table_is_the_run_of_this_commit(paper_run):
    tmp_path = paper_run
    df = load_tool("doc_figures")
    readme = (ROOT / "README.md").read_text()
    assert "<!-- generated: paper-metrics" in readme
    assert df.main(["--check", "--metrics", str(tmp_path / "metrics.json"), str(ROOT / "README.md")]) == 0


def test_the_findings_are_the_run_of_this_commit_and_the_kept_studies(paper_run):
    """docs/findings.md: its table of the paper's scenario is the run of this commit, its studies' tables what
    the kept sweep results give (docs/results/sweeps/*.parquet)."""
    tmp_path = paper_run
    doc = ROOT / "docs" / "findings.md"
    text = doc.read_text()
    for block in ("findings-paper", "alpha-boundary", "alpha-gains", "alg4-ratios", "env-map", "monte-carlo"):
        assert f"<!-- generated: {block}" in text, block
    assert load_tool("doc_figures").main(["--check", "--metrics", str(tmp_path / "metrics.json"), str(doc)]) == 0


def test_the_check_fails_on_a_changed_figure(tmp_path):
    df = load_tool("doc_figures")
    import json
    m = {f"algorithm_{a}": {k: 1.0 for k, *_ in df.PAPER_ROWS} for a in (1, 2, 3, 4)}
    (tmp_path / "m.json").write_text(json.dumps(m))
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- generated: paper-metrics -->\nold\n<!-- end generated -->\ny\n")
    assert df.main(["--check", "--metrics", str(tmp_path / "m.json"), str(doc)]) == 1
    assert df.main(["--metrics", str(tmp_path / "m.json"), str(doc)]) == 0
    assert df.main(["--check", "--metrics", str(tmp_path / "m.json"), str(doc)]) == 0
    assert "| contact-force RMSE, 2-8 s [N] | 1.000 |" in doc.read_text()


def test_the_robustness_page_is_generated_from_the_kept_reports():
    page = (ROOT / "docs" / "robustness-results.md").read_text()
    cmd = re.search(r"--doc-from ([^`]+)`", page).group(1).split()
    assert cmd and all(c.startswith("docs/results/") for c in cmd)   # kept in git, not runs/
    assert robustness.doc_from([ROOT / c for c in cmd]).replace(str(ROOT) + "/", "") == page


def test_the_cycle_cost_in_the_targets_doc_is_this_commits(tmp_path):
    """docs/targets.md's tables of instructions, memory and presets are make timing's JSON of these sources
    (QEMU counts instructions: the same sources give the same figures on every machine)."""
    out = fresh_timing()
    df = load_tool("doc_figures")
    doc = (ROOT / "docs" / "targets.md").read_text()
    for block in ("cycle-cost", "cycle-stages", "presets", "cortex-m3"):
        assert f"<!-- generated: {block}" in doc
    assert df.main(["--check", "--timing", str(out), str(ROOT / "docs" / "targets.md")]) == 0


def test_the_plant_accuracy_in_the_plant_doc_is_this_commits(tmp_path):
    """docs/plant.md's accuracy table is the closed loop at 1, 2 and 4 sub-steps against 16, computed now
    (double controller, noise off: the same on every run)."""
    import json
    from dualarm_vdc.perf.bench import plant_accuracy_by_substeps
    b = tmp_path / "bench.json"
    b.write_text(json.dumps({"plant_accuracy_by_substeps": plant_accuracy_by_substeps()}))
    doc = ROOT / "docs" / "plant.md"
    assert "<!-- generated: plant-accuracy" in doc.read_text()
    assert load_tool("doc_figures").main(["--check", "--bench", str(b), str(doc)]) == 0


def test_the_dual_panda_figures_are_the_run_of_this_commit(tmp_path):
    """docs/guide.md's and docs/spatial.md's dual-Panda tables are its scenario run now (deterministic for
    its seed: the records are the same on every machine); the guide's cycle-cost table, checked with them, is
    make timing's of these sources."""
    assert run.main(["--scenario", str(ROOT / "host" / "scenarios" / "dual_panda.toml"), "--out", str(tmp_path),
                     "--no-figures", "--progress", "never"]) == 0
    docs = [ROOT / "docs" / "guide.md", ROOT / "docs" / "spatial.md"]
    for d in docs:
        assert "<!-- generated: dual-panda" in d.read_text(), d
    assert load_tool("doc_figures").main(["--check", "--dual-panda", str(tmp_path), "--timing", str(fresh_timing()),
                                          *map(str, docs)]) == 0


def test_the_sweep_figures_are_the_kept_summaries():
    """docs/sweeps.md's scale table is what the kept sweep summaries give (each a make sweep's summary.json)."""
    kept = sorted((ROOT / "docs" / "results" / "sweeps").glob("*.json"))
    assert {p.stem for p in kept} >= {"scale-1-worker", "scale-2-workers", "monte_carlo"}
    doc = ROOT / "docs" / "sweeps.md"
    assert "<!-- generated: sweep-scale" in doc.read_text()
    assert load_tool("doc_figures").main(["--check", str(doc)]) == 0


def test_the_pil_and_bench_tables_are_the_kept_runs():
    """docs/targets.md's PIL table and docs/guide.md's timings are what the kept make pil and make bench
    outputs give (docs/results/pil/*.json, docs/results/bench.json)."""
    assert {p.stem for p in (ROOT / "docs" / "results" / "pil").glob("*.json")} == {"cortex-m4", "cortex-m7",
                                                                                   "stm32f405", "cortex-m3"}
    df = load_tool("doc_figures")
    assert "<!-- generated: pil" in (ROOT / "docs" / "targets.md").read_text()
    assert "<!-- generated: bench" in (ROOT / "docs" / "guide.md").read_text()
    assert df.main(["--check", "--blocks", "pil", str(ROOT / "docs" / "targets.md")]) == 0
    assert df.main(["--check", "--blocks", "bench", str(ROOT / "docs" / "guide.md")]) == 0


def test_only_the_named_blocks_are_rendered(tmp_path):
    df = load_tool("doc_figures")
    doc = tmp_path / "d.md"
    text = ("<!-- generated: can-fd-load -->\nstale\n<!-- end generated -->\n"
            "<!-- generated: pil -->\nstale\n<!-- end generated -->\n")
    doc.write_text(text)
    assert df.main(["--check", "--blocks", "can-fd-load", str(doc)]) == 1
    assert df.main(["--blocks", "can-fd-load", str(doc)]) == 0
    out = doc.read_text()
    assert out.count("stale") == 1 and "load" in out and out.endswith("<!-- generated: pil -->\nstale\n<!-- end generated -->\n")


def test_the_franka_page_is_the_kept_runs():
    """docs/franka.md's tables are what the kept make franka, its fault runs and the two runs with the cell's
    model errors off give (docs/results/franka/)."""
    kept = ROOT / "docs" / "results" / "franka"
    for sub in (".", "kill", "stop", "stall", "no_friction", "no_armature"):
        for k in ("metrics", "link"):
            assert (kept / sub / f"{k}.json").is_file(), (sub, k)
    assert load_tool("doc_figures").main(["--check", "--blocks", "franka", str(ROOT / "docs" / "franka.md")]) == 0


def test_the_q_format_table_is_the_kept_ranges():
    """docs/fixed-point.md's table is the kept report of `dualarm-vdc ranges` (docs/results/ranges.json), which
    this version wrote, and every format in it is the one its range calls for."""
    import json
    from dualarm_vdc import __version__
    from dualarm_vdc.target import ranges
    r = json.loads((ROOT / "docs" / "results" / "ranges.json").read_text())
    assert r["version"] == __version__ and r["samples"] == 250 and r["algorithms"] == [1, 2, 3, 4]
    for name, f in r["table"].items():
        if not f.get("always_zero"):
            assert f["q"] == ranges.q_format(f["max_abs"], r["headroom"])["q"], name
    assert load_tool("doc_figures").main(["--check", "--blocks", "q-formats", str(ROOT / "docs" / "fixed-point.md")]) == 0


def test_the_fixed_point_monte_carlo_is_the_kept_sweep():
    """docs/fixed-point.md's Monte Carlo of the float and the fixed-point build is what the kept sweep result gives
    (docs/results/sweeps/monte_carlo_fixed.parquet, a make sweep of host/sweeps/monte_carlo_fixed.toml): every
    sample on both builds."""
    import pandas as pd
    d = pd.read_parquet(ROOT / "docs" / "results" / "sweeps" / "monte_carlo_fixed.parquet")
    counts = d.groupby("set.run.controller_scalar").size().to_dict()
    assert counts == {"float": 250, "fixed": 250, "double": 250} and set(d["algorithm"]) == {1}
    assert load_tool("doc_figures").main(["--check", "--blocks", "monte-carlo-fixed",
                                          str(ROOT / "docs" / "fixed-point.md")]) == 0


def test_algorithm_5s_monte_carlo_is_the_kept_sweep():
    """docs/algorithm5.md's Monte Carlo table is what the kept sweep result gives
    (docs/results/sweeps/monte_carlo_alg5.parquet, make sweep of host/sweeps/monte_carlo_alg5.toml)."""
    doc = ROOT / "docs" / "algorithm5.md"
    assert "<!-- generated: monte-carlo-alg5" in doc.read_text()
    assert load_tool("doc_figures").main(["--check", "--blocks", "monte-carlo-alg5", str(doc)]) == 0


def test_algorithm_5s_dual_panda_table_is_the_kept_run():
    doc = ROOT / "docs" / "algorithm5.md"
    assert "<!-- generated: dual-panda-alg5" in doc.read_text()
    assert load_tool("doc_figures").main(["--check", "--blocks", "dual-panda-alg5", str(doc)]) == 0
