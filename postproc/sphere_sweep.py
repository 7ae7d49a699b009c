"""The monomer-monomer alpha against the attraction number C_A (yade_scripts/sphere_sweep.py's CSV).

    python3 -m postproc.sphere_sweep SWEEP.csv [--out alpha_vs_ca.png]

One curve per vdW cutoff and retardation model, alpha (log) against C_A = A_H / (36 pi mu gamma a^3) (log;
docs/dimensionless.md), each point with its limiting-trajectory bound; an open marker where the capture region
reaches the start square's edge (alpha there is eq 11 over the square: the capture cross-section is larger);
the local slope d ln alpha / d ln C_A of each curve in the sidecar.  For comparison, the classical result for
two equal spheres with unretarded attraction and no cutoff: alpha grows as a weak power of C_A (van de Ven &
Mason, Colloid Polym. Sci. 1977, report an exponent of about 0.18) -- a slope, not a line drawn through our
points.  PNG + JSON sidecar (the sweep's sidecar, the points, the slopes).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from engines.outputs import write_sidecar  # noqa: E402

__all__ = ["read_sweep", "local_slopes", "sweep_figure", "main"]


def read_sweep(path: str) -> pd.DataFrame:
    """The finished rows (outcome ok) of a sweep CSV; ValueError naming what is wrong."""
    try:
        df = pd.read_csv(path, float_precision="round_trip")
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read it as a sweep CSV ({exc})") from None
    need = {"attraction", "alpha", "err", "retardation", "vdw_cutoff_m", "outcome", "edge_nodes"}
    if not need <= set(df.columns):
        raise ValueError(f"{path}: not a sphere_sweep.py CSV (missing {sorted(need - set(df.columns))})")
    ok = df[df["outcome"] == "ok"].copy()
    if ok.empty:
        raise ValueError(f"{path}: no finished condition")
    ok["cutoff"] = ok["vdw_cutoff_m"].map(lambda v: "no cutoff" if pd.isna(v) else f"cutoff {v * 1e9:g} nm")
    return ok


def local_slopes(df: pd.DataFrame) -> dict:
    """{curve: [(C_A geometric midpoint, d ln alpha / d ln C_A), ...]} between neighbouring points."""
    out = {}
    for (cut, ret), g in df.groupby(["cutoff", "retardation"]):
        g = g.sort_values("attraction")
        x, y = np.log(g["attraction"].to_numpy()), np.log(g["alpha"].to_numpy())
        out[f"{cut}, {ret}"] = [(float(np.exp((x[k] + x[k + 1]) / 2)), float((y[k + 1] - y[k]) / (x[k + 1] - x[k])))
                                for k in range(len(x) - 1)]
    return out


def sweep_figure(df: pd.DataFrame, png: str, meta: dict) -> str:
    """Write the figure and its sidecar; returns the PNG path."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    styles = {"schenkel-kitchener": "-", "gregory": "--", "none": ":"}
    for (cut, ret), g in df.groupby(["cutoff", "retardation"]):
        g = g.sort_values("attraction")
        color = "tab:blue" if cut.startswith("cutoff") else "tab:red"
        ax.errorbar(g["attraction"], g["alpha"], yerr=g["err"], ls=styles.get(ret, "-"), color=color, lw=1.2,
                    marker="o", ms=4, mfc=color, label=f"{cut}, retardation: {ret}")
        edge = g[g["edge_nodes"] > 0]
        if len(edge):
            ax.plot(edge["attraction"], edge["alpha"], "o", ms=8, mfc="none", mec="k")
    ax.plot([], [], "o", ms=8, mfc="none", mec="k", label="capture reaches the start square's edge")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"attraction number $C_A = A_H / (36\pi\mu\gamma a^3)$")
    ax.set_ylabel(r"collision efficiency $\alpha$ (eq 11)")
    ax.set_title("two equal spheres in simple shear: limiting trajectories", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=130, bbox_inches="tight")
    plt.close(fig)
    points = df[["key", "shear_rate", "vdw_cutoff_m", "retardation", "attraction", "alpha", "err", "edge_nodes",
                 "converged"]].to_dict(orient="records")
    write_sidecar(png, dict(meta, points=points, local_slopes=local_slopes(df),
                            caption="alpha of two equal spheres against C_A, one curve per cutoff and retardation; "
                                    "open markers: the capture region reaches the start square's edge"))
    return png


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python3 -m postproc.sphere_sweep", description=__doc__.splitlines()[0])
    p.add_argument("csv", help="a yade_scripts/sphere_sweep.py CSV")
    p.add_argument("--out", default=None, help="the PNG (default: beside the CSV, .png)")
    args = p.parse_args(argv)
    try:
        df = read_sweep(args.csv)
        side = {}
        if os.path.exists(args.csv + ".json"):
            with open(args.csv + ".json") as fh:
                side = json.load(fh)
    except (ValueError, OSError) as exc:
        print(f"postproc.sphere_sweep: {exc}", file=sys.stderr)
        return 2
    png = args.out or os.path.splitext(args.csv)[0] + ".png"
    sweep_figure(df, png, {"source_csv": os.path.abspath(args.csv), "sweep": side})
    for curve, slopes in local_slopes(df).items():
        print(f"{curve}: local slope d ln alpha / d ln C_A " + ", ".join(f"{s:+.3f}" for _, s in slopes))
    print(f"figure: {png} (+ .json sidecar)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
