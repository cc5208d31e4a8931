"""The controller's table of range-checked parameters (firmware/src/vdc_params.def), read through cffi
from the library itself, never retyped.

  dualarm-vdc params docs [--check]   write docs/parameters.md from the table (--check: fail if stale)
  dualarm-vdc params list             one line per entry

`table()` gives the entries as dicts; `describe(name)` the line a refusal prints (unit, range,
equation), which the scenario loader and the plant host add to the controller's refusal.
"""
from __future__ import annotations

import argparse
import functools
import sys

from .lib import load
from .paths import ROOT

DOC = ROOT / "docs" / "parameters.md"
BLOCKS = {0: ("arm", "vdc_arm_params_t", "per arm"), 1: ("link", "vdc_link_params_t", "per arm"),
          2: ("joint", "vdc_joint_params_t", "per arm"), 3: ("inner", "vdc_inner_params_t", "both arms"),
          4: ("ifc", "vdc_ifc_params_t", "both arms"), 5: ("outer", "vdc_outer_params_t", ""),
          6: ("kf", "vdc_kf_params_t", ""), 7: ("ctrl", "vdc_ctrl_params_t", "")}
DIMS = {0: None, 1: "1", 3: "3", 4: "4", 6: "6", 16: "arm", 17: "n", 18: "m", 19: "n_p", 20: "n_ch"}
TYPES = {0: "real", 1: "u8", 2: "u32"}
CONDS = {0: "", 1: "when psi adapts (algorithms 1, 2, 4, 5)", 2: "when the safety monitor is on", 3: "with algorithm 5"}


def _s(ffi, p) -> str | None:
    return None if p == ffi.NULL else ffi.string(p).decode()


@functools.lru_cache(maxsize=None)
def table(variant: str = "d") -> tuple[dict, ...]:
    v = load(variant)
    n = v.ffi.new("int *")
    t = v.lib.vdc_param_table(n)
    docs = v.lib.vdc_param_docs()
    if docs == v.ffi.NULL:
        raise RuntimeError(f"the {variant} library was built without VDC_PARAM_DOCS")
    out = []
    for i in range(n[0]):
        e, d = t[i], docs[i]
        status = int(e.status)
        out.append({
            "name": _s(v.ffi, e.name), "unit": _s(v.ffi, d.unit), "eq": _s(v.ffi, d.eq), "doc": _s(v.ffi, d.doc),
            "block": BLOCKS[e.block][0], "struct": BLOCKS[e.block][1], "type": TYPES[e.type],
            "offset": int(e.offset), "row_stride": int(e.row_stride),
            "lo_offset": int(e.lo_offset), "hi_offset": int(e.hi_offset),
            "rows": DIMS[e.rows], "cols": DIMS[e.cols], "flags": int(e.flags), "cond": CONDS[e.cond],
            "status": status, "status_name": _status_name(v, status),
            "lo": float(e.lo), "hi": float(e.hi),
            "default": float(d.dflt) if d.has_default else None, "key": _s(v.ffi, d.key) or "",
        })
    return tuple(out)


def _status_name(v, st: int) -> str:
    for k in dir(v.lib):
        if k.startswith("VDC_ERR_") and getattr(v.lib, k) == st:
            return k
    return str(st)


def range_text(e: dict) -> str:
    """[lo, hi] with the table's open ends and the bounds taken from other fields, in words."""
    f = e["flags"]
    lo = e["lo_from"] if f & 4 else f"{e['lo']:g}"
    hi = "the bound of Eq. (66)" if f & 16 else (e["hi_from"] if f & 8 else f"{e['hi']:g}")
    return f"{'(' if f & 1 else '['}{lo}, {hi}{')' if f & 2 else ']'}"


def with_bound_fields(t: tuple[dict, ...], variant: str = "d") -> list[dict]:
    """The entries with the names of the fields their LF/HF bounds come from (by offset, through cffi)."""
    v = load(variant)
    out = []
    for e in t:
        e = dict(e)
        one = e["rows"] is None and e["cols"] == "1"
        for key, off in (("lo_from", e["lo_offset"]), ("hi_from", e["hi_offset"])):
            e[key] = _member_at(v, e["struct"], off, scalar=one)
        out.append(e)
    return out


def _member_at(v, struct: str, off: int, prefix: str = "", scalar: bool = False) -> str:
    """The member path of `struct` that starts at byte `off`; with `scalar`, an array's element is named
    ([0]: a scalar entry's bound from an array field is its first element)."""
    for name, f in v.ffi.typeof(struct).fields:
        size = v.ffi.sizeof(f.type)
        if f.offset <= off < f.offset + size:
            ty = f.type
            while ty.kind == "array":
                ty = ty.item
            if ty.kind == "struct" and off - f.offset < v.ffi.sizeof(ty):
                return _member_at(v, ty.cname, off - f.offset, prefix + name + ".", scalar)
            if scalar and f.type.kind == "array":
                return prefix + name + f"[{(off - f.offset) // v.ffi.sizeof(ty)}]"
            return prefix + name
    return f"+{off}"


def default(name: str) -> float:
    """The table's default of an entry (vdc_paper_defaults' value of every element); KeyError for a name not in
    the table or set element by element."""
    for e in table():
        if e["name"] == name and e["default"] is not None:
            return e["default"]
    raise KeyError(f"{name}: not a table entry with one default")


def scenario_keys(e: dict) -> tuple[bool, list[str]]:
    """An entry's scenario keys: (True, [key]) when the host writes the key's value to the field unchanged,
    (False, keys) when it computes the field from them, (False, []) when no scenario sets it."""
    k = e["key"]
    if not k:
        return False, []
    if k.startswith("~"):
        return False, k[1:].split(",")
    return True, [k]


def _default_text(e: dict) -> str:
    return "per element" if e["default"] is None else f"{e['default']:g}"


def _key_text(e: dict) -> str:
    plain, keys = scenario_keys(e)
    if plain:
        return f"`{keys[0]}`"
    return ("from " + ", ".join(f"`{k}`" for k in keys)) if keys else "-"


def describe(name: str) -> str | None:
    """'unit ..., range ..., Eq. ...' of a table entry, or None for a name not in the table."""
    for e in with_bound_fields(table()):
        if e["name"] == name:
            return f"[{e['unit']}] in {range_text(e)}, {e['eq']}: {e['doc']}"
    return None


def markdown() -> str:
    t = with_bound_fields(table())
    n = len(t)
    lines = ["# Controller parameters", "",
             "Generated from the firmware's table (`firmware/src/vdc_params.def`) by "
             "`dualarm-vdc params docs`; `make test` fails when this file is stale. Do not edit.", "",
             f"{n} entries. Every block's init checks its entries on its own struct; `vdc_ctrl_init` checks them all "
             "in this order and names the first value outside (`param_error`, `param_lo`, `param_hi`). A NaN or "
             "an infinity is refused as `VDC_ERR_PARAM_NONFINITE`. Shapes: `n` joints of the arm, `m` task rows, "
             "`n_p` parameters of the link form (4 planar, 10 spatial), `n_ch` filter channels; the maxima are "
             "the build's preset (`vdc_config.h`). What is not a range (rotations, task rows, m <= n, "
             "n_ch = 2 m + 1, schedules, the contact normal's length) is checked in the blocks' code.", "",
             "The default is `vdc_paper_defaults`' value of every element (\"per element\": set element by element "
             "from the arm model, per arm or per channel, `vdc_paper.c`). The scenario key is the scenario file's "
             "key whose value the host writes to the field unchanged, one name from the TOML to the C struct; "
             "\"from\" names the keys the host computes the field from. A test checks every default against "
             "`vdc_paper_defaults` and every plain key three ways: `host/scenarios/paper.toml`'s value, the field "
             "the host writes from it and the default agree.", ""]
    for b, (short, struct, per) in BLOCKS.items():
        rows = [e for e in t if e["block"] == short]
        if not rows:
            continue
        lines += [f"## `{struct}`" + (f" ({per})" if per else ""), "",
                  "| name | type | shape | unit | default | range | refused as | scenario key | equation | description |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for e in rows:
            shape = " x ".join(x for x in (e["rows"], e["cols"]) if x and x != "1") or "1"
            cond = f" ({e['cond']})" if e["cond"] else ""
            cells = [f"`{e['name']}`", e["type"], shape, e["unit"], _default_text(e), range_text(e) + cond,
                     f"`{e['status_name']}`", _key_text(e), e["eq"], e["doc"]]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("docs", "list"))
    ap.add_argument("--check", action="store_true", help="docs: fail if docs/parameters.md is not the table's")
    a = ap.parse_args(argv)
    if a.what == "list":
        for e in with_bound_fields(table()):
            print(f"{e['name']:32s} {e['unit'] or '':24s} {range_text(e):32s} {e['status_name']}")
        return 0
    text = markdown()
    if a.check:
        if not DOC.exists() or DOC.read_text() != text:
            print(f"{DOC} is stale: run `dualarm-vdc params docs`", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text)
    print(f"wrote {DOC} ({len(table())} parameters)")
    return 0



def name_parameter(message: str) -> str:
    """An image without the parameter names (VDC_NO_PARAM_NAMES) says "parameter #N": add the name,
    unit and range from the host's copy of the same table (the image and the host build one .def)."""
    import re
    m = re.search(r"parameter #(\d+)", message)
    if not m:
        return message
    t = table()
    k = int(m.group(1))
    if k >= len(t):
        return message
    extra = describe(t[k]["name"])
    return message.replace(m.group(0), f"{m.group(0)} ({t[k]['name']}" + (f", {extra}" if extra else "") + ")")


if __name__ == "__main__":
    sys.exit(main())
