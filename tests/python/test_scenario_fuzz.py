"""The scenario parser with hostile input (a mutation fuzzer in Python: the
parser is Python's tomllib plus our checks). Property: every input either
loads or raises ScenarioError with a message; nothing else escapes."""
from dualarm_vdc.suites.scenario_fuzz import hostile_overrides, mutated_files

N = 3000


def test_mutated_scenario_files(tmp_path):
    c = mutated_files(N, 2026, tmp_path)
    assert c["escaped"] == 0, c["first_escape"]
    assert c["executions"] == N and c["loaded"] + c["rejected"] == N
    assert c["rejected"] > 0           # the mutations do reach the checks


def test_hostile_overrides():
    c = hostile_overrides(2000, 7)
    assert c["escaped"] == 0, c["first_escape"]
    assert c["executions"] == 2000 and c["loaded"] + c["rejected"] == 2000
    assert c["rejected"] > 0
