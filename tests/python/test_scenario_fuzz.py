"""The scenario parser with hostile input (a mutation fuzzer in Python: the
parser is Python's tomllib plus our checks). Property: every input either
loads or raises ScenarioError with a message; nothing else escapes."""
import numpy as np

from dualarm_vdc import scenario as S

N = 3000


def test_mutated_scenario_files(tmp_path):
    base = S.PAPER.read_bytes()
    rng = np.random.default_rng(2026)
    other = 0
    for i in range(N):
        b = bytearray(base)
        for _ in range(int(rng.integers(1, 8))):
            op = rng.integers(0, 3)
            pos = int(rng.integers(0, len(b)))
            if op == 0:
                b[pos] = int(rng.integers(0, 256))
            elif op == 1:
                del b[pos:pos + int(rng.integers(1, 40))]
            else:
                b[pos:pos] = bytes(rng.integers(0, 256, int(rng.integers(1, 10))).astype(np.uint8))
        path = tmp_path / "s.toml"
        path.write_bytes(bytes(b))
        try:
            S.load(path)
        except S.ScenarioError as e:
            assert str(e)
        except Exception as e:  # noqa: BLE001
            other += 1
            raise AssertionError(f"input {i}: {type(e).__name__}: {e}")
    assert other == 0


def test_hostile_overrides():
    rng = np.random.default_rng(7)
    keys = ["environment.stiffness", "run.algorithms", "controller.K_o", "arms.a.q0", "safety.recover_cycles",
            "nosuch", "run", "a.b.c.d", "=", ""]
    vals = ["1e400", "nan", "[", "[1,2,3,4,5]", '"x"', "true", "-0", "{a=1}", "1 2", "\x00"]
    for _ in range(2000):
        s = f"{keys[rng.integers(len(keys))]}={vals[rng.integers(len(vals))]}"
        try:
            S.load(sets=[s])
        except S.ScenarioError as e:
            assert str(e)
