"""The one fault grammar: the Python parser (dualarm_vdc.links.faults) and the C++ plant host's (host/hil/faults.cpp)
know the same kinds and accept and refuse the same specs."""
import re
import subprocess

import pytest

from dualarm_vdc.links import faults as F
from dualarm_vdc.core.paths import native

GOOD = ["drop@100", "pause@400:300", "restart@600:200", "bias@5:-2.5", "spike@1:300", "drift@9:-10",
        "sigstop@2500:200", "hold@7:20", "stall_burst@3:50", "plant_restart@600", "freeze@0:200"]
BAD = ["drop", "drop@", "drop@-1", "drop@1.5", "drop@x", "bogus@1", "drop@1:5", "pause@1:", "pause@1:x",
       "pause@1:-3", "pause@1:nan", "bias@1:inf", "lose@1", "garbage@1"]


def cpp_verdict(spec):
    """(accepted, message) of dp_hil's own parser: it parses --fault before it reads any file. A parse error
    quotes the spec (--fault 'SPEC': ...); a kind this set-up cannot run is refused after the parse."""
    r = subprocess.run([str(native() / "dp_hil"), "--plant", "/nonexistent", "--ctrl", "/nonexistent", "--log",
                        "/nonexistent/x", "--report", "/nonexistent/y", "--fault", spec],
                       capture_output=True, text=True, timeout=30)
    msg = r.stderr + r.stdout
    return "--fault '" not in msg, msg


def test_the_cpp_host_knows_the_same_kinds():
    _, msg = cpp_verdict("bogus@1")
    names = re.search(r"KIND one of ([a-z_ ]+)", msg).group(1).split()
    assert names == list(F.PLANT_HOST)
    assert set(F.PLANT_HOST) <= set(F.KINDS) and set(F.SPATIAL_LCM) <= set(F.KINDS)


@pytest.mark.parametrize("spec", GOOD + BAD)
def test_both_parsers_agree(spec):
    try:
        F.parse(spec, F.PLANT_HOST)
        py = True
    except F.FaultError:
        py = False
    cpp, msg = cpp_verdict(spec)
    assert py == cpp, (spec, msg)
    assert py == (spec in GOOD)


def test_a_plan_refuses_two_faults_on_one_cycle_and_names_the_spec():
    with pytest.raises(F.FaultError, match="cycle 5 already has a fault"):
        F.plan(["drop@5", "nan@5"])
    with pytest.raises(F.FaultError, match="'drop@1:5': drop takes no argument"):
        F.plan(["drop@1:5"])
    assert F.plan(["pause@4:300", "drop@1"]) == {4: F.Fault("pause", 4, 300.0), 1: F.Fault("drop", 1)}
    assert cpp_verdict("drop@5")[0] and not cpp_verdict("drop@1:5")[0]


def test_each_link_refuses_the_kinds_it_cannot_inject():
    with pytest.raises(F.FaultError, match="KIND one of lose, duplicate, garbage, stale, nan"):
        F.parse("drop@1", F.SPATIAL_LCM)
    assert F.parse("lose@3", F.SPATIAL_CAN_FD).kind == "lose"
    with pytest.raises(F.FaultError):
        F.parse("sigstop@1:200", F.SPATIAL_CAN_FD)
