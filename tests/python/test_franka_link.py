"""The Franka link and the cell it is proven against (docs/franka.md): the Net F/T records, the FR3 model
against libfranka's own (the robot's), the cell's wrist wrenches against the box's Newton-Euler equations,
and a short closed-loop run of `dualarm-vdc franka` judged from the cell's ground truth."""
import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from dualarm_vdc.core import paths
from dualarm_vdc.franka import fr3, link, netft, scene

SCENARIO = paths.data("scenarios", "dual_fr3.toml")


def test_netft_records_round_trip_and_bad_ones_are_counted():
    w = np.array([1.5, -2.25, 30.0, 0.125, -0.5, 0.75])
    rdt, ft, status, back = netft.decode(netft.encode(7, 1234, 0, w))
    assert (rdt, ft, status) == (7, 1234, 0)
    assert np.abs(back - w).max() <= 0.5e-6                  # one count is 1e-6 N (N m)
    big = netft.decode(netft.encode(1, 1, 0, [1e9, -1e9, np.nan, 0, 0, 0]))[3]
    assert big[0] == (2 ** 31 - 1) / 1e6 and big[1] == -2 ** 31 / 1e6 and big[2] == 0.0   # saturates
    with pytest.raises(netft.NetFTError):
        netft.decode(b"\x00" * 35)
    s = netft.Sensor("127.0.0.1", 0)
    c = netft.Client("127.0.0.1", s.sock.getsockname()[1])
    try:
        c.sock.sendto(b"junk", c.addr)                       # not a request: counted, not answered
        c.start()
        import time
        for seq in range(5):
            time.sleep(0.01)
            s.publish(seq, w * seq)
        time.sleep(0.05)
        rec = c.newest()
        assert rec is not None and rec[1] == 4 and np.allclose(rec[3], 4 * w, atol=1e-5)
        assert c.records == 5 and c.skipped == 0 and s.bad_requests == 1
    finally:
        c.close()
        s.close()


def _cell(tmp_path, *extra):
    proc = subprocess.Popen([sys.executable, "-m", "dualarm_vdc.franka.cell", "--seconds", "120",
                             "--report", str(tmp_path / "cell.json"), *extra], stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert line.startswith("hosts "), line
    return proc, line.split()[1:]


def test_fr3_model_equals_the_robots_own(tmp_path):
    """fr3.arm (the URDF and the end effector the robot reports) against libfranka's Model of the robot at
    its state: mass matrix, gravity (the robot reports g in O_ddP_O), the zero Jacobian and O_T_EE."""
    import pinocchio as pin
    import pylibfranka as pf
    proc, hosts = _cell(tmp_path)
    try:
        code = r"""
import json, sys, numpy as np, pylibfranka as pf
out = []
for h in sys.argv[1:3]:
    r = pf.Robot(h, pf.RealtimeConfig.kIgnore)
    st, m = r.read_once(), r.load_model()
    out.append({"q": list(st.q), "m_ee": st.m_ee, "F_x_Cee": list(st.F_x_Cee), "I_ee": list(st.I_ee),
                "F_T_EE": list(st.F_T_EE), "O_T_EE": list(st.O_T_EE), "g": list(st.O_ddP_O),
                "M": list(m.mass(st)), "G": list(m.gravity(st)), "J": list(m.zero_jacobian(st))})
print(json.dumps(out))
"""
        r = subprocess.run([sys.executable, "-c", code, *hosts[:2]], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        states = json.loads(r.stdout)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    del pf
    for s in states:
        assert np.allclose(s["g"], [0.0, 0.0, -9.81], atol=1e-6)
        ee = fr3.EndEffector(s["m_ee"], tuple(s["F_x_Cee"]), tuple(s["I_ee"]), tuple(s["F_T_EE"]))
        m = fr3.arm(ee).pinocchio(s["g"])
        d = m.createData()
        q = np.array(s["q"])
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(M - np.reshape(s["M"], (7, 7), order="F")).max() < 1e-9
        assert np.abs(pin.computeGeneralizedGravity(m, d, q) - np.array(s["G"])).max() < 1e-9
        pin.framesForwardKinematics(m, d, q)
        fid = m.getFrameId("ee")
        J = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(J - np.reshape(s["J"], (6, 7), order="F")).max() < 1e-9
        # O_T_EE is the server's own forward kinematics, packed in float32 (franky-sim's state): 1.3e-6 seen,
        # 1e-5 allowed (1e-9 would need double on the wire)
        assert np.abs(d.oMf[fid].homogeneous - np.reshape(s["O_T_EE"], (4, 4), order="F")).max() < 1e-5


def test_the_cells_wrist_wrenches_balance_the_box():
    """The welds' wrenches on the box (Scene.weld_wrenches), the table's force, (81) and gravity against
    the box's accelerations in the same mj_forward: Newton's and Euler's equations to rounding."""
    from franky_sim.mujoco_simulator import MujocoSimulator
    sc = tomllib.load(open(SCENARIO, "rb"))
    sc["environment"]["table_z"] = sc["robot"]["height"] - sc["object"]["size"][2] / 2 + 0.002   # in contact
    sc["disturbance"]["object_force_t"] = [0.0, 1.0]            # (81) on
    s = scene.cell_setup(sc)
    with MujocoSimulator() as sim:
        w = scene.Scene(sc, s, sim)
        sim.start()
        w.start()
        rng = np.random.default_rng(3)
        worst = 0.0
        for i in range(60):
            for r in w.robots:
                r.torque_control(rng.normal(0.0, 3.0, 7))
            sim.step()
            d = sim.data
            W = w.weld_wrenches()
            p, R, v, om = w._box()
            Fc, delta = w.contact(p, R, v, om)
            assert delta > 0 or i < 5
            a = d.qacc[w.box_dof:w.box_dof + 3]
            wd = R @ d.qacc[w.box_dof + 3:w.box_dof + 6]
            m = s.box_mass
            F = W[:, :3].sum(axis=0) + Fc + w.f_dis + m * np.array(sc["plant"]["gravity"])
            Iw = R @ np.diag(sim.model.body_inertia[w.box]) @ R.T
            pc = p + R @ w.contact_point
            Mo = sum(W[k, 3:] + np.cross(w.tcp_world(k)[1] - p, W[k, :3]) for k in range(2)) + np.cross(pc - p, Fc)
            worst = max(worst, np.abs(F - m * a).max(), np.abs(Mo - (Iw @ wd + np.cross(om, Iw @ om))).max())
        assert worst < 1e-6, worst
        T = w.truth_arrays()
        assert T["weld_err"].max() < 1e-3                      # the grasp holds
        assert (T["f_contact"][5:] > 0).all()


def test_a_short_run_through_libfranka_is_judged_from_the_cells_truth(tmp_path):
    out = tmp_path / "dual_fr3"
    r = subprocess.run([sys.executable, "-m", "dualarm_vdc.franka.session", "--algorithms", "1", "--seconds",
                        "1.5", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    met = json.loads((out / "metrics.json").read_text())["algorithm_1"]
    lk = json.loads((out / "link.json").read_text())
    n = 1500
    assert met["cycles"] == n and lk["cycles"]["algorithm_1"] == n
    assert lk["libfranka_errors"]["algorithm_1"] == []
    assert met["paired_same_step_cycles"] >= n - 10            # the queued states of the start may not pair
    for key in ("p50", "p99", "p999", "max"):
        assert lk["bridge_latency_us"][key] > 0
    assert lk["realtime_factor"] > 0 and lk["pairing_skew_cycles_max"] >= 0
    truth = np.load(out / "truth_algorithm_1.npz")
    assert np.isfinite(truth["wrench"]).all() and truth["weld_err"].max() < 1e-3
    # free motion, the first 1.5 s: the box follows (77) within a few millimetres, the squeeze holds
    assert met["object_position_rmse_m_free"] < 0.005
    assert met["internal_force_max_error_N"] < 5.0
    assert met["max_joint_limit_fraction"] < 0.98
    rec = np.load(out / "link_algorithm_1.npz")
    g = rec["tau"] - rec["tau_cmd"]                            # what was left to the robot: gravity
    assert np.abs(g).max() > 1.0 and np.isfinite(rec["tau_cmd"]).all()
    assert link.skew_cycles({"cycles": n, "ids": rec["ids"], "ft_seq": rec["ft_seq"]}) == lk["pairing_skew_cycles_max"] <= 1


def _franka(out, *args):
    r = subprocess.run([sys.executable, "-m", "dualarm_vdc.franka.session", "--algorithms", "1", "--out", str(out),
                        *args], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return (json.loads((out / "metrics.json").read_text())["algorithm_1"],
            json.loads((out / "link.json").read_text()))


def test_a_killed_controller_process_leaves_the_box_held(tmp_path):
    """SIGKILL of the controller process 1 s into the control: libfranka's connections close, the robots
    hold their positions, and the box stays in the hands (the cell's truth after the kill)."""
    met, lk = _franka(tmp_path, "--seconds", "3", "--controller-fault", "kill@1")
    f = met["after_controller_fault"]
    assert f["kind"] == "kill" and f["physics_s_after"] >= 0.5
    assert f["grasp_error_max_m"] < 1e-3 and f["box_displacement_max_mm"] < 5.0
    assert f["internal_force_max_N"] < 100.0
    assert "algorithm_1" not in lk["cycles"]                     # the killed process left no records


def test_a_stopped_controller_gets_the_robots_reflex_and_reports_it(tmp_path):
    """SIGSTOP of the controller process for 1.5 s: the cell's robots abort the motion after 0.5 s of
    silence (the reflex) and hold; on SIGCONT libfranka raises, the link records the error and ends."""
    met, lk = _franka(tmp_path, "--seconds", "4", "--controller-fault", "stop@1:1.5")
    f = met["after_controller_fault"]
    assert sorted(r["arm"] for r in f["reflexes"]) == [0, 1]
    errs = lk["libfranka_errors"]["algorithm_1"]
    assert len(errs) == 1 and errs[0]["kind"] == "ControlException" and errs[0]["stop"] == "robot", errs
    assert 100 <= lk["cycles"]["algorithm_1"] < 4000                  # it ran, and ended at the reflex
    assert f["grasp_error_max_m"] < 1e-3 and f["box_displacement_max_mm"] < 5.0


def test_a_stalled_wrist_sensor_stream_makes_the_scenarios_stop(tmp_path):
    """arm a's Net F/T sends nothing for 0.3 s from 1 s of control on: the link leaves the last measurement
    as it was, the controller's stuck-at monitor stops (safety.stop_sensor = controlled) within
    safety.stuck_cycles (+1) cycles, and the box stays in the hands."""
    met, lk = _franka(tmp_path, "--seconds", "2", "--ft-stall", "0@1:0.3")
    sc = tomllib.load(open(SCENARIO, "rb"))
    ff = met["first_fault"]
    assert ff is not None and ff["status"] == -36                              # VDC_ERR_SENSOR_STUCK
    assert 1.0 <= ff["t"] <= 1.0 + (sc["safety"]["stuck_cycles"] + 2) * 1e-3
    assert ff["flags"] & 0x0800                                                # VDC_FLAG_CONTROLLED_STOP
    assert lk["cell"]["algorithm_1"]["ft_stall"]["steps_without_record"] == 300
    assert lk["libfranka_errors"]["algorithm_1"] == [] and met["grasp_error_max_m"] < 1e-3


def test_libfranka_errors_map_to_whose_stop_they_are():
    import pylibfranka as pf
    assert link.stop_of(pf.ControlException("libfranka: Move command aborted: reflex")) == "robot"
    assert link.stop_of(pf.NetworkException("libfranka: UDP receive: Timeout")) == "link"
    assert link.stop_of(pf.CommandException("refused")) == "command"
    assert link.stop_of(pf.RealtimeException("no SCHED_FIFO")) == "realtime"


def test_the_box_is_pressed_onto_the_table_with_the_demanded_force(tmp_path):
    """Into contact: the box meets the table after 2 s and is held on it; from 3.2 s on, the true contact
    force is the demand of (76) (15 N) to within 2 N on average, and the grasp and the squeeze hold."""
    met, lk = _franka(tmp_path, "--seconds", "3.6")
    from dualarm_vdc.franka import session
    rec = link.load(tmp_path / "link_algorithm_1.npz")
    truth, trace = np.load(tmp_path / "truth_algorithm_1.npz"), np.load(tmp_path / "trace_algorithm_1.npz")
    s = session.steps_of(rec, trace)[:, 0]
    t = np.arange(len(s)) * 1e-3
    f, fd = truth["f_contact"][s], rec["f_contact_d"]
    assert (f[t < 1.9] == 0).all() and met["contact_losses"] == 0
    late = t >= 3.2
    assert np.abs(fd[late] - 15.0).max() < 1e-3
    assert abs(f[late].mean() - 15.0) < 2.0 and (f[late] > 5.0).all()
    assert met["grasp_error_max_m"] < 1e-3 and met["internal_force_rms_error_N"] < 1.0
    assert lk["libfranka_errors"]["algorithm_1"] == []
