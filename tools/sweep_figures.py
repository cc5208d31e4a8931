#!/usr/bin/env python3
"""Figures of a sweep's results: a Parquet file of `make sweep` to PNG.

    tools/sweep_figures.py runs/sweeps/<name>.parquet --x environment.stiffness \
        [--y controller.alpha] [--metric contact_force_steady_error_N] [--out DIR] [--bound alpha]

One figure per algorithm. With --y it is a heatmap of the metric over the (x, y) grid, with the unstable runs
crossed out (the verdict of dualarm_vdc.batch) and the stable region's edge drawn. Without --y, it is the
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



def alpha_bound(k_env: np.ndarray, sets: dict) -> np.ndarray:
    """Eq. (66) at each K_env, from the firmware (the paper scenario's outer loop, with `sets` applied)."""
    from dualarm_vdc import scenario as S
    from dualarm_vdc.lib import load
    v = load("d")
    out = []
    for k in k_env:
        sc = S.load(sets=[f"{a}={b!r}" for a, b in sets.items()] + [f"controller.env_stiffness_max={float(k)!r}"])
        p = S.ctrl_params(v, sc, 1)
        out.append(v.lib.vdc_outer_alpha_bound(v.ffi.addressof(p.outer)))
    return np.array(out)


def ratio_figures(df, a, xc, yc, mc, out, plt) -> int:
    """metric(algorithm) / metric(--ratio-to algorithm) on each grid cell, as a heatmap and a table."""
    if not yc:
        print("sweep_figures: --ratio-to needs --y", file=sys.stderr)
        return 1
    ref = df[df["algorithm"] == a.ratio_to].set_index([xc, yc])[mc]
    for alg, d in df[df["algorithm"] != a.ratio_to].groupby("algorithm"):
        r = d.set_index([xc, yc])[mc] / ref
        xs, ys = np.sort(d[xc].unique()), np.sort(d[yc].unique())
        Z = np.array([[r.get((x, y), np.nan) for x in xs] for y in ys], dtype=float)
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
        print(f"| {a.y} \\ {a.x} | " + " | ".join(f"{x:g}" for x in xs) + " |")
        print("| --- |" + " --- |" * len(xs))
        for i, y in enumerate(ys):
            print(f"| {y:g} | " + " | ".join(f"{Z[i, j]:.2f}" for j in range(len(xs))) + " |")
        print(f"written: {f}")
    return 0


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
            ys = np.sort(d[yc].unique())
            logy = ys.min() > 0 and ys.max() / ys.min() > 20
            Z = np.full((len(ys), len(xs)), np.nan)
            U = np.zeros_like(Z, dtype=bool)
            for _, r in d.iterrows():
                i, j = np.searchsorted(ys, r[yc]), np.searchsorted(xs, r[xc])
                Z[i, j] = r[mc] if r[mc] is not None else np.nan
                U[i, j] = not bool(r["stable"])
            if a.table:   # the metric on the grid, as the figure shows it (* = unstable)
                print(f"algorithm {alg}: {a.metric}")
                print(f"| {a.y} \\ {a.x} | " + " | ".join(f"{x:,.0f}" if x >= 100 else f"{x:g}" for x in xs) + " |")
                print("| --- |" + " --- |" * len(xs))
                for i, y in enumerate(ys):
                    print(f"| {y:g} | " + " | ".join(("-" if np.isnan(Z[i, j]) else f"{Z[i, j]:.3g}") + ("*" if U[i, j] else "")
                                                    for j in range(len(xs))) + " |")
            im = ax.pcolormesh(xs, ys, Z, shading="nearest", cmap="viridis")
            fig.colorbar(im, ax=ax, label=a.metric)
            iy, ix = np.nonzero(U)
            ax.plot(xs[ix], ys[iy], "x", color="red", ms=8, mew=2, label="unstable (batch verdict)")
            if U.any() and (~U).any():
                ax.contour(xs, ys, U.astype(float), levels=[0.5], colors="white", linewidths=1.5)
            if a.bound == "alpha":
                kk = np.geomspace(xs.min(), xs.max(), 60) if logx else np.linspace(xs.min(), xs.max(), 60)
                ax.plot(kk, alpha_bound(kk, fixed), "w--", lw=2, label="Eq. (66)")
            # the measured boundary along y at each x: the largest y stable with every y below it stable
            bnd = []
            bx = alpha_bound(xs, fixed) if a.bound == "alpha" else [None] * len(xs)
            for j, x in enumerate(xs):
                col = U[:, j]
                first = int(np.argmax(col)) if col.any() else None
                bnd.append({"x": float(x), "stable_up_to": float(ys[first - 1]) if first else (None if first == 0 else float(ys[-1])),
                            "first_unstable": float(ys[first]) if first is not None else None,
                            "bound": float(bx[j]) if bx[j] is not None else None,
                            "unstable_below_bound": bool(bx[j] is not None and U[:, j][ys < bx[j]].any())})
            ax.plot([b["x"] for b in bnd if b["stable_up_to"]], [b["stable_up_to"] for b in bnd if b["stable_up_to"]],
                    "s", color="white", mfc="none", ms=9, label="largest stable (all below stable)")
            bf = out / f"boundary_{a.x}_{a.y}_alg{alg}.json"
            bf.write_text(json.dumps({"x": a.x, "y": a.y, "algorithm": int(alg), "rows": bnd}, indent=1) + "\n")
            print(f"| {a.x} | {a.y} stable up to | first unstable |" + (" Eq. (66) | unstable below (66) |" if a.bound else ""))
            print("| --- | --- | --- |" + (" --- | --- |" if a.bound else ""))
            for b in bnd:
                f = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
                print(f"| {b['x']:,.0f} | {f(b['stable_up_to'])} | {f(b['first_unstable'])} |" +
                      (f" {f(b['bound'])} | {'yes' if b['unstable_below_bound'] else 'no'} |" if a.bound else ""))
            written.append(bf)
            ax.set_ylabel(a.y)
            if logy:
                ax.set_yscale("log")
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
