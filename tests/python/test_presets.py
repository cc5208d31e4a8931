"""The build-time presets of vdc_config.h on the host. The planar3 build (the paper's board:
3 joints per arm, the planar VDC form only) sizes its structs by the preset, refuses what the preset left
out with its own status, and runs the paper's scenario bit for bit as the default build does."""
import numpy as np

from dualarm_vdc.model import scenario as S
from dualarm_vdc.target import timing
from dualarm_vdc.core.lib import load
from dualarm_vdc.model.sim import Sim
from dualarm_vdc.core import logs


def test_the_presets_dimensions_come_from_the_struct_layouts():
    f, f3 = load("f"), load("f3")
    assert (f.preset, f.MAX_DOF, f.TASK_MAX, f.LINK_NP_MAX, f.KF_MAX_CH) == ("spatial7", 7, 6, 10, 13)
    assert (f3.preset, f3.MAX_DOF, f3.TASK_MAX, f3.LINK_NP_MAX, f3.KF_MAX_CH) == ("planar3", 3, 3, 4, 7)
    assert f3.ffi.sizeof("vdc_ctrl_t") < f.ffi.sizeof("vdc_ctrl_t") / 2
    assert f3.ffi.sizeof("vdc_ctrl_params_t") < f.ffi.sizeof("vdc_ctrl_params_t")


def test_planar3_refuses_what_it_left_out():
    v = load("f3")
    sc = S.load()
    p = S.ctrl_params(v, sc, 1)
    c = v.new("vdc_ctrl_t")
    assert v.lib.vdc_ctrl_init(p, c, v.ffi.NULL) == 0
    p.link[1].form = 1                                   # the spatial VDC form
    assert v.lib.vdc_ctrl_init(p, c, v.ffi.NULL) == v.lib.VDC_ERR_PRESET
    assert "preset" in v.status_str(v.lib.VDC_ERR_PRESET)
    p = S.ctrl_params(v, sc, 1)
    R = v.arr(p.arm[0].joint_R, (3, 9))
    R[1] = [1, 0, 0, 0, 0, -1, 0, 1, 0]                  # joint 2 about x: not a planar arm
    assert v.lib.vdc_ctrl_init(p, c, v.ffi.NULL) == v.lib.VDC_ERR_PRESET
    # the low-passes of the law's velocities and of d(t) (VDC_LAW_FILTERS, docs/spatial.md)
    # and the filter's steady start, its innovation gate and the blended force schedule (VDC_SHAPING)
    fields = {"qd_tau": lambda p: p, "outer.d_tau": lambda p: p.outer, "kf.dt_steady": lambda p: p.kf,
              "kf.gate": lambda p: p.kf, "f_env_schedule.ramp": lambda p: p.f_env_schedule}
    for field, part in fields.items():
        p = S.ctrl_params(v, sc, 1)
        setattr(part(p), field.split(".")[-1], 0.01)
        assert v.lib.vdc_ctrl_init(p, c, v.ffi.NULL) == v.lib.VDC_ERR_PRESET, field
    # the default build takes them all
    d = load("f")
    q = S.ctrl_params(d, sc, 1)
    q.link[1].form = 1
    assert d.lib.vdc_ctrl_init(q, d.new("vdc_ctrl_t"), d.ffi.NULL) != d.lib.VDC_ERR_PRESET
    q = S.ctrl_params(d, sc, 1)
    for field, part in fields.items():
        setattr(part(q), field.split(".")[-1], 0.01)
    assert d.lib.vdc_ctrl_init(q, d.new("vdc_ctrl_t"), d.ffi.NULL) == 0


def test_planar3_refuses_other_dimensions_than_its_fixed_loop_bounds():
    """planar3's cycle loops over 3 joints and 3 task rows as constants (VDC_N_DOF, VDC_N_TASK): every block that
    runs such a loop refuses another size at init, the controller too, and the default build takes it."""
    v, d = load("f3"), load("f")
    sc = S.load()
    p = S.ctrl_params(v, sc, 1)
    p.arm[1].n_dof = 2                                   # in the table's range, not the preset's
    assert v.lib.vdc_ctrl_init(p, v.new("vdc_ctrl_t"), v.ffi.NULL) == v.lib.VDC_ERR_PRESET
    assert v.lib.vdc_kin_init(v.ffi.addressof(p.arm[1])) == v.lib.VDC_ERR_PRESET
    pj = S.ctrl_params(v, sc, 1)                         # (the parent kept alive: cffi's views do not own it)
    pj.joint[0].n_dof = 2
    assert v.lib.vdc_joint_init(v.ffi.addressof(pj.joint[0]), v.new("vdc_joint_state_t")) == v.lib.VDC_ERR_PRESET
    for name, block in (("inner", "vdc_inner_state_t"), ("ifc", "vdc_ifc_state_t")):
        q = S.ctrl_params(v, sc, 1)
        getattr(q, name).m = 2
        init = getattr(v.lib, f"vdc_{name}_init")
        assert init(v.ffi.addressof(getattr(q, name)), v.new(block)) == v.lib.VDC_ERR_PRESET
    pk = S.ctrl_params(v, sc, 1)
    pk.kf.n_ch = 5
    assert v.lib.vdc_kf_init(v.ffi.addressof(pk.kf), v.new("vdc_kf_state_t")) == v.lib.VDC_ERR_PRESET
    pd = S.ctrl_params(d, sc, 1)
    pd.joint[0].n_dof = 2
    assert d.lib.vdc_joint_init(d.ffi.addressof(pd.joint[0]), d.new("vdc_joint_state_t")) == 0


def test_planar3_runs_the_scenario_bit_for_bit_as_the_default_build(tmp_path):
    sc = S.load()
    n = 1500                                              # free motion and the first contact
    sim = Sim(sc, 1, tmp_path / "src.lcmlog", variant="f")
    sim.run(n)
    sim.close()
    st = logs.read(tmp_path / "src.lcmlog", channels=["STATE"])["STATE"]
    meas = np.concatenate([st["q"].reshape(n, 14), st["qd"].reshape(n, 14), st["wrench"].reshape(n, 12),
                           st["f_contact"].reshape(n, 1)], axis=1).astype(np.float32)
    out = {}
    for v in ("f", "f3"):
        vdc = load(v)
        out[v] = timing.host_outputs(vdc, S.ctrl_params(vdc, sc, 1), meas)
    assert np.array_equal(out["f"][0], out["f3"][0]) and (out["f"][0] == 0).all()
    assert np.array_equal(out["f"][1], out["f3"][1])
    assert np.count_nonzero(out["f"][1]) > 0
