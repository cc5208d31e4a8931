"""The plant's side of the closed loop of the spatial scenario, written once for every link: the in-process
controller (spatial_run.run), the controller process over LCM (spatial_hil), CAN FD frames on python-can's
virtual bus to the in-process controller and slcan FD lines to the controller process (spatial_can).

Cycle k, in lockstep:
  1. the plant's ground truth of cycle k (the caller's `truth` hook sees it first), then its measurement;
  2. the link sends the state of cycle k, with the cycle's fault (faults.py) on its first sending;
  3. the loop waits for the link's answer of cycle k, has the link send the state again after `resend_s`
     without one, and gives up after `give_up_s`, or at once when the link says its controller is gone;
  4. the caller's `answer` hook records the cycle, and the plant integrates over [t_k, t_k + dt) on the
     torques the link says were applied.
The planar plant's host is build/host/dp_hil (host/hil/dp_hil.cpp), whose Run object has the same steps
and adds the real-time clock.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from . import faults as F


class LinkError(RuntimeError):
    """The link lost its controller, or no answer came in time."""


class Link:
    """A link to the controller as the loop sees it. `kinds`: the faults it implements on a cycle's first
    sending (faults.py's lists)."""
    kinds: tuple[str, ...] = ()

    def send(self, k: int, m: dict, kind: str | None) -> bool:
        """The state of cycle k (the plant's measurement m) with the fault `kind` on it; True if the fault was
        injected (a fault that has nothing to act on, e.g. "stale" at cycle 0, is not)."""
        raise NotImplementedError

    def answer(self, k: int, timeout_s: float) -> np.ndarray | None:
        """The torques applied in cycle k (2 x 7) once the controller's answer of cycle k is in, waiting for
        it at most timeout_s; None if it has not come."""
        raise NotImplementedError

    def resend(self, k: int) -> None:
        """The state of cycle k again, as it was first meant to go (no fault)."""
        raise NotImplementedError

    def gone(self) -> str | None:
        """Why the controller can no longer answer (its process exited), or None."""
        return None

    def close(self) -> dict:
        """What the link counted, for the run's report."""
        return {}


@dataclasses.dataclass
class Result:
    applied: np.ndarray      # (cycles, 2, 7) the torques the plant applied [N m]
    injected: dict           # {kind: cycles it was injected in}
    resends: int             # states sent again for want of an answer
    wall_s: float
    counts: dict             # the link's own (Link.close)


def lockstep(plant, link: Link, cycles: int, dt: float, faults: dict | None = None, resend_s: float = 0.02,
             give_up_s: float = 10.0, truth=None, answer=None) -> Result:
    """The closed loop for `cycles` periods. faults {cycle: kind} (kinds of link.kinds); truth(k, g) and
    answer(k, g, m, tau) the caller's hooks."""
    try:
        faults = F.check(faults, link.kinds, type(link).__name__)
    except F.FaultError:
        link.close()
        raise
    applied = np.zeros((cycles, 2, 7))
    injected = {kind: 0 for kind in link.kinds}
    resends = 0
    t0 = time.perf_counter()
    try:
        for k in range(cycles):
            g = plant.truth()
            if truth is not None:
                truth(k, g)
            m = plant.measure()
            kind = faults.get(k)
            if link.send(k, m, kind) and kind is not None:
                injected[kind] += 1
            t_sent = t_last = time.perf_counter()
            while (tau := link.answer(k, resend_s)) is None:
                why = link.gone()
                if why is not None:
                    raise LinkError(f"cycle {k}: {why}")
                now = time.perf_counter()
                if now - t_sent > give_up_s:
                    raise LinkError(f"no command for cycle {k} in {give_up_s} s")
                if now - t_last >= resend_s:   # lost or late: the same state again
                    link.resend(k)
                    resends += 1
                    t_last = now
            applied[k] = tau
            if answer is not None:
                answer(k, g, m, applied[k])
            plant.step(applied[k], dt)
    finally:
        counts = link.close()
    return Result(applied, injected, resends, time.perf_counter() - t0, counts)


class InProcess(Link):
    """The controller (spatial_run.Controller) called in this process; meas_filter(k, m) and tau_filter(k, tau)
    stand for a transport between the two (what the other side decodes)."""
    kinds = ()

    def __init__(self, ctl, dt: float, meas_filter=None, tau_filter=None, diag: bool = True):
        self.ctl, self.dt, self.meas_filter, self.tau_filter, self.diag = ctl, dt, meas_filter, tau_filter, diag
        self.status = 0

    def send(self, k, m, kind):
        self.status = self.ctl.step(k, m if self.meas_filter is None else self.meas_filter(k, m), self.dt,
                                    diag=self.diag)
        return False

    def answer(self, k, timeout_s):
        tau = self.ctl.tau
        return tau.astype(float) if self.tau_filter is None else self.tau_filter(k, tau.copy())

    def resend(self, k):
        raise LinkError("an in-process controller always answers")


def same_bits(applied: np.ndarray, reference: np.ndarray) -> dict:
    """The run's applied torques against a reference's, cycle by cycle: bit for bit."""
    a, b = np.ascontiguousarray(applied, np.float64), np.ascontiguousarray(reference, np.float64)
    same = np.all(a.view(np.uint64) == b.view(np.uint64), axis=(1, 2))   # bits: -0 is not 0
    return {"bit_identical_cycles_vs_in_process": int(same.sum()),
            "first_differing_cycle": None if same.all() else int(np.argmin(same)),
            "max_abs_tau_difference_Nm": float(np.max(np.abs(applied - reference))) if applied.size else 0.0}
