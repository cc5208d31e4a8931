"""The robot cell (dualarm_vdc.franka.cell): two FR3s on franky-sim in their own process, driven by libfranka
(pylibfranka) from another process in torque control, one thread reading both arms and then answering
both. The cell's lockstep must give every cycle a fresh step of both arms: the physics step of each state
the client reads (from the cell's trace, by message id) is one more than the cycle before's, and the two
arms' states of a cycle are of the same step. Only a copy the cell sends and counts (a re-send after
silence, a realignment of uneven queues) may break that, and never more often than it counts."""
import json
import subprocess
import sys

import numpy as np

CLIENT = r"""
import json, sys
import pylibfranka as pf
hosts, n = sys.argv[1:3], int(sys.argv[3])
ctrls = [pf.Robot(h, pf.RealtimeConfig.kIgnore).start_torque_control() for h in hosts]
rows = []
for k in range(n):
    st = [c.readOnce()[0] for c in ctrls]
    for c in ctrls:
        tau = pf.Torques([0.0] * 7)
        tau.motion_finished = k == n - 1
        c.writeOnce(tau)
    rows.append([round(s.time.to_sec() * 1000) for s in st] + [list(s.q) for s in st])
print(json.dumps(rows))
"""


def test_both_arms_advance_one_step_a_cycle_in_lockstep(tmp_path):
    report, trace = tmp_path / "cell.json", tmp_path / "trace.npz"
    cell = subprocess.Popen([sys.executable, "-m", "dualarm_vdc.franka.cell", "--seconds", "60", "--report",
                             str(report), "--trace", str(trace)], stdout=subprocess.PIPE, text=True)
    try:
        line = cell.stdout.readline()
        assert line.startswith("hosts "), line
        hosts = line.split()[1:3]
        assert all(h.startswith("127.") for h in hosts)            # loopback only
        n = 600
        r = subprocess.run([sys.executable, "-c", CLIENT, *hosts, str(n)], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        rows = json.loads(r.stdout)
    finally:
        cell.terminate()
        cell.wait(timeout=30)
    assert len(rows) == n
    doc = json.loads(report.read_text())
    assert doc["hosts"] == hosts
    tr = np.load(trace)
    step = np.empty((n, 2), dtype=np.int64)
    for i in range(2):
        ids, steps = tr[f"arm{i}"].T
        assert (np.diff(ids) == 1).all()                         # every state sent is traced, in order
        idx = np.array([row[i] for row in rows]) - ids[0]
        assert ((idx >= 0) & (idx < len(ids))).all()
        step[:, i] = steps[idx]
    resends = sum(doc["resends"]) + sum(doc["realignments"])     # the copies the cell sent (counted)
    fresh = np.diff(step, axis=0) == 1
    assert (~fresh).sum() <= 2 * resends, step[1:][~fresh.all(axis=1)][:10]    # a fresh step a cycle ...
    assert (step[:, 0] != step[:, 1]).sum() <= 2 * resends                      # ... of both arms
    if resends == 0:
        assert fresh.all() and (step[:, 0] == step[:, 1]).all()
    q = np.array([row[2] for row in rows])
    assert np.all(np.isfinite(q)) and np.abs(q - q[0]).max() < 0.05       # zero torque: the cell holds gravity
    assert doc["steps"] >= step.max() and doc["realtime_factor"] > 0
