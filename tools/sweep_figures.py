#!/usr/bin/env python3
"""Figures of a sweep's results: a Parquet file of `make sweep` to PNG.

    tools/sweep_figures.py runs/sweeps/<name>.parquet --x environment.stiffness \
        [--y controller.alpha] [--metric contact_force_steady_error_N] [--out DIR] [--bound alpha]

One figure per algorithm. With --y it is a heatmap of the metric over the (x, y) grid, with the unstable runs
crossed out (the verdict of dualarm_vdc.sweeps.batch) and the stable region's edge drawn. Without --y, it is the
metric against x, with the unstable runs marked. `--bound alpha` overlays the Routh bound of Eq. (66) on the
y axis (y must be controller.alpha and x environment.stiffness): alpha_max(K_env) from the firmware's own
vdc_outer_alpha_bound, with the scenario's H_o, K_o, beta, d0 and dt. A key of the grid that the figure does
not show must be fixed by --where KEY=VALUE. A heatmap also writes boundary_<x>_<y>_alg<N>.json and prints
it as a table: at each x, the largest y whose run and every run below it were stable, the first unstable y,
and (with --bound alpha) Eq. (66) and whether any run below it was unstable. --ratio-to ALG draws, for each
other algorithm, its metric divided by ALG's on every cell, and prints the table.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from dualarm_vdc.sweeps import tables as T

alpha_bound = T.alpha_bound   # Eq. (66) at each K_env, from the firmware



def ratio_figures(df, a, xc, yc, mc, out, plt) -> int:
    """metric(algorithm) / metric(--ratio-to algorithm) on each grid cell, as a heatmap and a table."""
    if not yc:
        print("sweep_figures: --ratio-to needs --y", file=sys.stderr)
        return 1
    for alg in sorted(set(df["algorithm"]) - {a.ratio_to}):
        xs, ys, Z = T.ratio_grid(df, a.x, a.y, mc, alg, a.ratio_to)
        fig, ax = plt.subplots(figsize=(7, 5))
        im = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="RdBu_r", vmin=0.0, vmax=2.0)
        fig.colorbar(im, ax=ax, label=f"{a.metric}: algorithm {alg} / algorithm {a.ratio_to}")
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                ax.text(x, y, f"{Z[i, j]:.2f}", ha="center", va="center", fontsize=8)
        ax.set_xlabel(a.x)
        ax.set_ylabel(a.y)
        ax.set_title(f"{a.metric}: algorithm {alg} / {a.ratio_to}")
        fig.tight_layout()
        f = out / f"ratio_{a.metric}_{a.x}_{a.y}_alg{alg}_to_{a.ratio_to}.png"
        fig.savefig(f, dpi=110)
        plt.close(fig)
        print(T.ratio_md(df, a.x, a.y, mc, alg, a.ratio_to), end="")
        print(f"written: {f}")
    return 0


def heatmap(fig, ax, d, a, xc: str, yc: str, mc: str, xs, logx: bool, fixed: dict, out: pathlib.Path,
            alg) -> pathlib.Path:
    """One algorithm's metric over the (x, y) grid, its unstable cells crossed out, the measured stable
    boundary along y at each x (written as JSON beside the figures, and printed as a table) and, with --bound
    alpha, Eq. (66). Returns the boundary's JSON."""
    xs, ys, Z, U = T.grid(d, xc, yc, mc)
    logy = ys.min() > 0 and ys.max() / ys.min() > 20
    if a.table:   # the metric on the grid, as the figure shows it (* = unstable)
        print(f"algorithm {alg}: {a.metric}")
        print(T.grid_md(d, a.x, a.y, mc), end="")
    im = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label=a.metric)
    iy, ix = np.nonzero(U)
    ax.plot(xs[ix], ys[iy], "x", color="red", ms=8, mew=2, label="unstable (batch verdict)")
    if U.any() and (~U).any():
        ax.contour(xs, ys, U.astype(float), levels=[0.5], colors="white", linewidths=1.5)
    if a.bound == "alpha":
        kk = np.geomspace(xs.min(), xs.max(), 60) if logx else np.linspace(xs.min(), xs.max(), 60)
        ax.plot(kk, T.alpha_bound(kk, fixed), "w--", lw=2, label="Eq. (66)")
    bnd = T.boundary(d, a.x, a.y, T.alpha_bound(xs, fixed) if a.bound == "alpha" else None)
    ax.plot([b["x"] for b in bnd if b["stable_up_to"]], [b["stable_up_to"] for b in bnd if b["stable_up_to"]],
            "s", color="white", mfc="none", ms=9, label="largest stable (all below stable)")
    bf = out / f"boundary_{a.x}_{a.y}_alg{alg}.json"
    bf.write_text(json.dumps({"x": a.x, "y": a.y, "algorithm": int(alg), "rows": bnd}, indent=1) + "\n")
    print(T.boundary_md(bnd, a.x, a.y), end="")
    ax.set_ylabel(a.y)
    if logy:
        ax.set_yscale("log")
    return bf


def main(argv=None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--x", required=True, help="a scenario key of the sweep (its column is set.<key>)")
    ap.add_argument("--y", default=None)
    ap.add_argument("--metric", default="contact_force_steady_error_N", help="a metric of metrics.json")
    ap.add_argument("--where", action="append", default=[], metavar="KEY=VALUE", help="fix another swept key")
    ap.add_argument("--bound", choices=("alpha",), default=None)
    ap.add_argument("--table", action="store_true", help="heatmap: also print the metric's grid as a table")
    ap.add_argument("--ratio-to", type=int, default=None, metavar="ALG",
                    help="plot each other algorithm's metric divided by this algorithm's, cell by cell")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    path = pathlib.Path(a.results)
    df = pd.read_parquet(path)
    out = pathlib.Path(a.out) if a.out else path.parent / "figures"
    out.mkdir(parents=True, exist_ok=True)
    xc, yc, mc = f"set.{a.x}", f"set.{a.y}" if a.y else None, a.metric
    for c in [xc, mc] + ([yc] if yc else []):
        if c not in df.columns:
            print(f"sweep_figures: no column {c} in {path} (columns: {', '.join(df.columns)})", file=sys.stderr)
            return 1
    fixed = {}
    for w in a.where:
        k, v = w.split("=", 1)
        fixed[k] = float(v)
        df = df[np.isclose(df[f"set.{k}"], float(v))]
    shown = {xc, yc}
    for c in df.columns:
        if c.startswith("set.") and c not in shown and df[c].nunique() > 1:
            print(f"sweep_figures: {c} varies too; fix it with --where {c[4:]}=VALUE", file=sys.stderr)
            return 1
    written = []
    if a.ratio_to is not None:
        return ratio_figures(df, a, xc, yc, mc, out, plt)
    for alg, d in df.groupby("algorithm"):
        fig, ax = plt.subplots(figsize=(7, 5))
        xs = np.sort(d[xc].unique())
        logx = xs.min() > 0 and xs.max() / xs.min() > 20
        if yc:
            written.append(heatmap(fig, ax, d, a, xc, yc, mc, xs, logx, fixed, out, alg))
        else:
            d = d.sort_values(xc)
            ax.plot(d[xc], d[mc], "o-", label=a.metric)
            bad = d[~d["stable"].astype(bool)]
            ax.plot(bad[xc], bad[mc], "x", color="red", ms=9, mew=2, label="unstable (batch verdict)")
            ax.set_ylabel(a.metric)
        if logx:
            ax.set_xscale("log")
        ax.set_xlabel(a.x)
        ax.set_title(f"{path.parent.name}: algorithm {alg}, {len(d)} runs, {int(d['stable'].sum())} stable")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        f = out / f"{a.metric}_{a.x}{'_' + a.y if a.y else ''}_alg{alg}.png"
        fig.savefig(f, dpi=110)
        plt.close(fig)
        written.append(f)
    for f in written:
        print(f"written: {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
