"""The planar-spatial agreement: the paper's planar scenario run through the generic 3-D blocks of the
cycle (the generic kinematics with its 3 x 3 rotations, the generic reference and task-space solve, the
generic force separation, the spatial VDC form) gives the planar path's torques."""
import numpy as np

from dualarm_vdc.core import logs
from dualarm_vdc.model import scenario as S
from dualarm_vdc.target import timing as T
from dualarm_vdc.core.lib import load
from dualarm_vdc.model.sim import Sim


def _inputs(tmp_path, n):
    sc = S.load()
    path = tmp_path / "source.lcmlog"
    sim = Sim(sc, 1, path, variant="f")
    sim.run(n)
    sim.close()
    st = logs.read(path, channels=["STATE"])["STATE"]
    return sc, np.concatenate([st["q"].reshape(n, 14), st["qd"].reshape(n, 14), st["wrench"].reshape(n, 12),
                               st["f_contact"].reshape(n, 1)], axis=1).astype(np.float64)


def _torques(vdc, p, meas):
    c = vdc.new("vdc_ctrl_t")
    assert vdc.lib.vdc_ctrl_init(p, c, vdc.ffi.NULL) == 0
    m, o = vdc.new("vdc_meas_t"), vdc.new("vdc_output_t")
    N = vdc.MAX_DOF
    q, qd, w = vdc.arr(m.q, (2, N)), vdc.arr(m.qd, (2, N)), vdc.arr(m.wrench, (2, 6))
    tau = np.zeros((len(meas), 2, 3))
    for k, r in enumerate(meas):
        q[:], qd[:] = r[:14].reshape(2, 7)[:, :N], r[14:28].reshape(2, 7)[:, :N]
        w[:] = r[28:40].reshape(2, 6)
        m.f_contact = r[40]
        assert vdc.lib.vdc_ctrl_step(p, c, m, vdc.ffi.NULL, 1e-3, o, vdc.ffi.NULL) == 0
        tau[k] = vdc.arr(o.tau, (2, N))[:, :3]
    return tau, list(c.kin_planar)


def test_the_planar_scenario_through_the_generic_3d_blocks_gives_the_planar_paths_torques(tmp_path):
    # The same controller twice on the inputs of a closed-loop run (2.5 s: free motion, the first contact):
    # once on the planar path with the planar VDC form, once in the spatial VDC form with each tool frame turned
    # by pi about its x axis (and the grasp with it).
    # That changes no physics the task rows see (x, y and theta_z of the end-effector, the world-axes wrench),
    # but the arm is no longer "planar" to vdc_kin_is_planar, so every stage takes its generic 3-D form.
    # Double build; both are exact algorithms, so they differ by rounding carried through the adaptation and
    # the integrators: bound 1e-9 N m, measured 1.6e-13 N m (of torques up to 100 N m).
    vdc = load("d")
    sc, meas = _inputs(tmp_path, 2500)
    planar = S.ctrl_params(vdc, sc, 1)                 # the planar path and the planar VDC form
    generic = T.spatial_params(vdc, sc)                # the spatial VDC form (6-D twists, 10 parameters a link)
    flip = np.diag([1.0, -1.0, -1.0])
    for k in range(2):
        tR = vdc.arr(generic.arm[k].tool_R).reshape(3, 3)
        tR[:] = tR @ flip
        gR = vdc.arr(generic.grasp_R[k]).reshape(3, 3)
        gR[:] = gR @ flip
    a, kin_a = _torques(vdc, planar, meas)
    b, kin_b = _torques(vdc, generic, meas)
    assert kin_a == [1, 1] and kin_b == [0, 0]          # the two runs did take different paths
    assert np.abs(a).max() > 10.0
    assert np.max(np.abs(a - b)) <= 1e-9
