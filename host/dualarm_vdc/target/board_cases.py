"""The board's parameter path on the image in PIL: another node's frames on the bus while the law runs, a
set at rest in maintenance, a boot with a stored set (`make robustness`: `param_cases`). Each case's
verdict comes from the commands and the plant's truth of every cycle."""
from __future__ import annotations

import pathlib
import secrets

import numpy as np

from ..core import logs
from . import pil
from ..verify import truth
from .board import ID_PARAM_ACK, data_lines, end_line, maint_line, set_lines, sign
from ..core.paths import ROOT

# ------------------------------------------------------------------ the parameter path's cases on the image
PARAM_K = 600          # the cycle at which another node's frames arrive, the law in motion
PARAM_CYCLES = 1500


def _answers(log: pathlib.Path) -> list[tuple[int, int]]:
    """The image's PARAM_ACK answers in the run, as (cycle, code), from the CAN frames the plant host logged."""
    C = logs.read(log, channels=["CAN"])["CAN"]
    if not C:
        return []
    sel = (C["direction"] == 1) & (C["id"] == ID_PARAM_ACK)
    return [(int(c), int(bytes(d)[0])) for c, d in zip(C["cycle"][sel], C["data"][sel])]


def _commands(log: pathlib.Path):
    C = logs.read(log, channels=["COMMAND"])["COMMAND"]
    _, i = np.unique(C["cycle"], return_index=True)
    return C["cycle"][i], C["tau"][i]


def _same_commands(a: pathlib.Path, b: pathlib.Path) -> dict:
    ca, ta = _commands(a)
    cb, tb = _commands(b)
    n = min(len(ca), len(cb))
    same = (ca[:n] == cb[:n]) & np.all(ta[:n] == tb[:n], axis=(1, 2))
    return {"commands_compared": int(n), "commands_differing": int(np.count_nonzero(~same)) + abs(len(ca) - len(cb)),
            "first_differing_cycle": int(ca[:n][~same][0]) if (~same).any() else None}


def _held(log: pathlib.Path, k: int) -> bool:
    s = truth.series(logs.read(log, channels=["TRUTH", "SETPOINT", "COMMAND"]))
    return bool(truth.held(s, k * 1e-3)["object_held"])


def param_cases(target: str = "cortex-m4", out_root: pathlib.Path | None = None, k: int = PARAM_K,
                cycles: int = PARAM_CYCLES, only=None) -> dict:
    """The parameter path on the image in PIL (QEMU), each case judged from what the image answered, every
    command it sent and the plant's truth:
      - in motion (another node's frames on bus a at cycle k, the law running): a whole valid newer set with
        no maintenance, a maintenance request, a short set, a repeated PARAM_END, a replay of the running set,
        a set under another key. Each must be refused with the expected code, and change nothing: every
        command bit-identical to the same run without those frames, the object held;
      - at boot (in maintenance, before the run's own set): a short set, a wrong tag, a missing chunk, a
        replay of an accepted version and an older one, an image with no key. Each refused with its code;
        then the run's set is taken and the run's commands equal the reference's;
      - maintenance at rest (`maintenance_at_rest`): in a run that takes a controlled stop (the contact-force
        limit, held to the end), a maintenance request in motion is refused, and one in the stop with the arms
        at rest is granted (then left); the commands equal the same run without the requests."""
    out_root = pathlib.Path(out_root or ROOT / "runs" / "robustness" / "board")
    res = {}
    key = secrets.token_bytes(32)
    other = secrets.token_bytes(32)
    ref = pil.closed_loop(target, cycles, out_root / f"{target}-reference", key=key)
    data = ref["data"]
    v1 = sign(data, key, 1)
    v2 = sign(data, key, 2)

    def wanted(name):
        return only is None or name in only

    def in_motion(name, text, want):
        if not wanted(name):
            return
        r = pil.closed_loop(target, cycles, out_root / f"{target}-{name}", injects=[(k, text)], key=key)
        got = [c for _, c in _answers(r["log"])]
        same = _same_commands(ref["log"], r["log"])
        accepted = sum("PARAMS accepted" in ln for ln in r["console"])
        ok = got == want and same["commands_differing"] == 0 and accepted == 1 and _held(r["log"], k)
        res[name] = {"name": name, "target": target, "when": f"in motion, cycle {k}", "answers": got,
                     "expected": want, **same, "sets_accepted": accepted, "pass": bool(ok)}

    in_motion("end_mid_motion", set_lines(v2), [4])
    in_motion("maintenance_in_motion", maint_line(True) + set_lines(v2), [8, 4])
    in_motion("short_set", data_lines(v2) + end_line(20), [4])
    in_motion("repeated_end", end_line(len(v1)), [4])
    in_motion("replay", set_lines(v1), [4])
    in_motion("wrong_tag", set_lines(sign(data, other, 2)), [4])

    def at_boot(name, steps, want):
        """steps(q, key, data) -> the codes the image answered at boot"""
        if not wanted(name):
            return
        r = pil.closed_loop(target, cycles, out_root / f"{target}-{name}", key=key, version=3,
                            at_boot=lambda q, kk, dd: steps(q, kk, dd))
        same = _same_commands(ref["log"], r["log"])
        ok = r["boot"] == want and same["commands_differing"] == 0
        res[name] = {"name": name, "target": target, "when": "at boot, in maintenance", "answers": r["boot"],
                     "expected": want, **same, "pass": bool(ok)}

    def ex(q, text):
        return pil.exchange(q, text, timeout=30)["code"]

    at_boot("boot_short_set", lambda q, kk, dd: [ex(q, maint_line()), ex(q, data_lines(sign(dd, kk, 2)) + end_line(20))], [7, 2])
    at_boot("boot_wrong_tag", lambda q, kk, dd: [ex(q, maint_line()), ex(q, set_lines(sign(dd, other, 2)))], [7, 5])
    at_boot("boot_missing_chunk", lambda q, kk, dd: [ex(q, maint_line()), ex(q, "".join(
        ln + "\r" for i, ln in enumerate(set_lines(sign(dd, kk, 2)).split("\r")) if ln and i != 7))], [7, 1])
    at_boot("boot_replay", lambda q, kk, dd: [ex(q, maint_line()), ex(q, set_lines(sign(dd, kk, 2))),
                                              ex(q, maint_line()), ex(q, set_lines(sign(dd, kk, 2))),
                                              ex(q, set_lines(sign(dd, kk, 1)))], [7, 0, 7, 6, 6])
    if wanted("boot_no_key"):
        _no_key(target, out_root, v2, res)
    if wanted("maintenance_at_rest"):
        _maintenance_at_rest(target, out_root, k, key, res)
    return res


def _no_key(target, out_root, v2, res):
    """an image as built (erased key section): it takes no set"""

    def ex(q, text):
        return pil.exchange(q, text, timeout=30)["code"]
    image = pil.build(target)
    q = pil.Qemu(target, image, out_root)
    try:
        q.wait_for("PIL ready")
        codes = [ex(q, maint_line()), ex(q, set_lines(v2))]
    finally:
        q.stop()
    res["boot_no_key"] = {"name": "boot_no_key", "target": target, "when": "at boot, no key provisioned",
                          "answers": codes, "expected": [7, 9], "pass": codes == [7, 9]}


def _maintenance_at_rest(target, out_root, k, key, res):
    """maintenance: refused in motion, granted in a controlled stop with the arms at rest"""
    sets = ["safety.recover_cycles=0", "safety.f_contact_limit=12.0"]
    n = 6000
    base = pil.closed_loop(target, n, out_root / f"{target}-stop-reference", sets=sets, key=key)
    rest = _rest_cycle(base["log"])
    r = {"name": "maintenance_at_rest", "target": target, "at_rest_from_cycle": rest}
    if rest is None or rest + 50 >= n:
        r.update({"pass": False, "reported": "the arms never came to rest in the stop"})
    else:
        k2 = rest + 50
        run = pil.closed_loop(target, n, out_root / f"{target}-stop-maintenance", sets=sets, key=key,
                              injects=[(k, maint_line(True)), (k2, maint_line(True) + maint_line(False))])
        got = _answers(run["log"])
        same = _same_commands(base["log"], run["log"])
        r.update({"when": f"cycle {k} (in motion) and {k2} (in the stop, at rest)", "answers": got,
                  "expected": [(k, 8), (k2, 7), (k2, 10)], **same})
        r["pass"] = bool(got == r["expected"] and same["commands_differing"] == 0 and _held(run["log"], k))
    res["maintenance_at_rest"] = r


def _rest_cycle(log: pathlib.Path, qd_rest: float = 0.01, n: int = 200):
    """The first cycle at which the image would grant maintenance: the commands carry a stop's flags and the
    last n states had every joint velocity within qd_rest (main_pil.c: STOP_FLAGS, QD_REST, REST_CYCLES)."""
    L = logs.read(log, channels=["STATE", "COMMAND"])
    sc, qd = L["STATE"]["cycle"], np.abs(L["STATE"]["qd"][:, :, :3]).max(axis=(1, 2))
    _, i = np.unique(sc, return_index=True)
    sc, qd = sc[i], qd[i]
    cc, fl = _first(L["COMMAND"]["cycle"], L["COMMAND"]["flags"])
    stop_flags = 0x0800 | 0x0080 | 0x0400
    stopped = dict(zip(cc.tolist(), ((fl & stop_flags) != 0).tolist()))
    run = 0
    for c, v in zip(sc.tolist(), qd.tolist()):
        run = run + 1 if v <= qd_rest else 0
        if run >= n and stopped.get(c - 1, False):
            return int(c)
    return None


def _first(c, v):
    _, i = np.unique(c, return_index=True)
    return c[i], v[i]
