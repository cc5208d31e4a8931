"""The processor-in-the-loop image in QEMU (firmware/targets/common/main_pil.c,
dualarm_vdc/target/pil.py): a short closed loop on the Cortex-M4F and on the STM32F405 port against the
CAN plant host, every command and the metrics equal to the host float build's, the in-loop cost
inside its budget; the STM32F405 in real-time mode (TIM2 tick); the parameters over the link
refused with the reason when they are corrupt or of another build; the STM32F405 images' memory
placement; the register header generated from the SVD refusing another SVD file."""
import json
import pathlib
import subprocess
import sys

import pytest

from dualarm_vdc.target import pil
from dualarm_vdc.model import scenario as S
from dualarm_vdc.jobs.hil_setup import write_params
from dualarm_vdc.core.lib import load


ROOT = pathlib.Path(__file__).resolve().parents[2]


def check_run(doc, out, cycles):
    assert doc["cycles"] == cycles and doc["commands_compared"] == cycles
    assert doc["commands_differing_from_host"] == 0
    assert doc["metrics_differing_from_host"] == []
    assert doc["over_budget"] == []
    assert 0 < doc["instructions_per_cycle"]["mean"] <= doc["instructions_per_cycle"]["max"]
    assert 0 < doc["link_instructions_per_cycle"]["mean"] and doc["cycles_per_s_wall"] > 0
    assert doc["parameters"]["code"] == 0
    # the image's own DIAG and LINK, one per law run: once per cycle (a re-sent set, cycle 0's too, is
    # answered again without the law)
    d = doc["diag_records"]
    assert d["diag"] == cycles and d["link"] == d["diag"] and d["bad_records"] == 0 and d["unstamped"] == 0
    mine = json.loads((out / "metrics.json").read_text())
    theirs = json.loads((out / "host" / "metrics.json").read_text())
    assert mine.keys() == theirs.keys() and mine["algorithm_1"].keys() == theirs["algorithm_1"].keys()
    assert mine["algorithm_1"]["cycles"] == cycles


def test_short_pil_run_agrees_with_the_host_and_stays_in_budget(tmp_path):
    doc = pil.run("cortex-m4", 500, tmp_path, figures=False)
    check_run(doc, tmp_path, 500)
    assert doc["counter"] == "systick" and doc["instructions_per_tick"] == 40


def test_fixed_point_image_on_the_m3_agrees_bit_for_bit_with_the_host_fixed_point_build(tmp_path):
    """The Cortex-M3 with no FPU (mps2-an385) runs the fixed-point build (Q31.32): its parameters as the fixed-point
    controller takes them (scalar code 264), its state decoded from the frames' integers and its torques encoded
    by integer operations, every command the host's fixed-point controller process's bit for bit, and no
    floating-point operation in the image."""
    doc = pil.run("cortex-m3", 300, tmp_path, figures=False)
    check_run(doc, tmp_path, 300)
    assert doc["scalar"] == "fixed" and doc["board"] == "mps2-an385"
    assert doc["float_in_image"]["soft_float_call_sites"] == 0 and doc["float_in_image"]["vfp_instructions"] == 0
    sent = (tmp_path / "ctrl_params_q3.bin").read_bytes()
    assert int.from_bytes(sent[12:16], "little") == 0x108           # the fixed-point controller's file
    assert (tmp_path / "host" / "ctrl_params_q3.bin").read_bytes() == sent   # the host's process ran on the same
    # the law's cost is the fixed-point cycle's, far above the float images' (docs/fixed-point.md)
    assert doc["instructions_per_cycle"]["mean"] > 3 * 9200


@pytest.mark.parametrize("case", ["double", "range"])
def test_the_fixed_point_image_refuses_a_double_file_and_an_out_of_range_value(tmp_path, case):
    """A double planar3 build's file has the fixed-point file's size: the scalar code tells them apart. A value
    outside the table's range is refused by the image's own check, in fixed point, and named by the host."""
    from dualarm_vdc.core import params, qreal
    sc = S.load()
    d3 = load("d3")
    cp = S.ctrl_params(d3, sc, 1)
    f = tmp_path / "p.bin"
    if case == "double":
        write_params(f, d3, cp)
    else:
        cp.outer.H = 0.0
        write_params(f, d3, qreal.to_q(d3, cp, "vdc_ctrl_params_t"))
    image, key = pil.provisioned("cortex-m3", tmp_path)
    q = pil.Qemu("cortex-m3", image, tmp_path)
    try:
        q.wait_for("PIL ready")
        ack = pil.send_params(q, f.read_bytes(), key)
    finally:
        q.stop()
    if case == "double":
        assert ack["code"] == 2 and "of scalar 8;" in ack["message"] and "of scalar 264" in ack["message"], ack
    else:
        k = [e["name"] for e in params.table()].index("outer.H")
        assert ack["code"] == 3 and f"parameter #{k}" in ack["message"], ack


def test_stm32f405_image_in_qemu_agrees_with_the_host(tmp_path):
    doc = pil.run("stm32f405", 300, tmp_path, figures=False)
    check_run(doc, tmp_path, 300)
    # QEMU's netduinoplus2 models no RCC: the bounded HSE wait runs out and the image says so, on the HSI
    assert doc["clock"] == "hse-timeout" and doc["sysclk_hz"] == 16_000_000
    assert doc["counter"] == "tim5" and doc["instructions_per_tick"] == 1 and doc["mode"] == "lockstep"


def test_a_retrying_host_does_not_count_in_the_cycles_link_cost(tmp_path):
    # A CI run failed on link_p99 (6,721 > 5,600 over 300 cycles): the lockstep host re-sends a state after
    # 20 ms without an answer, and the image counted the re-sent copies in the next cycle's link work, so the
    # guarded figure followed the machine's load. With a host retrying every 10 ms, the copies are counted
    # apart and the cycles' figures stay inside the budget.
    doc = pil.run("stm32f405", 100, tmp_path, figures=False, resend_ms=10)
    assert doc["answers_to_resent_states"] > 0 and doc["link_resent_instructions"] > 0
    assert doc["commands_differing_from_host"] == 0 and doc["commands_compared"] == 100
    assert doc["over_budget"] == []


def test_stm32f405_real_time_mode_runs_the_law_at_the_tick(tmp_path):
    doc = pil.run("stm32f405", 30, tmp_path, tick=True, figures=False)
    assert doc["mode"] == "tick"
    assert doc["commands_differing_from_host"] == 0 and doc["commands_compared"] == 30
    assert doc["over_budget"] == []


def test_stm32f405_state_placement():
    """The controller's state in CCM RAM on the board image (0x10000000), in the model's SRAM past 128 KB in
    QEMU's (which has no CCM); the parameter buffer in SRAM on both."""
    pil.build("stm32f405")
    r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware/targets/stm32f405"),
                        f"OUT={ROOT / 'build/fw/stm32f405'}", "board"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for image, ccm in (("board.elf", 0x10000000), ("pil.elf", 0x20020000)):
        nm = subprocess.run(["arm-none-eabi-nm", str(ROOT / "build/fw/stm32f405" / image)], capture_output=True,
                            text=True, check=True).stdout
        sym = {ln.split()[2]: int(ln.split()[0], 16) for ln in nm.splitlines() if len(ln.split()) == 3}
        for name in ("APP", "RX", "PARAMS"):
            assert ccm <= sym[name] < ccm + 0x10000, (image, name, hex(sym[name]))
        assert 0x20000000 <= sym["PRX"] < 0x20020000              # the staged parameter set
        assert 0x20000000 <= sym["APP_CHECK"] < 0x20020000        # where a set is checked before it runs
        assert sym["DEVICE_KEY"] == 0x080A0000                    # the key's own flash sector
        assert sym["_estack"] == ccm + 0x10000          # the stack at the top of CCM


def test_the_register_header_refuses_another_svd(tmp_path):
    svd = ROOT / "build" / "svd" / "STM32F40x.svd"
    bad = tmp_path / "STM32F40x.svd"
    bad.write_bytes(svd.read_bytes().replace(b"<name>CAN1</name>", b"<name>CANX</name>", 1))
    r = subprocess.run([sys.executable, str(ROOT / "tools/svd_header.py"), str(bad), str(tmp_path / "h.h"),
                        "--peripherals", "CAN1", "--sha256", "d431218e763d029c46b4d1e54e68b33f6ac7ff01a45d3e40e58858a0cb137e00"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "SHA-256" in r.stderr and not (tmp_path / "h.h").exists()


@pytest.mark.parametrize("case", ["crc", "build"])
def test_a_bad_parameter_set_is_refused_over_the_link(tmp_path, case):
    sc = S.load()
    v = load("f" if case == "crc" else "d")          # "build": a double build's file for the float image
    f = tmp_path / "p.bin"
    write_params(f, v, S.ctrl_params(v, sc, 1))
    data = bytearray(f.read_bytes())
    if case == "crc":
        data[100] ^= 0x01
    image, key = pil.provisioned("cortex-m4", tmp_path)
    q = pil.Qemu("cortex-m4", image, tmp_path)
    try:
        q.wait_for("PIL ready")
        ack = pil.send_params(q, bytes(data), key)
    finally:
        q.stop()
    assert ack["code"] == 2
    assert ("CRC" in ack["message"]) if case == "crc" else ("of scalar 8;" in ack["message"] and
                                                            "of scalar 4" in ack["message"])


def test_a_configuration_refused_by_the_image_is_named_by_the_host(tmp_path):
    """The images carry no parameter names (VDC_NO_PARAM_NAMES, 1.3 kB of flash): a well-formed file
    whose outer.H is 0 (the range is (0, 1e9]) is refused with code 3 and "parameter #N", N the entry's
    index in the table; the host's copy of the same table turns it into the name, unit and range."""
    from dualarm_vdc.core import params
    sc = S.load()
    v = load("f")
    cp = S.ctrl_params(v, sc, 1)
    cp.outer.H = 0.0
    f = tmp_path / "p.bin"
    write_params(f, v, cp)
    image, key = pil.provisioned("cortex-m4", tmp_path)
    q = pil.Qemu("cortex-m4", image, tmp_path)
    try:
        q.wait_for("PIL ready")
        ack = pil.send_params(q, f.read_bytes(), key)
    finally:
        q.stop()
    k = [e["name"] for e in params.table()].index("outer.H")
    assert ack["code"] == 3 and f"parameter #{k}" in ack["message"], ack
    assert "outer.H" not in ack["message"]                        # the image has no names
    named = pil.name_parameter(ack["message"])
    print(named)
    assert f"parameter #{k} (outer.H, " in named and params.describe("outer.H") in named
