"""Issue #12: the processor-in-the-loop image in QEMU (firmware/targets/cortex-m/main_pil.c,
dualarm_vdc/pil.py): a short closed loop on the Cortex-M4F against the CAN plant host, every
command equal to the host float build's, the in-loop cost inside its budget; and the
parameters over the link refused with the reason when they are corrupt or of another build."""
import pathlib

import pytest

from dualarm_vdc import pil, scenario as S
from dualarm_vdc.hil_setup import write_params
from dualarm_vdc.lib import load


def test_short_pil_run_agrees_with_the_host_and_stays_in_budget(tmp_path):
    doc = pil.run("cortex-m4", 500, tmp_path)
    assert doc["cycles"] == 500 and doc["commands_compared"] == 500
    assert doc["commands_differing_from_host"] == 0
    assert doc["over_budget"] == []
    assert 0 < doc["instructions_per_cycle"]["mean"] <= doc["instructions_per_cycle"]["max"]
    assert 0 < doc["link_instructions_per_cycle"]["mean"] and doc["cycles_per_s_wall"] > 0
    assert doc["parameters"]["code"] == 0


@pytest.mark.parametrize("case", ["crc", "build"])
def test_a_bad_parameter_set_is_refused_over_the_link(tmp_path, case):
    sc = S.load()
    v = load("f" if case == "crc" else "d")          # "build": a double build's file for the float image
    f = tmp_path / "p.bin"
    write_params(f, v, S.ctrl_params(v, sc, 1))
    data = bytearray(f.read_bytes())
    if case == "crc":
        data[100] ^= 0x01
    q = pil.Qemu("cortex-m4", pil.build("cortex-m4"))
    try:
        q.wait_for("PIL ready")
        ack = pil.send_params(q, bytes(data))
    finally:
        q.stop()
    assert ack["code"] == 2
    assert ("CRC" in ack["message"]) if case == "crc" else ("8-byte scalars" in ack["message"] and
                                                            "4-byte" in ack["message"])
