"""The robot cell: two FR3 arms served over the Franka network protocol by franky-sim (MuJoCo), with the box,
the table, the disturbances and the Net F/T sensors of franka/scene.py, stepped in lockstep with the
libfranka clients that drive them, in a process of its own (docs/franka.md).

    dualarm-vdc franka-cell [--scenario F] [--set K=V] [--seconds S] [--report F] [--trace F] [--truth F]
                            [--ft-stall K@T:D]

The cell prints `hosts ARM_A ARM_B TABLE` once it listens (the robots on 127.0.0.1 and 127.0.0.2, port
1337, a Net F/T at each wrist on the same addresses and one under the table on 127.0.0.3, port 49152),
then serves until S seconds have passed or it is sent SIGTERM, and writes its report (JSON: the physics
steps, the re-sends, realignments and reflexes per arm, the wall time, the real-time factor); with
--trace, the physics step of every state it sent by message id (libfranka's `RobotState.time` is the
message id in ms), from which a client tells which step each state it read is; with --truth, the ground
truth of every step.

The lockstep is flow control per arm (Lockstep). libfranka's `readOnce` returns the next queued state, not
the newest, so a state sent while its client is busy elsewhere stays queued, and a server that waits for
the answer to the newest state it sent deadlocks against a client that reads both arms in turn. So:
- an arm is live while its robot is in torque control and its client answers; it has at most one state of
  ours in flight: after a step it gets the new state once it has answered the last one it was sent;
- the physics steps (1 ms) once every live arm has answered a state sent since the last step;
- one arm answered and the other not for REALIGN_S: the queues are uneven, and the answered arm gets its
  state again at once; an arm silent for RESEND_S gets its state again (a lost datagram);
- an arm in torque control silent for REFLEX_S gets the robot's reflex: the motion is aborted (libfranka's
  client sees it preempted) and the arm holds its position (franky-sim's idle hold);
- an arm not in control gets one state a step (after its torque control has ended, also the same state
  every period while the physics waits for the other arm: libfranka's end of a motion reads states);
  while no arm is in control the cell runs at its own 1 kHz.
The states queued before an arm's control began drain at its client's pace, then every cycle's pair of
states is of the same step.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import signal
import sys
import time

from ..core import paths
from ..model import scenario

DT = 1e-3            # [s] the cell's physics step, the FCI's period
TABLE_HOST = "127.0.0.3"  # the table's load cell (a Net F/T); the wrist sensors share the robots' addresses
DUAL_FR3 = paths.data("scenarios", "dual_fr3.toml")
REALIGN_S = 0.005    # [s] an arm answered, the other not, for this long: the queues are uneven (Lockstep)
REFLEX_S = 0.5       # [s] silence of an arm in torque control after which its robot aborts the motion
RESEND_S = 0.2       # [s] silence after which an arm in control gets its state again (a lost datagram);
                     #     libfranka gives up on a state after 1 s (its UDP timeout)


class Lockstep:
    """The flow control over franky-sim's robot servers (`SimulationServer.robot_servers`) and its simulator."""

    def __init__(self, sim, servers, resend_s: float = RESEND_S, on_step=None, reflex_s: float = REFLEX_S):
        from franky_sim.franka_robot_protocol import UDPCommand
        from franky_sim.franka_robot_server import ControlMode
        self.torque_mode = ControlMode.TORQUE
        self.sim, self.servers, self.resend_s, self.on_step = sim, list(servers), resend_s, on_step
        self.reflex_s = reflex_s
        self.reflexes = []                                    # {arm, step, silent_s} of each reflex
        self.t_answer = {id(s): 0.0 for s in self.servers}   # when each arm last answered
        self.ended = set()                                    # arms whose torque control has ended
        self.realigned = {id(s): 0 for s in self.servers}     # copies sent to even the arms' queues
        self.answered = {id(s): -1 for s in self.servers}    # the id of the last state each arm answered
        self.sent = {id(s): -1 for s in self.servers}        # ... the id of the last state sent to it
        self.step_sent = {id(s): None for s in self.servers}  # ... the first state sent to it since the step
        self.t_sent = {id(s): 0.0 for s in self.servers}
        self.steps = 0
        self.copies = {id(s): 0 for s in self.servers}        # ... the re-sends to it after silence
        self.trace = {id(s): [] for s in self.servers}        # ... (message id, physics step) of each state sent
        for s in self.servers:
            self._hook(s, UDPCommand)

    def _hook(self, server, command_type):
        handle = server._handle_udp_command
        key = id(server)

        def on_command(data: bytes):
            self.answered[key] = command_type.from_bytes(data).message_id
            self.t_answer[key] = time.monotonic()
            return handle(data)
        server._handle_udp_command = on_command

    @staticmethod
    def _next_id(server) -> int:
        return server._FrankaServer__message_id      # the id its next state will carry

    def _send(self, server) -> None:
        k = id(server)
        self.sent[k] = self._next_id(server)
        if self.step_sent[k] is None:
            self.step_sent[k] = self.sent[k]
        server.send_state()
        if self._next_id(server) > self.sent[k]:             # sent (not before the arm's UDP connection)
            self.trace[k].append((self.sent[k], self.steps))
        self.t_sent[k] = time.monotonic()

    def in_torque_control(self, server) -> bool:
        return server.udp_connected and server._FrankaRobotServer__control_mode == self.torque_mode

    def _reflex(self, i: int, server, silent_s: float) -> None:
        """The robot's reaction to a controller that stopped answering (a Franka's communication
        constraints reflex): the motion is aborted and the arm holds its position (franky-sim's idle hold)."""
        server.stop_motion(send_preemption_signal=True)
        self.reflexes.append({"arm": i, "step": self.steps, "silent_s": round(silent_s, 3)})

    def run_once(self) -> None:
        for s in self.servers:
            s.process_commands()
        now = time.monotonic()
        for i, s in enumerate(self.servers):
            k = id(s)
            if self.answered[k] >= 0 and self.in_torque_control(s) and now - self.t_answer[k] > self.reflex_s:
                self._reflex(i, s, now - self.t_answer[k])
            if not self.in_torque_control(s):                  # ended, aborted or disconnected: not live
                if self.answered[k] >= 0:
                    self.ended.add(k)                         # its client may still read states (below)
                self.answered[k], self.sent[k] = -1, -1
            if not s.udp_connected:
                self.ended.discard(k)
        live = [s for s in self.servers if self.answered[id(s)] >= 0]
        if not live or all(self.step_sent[id(s)] is not None and self.answered[id(s)] >= self.step_sent[id(s)]
                           for s in live):
            self.sim.step()
            self.steps += 1
            if self.on_step is not None:
                self.on_step(self.steps)
            for s in self.servers:
                self.step_sent[id(s)] = None
            if not live:
                for s in self.servers:
                    self._send(s)
                time.sleep(DT)
                return
        now = time.monotonic()
        # a live arm that has answered everything while another live arm has not: its client reads the arms in
        # turn and is waiting for this one, while the other's state is queued behind an older one (the queues
        # are uneven). The same state again, at once, evens them (counted as a realignment)
        waiting = [s for s in live if self.answered[id(s)] < self.sent[id(s)]]
        for s in self.servers:
            k = id(s)
            if not s.udp_connected:
                continue
            idle = self.answered[k] >= self.sent[k]          # nothing of ours in flight to this arm
            if s not in live:
                # not in torque control: one state a step; after its motion has ended, also the same state every
                # period while the physics waits for the other arm (libfranka's end of a motion reads states)
                if self.step_sent[k] is None or (k in self.ended and now - self.t_sent[k] >= DT):
                    self._send(s)
            elif idle and self.step_sent[k] is None:       # the new step's state
                self._send(s)
            elif idle and waiting and now - self.t_answer[k] > REALIGN_S and now - self.t_sent[k] > REALIGN_S:
                self.realigned[k] += 1
                self._send(s)
            elif not idle and now - self.t_sent[k] > self.resend_s:   # lost: the same state again
                self.copies[k] += 1
                self._send(s)


def report_gravity(server, gravity) -> None:
    """Have a robot server report the gravity vector in its states (`O_ddP_O`), as a Franka does:
    libfranka's `Model::gravity(state)` uses it. franky-sim reports zero there, and adds the gravity of its
    own model to the torques, so without this a client's gravity-free command would lose gravity twice."""
    g = tuple(float(v) for v in gravity)
    server._get_state_bytes = lambda: server.robot_state.replace(O_ddP_O=g).pack_state()


def serve(seconds: float, report: pathlib.Path | None, trace: pathlib.Path | None = None,
          scenario=None, sets=(), truth: pathlib.Path | None = None, table_host: str = TABLE_HOST,
          stall=None) -> int:
    """stall: (sensor 0 | 1 | 2, from [s], for [s]) of control time: the Net F/T at arm a's wrist, arm b's or
    under the table sends no record (its stream stops)."""
    import numpy as np
    from franky_sim import SimulationServer
    from franky_sim.mujoco_simulator import MujocoSimulator
    from . import netft, scene as S
    from ..model import spatial_run
    sc = spatial_run.load(scenario or DUAL_FR3, sets)
    setup = S.cell_setup(sc)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    g = sc["plant"]["gravity"]
    with MujocoSimulator(enable_visualization=False, gravity=tuple(g)) as sim:
        world = S.Scene(sc, setup, sim)
        with SimulationServer(sim) as server:
            world.start()
            hosts = [s.hostname for s in server.robot_servers]
            for s in server.robot_servers:
                report_gravity(s, g)
            sensors = [netft.Sensor(h) for h in hosts] + [netft.Sensor(table_host)]

            control_steps = []           # the step at which torque control began (the first live step)

            def on_step(step):
                wrist, contact = world.readings()
                if not control_steps and any(ls.answered[id(s)] >= 0 for s in ls.servers):
                    control_steps.append(step)
                t_ctl = (step - control_steps[0]) * DT if control_steps else -1.0
                for k, value in enumerate([wrist[0], wrist[1], [0.0, 0.0, contact, 0.0, 0.0, 0.0]]):
                    if stall is not None and stall[0] == k and stall[1] <= t_ctl < stall[1] + stall[2]:
                        stalled.add(step)            # the stream stops: no record of this step
                        continue
                    sensors[k].publish(step, value)

            ls = Lockstep(sim, server.robot_servers, on_step=on_step)
            stalled = set()
            for k in range(3):
                sensors[k].publish(0, np.zeros(6))
            print("hosts " + " ".join(hosts) + " " + table_host, flush=True)
            t0 = time.monotonic()
            while not stop and time.monotonic() - t0 < seconds:
                ls.run_once()
            wall = time.monotonic() - t0
            keys = [id(s) for s in ls.servers]
            for s in sensors:
                s.close()
    doc = {"hosts": hosts, "table_host": table_host, "steps": ls.steps, "reflexes": ls.reflexes,
           "resends": [ls.copies[k] for k in keys], "realignments": [ls.realigned[k] for k in keys],
           "wall_s": round(wall, 3),
           "realtime_factor": round(ls.steps * DT / wall, 3) if wall > 0 else None,
           "ft_bad_requests": sum(s.bad_requests for s in sensors),
           "ft_stall": None if stall is None else {"sensor": stall[0], "from_s": stall[1], "for_s": stall[2],
                                                    "steps_without_record": len(stalled)}}
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(json.dumps(doc, indent=1) + "\n")
    if trace is not None:
        trace.parent.mkdir(parents=True, exist_ok=True)
        np.savez(trace, **{f"arm{i}": np.array(ls.trace[k], dtype=np.int64).reshape(-1, 2)
                           for i, k in enumerate(keys)})
    if truth is not None:
        truth.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(truth, **world.truth_arrays(), q_min=setup.q_min, q_max=setup.q_max)
    print(json.dumps(doc), flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="serve this long [s] (or until SIGTERM)")
    ap.add_argument("--scenario", default=None, help="the cell's scenario (default host/scenarios/dual_fr3.toml)")
    scenario.add_set_option(ap)
    ap.add_argument("--report", default=None, help="write the cell's report (JSON) here")
    ap.add_argument("--truth", default=None, help="write the ground truth of every physics step (.npz) here")
    ap.add_argument("--ft-stall", default=None, metavar="K@T:D",
                    help="Net F/T K (0: arm a's wrist, 1: arm b's, 2: the table) sends nothing from T s of "
                         "control time on, for D s")
    ap.add_argument("--trace", default=None, help="write each state sent, (message id, physics step) per arm "
                    "(arrays arm0, arm1 of an .npz), here")
    a = ap.parse_args(argv)
    path = lambda v: pathlib.Path(v) if v else None
    stall = None
    if a.ft_stall:
        k, _, rest = a.ft_stall.partition("@")
        t, _, d = rest.partition(":")
        stall = (int(k), float(t), float(d))
    return serve(a.seconds, path(a.report), path(a.trace), a.scenario, a.sets, path(a.truth), stall=stall)


if __name__ == "__main__":
    sys.exit(main())
