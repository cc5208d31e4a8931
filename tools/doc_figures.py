"""The measured figures of the README, rendered from the JSON the commands write.

A generated block in a Markdown file sits between

    <!-- generated: NAME (...) -->
    ...
    <!-- end generated -->

and this tool rewrites what is between the two lines from the artefact. `--check` writes nothing and
fails when a block differs from what the artefact gives (tests/python/test_doc_figures.py runs the
scenario and checks the README this way).

    .venv/bin/python tools/doc_figures.py [--metrics runs/paper/metrics.json] [--check] [FILE ...]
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


RENDER = {"paper-metrics": ("metrics", paper_metrics)}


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
    ap.add_argument("files", nargs="*", default=[str(ROOT / "README.md")])
    ap.add_argument("--metrics", default=str(ROOT / "runs" / "paper" / "metrics.json"),
                    help="the metrics.json of a `make run` of the paper's scenario")
    ap.add_argument("--check", action="store_true", help="fail when a block differs; write nothing")
    a = ap.parse_args(argv)
    art = {"metrics": json.loads(pathlib.Path(a.metrics).read_text())}
    stale = []
    for f in map(pathlib.Path, a.files):
        old = f.read_text()
        new = render(old, art)
        if new != old:
            stale.append(str(f))
            if not a.check:
                f.write_text(new)
    if a.check and stale:
        print(f"doc_figures: out of date with {a.metrics}: {', '.join(stale)}", file=sys.stderr)
        return 1
    print(f"doc_figures: {'checked' if a.check else 'wrote'} {len(a.files)} file(s), {len(stale)} changed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
