"""The plant side's LCM link: the encoders of its messages (lcm-gen Python types), the run's LCM log of every
message as it is sent or received, and the receiver of the controller's COMMAND, DIAG and LINK messages."""
from __future__ import annotations

import time

import numpy as np

from ..core import logs


# ------------------------------------------------------------------ messages
class Messages:
    """Encoders of the plant side's messages (lcm-gen Python types)."""

    def __init__(self, vdc, cp, n_dof: int):
        ty = logs.types()
        self.T = ty
        self.vdc, self.cp, self.n = vdc, cp, n_dof
        self.sp = vdc.new("vdc_setpoint_t")

    def state(self, k, utime, m, tau=None) -> bytes:
        """tau: the torque the plant applied over the last period (the command of cycle k - 1), (2, n) [N m]."""
        msg = self.T["STATE"]()
        msg.utime, msg.cycle, msg.n_dof = utime, k, self.n
        q, qd = np.zeros((2, 7)), np.zeros((2, 7))
        q[:, : self.n], qd[:, : self.n] = m["q"], m["qd"]
        msg.q, msg.qd = q.tolist(), qd.tolist()
        msg.wrench = m["wrench"].tolist()
        msg.f_contact = float(m["f_contact"])
        msg.applied_cycle = k - 1          # lockstep: the plant applied the answer to the cycle before
        if tau is not None and k > 0:
            t = np.zeros((2, 7))
            t[:, : self.n] = np.asarray(tau, float)[:, : self.n]
            msg.tau_applied = t.tolist()
        return msg.encode()

    def truth(self, k, utime, g, tau) -> bytes:
        msg = self.T["TRUTH"]()
        msg.utime, msg.cycle, msg.t = utime, k, g["t"]
        pad = lambda a: (a if a.shape[1] == 7 else np.pad(a, ((0, 0), (0, 7 - a.shape[1])))).tolist()  # noqa: E731
        msg.q, msg.qd = pad(g["q"]), pad(g["qd"])
        msg.obj_p, msg.obj_R = g["obj_p"].tolist(), g["obj_R"].ravel().tolist()
        msg.obj_v, msg.obj_w = g["obj_v"].tolist(), g["obj_w"].tolist()
        msg.wrench = g["wrench"].tolist()
        msg.f_contact = g["f_contact"]
        msg.tau_applied = pad(np.asarray(tau, float)[:, : self.n])
        msg.tau_disturbance = pad(g["tau_disturbance"])
        msg.f_disturbance = g["f_disturbance"].tolist()
        msg.constraint_violation = g["violation_pos"]
        return msg.encode()

    def setpoint(self, k, utime, t) -> bytes:
        v = self.vdc
        v.lib.vdc_ctrl_internal_setpoint(self.cp, t, self.sp)
        msg = self.T["SETPOINT"]()
        msg.utime, msg.cycle = utime, k
        for f in ("p", "v", "a", "R", "w", "wd"):
            setattr(msg, f, v.arr(getattr(self.sp, f)).astype(float).tolist())
        msg.f_env_d = float(self.sp.f_env_d)
        msg.f_int_d = v.arr(self.sp.f_int_d, (2, 6)).astype(float).tolist()
        return msg.encode()


class LogWriter:
    """Every message, as it is sent or received, into an LCM log."""

    def __init__(self, path, prefix: str = "DUALARM_"):
        import lcm
        from ..core import logs
        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        t = self.now_us()          # the log's clock, as every event after it
        self.log.write_event(t, prefix + "RUN", logs.run_info_event("dualarm-vdc", t))   # who, which version
        self.events = 0

    @staticmethod
    def now_us() -> int:
        """CLOCK_MONOTONIC [us]: the clock the controller process stamps its own log with."""
        return time.monotonic_ns() // 1000

    def write(self, channel: str, data: bytes, utime: int | None = None):
        self.log.write_event(self.now_us(), channel, data)
        self.events += 1

    def close(self):
        self.log.close()


# ------------------------------------------------------------------ LCM link
class LcmLink:
    def __init__(self, url, prefix, log: LogWriter):
        import lcm
        self.lc = lcm.LCM(url)
        self.prefix, self.log = prefix, log
        self.T = logs.types()
        self.commands: dict[int, tuple] = {}
        self.link_status = None
        self.rx_time: dict[int, float] = {}
        for suffix in ("COMMAND", "DIAG", "LINK"):
            self.lc.subscribe(prefix + suffix, self._on)

    def _on(self, channel, data):
        self.log.write(channel, data)
        suffix = channel[len(self.prefix):]
        if suffix == "COMMAND":
            try:
                c = self.T["COMMAND"].decode(data)
            except ValueError:
                return
            if c.cycle not in self.commands:
                self.rx_time[c.cycle] = time.perf_counter()
            self.commands[c.cycle] = (np.array(c.tau), c.status, c.flags, c.bad_index)
        elif suffix == "LINK":
            try:
                self.link_status = self.T["LINK"].decode(data)
            except ValueError:
                pass

    def send(self, suffix, data):
        ch = self.prefix + suffix
        self.lc.publish(ch, data)
        self.log.write(ch, data)

    def poll(self, timeout_s: float):
        self.lc.handle_timeout(max(0, int(timeout_s * 1000)))
