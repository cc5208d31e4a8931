"""The measured figures of the README, rendered from the JSON the commands write.

A generated block in a Markdown file sits between

    <!-- generated: NAME (...) -->
    ...
    <!-- end generated -->

and this tool rewrites what is between the two lines from the artefact. `--check` writes nothing and
fails when a block differs from what the artefact gives (tests/python/test_doc_figures.py runs the
scenario and checks the README this way).

    .venv/bin/python tools/doc_figures.py [--metrics runs/paper/metrics.json] [--timing build/timing]
        [--bench runs/bench/bench.json] [--dual-panda runs/dual_panda] [--check] [FILE ...]

Blocks, and the artefact each is rendered from:
- paper-metrics (README) and findings-paper (docs/findings.md): a `make run`'s metrics.json (--metrics);
- cycle-cost, cycle-stages, presets, cortex-m3 (docs/targets.md, docs/guide.md): `make timing`'s JSON (--timing);
- plant-accuracy (docs/plant.md): bench.json's plant_accuracy_by_substeps (--bench; deterministic);
- bench (docs/guide.md): a kept bench.json (--bench-kept, docs/results/bench.json);
- q-formats (docs/fixed-point.md): the kept report of `dualarm-vdc ranges` (--ranges, docs/results/ranges.json);
- dual-panda, dual-panda-tables (docs/guide.md, docs/spatial.md): a `make run` of the dual-Panda scenario
  (--dual-panda: its metrics.json and crosscheck.json);
- can-fd-load (docs/spatial.md): computed by links.can_codec;
- sweep-scale (docs/sweeps.md), alpha-boundary, alpha-gains, alg4-ratios, env-map, monte-carlo
  (docs/findings.md), monte-carlo-fixed (docs/fixed-point.md): kept sweep summaries and results (--sweeps,
  docs/results/sweeps/);
- pil (docs/targets.md): kept `make pil` timing.json (--pil, docs/results/pil/);
- franka (docs/franka.md): a kept `make franka` and its fault runs (--franka, docs/results/franka/).
Every kept artefact is a run's own output, copied; tests/python/test_doc_figures.py checks every block.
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


ALGORITHMS = ("algorithm_1", "algorithm_2", "algorithm_3", "algorithm_4")


def algorithm_columns(m: dict) -> list[tuple[str, dict]]:
    """(heading, metrics) of each of the four algorithms that metrics.json has."""
    return [(f"alg. {a[-1]}", m[a]) for a in ALGORITHMS if a in m]


def metric_table(cols: list[tuple[str, dict]], rows) -> list[str]:
    """A markdown table: a row per (key, label, scale, format) of rows, a column per (heading, metrics)."""
    lines = ["| metric | " + " | ".join(c for c, _ in cols) + " |", "| --- |" + " --- |" * len(cols)]
    for key, label, scale, spec in rows:
        lines.append(f"| {label} | " + " | ".join("-" if v.get(key) is None else format(scale * v[key], spec)
                                                  for _, v in cols) + " |")
    return lines


def paper_metrics(m: dict) -> str:
    lines = metric_table(algorithm_columns(m), PAPER_ROWS)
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


def cortex_m3(t: dict) -> str:
    """The Cortex-M3 (no FPU) images of the paper's board (build/timing/cortex-m3.json: make timing)."""
    d = t["cortex-m3"]
    lines = ["| build | instructions per cycle, mean / max | time per cycle (mean) | bit-identical cycles | "
             "flash (library) | RAM | stack | soft-float call sites | VFP instructions |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for form, f in d["forms"].items():
        fl, us = f["float_in_image"], f["us_per_cycle_at_mhz"]
        lines.append(f"| {form} | {_n(f['instructions_per_cycle_mean'])} / {_n(f['instructions_per_cycle_max'])} | "
                     f"{us['mean_us'][0]:.0f}-{us['mean_us'][1]:.0f} us at {us['mhz']} MHz | "
                     f"{f['bit_identical_cycles']} of {f['cycles']} | {_n(f['flash_bytes'])} B | {_n(f['ram_bytes'])} B | "
                     f"{_n(f['stack_bytes'])} B | {_n(fl['soft_float_call_sites'])} | {_n(fl['vfp_instructions'])} |")
    fx = d["forms"].get("fixed")
    if fx is not None:
        vf, g = fx["vs_float_build"], fx["goals"]
        unmet = [k for k, ok in g["met"].items() if not ok]
        lines += ["", f"fixed: Q31.32 (`vdc_qreal.h`), bit for bit the host's fixed-point build; against the host's float "
                  f"build on the same recorded inputs its torques are at most {_sig2(vf['max_abs_difference_Nm'])} N m "
                  f"apart (RMS {_sig2(vf['rms_difference_Nm'])} N m). Soft float costs {fx['softfloat_over_fixed']:g} "
                  f"times its instructions. The goals ({_n(g['instructions_per_cycle_mean'])} instructions per cycle, "
                  f"{_n(g['flash_bytes'])} B of flash, {_n(g['ram_bytes'])} B of RAM, {g['cheaper_than_softfloat']:g} "
                  "times cheaper than soft float): " + ("all met." if not unmet else
                  "not met: " + ", ".join(k.replace("_", " ") for k in unmet) + " (docs/fixed-point.md).")]
    sf = d["forms"]["softfloat"]
    q = d["q_operations_instructions_per_call"]
    calls = sf["float_calls_per_cycle"]
    lines += ["", "The Q-format operations (`vdc_q.h`) on the M3, instructions per call:", "",
              "| " + " | ".join(q) + " |", "|" + " --- |" * len(q), "| " + " | ".join(_n(v) for v in q.values()) + " |",
              "", "The soft-float calls of one cycle (planar3), and the Q-format operation each would be:", "",
              "| routine | calls per cycle | as |", "| --- | --- | --- |"]
    for k, v in sorted(calls.items(), key=lambda kv: -kv[1]):
        lines.append(f"| `{k}` | {v:,.1f} | {d['q_operation_for_float_routine'].get(k, '?')} |")
    lines += ["", f"Those calls as calls of the Q-format operations: {_n(d['float_calls_as_q_calls_instructions_per_cycle'])} "
              "instructions per cycle, the operations alone; with the multiplies and adds inline "
              f"(`vdc_q_inline.h`, the shift a constant): {_n(d['float_calls_as_inline_q_instructions_per_cycle'])}."]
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


# the dual-Panda table: metrics.json key, row label, scale, format
PANDA_ROWS = (
    ("contact_force_steady_error_N", "contact force, steady error on the plateaus [N]", 1.0, ".3f"),
    ("worst_plateau_level_N", "contact force, worst plateau's mean error [N]", 1.0, ".3f"),
    ("contact_force_ripple_N", "contact force, ripple [N]", 1.0, ".3f"),
    ("contact_force_overshoot_N", "contact force, overshoot [N]", 1.0, ".2f"),
    ("contact_losses", "contact losses", 1, "d"),
    ("internal_force_max_error_N", "true internal force, max error [N]", 1.0, ".2f"),
    ("internal_force_rms_error_N", "true internal force, RMS error [N]", 1.0, ".3f"),
    ("internal_moment_max_error_Nm", "true internal moment, max error [N m]", 1.0, ".3f"),
    ("internal_moment_rms_error_Nm", "true internal moment, RMS error [N m]", 1.0, ".3f"),
    ("internal_force_max_error_estimate_N", "the controller's estimate of it, max error [N]", 1.0, ".3f"),
    ("internal_moment_max_error_estimate_Nm", "the controller's estimate of it, max error [N m]", 1.0, ".3f"),
    ("internal_force_passive_jump_N", "internal force's passive jump at (81) [N]", 1.0, ".3f"),
    ("internal_moment_passive_jump_Nm", "internal moment's passive jump at (81) [N m]", 1.0, ".3f"),
    ("object_position_rmse_m_free", "box position RMSE, free motion [mm]", 1e3, ".2f"),
    ("object_orientation_rmse_deg_free", "box orientation RMSE, free motion [deg]", 1.0, ".3f"),
    ("max_joint_limit_fraction", "joints, largest fraction of their range [%]", 1e2, ".1f"),
    ("controller_faults", "controller faults", 1, "d"),
)


def dual_panda(d: dict) -> str:
    """The dual-Panda run: each algorithm's metrics, and the plant against Pinocchio and MuJoCo."""
    c = d["crosscheck"]
    m = {a: dict(v, worst_plateau_level_N=_worst(v["contact_force_plateaus"], "mean_error_N"))
         for a, v in d["metrics"].items() if a.startswith("algorithm_")}
    lines = metric_table(algorithm_columns(m), PANDA_ROWS)
    lines += ["", f"The plant against Pinocchio's constrained dynamics on {c['states']} states "
              f"({c['states_in_contact']} in contact): joint accelerations to {_exp(c['pinocchio_max_abs_error_qdd'])}, "
              f"constraint forces to {_exp(c['pinocchio_max_abs_error_lambda'])}; against MuJoCo as a twin plant over "
              f"{c['cycles']:,} cycles: the box within {_sig2(c['mujoco_object_position_max_diff_m'] * 1e6)} um and "
              f"{_exp(c['mujoco_object_orientation_max_diff_deg'])} deg, the contact force within "
              f"{_sig2(c['mujoco_contact_force_rms_diff_N'])} N RMS."]
    return "\n".join(lines) + "\n"


def _worst(plateaus: list, key: str) -> float:
    """The plateau of the largest absolute `key`, signed as measured (the level or the mean absolute error)."""
    return max((p[key] for p in plateaus), key=abs)


def dual_panda_tables(d: dict) -> str:
    """Algorithm 1 of the dual-Panda run on the other tables (metrics.json: robustness), the controller keeping
    the nominal table's values."""
    a1 = d["metrics"]["algorithm_1"]
    lines = ["| table | steady error [N] | worst plateau's mean error [N] | worst plateau's mean absolute error [N] | "
             "controller faults |", "| --- | --- | --- | --- | --- |",
             f"| the scenario's | {a1['contact_force_steady_error_N']:.3f} | "
             f"{_worst(a1['contact_force_plateaus'], 'mean_error_N'):.3f} | "
             f"{_worst(a1['contact_force_plateaus'], 'mean_abs_error_N'):.3f} | {a1['controller_faults']} |"]
    for v in a1.get("robustness", []):
        lines.append(f"| {v['variant']} | {v['contact_force_steady_error_N']:.3f} | "
                     f"{_worst(v['contact_force_plateaus'], 'mean_error_N'):.3f} | "
                     f"{_worst(v['contact_force_plateaus'], 'mean_abs_error_N'):.3f} | {v['controller_faults']} |")
    return "\n".join(lines) + "\n"


FRANKA_ROWS = (
    ("object_position_rmse_m_free", "box RMSE, free motion [mm]", 1e3, ".2f"),
    ("contact_force_steady_error_N", "contact force, steady error [N]", 1.0, ".3f"),
    ("worst_plateau_abs_N", "worst plateau's mean absolute error [N]", 1.0, ".2f"),
    ("contact_force_ripple_N", "contact force ripple [N]", 1.0, ".3f"),
    ("internal_force_max_error_N", "true internal force, max error, 1-10 s [N]", 1.0, ".2f"),
    ("internal_force_rms_error_N", "true internal force, RMS error, 1-10 s [N]", 1.0, ".3f"),
    ("internal_force_max_error_t_s", "time of the largest internal-force error [s]", 1.0, ".2f"),
    ("internal_force_passive_jump_N", "(81)'s edges alone on the true internal force [N]", 1.0, ".2f"),
    ("max_joint_limit_fraction", "largest joint range fraction", 1.0, ".3f"),
    ("max_abs_joint_torque_Nm", "largest joint torque [N m]", 1.0, ".1f"),
)


def franka(d: dict) -> str:
    """`make franka` (docs/results/franka: metrics.json, link.json), its fault runs (kill/, stop/, stall/) and
    algorithm 1 with the cell's joint friction and armature off (no_friction/, no_armature/)."""
    m = {a: dict(v, worst_plateau_abs_N=_worst(v["contact_force_plateaus"], "mean_abs_error_N"))
         for a, v in d["run"]["metrics"].items() if a.startswith("algorithm_")}
    lines = metric_table(algorithm_columns(m), FRANKA_ROWS)
    lk = d["run"]["link"]
    lat = lk["bridge_latency_us"]
    errors = sum(len(v) for v in lk["libfranka_errors"].values())
    lines += ["", f"The link over {lat['samples']:,} cycles: bridge latency p50 {lat['p50']:.0f} us, p99 "
              f"{lat['p99']:.0f} us, p99.9 {lat['p999']:.0f} us, max {lat['max']:.0f} us; pairing skew "
              f"{lk['pairing_skew_cycles_max']} cycles between the arms, {lk['ft_skew_cycles_max']} between a "
              f"Net F/T and the states; the cell's real-time factor {lk['realtime_factor']:.2f} (the slowest "
              f"algorithm's); libfranka errors: {errors}.", ""]
    lines += ["| fault (algorithm 1) | what the controller did | the box after it |", "| --- | --- | --- |"]
    for name, label in (("kill", "SIGKILL of the controller process"), ("stop", "SIGSTOP of it, SIGCONT later"),
                        ("stall", "arm a's Net F/T stream stopped")):
        a1 = d[name]["metrics"]["algorithm_1"]
        f = a1.get("after_controller_fault")
        if f is not None:
            errs = d[name]["link"]["libfranka_errors"].get("algorithm_1", [])
            did = ("killed %.1f s (wall) into the control" % f["at_s"] if f["kind"] == "kill" else
                   "stopped %.1f s (wall) into the control, for %.1f s; reflexes of arms %s; libfranka: %s" % (
                       f["at_s"], f["for_s"], ", ".join(str(r["arm"]) for r in f["reflexes"]) or "none",
                       "; ".join(e["message"] for e in errs) or "no error"))
            box = (f"over {f['physics_s_after']:.2f} s after: moved {f['box_displacement_max_mm']:.2f} mm at most, "
                   f"grasp error {f['grasp_error_max_m'] * 1e3:.3f} mm, internal force up to "
                   f"{f['internal_force_max_N']:.1f} N")
        else:
            ff, st = a1["first_fault"], d[name]["link"]["cell"]["algorithm_1"]["ft_stall"]
            did = (f"{st['steps_without_record']} steps without a record from {st['from_s']:.1f} s; the stuck-at "
                   f"monitor's stop (status {ff['status']}) at {ff['t']:.3f} s" if ff else "no fault seen")
            box = (f"grasp error {a1['grasp_error_max_m'] * 1e3:.3f} mm at most; true internal force max error "
                   f"{a1['internal_force_max_error_N']:.1f} N")
        lines.append(f"| {label} | {did} | {box} |")
    cols = [("as the MJCF", d["run"]["metrics"]["algorithm_1"]),
            ("its joint friction off", d["no_friction"]["metrics"]["algorithm_1"]),
            ("its armature off", d["no_armature"]["metrics"]["algorithm_1"])]
    lines += ["", "Algorithm 1 with the cell's model errors off (`--set cell.joint_friction=0`, `cell.armature=0`):", ""]
    lines += metric_table(cols, [r for r in FRANKA_ROWS if r[0] in (
        "object_position_rmse_m_free", "contact_force_steady_error_N", "internal_force_max_error_N",
        "internal_force_rms_error_N")])
    return "\n".join(lines) + "\n"


def can_fd_load(_: dict) -> str:
    """The buses' worst-case occupancy at 1 kHz, computed by the codec (links.can_codec): the FD cycle at two
    bit-rate pairs, and classic CAN for one 7-joint arm."""
    from dualarm_vdc.links import can_codec as C
    lines = ["| nominal / data bit rate | busy per 1 ms cycle | load |", "| --- | --- | --- |"]
    for rates in (C.FD_BITRATES, (500_000, 2_000_000)):
        r = C.fd_bus_load(C.FD_CYCLE, rates=rates)
        name = f"{rates[0] // 1000:,} kbit/s / {rates[1] / 1e6:g} Mbit/s"
        if rates == C.FD_BITRATES:
            name = f"**{name} (chosen)**"
        load = f"{100 * r['load']:.1f} %" + ("" if r["load"] <= 1.0 else ": does not fit")
        lines.append(f"| {name} | {r['busy_us_per_cycle']:,.0f} us | {load} |")
    c = C.classic_bus_load_2x7()
    lines += ["", f"Classic CAN at its frames' resolutions: {c['frames_per_arm_and_cycle']} frames a cycle for one "
              f"7-joint arm, {c['busy_us_per_cycle']:,.0f} us of a {c['bit_rate'] // 1000:,} kbit/s bus each 1 ms "
              f"cycle, worst case: {100 * c['load']:.0f} %."]
    return "\n".join(lines) + "\n"


def sweep_scale(summaries: dict) -> str:
    """The sweeps' speed, from the summary.json of each kept run (docs/results/sweeps/NAME.json)."""
    lines = ["| sweep (spec) | runs | workers | wall of the runs | runs/s | Dask's overhead per run | whole sweep "
             "(cluster start, merge) | stable |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, m in sorted(summaries.items()):
        lines.append(f"| {name} ({m['spec']}) | {m['runs']:,} | {m['workers']} | {m['wall_s']:.2f} s | "
                     f"{m['runs_per_s']:.2f} | {m['dask_overhead_per_run_s']:.3f} s | {m['total_s']:.2f} s | "
                     f"{m['stable']:,} of {m['rows']:,} |")
    return "\n".join(lines) + "\n"


PIL_NAMES = {"cortex-m4": "Cortex-M4F (`mps2-an386`)", "cortex-m7": "Cortex-M7 (`mps2-an500`)",
             "stm32f405": "STM32F405 (`netduinoplus2`)", "cortex-m3": "Cortex-M3, fixed point (`mps2-an385`)"}


def pil(runs: dict) -> str:
    """`make pil` on each target (its timing.json, kept as docs/results/pil/TARGET.json)."""
    lines = ["| target | cycles | commands differing from the host | metrics differing | control law, instructions "
             "mean / p99 / max (cycle) | link, mean / p99 / max | link's work on re-sent states | stack | cycles per "
             "s of wall time |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for t in ("cortex-m4", "cortex-m7", "stm32f405", "cortex-m3"):
        if t not in runs:
            continue
        r = runs[t]
        law, link = r["instructions_per_cycle"], r["link_instructions_per_cycle"]
        lines.append(f"| {PIL_NAMES[t]} | {r['cycles']:,} | {r['commands_differing_from_host']} | "
                     f"{', '.join(r['metrics_differing_from_host']) or 'none'} | "
                     f"{_n(law['mean'])} / {_n(law['p99'])} / {_n(law['max'])} ({law['max_cycle']}) | "
                     f"{_n(link['mean'])} / {_n(link['p99'])} / {_n(link['max'])} | "
                     f"{_n(r['link_resent_instructions'])} | "
                     f"{'-' if r['stack_bytes'] is None else format(r['stack_bytes'], ',') + ' B'} | "
                     f"{r['cycles_per_s_wall']:g} |")
    return "\n".join(lines) + "\n"


# docs/findings.md's table of the paper's scenario: metrics.json key, row label, scale, format
FINDINGS_ROWS = (
    ("contact_force_rmse_N", "contact-force RMSE [N], 2-8 s", 1.0, ".3f"),
    ("contact_force_ripple_N", "ripple [N] (RMS about 50 ms mean)", 1.0, ".3f"),
    ("contact_force_steady_error_N", "steady error [N] (last 0.5 s of each plateau)", 1.0, ".3f"),
    ("contact_force_steady_bias_N", "steady bias [N] (signed)", 1.0, "+.3f"),
    ("contact_force_plateau_std_N", "plateau std [N]", 1.0, ".3f"),
    ("contact_losses", "contact losses, 2-8 s", 1, "d"),
    ("internal_force_max_error_N", "internal force, max error [N], 1-10 s", 1.0, ".3f"),
    ("internal_force_rms_error_contact_N", "internal force, RMS error [N], 2-8 s", 1.0, ".3f"),
    ("internal_force_max_error_truth_N", "internal force of the true wrist wrenches, max error [N], 1-10 s", 1.0, ".2f"),
    ("internal_force_rms_error_truth_N", "the same, RMS error [N], 1-10 s", 1.0, ".3f"),
    ("object_position_rmse_m_free", "object RMSE, 0.5-2 and 8-10 s [mm]", 1e3, ".2f"),
    ("object_y_deviation_contact_m", "mean Y deviation, 2-8 s [mm]", 1e3, ".2f"),
    ("max_abs_joint_torque_Nm", "max abs torque [N m]", 1.0, ".0f"),
)


def findings_paper(m: dict) -> str:
    """The paper's scenario, the four algorithms and algorithm 3 at the other K_o (metrics.json of make run)."""
    cols = algorithm_columns(m) + [(f"alg. 3, K_o = {k}", v) for k, v in sorted(
        m.get("algorithm_3_by_K_o", {}).items(), key=lambda kv: float(kv[0]))]
    return "\n".join(metric_table(cols, FINDINGS_ROWS)) + "\n"


def _tables():
    from dualarm_vdc.sweeps import tables as T
    return T


def alpha_boundary(st: dict) -> str:
    """The alpha study: algorithm 1's boundary in alpha at each K_env against Eq. (66)."""
    T = _tables()
    d = st["alpha"]
    d = d[d["algorithm"] == 1]
    ks = sorted(d[T.col("environment.stiffness")].unique())
    rows = T.boundary(d, "environment.stiffness", "controller.alpha",
                      T.alpha_bound(ks, {"controller.env_stiffness_max": 1.0}))
    return T.boundary_md(rows, "K_env [N/m]", "alpha")


def alpha_gains(st: dict) -> str:
    """The alpha study with K_o, H_o and beta halved and doubled: per combination, where a run below (66) is
    unstable, and how far above (66) the boundary lies where (66) holds."""
    T = _tables()
    d = st["alpha_gains"]
    lines = ["| K_o | H_o | beta | K_env where a run below (66) is unstable | at | first unstable alpha / (66), "
             "where (66) holds |", "| --- | --- | --- | --- | --- | --- |"]
    keys = ("controller.K_o", "controller.H_o", "controller.beta")
    combos = sorted(set(map(tuple, d[[T.col(k) for k in keys]].to_numpy().tolist())))
    n_fail = n_cells = 0
    for combo in combos:
        fixed = dict(zip(keys, combo))
        g = T.where(d, fixed)
        ks = sorted(g[T.col("environment.stiffness")].unique())
        rows = T.boundary(g, "environment.stiffness", "controller.alpha",
                          T.alpha_bound(ks, {**fixed, "controller.env_stiffness_max": 1.0}))
        bad = [r for r in rows if r["unstable_below_bound"]]
        ok = [r["first_unstable"] / r["bound"] for r in rows if not r["unstable_below_bound"] and r["first_unstable"]]
        n_fail += len(bad)
        n_cells += len(rows)
        at = ", ".join(f"{r['x']:,.0f}" for r in bad) or "-"
        span = f"{min(ok):.2f} to {max(ok):.2f}" if ok else "-"
        lines.append(f"| {combo[0]:g} | {combo[1]:g} | {combo[2]:g} | {len(bad)} of {len(rows)} | {at} | {span} |")
    return "\n".join(lines) + f"\n\n(66) fails in {n_fail} of the {n_cells} cells.\n"


ALG4_RATIOS = (("contact_force_ripple_N", "Contact-force ripple (RMS of the force about its 50 ms moving average, "
                                          "2-8 s)"),
               ("internal_force_rms_error_contact_N", "Internal-force RMS error in contact"),
               ("object_position_rmse_m_free", "Object position RMS error in free motion"))


def alg4_ratios(st: dict) -> str:
    """Algorithm 4's metrics over algorithm 1's, cell by cell over K_D and the initial parameter error."""
    T = _tables()
    d = st["alg4_gains"]
    out = [f"All {int(d['stable'].sum())} of the {len(d)} runs are stable by the batch criterion.", ""]
    for metric, label in ALG4_RATIOS:
        out += [f"{label}:", "", T.ratio_md(d, "controller.K_D", "controller.theta_init_factor", metric, 4, 1,
                                            y_label="initial estimate", x_label="K_D").rstrip("\n"), ""]
    return "\n".join(out)


ENV_TABLES = (("contact_force_steady_error_N", 1, "Steady error [N], algorithm 1"),
              ("contact_force_steady_error_N", 3, "Steady error [N], algorithm 3"),
              ("contact_force_overshoot_N", 1, "Overshoot [N], algorithm 1"),
              ("contact_force_steady_error_N", 5, "Steady error [N], algorithm 5"),
              ("contact_force_overshoot_N", 5, "Overshoot [N], algorithm 5"))
# algorithm 5's goals in each cell of the map (docs/algorithm5.md): stable by the batch criterion, no contact loss
# while a force is demanded, the steady error within STEADY on every plateau, the overshoot within OVERSHOOT,
# and free-motion tracking within FREE of algorithm 1's in the same cell
ALG5_GOALS = {"steady_N": 0.5, "overshoot_N": 5.0, "free_ratio": 1.10}


def alg5_goals(d) -> str:
    """Algorithm 5's goals per cell of the environment map: a table of the goals each cell misses (U unstable, L
    contact lost, S a plateau's steady error, O overshoot, F free-motion tracking; ok: every goal met)."""
    import json as _json
    T = _tables()
    kc, yc = T.col("environment.stiffness"), T.col("environment.surface_y")
    a1 = d[d["algorithm"] == 1].set_index([kc, yc])
    a5 = d[d["algorithm"] == 5].set_index([kc, yc])
    ks, ys = sorted(d[kc].unique()), sorted(d[yc].unique())
    g = ALG5_GOALS
    lines = ["| surface y \\ K_env | " + " | ".join(f"{k:,.0f}" for k in ks) + " |",
             "| --- | " + " | ".join("---" for _ in ks) + " |"]
    met = 0
    for y in ys:
        cells = []
        for k in ks:
            r, r1 = a5.loc[(k, y)], a1.loc[(k, y)]
            pl = r["contact_force_plateaus"]
            pl = _json.loads(pl) if isinstance(pl, str) else list(pl)
            miss = ("U" if not bool(r["stable"]) else "") + ("L" if r["contact_losses"] > 0 else "") + \
                ("S" if max(p["mean_abs_error_N"] for p in pl) > g["steady_N"] else "") + \
                ("O" if r["contact_force_overshoot_N"] > g["overshoot_N"] else "") + \
                ("F" if r["object_position_rmse_m_free"] > g["free_ratio"] * r1["object_position_rmse_m_free"] else "")
            met += not miss
            cells.append(miss or "ok")
        lines.append(f"| {y:g} | " + " | ".join(cells) + " |")
    stable = {a: int(x["stable"].astype(bool).sum()) for a, x in d.groupby("algorithm")}
    head = (f"Algorithm 5's goals (steady error <= {g['steady_N']:g} N on every plateau, overshoot <= "
            f"{g['overshoot_N']:g} N, stable, no contact loss, free-motion tracking within "
            f"{g['free_ratio'] - 1:.0%} of algorithm 1's): met in {met} of {len(ks) * len(ys)} cells. Stable runs: "
            + ", ".join(f"algorithm {a} {n} of {int((d['algorithm'] == a).sum())}" for a, n in stable.items())
            + ". A cell's letters are the goals it misses: U unstable, L contact lost, S a plateau's steady error, "
            "O overshoot, F free-motion tracking.")
    return head + "\n\n" + "\n".join(lines) + "\n"


def env_map(st: dict) -> str:
    """The environment map: the metric tables over K_env and the surface's position, and the contact losses."""
    T = _tables()
    d = st["environment"]
    out = []
    for metric, alg, label in ENV_TABLES:
        out += [f"{label}:", "", T.grid_md(d[d["algorithm"] == alg], "environment.stiffness",
                                           "environment.surface_y", metric).rstrip("\n")
                .replace("| environment.surface_y \\ environment.stiffness |", "| surface y \\ K_env |"), ""]
    for alg in sorted(d["algorithm"].unique()):
        g = d[(d["algorithm"] == alg) & (d["contact_losses"] > 0)]
        cells = ", ".join(f"{r[T.col('environment.stiffness')]:,.0f} N/m at {r[T.col('environment.surface_y')]:g} m "
                          f"({int(r['contact_losses'])})" for _, r in g.sort_values(
                              [T.col("environment.surface_y"), T.col("environment.stiffness")]).iterrows())
        out.append(f"Contact losses, algorithm {alg}: {len(g)} of {int((d['algorithm'] == alg).sum())} runs"
                   + (f": {cells}." if cells else "."))
    unstable = {a: int((~g["stable"].astype(bool)).sum()) for a, g in d.groupby("algorithm")}
    out += ["", "Unstable runs (*): " + ", ".join(f"algorithm {a} {n}" for a, n in unstable.items()) + "."]
    if (d["algorithm"] == 5).any():
        out += ["", alg5_goals(d).rstrip("\n")]
    return "\n".join(out) + "\n"


MC_ROWS = (("contact_force_ripple_N", "contact-force ripple [N]"),
           ("contact_force_steady_error_N", "steady contact-force error [N]"),
           ("internal_force_rms_error_contact_N", "internal-force RMS error in contact [N]"),
           ("internal_force_max_error_N", "internal-force max error after 1 s [N]"),
           ("contact_losses", "contact losses"))


def monte_carlo(st: dict) -> str:
    """The Monte Carlo: the findings' fractions over the samples, and each metric's median / 95th percentile."""
    T = _tables()
    r = T.monte_carlo(st["monte_carlo"])
    un = r["unstable_runs_by_algorithm"]
    out = [f"{r['runs']:,} runs; {r['samples_judged']} samples judged on their four runs, {r['samples_apart']} "
           "apart; unstable runs by the batch criterion: " + ", ".join(f"algorithm {a} {n}" for a, n in un.items())
           + ".", "", T.findings_md(r).rstrip("\n"), "", "Medians / 95th percentiles over the samples:", "",
           "| metric | alg. 1 | alg. 2 | alg. 3 | alg. 4 |", "| --- | --- | --- | --- | --- |"]
    for m, label in MC_ROWS:
        out.append(f"| {label} | " + " | ".join(
            f"{r['distributions'][a][m]['median']:.3g} / {r['distributions'][a][m]['p95']:.3g}" for a in (1, 2, 3, 4))
            + " |")
    return "\n".join(out) + "\n"


def monte_carlo_alg5(st: dict) -> str:
    """The Monte Carlo of algorithms 1 and 5 on the same samples (host/sweeps/monte_carlo_alg5.toml): stable
    counts, the unstable samples with their model errors, and the metrics' medians / 95th percentiles."""
    d = st["monte_carlo_alg5"]
    keys = [c for c in d.columns if c.startswith("set.")]
    stable = {int(a): (int(g["stable"].astype(bool).sum()), len(g)) for a, g in d.groupby("algorithm")}
    un = d[~d["stable"].astype(bool)].sort_values(keys + ["algorithm"])
    samples = un.groupby(keys)["algorithm"].apply(lambda x: sorted(int(v) for v in x))
    err = [k for k in keys if k.startswith("set.model_error.")]

    def sample(i, algs) -> str:
        v = dict(zip(keys, i))
        return (f"run.seed {int(v['set.run.seed'])} (" + ", ".join(f"{k[len('set.model_error.'):]} {v[k]:.2f}"
                                                                 for k in err)
                + "): algorithm " + " and ".join(str(a) for a in algs))
    out = [f"{len(d)} runs: {d.groupby(keys).ngroups} samples, each with algorithms "
           + " and ".join(str(a) for a in sorted(stable)) + ". Stable by the batch criterion: "
           + ", ".join(f"algorithm {a} {n} of {k}" for a, (n, k) in sorted(stable.items())) + ". Unstable: "
           + ("; ".join(sample(i, algs) for i, algs in samples.items()) or "none") + ".", "",
           "| metric (median / 95th percentile) | " + " | ".join(f"alg. {a}" for a in sorted(stable)) + " |",
           "| --- |" + " --- |" * len(stable)]
    for m, label in MC_ROWS:
        out.append(f"| {label} | " + " | ".join(
            f"{g[m].median():.3g} / {g[m].quantile(0.95):.3g}" for _, g in sorted(d.groupby("algorithm"))) + " |")
    return "\n".join(out) + "\n"


def dual_panda_alg5(doc: dict) -> str:
    """The dual-Panda scenario with algorithms 1 and 5, the table at multiples of its stiffness
    (tools/dual_panda_alg5.py; kept as docs/results/dual_panda_alg5.json)."""
    rows = doc["runs"]
    algs = sorted({r["algorithm"] for r in rows})
    cols = (("contact_force_steady_error_N", "steady error [N]", ".3g"), ("contact_force_overshoot_N", "overshoot [N]", ".3g"),
            ("contact_losses", "contact losses", "d"), ("contact_force_ripple_N", "ripple [N]", ".3g"),
            ("internal_force_max_error_N", "internal force, max error [N]", ".3g"))
    out = ["| table stiffness | " + " | ".join(f"{label}, alg. {a}" for _, label, _ in cols for a in algs) + " |",
           "| --- |" + " --- |" * (len(cols) * len(algs))]
    for f in sorted({r["factor"] for r in rows}):
        by = {r["algorithm"]: r for r in rows if r["factor"] == f}
        k = by[algs[0]]["stiffness_N_per_m"]
        out.append(f"| x{f:g} ({k:,.0f} N/m) | " + " | ".join(format(by[a][key], fmt) for key, _, fmt in cols for a in algs)
                   + " |")
    return "\n".join(out) + "\n"


def monte_carlo_fixed(st: dict) -> str:
    """The Monte Carlo of algorithm 1 on the float and the fixed-point build (host/sweeps/monte_carlo_fixed.toml):
    stable counts, the samples whose verdicts differ, saturations, and the metrics' medians per build."""
    d = st["monte_carlo_fixed"]
    col = "set.run.controller_scalar"
    keys = [c for c in d.columns if c.startswith("set.") and c != col]
    stable = {b: (int(g["stable"].astype(bool).sum()), len(g)) for b, g in d.groupby(col)}
    v = d.pivot_table(index=keys, columns=col, values="stable", aggfunc="first")
    differ = v[v["float"].astype(bool) != v["fixed"].astype(bool)]
    both_unstable = int((~v["float"].astype(bool) & ~v["fixed"].astype(bool)).sum())

    def verdict(x) -> str:
        return "stable" if bool(x) else "unstable"
    why = [f"run.seed {int(i[keys.index('set.run.seed')])}: float {verdict(r['float'])}, fixed {verdict(r['fixed'])}, "
           f"double (the reference) {verdict(r['double'])}" for i, r in differ.iterrows()] if "double" in v else []
    out = [f"{len(d)} runs: {len(v)} samples, algorithm 1, each on the float, the fixed-point and the double build. "
           "Stable by the batch criterion: " + ", ".join(f"{b} {n} of {k}" for b, (n, k) in sorted(stable.items()))
           + f"; unstable on float and fixed: {both_unstable}; verdicts that differ between float and fixed: "
           f"{len(differ)}" + (" (" + "; ".join(why) + ")" if why else "") + ". Saturations in the fixed-point runs: "
           f"at most {int(d[d[col] == 'fixed']['fixed_point_saturations'].max())}.", "",
           "| metric (median / 95th percentile) | float | fixed |", "| --- | --- | --- |"]
    for m, label in MC_ROWS:
        cells = []
        for b in ("float", "fixed"):
            x = d[(d[col] == b) & d["stable"].astype(bool)][m].astype(float)
            cells.append(f"{x.median():.3g} / {x.quantile(0.95):.3g}")
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


BENCH_ROWS = (("controller_cycle_ns_median", "controller cycle, both arms (float build, `vdc_ctrl_step`)"),
              ("pinocchio_rnea_both_arms_ns_median", "Pinocchio RNEA, both arms (C++)"),
              ("plant_step_ns_median", "plant step (one 1 ms period, RK4 with 2 sub-steps)"),
              ("mujoco_step_ns_median", "MuJoCo `mj_step` of the same closed chain (1 ms, RK4)"))


def _g(x: float) -> str:
    return f"{x:.4g}"


def q_formats(r: dict) -> str:
    """The measured range of every field of the controller and its proposed Q format (docs/results/ranges.json:
    dualarm-vdc ranges)."""
    lines = [f"{r['runs_in_ranges']} runs ({_n(r['cycles'])} cycles: the paper's scenario and "
             f"{r['samples']} Monte Carlo samples, algorithms {', '.join(map(str, r['algorithms']))}; "
             f"{len(r['excluded'])} unstable samples left out), {_n(r['scalars'])} scalars in {r['fields']} fields, "
             f"headroom {r['headroom']:g}x, {r['word_bits']}-bit words; {len(r['fields_not_one_q31'])} fields not "
             f"served by one format; {r['nonfinite_values']} non-finite values.", "",
             "| field | elements | min | max | Q format | resolution | coarse | become 0 | changes below resolution |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    bits = [f["integer_bits"] for f in r["table"].values() if not f.get("always_zero")]
    lines[0] += f" The fields need from {min(bits)} to {max(bits)} integer bits."
    zero = []
    for name, f in r["table"].items():
        if f.get("always_zero"):
            zero.append(name)
            continue
        lines.append(f"| `{name}` | {f['elements']} | {_g(f['min'])} | {_g(f['max'])} | {f['q']} | "
                     f"{f['resolution']:.2g} | {100 * f['coarse']:.2f} % | {100 * f['below_resolution']:.2f} % | "
                     + (f"{100 * f['changes_below_resolution']:.2f} % |" if "changes" in f else "|"))
    lines += ["", f"Always zero in these runs ({len(zero)} fields: the spatial form's, the stop's, the unused "
              "joints'): " + ", ".join(f"`{z}`" for z in zero) + "."]
    return "\n".join(lines) + "\n"


def bench(b: dict) -> str:
    """`make bench`'s timings (a bench.json kept as docs/results/bench.json): medians on its machine."""
    lines = ["| quantity | median |", "| --- | --- |"]
    lines += [f"| {label} | {b[k] / 1e3:.2f} us |" for k, label in BENCH_ROWS]
    lines += [f"| closed loop real-time factor, the batch path (best / median of {b['closed_loop_runs']} runs) | "
              f"{b['closed_loop_realtime_factor']:.0f}x / {b['closed_loop_realtime_factor_median']:.0f}x |",
              f"| closed loop real-time factor with the LCM log (the `make run` path) | "
              f"{b['closed_loop_realtime_factor_logged']:.0f}x |"]
    a = b["plant_accuracy"]
    return "\n".join(lines) + (
        f"\n\nOn {b['machine']}. The cycle costs {b['ratio_controller_to_rnea']} of Pinocchio's RNEA for both arms "
        f"(goal: at most 2) and a plant step {b['ratio_plant_to_mujoco']} of a MuJoCo step (goal: at most 1). "
        f"Against {a['reference_substeps']} sub-steps over the whole closed loop the plant is within "
        f"{_sig2(a['object_centre_max_error_m'] * 1e6)} um on the object and "
        f"{_sig2(a['contact_force_max_error_N'] * 1e3)} mN on the contact force (`docs/plant.md`).\n")


RENDER = {"paper-metrics": ("metrics", paper_metrics), "cycle-cost": ("timing", cycle_cost),
          "cycle-stages": ("timing", cycle_stages), "presets": ("timing", presets), "cortex-m3": ("timing", cortex_m3),
          "plant-accuracy": ("bench", plant_accuracy), "dual-panda": ("dual_panda", dual_panda),
          "dual-panda-tables": ("dual_panda", dual_panda_tables), "can-fd-load": ("none", can_fd_load),
          "sweep-scale": ("sweeps", sweep_scale), "pil": ("pil", pil),
          "findings-paper": ("metrics", findings_paper), "alpha-boundary": ("studies", alpha_boundary),
          "alpha-gains": ("studies", alpha_gains), "alg4-ratios": ("studies", alg4_ratios),
          "env-map": ("studies", env_map), "monte-carlo": ("studies", monte_carlo),
          "monte-carlo-fixed": ("studies", monte_carlo_fixed), "monte-carlo-alg5": ("studies", monte_carlo_alg5),
          "dual-panda-alg5": ("dual_panda_alg5", dual_panda_alg5),
          "bench": ("bench_kept", bench), "franka": ("franka", franka), "q-formats": ("ranges", q_formats)}


def _studies(d: pathlib.Path) -> dict:
    import pandas as pd
    return {f.stem: pd.read_parquet(f) for f in d.glob("*.parquet")}


class _Lazy(dict):
    """The artefacts, each read when a block first needs it."""

    def __init__(self, **loaders):
        super().__init__()
        self.loaders = loaders

    def __missing__(self, key):
        self[key] = self.loaders[key]()
        return self[key]


def render(text: str, artefacts: dict, only=None) -> str:
    """text with its generated blocks rendered from the artefacts (only: the names of the blocks to render;
    the others are left as they are)."""
    def one(mo):
        name = mo.group("name")
        if name not in RENDER:
            raise SystemExit(f"doc_figures: unknown generated block {name!r}")
        if only is not None and name not in only:
            return mo.group(0)
        src, fn = RENDER[name]
        return mo.group(1) + fn(artefacts[src]) + mo.group(4)
    return BLOCK.sub(one, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*", default=[str(ROOT / "README.md"), str(ROOT / "docs" / "targets.md")])
    ap.add_argument("--metrics", default=str(ROOT / "runs" / "paper" / "metrics.json"),
                    help="the metrics.json of a `make run` of the paper's scenario")
    ap.add_argument("--timing", default=str(ROOT / "build" / "timing"),
                    help="the directory of make timing's cortex-m4.json, cortex-m7.json and cortex-m3.json")
    ap.add_argument("--bench", default=str(ROOT / "runs" / "bench" / "bench.json"),
                    help="the bench.json of a `make bench`")
    ap.add_argument("--dual-panda", default=str(ROOT / "runs" / "dual_panda"),
                    help="the output directory of a `make run` of host/scenarios/dual_panda.toml (metrics.json, "
                         "crosscheck.json)")
    ap.add_argument("--sweeps", default=str(ROOT / "docs" / "results" / "sweeps"),
                    help="the kept sweeps: NAME.json, a sweep's summary.json; NAME.parquet, a study's results "
                         "(the columns the tables read)")
    ap.add_argument("--pil", default=str(ROOT / "docs" / "results" / "pil"),
                    help="the kept timing.json of `make pil` runs (TARGET.json)")
    ap.add_argument("--bench-kept", default=str(ROOT / "docs" / "results" / "bench.json"),
                    help="the kept bench.json of the guide's timing table")
    ap.add_argument("--franka", default=str(ROOT / "docs" / "results" / "franka"),
                    help="a kept `make franka` (metrics.json, link.json) and its fault runs (kill/, stop/, stall/)")
    ap.add_argument("--ranges", default=str(ROOT / "docs" / "results" / "ranges.json"),
                    help="the kept report of `dualarm-vdc ranges` (the Q-format table)")
    ap.add_argument("--blocks", default=None, help="comma-separated: render only these blocks (default: all)")
    ap.add_argument("--check", action="store_true", help="fail when a block differs; write nothing")
    a = ap.parse_args(argv)
    art = _Lazy(metrics=lambda: json.loads(pathlib.Path(a.metrics).read_text()),
                timing=lambda: {t: json.loads((pathlib.Path(a.timing) / f"{t}.json").read_text())
                                for t in ("cortex-m4", "cortex-m7", "cortex-m3")},
                bench=lambda: json.loads(pathlib.Path(a.bench).read_text()),
                ranges=lambda: json.loads(pathlib.Path(a.ranges).read_text()),
                none=lambda: {},
                bench_kept=lambda: json.loads(pathlib.Path(a.bench_kept).read_text()),
                studies=lambda: _studies(pathlib.Path(a.sweeps)),
                dual_panda_alg5=lambda: json.loads((ROOT / "docs" / "results" / "dual_panda_alg5.json").read_text()),
                pil=lambda: {f.stem: json.loads(f.read_text()) for f in pathlib.Path(a.pil).glob("*.json")},
                sweeps=lambda: {f.stem: json.loads(f.read_text()) for f in pathlib.Path(a.sweeps).glob("*.json")},
                dual_panda=lambda: {k: json.loads((pathlib.Path(a.dual_panda) / f"{k}.json").read_text())
                                    for k in ("metrics", "crosscheck")},
                franka=lambda: {run: {k: json.loads((pathlib.Path(a.franka) / sub / f"{k}.json").read_text())
                                      for k in ("metrics", "link")}
                                for run, sub in (("run", "."), ("kill", "kill"), ("stop", "stop"), ("stall", "stall"),
                                                 ("no_friction", "no_friction"), ("no_armature", "no_armature"))})
    stale = []
    for f in map(pathlib.Path, a.files):
        old = f.read_text()
        new = render(old, art, None if a.blocks is None else set(a.blocks.split(",")))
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
