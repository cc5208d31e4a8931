"""A mutation fuzzer for the scenario parser (Python's tomllib plus our
checks). Property: every input either loads or raises ScenarioError with a
message; nothing else escapes. Each function counts what happened, so the
test and `make robustness` report the same counted figures."""
from __future__ import annotations

import pathlib

import numpy as np

from ..model import scenario as S


def _outcome(counts: dict, load, label: str) -> None:
    try:
        load()
        counts["loaded"] += 1
    except S.ScenarioError as e:
        if str(e):
            counts["rejected"] += 1
        else:
            counts["escaped"] += 1
            counts["first_escape"] = counts["first_escape"] or f"{label}: ScenarioError without a message"
    except Exception as e:  # noqa: BLE001 -- anything else is what the fuzzer looks for
        counts["escaped"] += 1
        counts["first_escape"] = counts["first_escape"] or f"{label}: {type(e).__name__}: {e}"


def _counts() -> dict:
    return {"executions": 0, "loaded": 0, "rejected": 0, "escaped": 0, "first_escape": None}


def mutated_files(n: int, seed: int, workdir: pathlib.Path) -> dict:
    """n mutations (byte changes, cuts, insertions) of the paper's scenario file."""
    base = S.PAPER.read_bytes()
    rng = np.random.default_rng(seed)
    c = _counts()
    path = pathlib.Path(workdir) / "s.toml"
    for i in range(n):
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
        path.write_bytes(bytes(b))
        c["executions"] += 1
        _outcome(c, lambda: S.load(path), f"input {i}")
    return c


def hostile_overrides(n: int, seed: int) -> dict:
    """n --set overrides drawn from hostile keys and values."""
    rng = np.random.default_rng(seed)
    keys = ["environment.stiffness", "run.algorithms", "controller.K_o", "arms.a.q0", "safety.recover_cycles",
            "nosuch", "run", "a.b.c.d", "=", ""]
    vals = ["1e400", "nan", "[", "[1,2,3,4,5]", '"x"', "true", "-0", "{a=1}", "1 2", "\x00"]
    c = _counts()
    for _ in range(n):
        s = f"{keys[rng.integers(len(keys))]}={vals[rng.integers(len(vals))]}"
        c["executions"] += 1
        _outcome(c, lambda: S.load(sets=[s]), repr(s))
    return c
