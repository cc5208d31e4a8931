"""The measured figures of the README, rendered from the JSON the commands write.

A generated block in a Markdown file sits between

    <!-- generated: NAME (...) -->
    ...
    <!-- end generated -->

and this tool rewrites what is between the two lines from the artefact. `--check` writes nothing and
fails when a block differs from what the artefact gives (tests/python/test_doc_figures.py runs the
scenario and checks the README this way).

    .venv/bin/python tools/doc_figures.py [--metrics runs/paper/metrics.json] [--timing build/timing]
        [--bench runs/bench/bench.json] [--check] [FILE ...]

Blocks: paper-metrics (the README's table, from a `make run`); cycle-cost, cycle-stages and presets
(docs/targets.md, from `make timing`); plant-accuracy (docs/plant.md, from `make bench`'s bench.json:
plant_accuracy_by_substeps, deterministic: the double controller, noise off).
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z0-9-]+)[^\n]*-->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)

# the paper's table: metrics.json key, row label, scale, format
PAPER_ROWS = (
    ("contact_force_rmse_N", "contact-force RMSE, 2-8 s [N]", 1.0, ".3f"),
    ("contact_force_ripple_N", "ripple [N]", 1.0, ".3f"),
    ("contact_force_steady_error_N", "steady error [N]", 1.0, ".3f"),
    ("internal_force_max_error_N", "internal force, max filtered error, 1-10 s [N]", 1.0, ".3f"),
    ("internal_force_max_error_truth_N", "internal force of the true wrenches, max error, 1-10 s [N]", 1.0, ".2f"),
    ("object_position_rmse_m_free", "object RMSE, free-motion windows [mm]", 1e3, ".2f"),
    ("object_y_deviation_contact_m", "mean Y deviation in contact [mm]", 1e3, ".2f"),
    ("max_abs_joint_torque_Nm", "largest joint torque [N m]", 1.0, ".1f"),
)


def paper_metrics(m: dict) -> str:
    algs = [k for k in ("algorithm_1", "algorithm_2", "algorithm_3", "algorithm_4") if k in m]
    lines = ["| metric | " + " | ".join(f"alg. {a[-1]}" for a in algs) + " |",
             "| --- |" + " --- |" * len(algs)]
    for key, label, scale, spec in PAPER_ROWS:
        cells = ["-" if m[a].get(key) is None else format(scale * m[a][key], spec) for a in algs]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    by_ko = m.get("algorithm_3_by_K_o", {})
    if by_ko:
        steady = ", ".join(f"{format(v['contact_force_steady_error_N'], '.2f')} N at K_o = {k}"
                           for k, v in sorted(by_ko.items(), key=lambda kv: float(kv[0])))
        lines += ["", f"Algorithm 3's steady error grows with K_o: {steady} (Figure 5(a))."]
    return "\n".join(lines) + "\n"


def _n(x) -> str:
    return f"{round(x):,}"


def cycle_cost(t: dict) -> str:
    """The cycle's cost per target and form, and per preset (build/timing/cortex-m{4,7}.json: make timing)."""
    names = {"cortex-m4": "Cortex-M4F", "cortex-m7": "Cortex-M7"}
    lines = ["| target | build | VDC form | instructions per cycle, mean / max | time per cycle (mean) | "
             "bit-identical cycles | flash | RAM | stack |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for tgt in ("cortex-m4", "cortex-m7"):
        d = t[tgt]
        for form in ("planar", "spatial"):
            f = d["forms"][form]
            us = f["us_per_cycle_at_mhz"]
            mem = (f"{d['objects_flash_bytes'] / 1000:.1f} kB (objects) | {d['objects_ram_bytes'] / 1000:.1f} kB | "
                   f"{d['stack_bytes'] / 1000:.1f} kB") if form == "planar" else "| |"
            lines.append(f"| {names[tgt]} | default | {form} | {_n(f['instructions_per_cycle_mean'])} / "
                         f"{_n(f['instructions_per_cycle_max'])} | {us['mean_us'][0]:.0f}-{us['mean_us'][1]:.0f} us at "
                         f"{us['mhz']} MHz | {f['bit_identical_cycles']} of {d['cycles_replayed']} | {mem} |")
        pr = d["presets"]["planar3"]
        lines.append(f"| {names[tgt]} | planar3 | planar | {_n(pr['instructions_per_cycle_mean'])} | | "
                     f"{pr['bit_identical_cycles_vs_host']} of {pr['cycles']} | {pr['flash_bytes'] / 1000:.1f} kB "
                     f"(linked) | {pr['ram_bytes'] / 1000:.1f} kB | {pr['stack_bytes'] / 1000:.1f} kB |")
        dp = d["dual_panda"]
        us = dp["us_per_cycle_at_mhz"]
        lines.append(f"| {names[tgt]} | default | dual Panda, 2 x 7 spatial | {_n(dp['instructions_per_cycle_mean'])} / "
                     f"{_n(dp['instructions_per_cycle_max'])} | {us['mean_us'][0]:.0f}-{us['mean_us'][1]:.0f} us at "
                     f"{us['mhz']} MHz | {dp['bit_identical_cycles_vs_host']} of {dp['cycles']} | | | |")
    return "\n".join(lines) + "\n"


STAGES = (("check", "checks (inputs, internal reference, plausibility)"), ("kinematics", "kinematics, both arms"),
          ("filter", "Kalman filter"), ("force_separation", "object pose, force separation"),
          ("outer_loop", "outer loop"), ("inner_loop", "inner loop"),
          ("reference_arm_a", "arm a: desired motion, required velocity"), ("vdc_arm_a", "arm a: VDC link + joint"),
          ("reference_arm_b", "arm b: desired motion, required velocity"), ("vdc_arm_b", "arm b: VDC link + joint"),
          ("ifc_and_output", "PI, torque sum, guard, safety monitor, output"))


def cycle_stages(t: dict) -> str:
    cols = [(tgt, form) for form in ("planar", "spatial") for tgt in ("cortex-m4", "cortex-m7")]
    short = {"cortex-m4": "M4F", "cortex-m7": "M7"}
    lines = ["| stage | " + " | ".join(f"{short[tg]} {fo}" for tg, fo in cols) + " |", "| --- |" + " --- |" * len(cols)]
    for key, label in STAGES:
        lines.append(f"| {label} | " + " | ".join(_n(t[tg]["forms"][fo]["per_block_instructions_mean"][key])
                                               for tg, fo in cols) + " |")
    lines.append("| the cycle | " + " | ".join(_n(t[tg]["forms"][fo]["instructions_per_cycle_mean"]) for tg, fo in cols) + " |")
    return "\n".join(lines) + "\n"


def presets(t: dict) -> str:
    short = {"cortex-m4": "M4F", "cortex-m7": "M7"}
    lines = ["| preset | target | flash (linked library) | RAM (static + params + state + output) | stack | "
             "instructions/cycle | vs host |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name in ("spatial7", "planar3"):
        for tgt in ("cortex-m4", "cortex-m7"):
            pr = t[tgt]["presets"][name]
            lines.append(f"| {name} | {short[tgt]} | {_n(pr['flash_bytes'])} B | {_n(pr['ram_bytes'])} B | "
                         f"{_n(pr['stack_bytes'])} B | {_n(pr['instructions_per_cycle_mean'])} | "
                         f"{_n(pr['bit_identical_cycles_vs_host'])}/{_n(pr['cycles'])} bit-identical |")
    return "\n".join(lines) + "\n"


def _sig2(x: float) -> str:
    """x to two significant digits, without an exponent (220, 0.47)."""
    import math
    if x == 0:
        return "0"
    return f"{x:.{max(0, 1 - math.floor(math.log10(abs(x))))}f}"


def _exp(x: float) -> str:
    """x as 7.7e-8 (two significant digits, the exponent without padding)."""
    m, e = f"{x:.1e}".split("e")
    return f"{m}e{int(e)}"


def plant_accuracy(b: dict) -> str:
    """The plant's accuracy at 1, 2 and 4 RK4 sub-steps against 16 (bench.json: plant_accuracy_by_substeps)."""
    a = b["plant_accuracy_by_substeps"]
    lines = ["| sub-steps | object centre, max error | contact force, max error | constraint violation, max |",
             "| --- | --- | --- | --- |"]
    for r in a["rows"]:
        f = r["contact_force_max_error_N"]
        cells = [str(r["substeps"]) + (" (default)" if r["substeps"] == a["default_substeps"] else ""),
                 f"{_sig2(r['object_centre_max_error_m'] * 1e6)} um",
                 f"{_sig2(f)} N" if f >= 0.1 else f"{_sig2(f * 1e3)} mN", f"{_exp(r['constraint_violation_max_m'])} m"]
        if r["substeps"] == a["default_substeps"]:
            cells = [f"**{c}**" for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\nAgainst {a['reference_substeps']} sub-steps, over {a['rows'][0]['cycles']:,} cycles.\n"


RENDER = {"paper-metrics": ("metrics", paper_metrics), "cycle-cost": ("timing", cycle_cost),
          "cycle-stages": ("timing", cycle_stages), "presets": ("timing", presets),
          "plant-accuracy": ("bench", plant_accuracy)}


class _Lazy(dict):
    """The artefacts, each read when a block first needs it."""

    def __init__(self, **loaders):
        super().__init__()
        self.loaders = loaders

    def __missing__(self, key):
        self[key] = self.loaders[key]()
        return self[key]


def render(text: str, artefacts: dict) -> str:
    def one(mo):
        name = mo.group("name")
        if name not in RENDER:
            raise SystemExit(f"doc_figures: unknown generated block {name!r}")
        src, fn = RENDER[name]
        return mo.group(1) + fn(artefacts[src]) + mo.group(4)
    return BLOCK.sub(one, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*", default=[str(ROOT / "README.md"), str(ROOT / "docs" / "targets.md")])
    ap.add_argument("--metrics", default=str(ROOT / "runs" / "paper" / "metrics.json"),
                    help="the metrics.json of a `make run` of the paper's scenario")
    ap.add_argument("--timing", default=str(ROOT / "build" / "timing"),
                    help="the directory of make timing's cortex-m4.json and cortex-m7.json")
    ap.add_argument("--bench", default=str(ROOT / "runs" / "bench" / "bench.json"),
                    help="the bench.json of a `make bench`")
    ap.add_argument("--check", action="store_true", help="fail when a block differs; write nothing")
    a = ap.parse_args(argv)
    art = _Lazy(metrics=lambda: json.loads(pathlib.Path(a.metrics).read_text()),
                timing=lambda: {t: json.loads((pathlib.Path(a.timing) / f"{t}.json").read_text())
                                for t in ("cortex-m4", "cortex-m7")},
                bench=lambda: json.loads(pathlib.Path(a.bench).read_text()))
    stale = []
    for f in map(pathlib.Path, a.files):
        old = f.read_text()
        new = render(old, art)
        if new != old:
            stale.append(str(f))
            if not a.check:
                f.write_text(new)
    if a.check and stale:
        print(f"doc_figures: out of date with the artefacts: {', '.join(stale)}", file=sys.stderr)
        return 1
    print(f"doc_figures: {'checked' if a.check else 'wrote'} {len(a.files)} file(s), {len(stale)} changed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
