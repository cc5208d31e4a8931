"""The Cortex-M timing check (make timing-check runs the images in QEMU; here:
its JSON files and that the budget guard fails when the cost regresses)."""
import copy
import json

import pytest

from dualarm_vdc.target import timing
from dualarm_vdc.core.paths import ROOT
from dualarm_vdc.model import scenario as S

OUT = ROOT / "build" / "timing"


@pytest.fixture(scope="module")
def results():
    files = {t: OUT / f"{t}.json" for t in timing.TARGETS}
    if any(timing.stale(f) for f in files.values()):
        timing.timing()          # remade from the current sources, not an earlier run's
    return {t: json.loads(f.read_text()) for t, f in files.items()}


def test_an_earlier_runs_json_is_stale(tmp_path):
    """a defect once: the fixture took any existing JSON, also one older than the firmware it describes"""
    old = tmp_path / "cortex-m4.json"
    old.write_text("{}")
    src = timing.inputs()[0]
    import os
    os.utime(old, (src.stat().st_mtime - 10, src.stat().st_mtime - 10))
    assert src in timing.stale(old)
    assert timing.stale(tmp_path / "missing.json") == timing.inputs()
    os.utime(old, (max(p.stat().st_mtime for p in timing.inputs()) + 10,) * 2)
    assert timing.stale(old) == []


def test_json_has_the_figures(results):
    for t, d in results.items():
        for k in ("instructions_per_cycle_mean", "instructions_per_cycle_max", "per_block", "flash_bytes", "ram_bytes",
                  "stack_bytes", "max_abs_error_vs_host"):
            assert d[k] is not None, (t, k)
        assert set(d["per_block"]) == set(timing.BLOCKS)
        for form in ("planar", "spatial"):
            f = d["forms"][form]
            assert f["instructions_per_cycle_min"] <= f["instructions_per_cycle_mean"] <= f["instructions_per_cycle_max"]
            # the blocks add up to the cycle within the cost of the profiling marks (a few percent)
            total = sum(f["per_block_instructions_mean"].values())
            assert 0.9 * f["instructions_per_cycle_mean"] <= total <= 1.2 * f["instructions_per_cycle_mean"]
        # the spatial form costs more than the planar one, in the VDC blocks
        assert d["forms"]["spatial"]["per_block_instructions_mean"]["vdc_arm_a"] > \
            2 * d["forms"]["planar"]["per_block_instructions_mean"]["vdc_arm_a"]


def test_budget_guard_fails_on_a_regression(results, capsys):
    assert timing.check(results) == 0
    worse = copy.deepcopy(results)
    worse["cortex-m4"]["forms"]["planar"]["instructions_per_cycle_mean"] *= 1.2
    assert timing.check(worse) == 1
    wrong = copy.deepcopy(results)
    wrong["cortex-m7"]["forms"]["spatial"]["max_abs_error_vs_host"] = 1e-3
    assert timing.check(wrong) == 1
    stage = copy.deepcopy(results)                                   # one stage over its budget
    stage["cortex-m7"]["forms"]["planar"]["per_block_instructions_mean"]["kinematics"] *= 1.5
    assert timing.check(stage) == 1
    torn = copy.deepcopy(results)
    torn["cortex-m4"]["persist_selftest_ok"] = False                 # the store's self-test on the target
    assert timing.check(torn) == 1
    assert all(d["persist_selftest_ok"] for d in results.values())
    assert "FAIL" in capsys.readouterr().err


def test_the_planar3_preset_is_smaller_and_agrees_bit_for_bit(results):
    """the presets of vdc_config.h. The paper's board (planar3) replays the scenario's 2,500 cycles
    bit for bit as the host's default build does, in less RAM and flash than the 7-DOF build."""
    for t, d in results.items():
        p = d["presets"]
        assert set(p) == set(timing.PRESETS)
        for name, x in p.items():
            assert x["preset_reported_by_image"] == name
            assert x["bit_identical_cycles_vs_host"] == x["cycles"] == timing.REPLAY_N and x["status_matches_host"]
            assert x["persist_selftest_ok"]
        assert p["planar3"]["ram_ctrl_bytes"] < p["spatial7"]["ram_ctrl_bytes"]
        assert p["planar3"]["ram_bytes"] < p["spatial7"]["ram_bytes"]
        assert p["planar3"]["flash_bytes"] < p["spatial7"]["flash_bytes"]
        assert d["host_preset_builds_agree"]


def test_a_budget_written_from_a_run_never_goes_up():
    old = {"planar": {"instructions_per_cycle_mean": 7100, "per_stage": {"check": 900}}, "flash_bytes": 24000}
    new = {"planar": {"instructions_per_cycle_mean": 7300, "per_stage": {"check": 800, "new_stage": 50}},
           "flash_bytes": 24400}
    got = timing._no_higher(new, old)
    assert got == {"planar": {"instructions_per_cycle_mean": 7100, "per_stage": {"check": 800, "new_stage": 50}},
                   "flash_bytes": 24000}


def test_two_pandas_run_on_both_targets_bit_for_bit_within_issue_14s_budget(results):
    # the dual-Panda cycle (2 x 7 joints, 6 task rows, the spatial VDC, the null-space posture term) on the
    # inputs of its closed loop: every cycle's torques the host float build's, bit for bit, and the M7 within
    # the spatial goal's 60,000 instructions (125 us at 480 MHz at one instruction per clock)
    for t, d in results.items():
        dp = d["dual_panda"]
        assert dp["cycles"] == timing.PANDA_N
        assert dp["bit_identical_cycles_vs_host"] == dp["cycles"] and dp["status_matches_host"], t
    assert results["cortex-m7"]["dual_panda"]["instructions_per_cycle_mean"] <= 60000


def test_the_per_stage_figure_has_a_bar_per_stage_and_target(results, tmp_path):
    """make timing draws build/timing/per_stage.png from its JSON; drawn here from the same results, it is a
    PNG whose panels hold one bar per (stage, target) of each form."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image
    real_close = plt.close
    kept = []
    plt.close = lambda fig=None: kept.append(fig)       # keep the figure to count its bars
    try:
        path = timing.stage_figure(results, tmp_path / "per_stage.png")
    finally:
        plt.close = real_close
    img = Image.open(path)
    assert img.format == "PNG" and img.size[0] > 600
    fig = kept[0]
    for ax, form in zip(fig.axes, ("planar", "spatial")):
        stages = results["cortex-m4"]["forms"][form]["per_block_instructions_mean"]
        bars = [p for p in ax.patches]
        assert len(bars) == len(stages) * len(results)
        widths = sorted(round(b.get_width(), 1) for b in bars)
        want = sorted(round(r["forms"][form]["per_block_instructions_mean"][s], 1) for r in results.values()
                      for s in stages)
        assert widths == want
    real_close(fig)


def test_the_cortex_m3_runs_the_papers_board_in_software_float_bit_for_bit(results):
    """mps2-an385 (no FPU): the planar3 source in software floating point gives the host's float torques on
    every replayed cycle, its image holds no VFP instruction and calls libgcc's float routines instead, and it
    costs many times the M4F's hardware float."""
    path = OUT / "cortex-m3.json"
    assert not timing.stale(path)             # written by the same timing run as the others
    m3 = json.loads(path.read_text())
    sf = m3["forms"]["softfloat"]
    assert m3["preset"] == "planar3" and sf["preset_reported_by_image"] == "planar3"
    assert sf["cycles"] == m3["cycles_replayed"] == timing.REPLAY_N
    assert sf["bit_identical_cycles"] == sf["cycles"] and sf["status_matches_host"]
    fl = sf["float_in_image"]
    assert fl["vfp_instructions"] == 0
    assert fl["soft_float_call_sites"] > 100 and {"__aeabi_fmul", "__aeabi_fdiv"} <= set(fl["soft_float_routines"])
    m4 = results["cortex-m4"]["presets"]["planar3"]["instructions_per_cycle_mean"]
    assert sf["instructions_per_cycle_mean"] > 5 * m4
    assert timing.check_m3(m3) == []
    bad = json.loads(json.dumps(m3))
    bad["forms"]["softfloat"]["float_in_image"]["vfp_instructions"] = 1
    bad["forms"]["softfloat"]["bit_identical_cycles"] -= 1
    assert len(timing.check_m3(bad)) == 2     # the guard fails on either


def test_the_cortex_m3_fixed_point_image_is_the_hosts_fixed_point_build_with_no_floating_point(results):
    """mps2-an385, SCALAR=fixed (Q31.32, vdc_qreal.h): the image gives the host's fixed-point torques (libvdc_q3 on
    the same raw inputs) on every replayed cycle, holds neither a soft-float call nor a VFP instruction, and stays
    near the float build on the same inputs: the adaptation and the filter integrate the two builds' different
    roundings over the 2,500 cycles, RMS well inside the closed-loop goal of 0.5 % of the torque limit."""
    m3 = json.loads((OUT / "cortex-m3.json").read_text())
    fx = m3["forms"]["fixed"]
    assert fx["preset_reported_by_image"] == "planar3" and fx["cycles"] == timing.REPLAY_N
    assert fx["bit_identical_cycles"] == fx["cycles"] and fx["status_matches_host"]
    assert fx["float_in_image"] == {"soft_float_call_sites": 0, "soft_float_routines": {}, "vfp_instructions": 0}
    limit = S.load()["controller"]["tau_max"]
    assert fx["vs_float_build"]["rms_difference_Nm"] <= 0.005 * limit / 10
    assert 0.0 < fx["vs_float_build"]["max_abs_difference_Nm"] <= 0.1
    # the cost, computed from the run, and the goals judged from it
    assert fx["softfloat_over_fixed"] == round(m3["forms"]["softfloat"]["instructions_per_cycle_mean"] /
                                               fx["instructions_per_cycle_mean"], 2)
    assert fx["goals"]["met"]["ram_bytes"] == (fx["ram_bytes"] <= 8000)
    bad = json.loads(json.dumps(m3))
    bad["forms"]["fixed"]["float_in_image"]["soft_float_call_sites"] = 1
    bad["forms"]["fixed"]["float_in_image"]["soft_float_routines"] = {"__aeabi_fmul": 1}
    assert len(timing.check_m3(bad)) == 1   # a soft-float call in the fixed-point image fails the check


def test_the_m3_counts_the_cycles_float_calls_and_the_q_operations_cost(results):
    """The M3's soft-float calls per cycle (QEMU's trace of the planar3 replay) and the measured cost of each
    Q-format operation; the cycle's calls as Q-format calls is their product, computed."""
    m3 = json.loads((OUT / "cortex-m3.json").read_text())
    calls = m3["forms"]["softfloat"]["float_calls_per_cycle"]
    costs = m3["q_operations_instructions_per_call"]
    assert calls["__aeabi_fmul"] > 100 and calls["__aeabi_fadd"] > 100 and calls["__aeabi_fdiv"] > 0
    assert "__cmpsf2" not in calls and m3["float_calls_unmapped"] == []
    assert set(costs) == {"add", "mul", "shift", "recip", "div", "rsqrt", "sqrt", "sincos", "mul_inline",
                          "add_inline"}
    assert all(v > 0 for v in costs.values()) and costs["add"] < costs["mul"] < costs["div"]
    assert costs["mul_inline"] < costs["mul"] and costs["add_inline"] < costs["add"]   # the constant shift folds
    est = sum(n * costs[m3["q_operation_for_float_routine"][k]] for k, n in calls.items())
    assert abs(est - m3["float_calls_as_q_calls_instructions_per_cycle"]) < 1.0
    inline = {"mul": "mul_inline", "add": "add_inline"}
    est = sum(n * costs[inline.get(m3["q_operation_for_float_routine"][k], m3["q_operation_for_float_routine"][k])]
              for k, n in calls.items())
    assert abs(est - m3["float_calls_as_inline_q_instructions_per_cycle"]) < 1.0
    # the float calls of a cycle cost most of the soft-float cycle: each is tens of instructions
    assert sum(calls.values()) * 20 < m3["forms"]["softfloat"]["instructions_per_cycle_mean"]
