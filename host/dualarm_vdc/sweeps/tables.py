"""The studies' tables from a sweep's results (a DataFrame of `make sweep`'s Parquet): a metric over a grid,
the measured stability boundary against Eq. (66), one algorithm's metric over another's, and the Monte
Carlo's findings and distributions. `tools/sweep_figures.py` and `tools/monte_carlo_report.py` print them,
and `tools/doc_figures.py` renders `docs/findings.md`'s tables with them from the kept results."""
from __future__ import annotations

import numpy as np


def col(key: str) -> str:
    """The results' column of a swept scenario key."""
    return f"set.{key}"


def where(df, fixed: dict):
    """The rows whose swept keys have the given values (float keys compared with isclose)."""
    for k, v in fixed.items():
        df = df[np.isclose(df[col(k)], float(v))]
    return df


def grid(d, xc: str, yc: str, mc: str):
    """One algorithm's metric on the (x, y) grid: xs, ys, Z[y, x] (NaN: no value) and U[y, x] (unstable)."""
    xs, ys = np.sort(d[xc].unique()), np.sort(d[yc].unique())
    Z = np.full((len(ys), len(xs)), np.nan)
    U = np.zeros_like(Z, dtype=bool)
    for _, r in d.iterrows():
        i, j = np.searchsorted(ys, r[yc]), np.searchsorted(xs, r[xc])
        Z[i, j] = r[mc] if r[mc] is not None else np.nan
        U[i, j] = not bool(r["stable"])
    return xs, ys, Z, U


def _x(x: float) -> str:
    return f"{x:,.0f}" if x >= 100 else f"{x:g}"


def grid_md(d, x: str, y: str, metric: str) -> str:
    """The metric on the grid as a markdown table (* = an unstable run), one algorithm's rows in d."""
    xs, ys, Z, U = grid(d, col(x), col(y), metric)
    lines = [f"| {y} \\ {x} | " + " | ".join(_x(v) for v in xs) + " |", "| --- |" + " --- |" * len(xs)]
    for i, yv in enumerate(ys):
        lines.append(f"| {yv:g} | " + " | ".join(("-" if np.isnan(Z[i, j]) else f"{Z[i, j]:.3g}") +
                                                 ("*" if U[i, j] else "") for j in range(len(xs))) + " |")
    return "\n".join(lines) + "\n"


def alpha_bound(k_env, sets: dict) -> np.ndarray:
    """Eq. (66) at each K_env, from the firmware (the paper scenario's outer loop, with `sets` applied)."""
    from ..core.lib import load
    from ..model import scenario as S
    v = load("d")
    out = []
    for k in k_env:
        sc = S.load(sets=[f"{a}={b!r}" for a, b in sets.items()] + [f"controller.env_stiffness_max={float(k)!r}"])
        p = S.ctrl_params(v, sc, 1)
        out.append(v.lib.vdc_outer_alpha_bound(v.ffi.addressof(p.outer)))
    return np.array(out)


def boundary(d, x: str, y: str, bound=None) -> list[dict]:
    """The measured boundary along y at each x of one algorithm's grid: the largest y stable with every y
    below it stable, the first unstable y, and with bound (the values of a bound at each x) whether a run
    below the bound was unstable."""
    xs, ys, _, U = grid(d, col(x), col(y), "stable")
    bx = [None] * len(xs) if bound is None else list(bound)
    rows = []
    for j, xv in enumerate(xs):
        c = U[:, j]
        first = int(np.argmax(c)) if c.any() else None
        rows.append({"x": float(xv),
                     "stable_up_to": float(ys[first - 1]) if first else (None if first == 0 else float(ys[-1])),
                     "first_unstable": float(ys[first]) if first is not None else None,
                     "bound": float(bx[j]) if bx[j] is not None else None,
                     "unstable_below_bound": bool(bx[j] is not None and c[ys < bx[j]].any())})
    return rows


def boundary_md(rows: list[dict], x: str, y: str) -> str:
    """The boundary rows as a markdown table (with Eq. (66)'s columns when the rows carry a bound)."""
    with_bound = any(r["bound"] is not None for r in rows)

    def f(v):
        return "-" if v is None else f"{v:.4g}"
    lines = [f"| {x} | {y} stable up to | first unstable |" + (" Eq. (66) | unstable below (66) |" if with_bound else ""),
             "| --- | --- | --- |" + (" --- | --- |" if with_bound else "")]
    for r in rows:
        lines.append(f"| {r['x']:,.0f} | {f(r['stable_up_to'])} | {f(r['first_unstable'])} |" +
                     (f" {f(r['bound'])} | {'yes' if r['unstable_below_bound'] else 'no'} |" if with_bound else ""))
    return "\n".join(lines) + "\n"


def ratio_grid(df, x: str, y: str, metric: str, alg: int, ref: int):
    """metric(alg) / metric(ref) on each cell of the (x, y) grid: xs, ys, Z[y, x]."""
    xc, yc = col(x), col(y)
    r_ref = df[df["algorithm"] == ref].set_index([xc, yc])[metric]
    d = df[df["algorithm"] == alg]
    r = d.set_index([xc, yc])[metric] / r_ref
    xs, ys = np.sort(d[xc].unique()), np.sort(d[yc].unique())
    Z = np.array([[r.get((xv, yv), np.nan) for xv in xs] for yv in ys], dtype=float)
    return xs, ys, Z


def ratio_md(df, x: str, y: str, metric: str, alg: int, ref: int, y_label: str | None = None,
             x_label: str | None = None) -> str:
    xs, ys, Z = ratio_grid(df, x, y, metric, alg, ref)
    lines = [f"| {y_label or y} \\ {x_label or x} | " + " | ".join(f"{v:g}" for v in xs) + " |", "| --- |" + " --- |" * len(xs)]
    for i, yv in enumerate(ys):
        lines.append(f"| {yv:g} | " + " | ".join(f"{Z[i, j]:.2f}" for j in range(len(xs))) + " |")
    return "\n".join(lines) + "\n"


# ---- the Monte Carlo: each sample's four runs judged by the bounds of the tests of the paper's findings
FINDINGS = {
    "F1": ("algorithm 1's ripple < 0.5 x algorithm 2's",
           lambda m: m[1]["contact_force_ripple_N"] < 0.5 * m[2]["contact_force_ripple_N"]),
    "F2": ("algorithm 3's steady error >= algorithm 1's + 0.3 N",
           lambda m: m[3]["contact_force_steady_error_N"] >= m[1]["contact_force_steady_error_N"] + 0.3),
    "F3": ("algorithm 4's internal-force RMS error >= 1.2 x algorithm 1's",
           lambda m: m[4]["internal_force_rms_error_contact_N"] >= 1.2 * m[1]["internal_force_rms_error_contact_N"]),
    "F4": ("algorithm 1's internal-force error <= 0.5 N after 1 s",
           lambda m: m[1]["internal_force_max_error_N"] <= 0.5),
    "F5": ("algorithm 1: free-motion RMS < 5 mm and contact Y deviation < -2 mm",
           lambda m: m[1]["object_position_rmse_m_free"] < 5e-3 and m[1]["object_y_deviation_contact_m"] < -2e-3),
}
MC_METRICS = ["contact_force_rmse_N", "contact_force_ripple_N", "contact_force_steady_error_N",
              "contact_force_overshoot_N", "contact_losses", "internal_force_max_error_N",
              "internal_force_rms_error_contact_N", "object_position_rmse_m_free", "object_y_deviation_contact_m",
              "max_abs_joint_torque_Nm"]


def monte_carlo(df) -> dict:
    """The findings' fractions over the samples judged on their four runs (a sample without all four, or with
    a refused one, is counted apart), each metric's distribution per algorithm, the unstable runs per
    algorithm (unstable runs stay in: algorithm 2 is the paper's vibrating case, which F1 is about)."""
    sets = sorted(c for c in df.columns if c.startswith("set."))
    per_sample, apart = [], 0
    for _, g in df.groupby(sets, sort=True):
        if sorted(g["algorithm"]) != [1, 2, 3, 4] or g["error"].notna().any():
            apart += 1
            continue
        per_sample.append({int(r["algorithm"]): {m: r[m] for m in MC_METRICS} for _, r in g.iterrows()})
    frac = {}
    for f, (text, test) in FINDINGS.items():
        held = sum(1 for m in per_sample if test(m))
        frac[f] = {"finding": text, "held": held, "samples": len(per_sample),
                   "fraction": held / len(per_sample) if per_sample else None}
    dist = {}
    for alg in (1, 2, 3, 4):
        d = df[df["algorithm"] == alg]
        dist[alg] = {}
        for m in MC_METRICS:
            x = d[m].dropna().to_numpy(dtype=float)
            if x.size:
                q = np.percentile(x, [5, 50, 95])
                dist[alg][m] = {"p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
                                "min": float(x.min()), "max": float(x.max()), "n": int(x.size)}
    unstable = {int(a): int((~g["stable"].astype(bool)).sum()) for a, g in df.groupby("algorithm")}
    return {"runs": int(len(df)), "samples_judged": len(per_sample), "samples_apart": apart,
            "unstable_runs_by_algorithm": unstable, "findings": frac, "distributions": dist}


def findings_md(r: dict) -> str:
    lines = ["| finding | held in | fraction |", "| --- | --- | --- |"]
    for f, v in r["findings"].items():
        frac = "-" if v["fraction"] is None else f"{v['fraction']:.1%}"
        lines.append(f"| {f}: {v['finding']} | {v['held']} of {v['samples']} | {frac} |")
    return "\n".join(lines) + "\n"
