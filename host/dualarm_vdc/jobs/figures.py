"""Figures 4-10 of the paper from logged runs (PNG, matplotlib Agg)."""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:red"}


def _contact_panel(ax, runs, title):
    first = True
    for label, s, color in runs:
        if first:
            ax.plot(s["t"], s["f_d"], "k--", lw=1.2, label="desired $F_{env,d}$ (76)")
            first = False
        ax.plot(s["t"], s["f"], color=color, lw=0.9, label=label)
    ax.set_title(title)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("contact force [N]")
    ax.set_xlim(0, runs[0][1]["t"][-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)


def fig_contact(path, panels, suptitle):
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 3.8), sharey=True)
    for ax, (title, runs) in zip(np.atleast_1d(axes), panels):
        _contact_panel(ax, runs, title)
    fig.suptitle(suptitle)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_y_error(path, S):
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
    for ax, algs, title in ((axes[0], (1, 2), "(a) Algorithm 1 and Algorithm 2"),
                            (axes[1], (3, 4), "(b) Algorithm 3 and Algorithm 4")):
        for a in algs:
            if a in S:
                s = S[a]
                ax.plot(s["t"], 1e3 * (s["p"][:, 1] - s["p_d"][:, 1]), color=COLORS[a], lw=0.9, label=f"Algorithm {a}")
        ax.axvspan(2, 8, color="0.9", zorder=0, label="contact stage (76)")
        ax.set_title(title)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("Y error of the object centre [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Figure 6: position tracking error in the Y direction (ground truth minus (77))")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_internal(path, s):
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
    names = ("$f_x$", "$f_y$", "$m_z$ [N m]")
    for k, ax in enumerate(axes):
        e = s["f_int"][:, k, :3] - s["f_int_d"][:, k, :3]
        for r in range(3):
            ax.plot(s["t"], e[:, r], lw=0.8, label=names[r])
        ax.axhspan(-0.5, 0.5, color="0.9", zorder=0, label="$\\pm$0.5 N")
        ax.set_ylim(-2, 2)
        ax.set_title(f"({'ab'[k]}) Arm-{'ab'[k]}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("filtered internal force error [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("Figure 7: internal force errors of Algorithm 1 (Kalman-filtered $F_I - F_{Id}$; the start-up transient is off scale)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_torque(path, s, joint):
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    for k, ax in enumerate(axes):
        ax.plot(s["t"], s["tau"][:, k, joint], lw=0.8, label="control torque")
        ax.plot(s["t"], s["tau_dis"][:, k, joint], lw=0.8, label="disturbance torque (79)+(80)")
        ax.set_title(f"({'ab'[k]}) joint {joint + 1} of Arm-{'ab'[k]}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("torque [N m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Figure {8 + joint}: control and disturbance torque of joint {joint + 1} (Algorithm 1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def paper_figures(out: pathlib.Path, S: dict, extra3: dict | None = None) -> list[pathlib.Path]:
    """S: {algorithm: series}; extra3: {K_o: series} for Figure 5(a). Writes what the runs allow."""
    out = pathlib.Path(out)
    files = []
    if 1 in S or 2 in S:
        p = out / "fig4_contact_force_alg1_alg2.png"
        panels = [(f"({'ab'[a - 1]}) Algorithm {a}", [(f"Algorithm {a}", S[a], COLORS[a])]) for a in (1, 2) if a in S]
        fig_contact(p, panels, "Figure 4: the force acting on the environment")
        files.append(p)
    if 3 in S and 4 in S:
        runs3 = [("Algorithm 3, $K_o$ = 300", S[3], COLORS[3])]
        for i, (Ko, s) in enumerate(sorted((extra3 or {}).items())):
            runs3.append((f"Algorithm 3, $K_o$ = {Ko:g}", s, ("tab:olive", "tab:cyan", "tab:purple")[i % 3]))
        p = out / "fig5_contact_force_alg3_alg4.png"
        fig_contact(p, [("(a) Algorithm 3", runs3), ("(b) Algorithm 4", [("Algorithm 4", S[4], COLORS[4])])],
                    "Figure 5: the force acting on the environment")
        files.append(p)
    if S:
        p = out / "fig6_y_position_error.png"
        fig_y_error(p, S)
        files.append(p)
    if 1 in S:
        p = out / "fig7_internal_force_error.png"
        fig_internal(p, S[1])
        files.append(p)
        for j in range(min(3, S[1]["tau"].shape[2])):
            p = out / f"fig{8 + j}_torque_joint{j + 1}.png"
            fig_torque(p, S[1], j)
            files.append(p)
    return files


def spatial_figures(out: pathlib.Path, recs: dict, f_int: dict, ang_err: dict, name: str = "dual Panda",
                    prefix: str = "fig_spatial") -> list[pathlib.Path]:
    """The spatial scenario's figures, every curve from the per-cycle ground truth: contact
    force against its demand, the internal wrench's error, the box's pose error, the joint torques
    (files prefix_contact.png, _internal, _pose, _torques; `name` in the titles)."""
    files = []
    algs = sorted(recs)
    fig, axes = plt.subplots(len(algs), 1, figsize=(8, 2.2 * len(algs)), sharex=True, squeeze=False)
    for ax, a in zip(axes[:, 0], algs):
        r = recs[a]
        ax.plot(r["t"], r["f_contact"], lw=0.8, label="contact force (truth)")
        ax.plot(r["t"], r["f_contact_d"], "k--", lw=0.8, label="demand (76)")
        ax.set_ylabel("N")
        ax.set_title(f"algorithm {a}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{name}: contact force on the table")
    fig.tight_layout()
    files.append(out / f"{prefix}_contact.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    r, fi = recs[algs[0]], f_int[algs[0]]
    e = fi - r["f_int_d"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for k, arm in enumerate("ab"):
        for j, ax_name in enumerate("xyz"):
            a1.plot(r["t"], e[:, k, j], lw=0.6, label=f"arm {arm} f_{ax_name}")
            a2.plot(r["t"], e[:, k, 3 + j], lw=0.6, label=f"arm {arm} n_{ax_name}")
    a1.set_ylabel("force error [N]")
    a2.set_ylabel("moment error [N m]")
    a2.set_xlabel("t [s]")
    late = r["t"] >= 1.0   # the axes show the run after its first second (the start-up transient is off scale)
    for ax, rows in ((a1, slice(0, 3)), (a2, slice(3, 6))):
        lim = 1.2 * float(np.abs(e[late][:, :, rows]).max()) if late.any() else 1.0
        ax.set_ylim(-lim, lim)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=3)
    fig.suptitle(f"{name}, algorithm {algs[0]}: internal wrench error (truth, 6-D; scale of t >= 1 s)")
    fig.tight_layout()
    files.append(out / f"{prefix}_internal.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for a in algs:
        rr = recs[a]
        a1.plot(rr["t"], 1e3 * np.linalg.norm(rr["box_p"] - rr["box_p_d"], axis=1), lw=0.7, label=f"algorithm {a}")
        a2.plot(rr["t"], ang_err[a], lw=0.7, label=f"algorithm {a}")
    a1.set_ylabel("|p - p_d| [mm]")
    a2.set_ylabel("orientation error [deg]")
    a2.set_xlabel("t [s]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{name}: box pose error (truth)")
    fig.tight_layout()
    files.append(out / f"{prefix}_pose.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for k, ax in enumerate(axes):
        for i in range(r["tau"].shape[2]):
            ax.plot(r["t"], r["tau"][:, k, i], lw=0.6, label=f"joint {i + 1}")
        ax.set_ylabel(f"arm {'ab'[k]} [N m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{name}, algorithm {algs[0]}: joint torques")
    fig.tight_layout()
    files.append(out / f"{prefix}_torques.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files
