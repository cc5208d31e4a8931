"""The one table of parameter ranges (firmware/src/vdc_params.def). Its locations agree with
the struct layouts as cffi sees them; every entry, pushed just outside its range in the paper's
configuration, is refused by vdc_ctrl_init with its status and its name, and by the block's own init
with the same status (the two could disagree before); just inside, that entry passes; docs/parameters.md
is the table's; the defaults and scenario keys agree with vdc_paper_defaults and paper.toml."""
import math
import re

import numpy as np
import pytest

from dualarm_vdc.core import params
from dualarm_vdc.model import scenario as S
from dualarm_vdc.core.lib import load

V = load("d")
SC = S.load()
T = params.with_bound_fields(params.table())
STRUCT_OF = {"arm": "vdc_arm_params_t", "link": "vdc_link_params_t", "joint": "vdc_joint_params_t",
             "inner": "vdc_inner_params_t", "ifc": "vdc_ifc_params_t", "outer": "vdc_outer_params_t",
             "kf": "vdc_kf_params_t", "ctrl": "vdc_ctrl_params_t"}


def field_path(e):
    """The member the entry names, from its name (the table's location is checked against it)."""
    name = re.sub(r" \(.*\)$", "", e["name"])
    return name if e["block"] == "ctrl" else name.split(".", 1)[1]


def test_every_entry_sits_where_its_name_says():
    seen = set()
    for e in T:
        path = field_path(e)
        off = V.ffi.offsetof(STRUCT_OF[e["block"]], *path.split("."))
        extra = e["offset"] - off
        assert extra == 0 or (path == "safety.stop" and extra == 3), e   # stop[3]: the LAW class's own entry
        assert params._member_at(V, e["struct"], e["offset"]) == path
        seen.add((e["block"], path, extra))
    assert len(seen) == len(T)


def block_struct(p, e, arm):
    b = e["block"]
    if b in ("arm", "link", "joint"):
        return getattr(p, b)[arm]
    return p if b == "ctrl" else getattr(p, b)


def element(p, e, arm):
    """A cffi view of the entry's element (arm's row for the arms' rows, the last column in range)."""
    s = block_struct(p, e, arm)
    ty = {"real": V.ffi.typeof("vdc_real"), "u8": V.ffi.typeof("uint8_t"), "u32": V.ffi.typeof("uint32_t")}[e["type"]]
    size = V.ffi.sizeof(ty)
    row = arm if e["rows"] == "arm" else 0
    off = e["offset"] + row * e["row_stride"]
    base = V.ffi.cast("uint8_t *", V.ffi.addressof(s)) if V.ffi.typeof(s).kind == "struct" else V.ffi.cast("uint8_t *", s)
    return V.ffi.cast(V.ffi.getctype(ty, "*"), base + off), base, row * e["row_stride"], size


def config(algorithm: int = 1):
    p = S.ctrl_params(V, SC, algorithm)
    assert p.safety.enabled == 1
    return p


def bound_value(base, off, row_off, e):
    ty = {"real": "vdc_real", "u8": "uint8_t", "u32": "uint32_t"}[e["type"]]
    return float(V.ffi.cast(ty + " *", base + off + row_off)[0])


def outside(e, base, row_off):
    """A value just outside the entry's range, and one just inside (None: none to try that way)."""
    f = e["flags"]
    lo = bound_value(base, e["lo_offset"], row_off, e) if f & 4 else e["lo"]
    if f & 16:
        hi = V.lib.vdc_outer_alpha_bound(V.ffi.addressof(config().outer))
    else:
        hi = bound_value(base, e["hi_offset"], row_off, e) if f & 8 else e["hi"]
    integer = e["type"] != "real"
    if integer:
        top = 255 if e["type"] == "u8" else 2 ** 32 - 1
        if hi < top:
            return int(hi) + 1, int(hi)
        return int(lo) - 1, int(lo)
    if lo <= -1e8:          # a finiteness entry
        return float("nan"), 0.0
    step = max(abs(lo), 1.0) * 1e-3
    return (lo if f & 1 else lo - step), lo + step


BLOCK_INIT = {
    "arm": lambda p, k: V.lib.vdc_kin_init(V.ffi.addressof(p.arm[k])),
    "link": lambda p, k: V.lib.vdc_link_init(V.ffi.addressof(p.link[k]), V.ffi.addressof(p.arm[k]), V.new("vdc_link_state_t")),
    "joint": lambda p, k: V.lib.vdc_joint_init(V.ffi.addressof(p.joint[k]), V.new("vdc_joint_state_t")),
    "inner": lambda p, k: V.lib.vdc_inner_init(V.ffi.addressof(p.inner), V.new("vdc_inner_state_t")),
    "ifc": lambda p, k: V.lib.vdc_ifc_init(V.ffi.addressof(p.ifc), V.new("vdc_ifc_state_t")),
    "outer": lambda p, k: V.lib.vdc_outer_init(V.ffi.addressof(p.outer), V.new("vdc_outer_state_t"), V.ffi.NULL),
    "kf": lambda p, k: V.lib.vdc_kf_init(V.ffi.addressof(p.kf), V.new("vdc_kf_state_t")),
}


@pytest.mark.parametrize("i", range(len(T)), ids=[f"{e['name']}#{i}" for i, e in enumerate(T)])
def test_every_entry_is_refused_just_outside_by_name_and_by_its_block(i):
    e = T[i]
    arm = 1 if e["block"] in ("arm", "link", "joint") or e["rows"] == "arm" else 0
    alg5 = e["cond"] == params.CONDS[3]        # checked with algorithm 5 only (its outer block's env_adapt)
    p = config(5 if alg5 else 1)
    if alg5:
        p.outer.env_adapt = 1                  # as vdc_ctrl_init sets it, for the block's own init below
    assert V.lib.vdc_ctrl_init(p, V.new("vdc_ctrl_t"), V.ffi.NULL) == 0
    ptr, base, row_off, _ = element(p, e, arm)
    bad, good = outside(e, base, row_off)
    ptr[0] = bad
    c = V.new("vdc_ctrl_t")
    st = V.lib.vdc_ctrl_init(p, c, V.ffi.NULL)
    want = V.lib.VDC_ERR_PARAM_NONFINITE if isinstance(bad, float) and math.isnan(bad) else e["status"]
    assert st == want, (e["name"], bad, st)
    assert V.ffi.string(c.param_error).decode() == e["name"]
    if not math.isnan(bad):
        assert c.param_lo <= c.param_hi
    if e["block"] in BLOCK_INIT:
        assert BLOCK_INIT[e["block"]](p, arm) == want, e["name"]     # the block's own init agrees
    ptr[0] = good                                                    # just inside: this entry passes
    c = V.new("vdc_ctrl_t")
    st = V.lib.vdc_ctrl_init(p, c, V.ffi.NULL)
    assert c.param_error == V.ffi.NULL or V.ffi.string(c.param_error).decode() != e["name"], (e["name"], good)


def test_the_preset_build_has_the_same_table():
    """The planar3 build's table differs only in the maxima of the preset (and its float rounding), and in
    algorithm 5, which the preset leaves out (vdc_config.h: VDC_ALG5): its rows and the switch's largest value."""
    a, b = params.table("d"), params.table("f3")
    alg5 = [e["name"] for e in a if e["name"].startswith("outer.env_") and e["name"] != "outer.env_stiffness_max"]
    # last in the table: every other entry has the same index in both builds (an image names a refused entry by
    # its index, and the host resolves it with its own table)
    assert len(alg5) == 6 and [e["name"] for e in a[-6:]] == alg5
    a = [e for e in a if e["name"] not in alg5]
    assert [e["name"] for e in a] == [e["name"] for e in b]
    preset = {"arm.n_dof": 3, "arm.m": 3, "joint.n_dof": 3, "inner.m": 3, "ifc.m": 3, "kf.n_ch": 7, "algorithm": 4}
    assert [e["hi"] for e in a if e["name"] == "algorithm"] == [5]
    for x, y in zip(a, b):
        assert (x["flags"], x["status"], x["cond"], x["type"]) == (y["flags"], y["status"], y["cond"], y["type"])
        assert np.float32(x["lo"]) == np.float32(y["lo"])
        assert np.float32(x["hi"]) == np.float32(y["hi"]) or y["hi"] == preset[x["name"]], x["name"]


def test_the_docs_are_the_tables():
    assert params.main(["docs", "--check"]) == 0
    text = params.DOC.read_text()
    assert all(f"`{e['name']}`" in text for e in T)


def test_a_refusal_names_unit_range_and_equation():
    from dualarm_vdc.model.sim import Sim, SimError
    with pytest.raises(SimError, match=r"outer\.H must lie in \[0, 1e\+09\] \(\[kg\] in \(0, 1e\+09\], \(30\)"):
        Sim(S.load(sets=["controller.H_o=0.0"]), 1)


# ---------------------------------------------------------------- defaults and scenario keys
DIMS = {"n": 3, "m": 3, "n_p": 4, "n_ch": 7, "arm": 2}   # the paper's configuration: 3 joints, 3 task rows, planar


def checked(p, e, arm):
    """The values of the elements of an entry the init checks (rows x cols with the paper's extents), as a
    float array of shape (rows, cols)."""
    ptr, base, _, size = element(p, e, 0)
    rows = 1 if e["rows"] is None else (int(e["rows"]) if e["rows"].isdigit() else DIMS[e["rows"]])
    cols = int(e["cols"]) if e["cols"].isdigit() else DIMS[e["cols"]]
    ptr, base, _, _ = element(p, e, arm if e["rows"] != "arm" else 0)
    ty = V.ffi.typeof(ptr)
    out = np.zeros((rows, cols))
    for r in range(rows):
        row = V.ffi.cast("uint8_t *", ptr) + r * e["row_stride"]
        out[r] = [float(V.ffi.cast(ty, row + c * size)[0]) for c in range(cols)]
    return out


def toml_value(sc, key):
    node = sc
    for part in key.split("."):
        node = node[part]
    return node


def defaults():
    p = V.new("vdc_ctrl_params_t")
    V.lib.vdc_paper_defaults(p)
    return p


ARMS = (0, 1)


@pytest.mark.parametrize("i", range(len(T)), ids=[f"{e['name']}#{i}" for i, e in enumerate(T)])
def test_every_default_is_the_paper_defaults_value(i):
    """DF(v): vdc_paper_defaults sets every checked element to v (both arms of a per-arm block)."""
    e = T[i]
    if e["default"] is None:
        pytest.skip("set element by element")
    p = defaults()
    for arm in (ARMS if e["block"] in ("arm", "link", "joint") else (0,)):
        np.testing.assert_array_equal(checked(p, e, arm), e["default"], err_msg=e["name"])


PLAIN = [e for e in T if params.scenario_keys(e)[0]]


@pytest.mark.parametrize("e", PLAIN, ids=[e["name"] for e in PLAIN])
def test_a_plain_key_is_written_unchanged_and_is_the_default(e):
    """paper.toml's value of the key, the field the host writes from it, and vdc_paper_defaults agree on
    every checked element: one name and one value from the TOML to the C struct."""
    key = params.scenario_keys(e)[1][0]
    v = np.asarray(toml_value(SC, key), float)
    host, lib = config(), defaults()
    for arm in (ARMS if e["block"] in ("arm", "link", "joint") else (0,)):
        want = np.broadcast_to(v, checked(host, e, arm).shape)
        np.testing.assert_array_equal(checked(host, e, arm), want, err_msg=f"{e['name']} from {key}")
        np.testing.assert_array_equal(checked(lib, e, arm), want, err_msg=f"{e['name']}: vdc_paper_defaults")
    if e["default"] is not None:
        assert np.all(v == e["default"]), (e["name"], key)


def test_every_key_is_a_scenario_files_and_every_parameter_of_the_paper_toml_has_an_entry():
    """Each key the table names exists in a shipped scenario file (the paper's or the dual-Panda one), and each
    key of paper.toml's [controller] and [safety] is named by the table, but the two switches that are not
    ranges (their C fields carry the same names)."""
    import tomllib
    panda = tomllib.loads((S.paths.data("scenarios", "dual_panda.toml")).read_text())
    named = set()
    for e in T:
        for key in params.scenario_keys(e)[1]:
            named.add(key)
            found = []
            for sc in (SC, panda):
                try:
                    toml_value(sc, key)
                    found.append(True)
                except KeyError:
                    pass
            assert found, (e["name"], key)
    switches = {"controller.tip_wrench_ff", "safety.enabled"}
    for sec in ("controller", "safety"):
        for k in SC[sec]:
            assert f"{sec}.{k}" in named | switches, f"{sec}.{k} is named by no table entry"


@pytest.mark.parametrize("e", PLAIN, ids=[e["name"] for e in PLAIN])
def test_a_plain_key_alone_moves_its_field(e):
    """The key's value moved to a probe of its own reaches the field, exactly (a value equal to another key's
    cannot hide a swapped name)."""
    import copy
    key = params.scenario_keys(e)[1][0]
    v = np.asarray(toml_value(SC, key), float)
    probe = (1.0 - v) if e["type"] == "u8" else (v + 1.0 if e["type"] == "u32" else v * 1.25 + 0.125)
    sc = copy.deepcopy(SC)
    *path, last = key.split(".")
    node = sc
    for part in path:
        node = node[part]
    node[last] = probe.tolist() if probe.ndim else (int(probe) if e["type"] != "real" else float(probe))
    p = S.ctrl_params(V, sc, 1)
    for arm in (ARMS if e["block"] in ("arm", "link", "joint") else (0,)):
        got = checked(p, e, arm)
        want = np.broadcast_to(np.asarray(node[last], float), got.shape)
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=0, err_msg=f"{e['name']} from {key}")
