"""The measured figures of the docs agree with the artefacts of this commit: the README's table is the
paper's scenario run now (deterministic for its seed), and each page generated from kept reports is what
its generator writes from them."""
import importlib.util
import re

from dualarm_vdc import paths, robustness, run

ROOT = paths.root()


def load_tool(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_readme_table_is_the_run_of_this_commit(tmp_path):
    assert run.main(["--out", str(tmp_path), "--no-figures", "--progress", "never"]) == 0
    df = load_tool("doc_figures")
    readme = (ROOT / "README.md").read_text()
    assert "<!-- generated: paper-metrics" in readme
    assert df.main(["--check", "--metrics", str(tmp_path / "metrics.json"), str(ROOT / "README.md")]) == 0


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
    from dualarm_vdc import timing
    out = ROOT / "build" / "timing"
    if any(timing.stale(out / f"{t}.json") for t in timing.TARGETS):
        timing.timing()          # remade from the current sources, not an earlier run's
    df = load_tool("doc_figures")
    doc = (ROOT / "docs" / "targets.md").read_text()
    for block in ("cycle-cost", "cycle-stages", "presets"):
        assert f"<!-- generated: {block}" in doc
    assert df.main(["--check", "--timing", str(out), str(ROOT / "docs" / "targets.md")]) == 0


def test_the_plant_accuracy_in_the_plant_doc_is_this_commits(tmp_path):
    """docs/plant.md's accuracy table is the closed loop at 1, 2 and 4 sub-steps against 16, computed now
    (double controller, noise off: the same on every run)."""
    import json
    from dualarm_vdc.bench import plant_accuracy_by_substeps
    b = tmp_path / "bench.json"
    b.write_text(json.dumps({"plant_accuracy_by_substeps": plant_accuracy_by_substeps()}))
    doc = ROOT / "docs" / "plant.md"
    assert "<!-- generated: plant-accuracy" in doc.read_text()
    assert load_tool("doc_figures").main(["--check", "--bench", str(b), str(doc)]) == 0
