#!/usr/bin/env python3
"""The force filter's normalised innovations |y| / sqrt(S) on a run's logged sensor readings, per channel:
what a gate (kf.gate, in these units) would see. The filter is recomputed here in numpy from the
scenario's q and r (the same recursion as vdc_kf_update, section 5's start), independently of the firmware.

    .venv/bin/python tools/innovations.py runs/paper/algorithm_1.lcmlog [--scenario host/scenarios/paper.toml]
"""
import argparse
import sys

import numpy as np

from dualarm_vdc.core import logs  # noqa: E402
from dualarm_vdc.model import scenario as S  # noqa: E402

CHANNELS = ("a f_x", "a f_y", "a m_z", "b f_x", "b f_y", "b m_z", "contact")


def innovations(log: str, sc: dict) -> np.ndarray:
    """(cycles - 1, 7) normalised innovations of the planar channels (the wrist rows x, y, z-moment of
    both arms, then the contact force)."""
    st = logs.read(log, channels=["STATE"])["STATE"]
    w, fc = np.asarray(st["wrench"], float), np.asarray(st["f_contact"], float)
    z = np.column_stack([w[:, 0, 0], w[:, 0, 1], w[:, 0, 5], w[:, 1, 0], w[:, 1, 1], w[:, 1, 5], fc])
    c, sn = sc["controller"], sc["sensors"]
    q = np.array([c["kf_q_force"]] * 2 + [c["kf_q_moment"]] + [c["kf_q_force"]] * 2 + [c["kf_q_moment"], c["kf_q_contact"]])
    r = np.array([sn["force_noise"]] * 2 + [sn["moment_noise"]] + [sn["force_noise"]] * 2 +
                 [sn["moment_noise"], sn["contact_noise"]], float) ** 2
    r = np.maximum(r, 1e-6)
    dt = sc["run"]["dt"]
    x0, x1 = z[0].copy(), np.zeros(7)
    P00, P01, P11 = r.copy(), np.zeros(7), np.full(7, 1.0)
    nu = np.empty((len(z) - 1, 7))
    for k in range(1, len(z)):
        x0 = x0 + dt * x1
        P00, P01, P11 = P00 + 2 * dt * P01 + dt * dt * P11 + q * dt ** 3 / 3, P01 + dt * P11 + q * dt * dt / 2, P11 + q * dt
        s = P00 + r
        y = z[k] - x0
        nu[k - 1] = np.abs(y) / np.sqrt(s)
        k0, k1 = P00 / s, P01 / s
        x0, x1 = x0 + k0 * y, x1 + k1 * y
        P11, P01, P00 = P11 - k1 * P01, (1 - k0) * P01, (1 - k0) * P00
    return nu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log")
    ap.add_argument("--scenario", default=None)
    ap.add_argument("--after-s", type=float, default=1.0, help="statistics from this time on (the start's transient)")
    a = ap.parse_args()
    sc = S.load(a.scenario)
    nu = innovations(a.log, sc)
    nu = nu[int(a.after_s / sc["run"]["dt"]):]
    print(f"{'channel':8s} {'max':>8s} {'p99.99':>8s} {'p99':>8s}   (|y| / sqrt(S), after {a.after_s:g} s)")
    for i, name in enumerate(CHANNELS):
        print(f"{name:8s} {nu[:, i].max():8.2f} {np.percentile(nu[:, i], 99.99):8.2f} {np.percentile(nu[:, i], 99):8.2f}")
    print(f"largest: {nu.max():.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
