"""Figures of an aggregate library (the paper's section 2.2): shape anisotropy and R_g against N.

* ``sa_vs_n.png``: shape anisotropy SA (eq 15) of every aggregate against its size N, with the
  mean per size;
* ``rg_vs_n.png``: radius of gyration R_g/a against N (log-log) with the fractal fit
  N = k_f (R_g/a)^D_f (engines.aggregates.morphology.fit_fractal_dimension);
* ``aggregates.png``: a few aggregates drawn in 3D (sizes spread over the library).

Each PNG has a JSON sidecar with the library's parameters and the figure's data.
No ``yade`` import; matplotlib with the Agg backend.
"""
from __future__ import annotations

import dataclasses
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from engines.aggregates.morphology import fit_fractal_dimension  # noqa: E402
from engines.outputs import write_sidecar  # noqa: E402

__all__ = ["write_figures"]


def write_figures(fig_dir: str, rows, aggs, radius: float, meta: dict, n_draw: int = 4) -> list:
    """SA vs N, R_g vs N with the fractal fit, and a few aggregates in 3D (PNG + JSON sidecar each).

    rows: the library's summary rows (dicts with n, sa, rg_m, file); aggs: its Aggregates in the
    same order; radius a (m); meta: recorded in every sidecar; n_draw: aggregates drawn.
    Returns the PNG paths.
    """
    os.makedirs(fig_dir, exist_ok=True)
    n = np.array([r["n"] for r in rows], dtype=float)
    sa = np.array([r["sa"] for r in rows])
    rg = np.array([r["rg_m"] for r in rows]) / radius
    written = []

    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(n, sa, s=10, alpha=0.5, label="aggregates")
    sizes = np.unique(n)
    ax.plot(sizes, [sa[n == s].mean() for s in sizes], "k-", lw=1, label="mean per N")
    ax.set_xlabel("N (primary particles)")
    ax.set_ylabel("shape anisotropy SA (eq 15)")
    ax.legend()
    written.append(_save(fig, os.path.join(fig_dir, "sa_vs_n.png"),
                         dict(meta, figure="SA vs N", n=n.tolist(), sa=sa.tolist())))

    fit = None
    try:
        fit = fit_fractal_dimension(n, rg * radius, radius=radius)
    except ValueError:
        pass
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(n, rg, "o", ms=3, alpha=0.5, label="aggregates")
    label = "no fit (fewer than two distinct R_g)"
    if fit is not None:
        xs = np.geomspace(max(n.min(), 2), n.max(), 50)
        ax.loglog(xs, (xs / fit.prefactor) ** (1.0 / fit.fractal_dimension), "k-",
                  label=f"N = {fit.prefactor:.3g} (R_g/a)^{fit.fractal_dimension:.3g}")
        label = None
    if label:
        ax.set_title(label)
    ax.set_xlabel("N (primary particles)")
    ax.set_ylabel("R_g / a")
    ax.legend()
    written.append(_save(fig, os.path.join(fig_dir, "rg_vs_n.png"),
                         dict(meta, figure="R_g vs N with fractal fit", n=n.tolist(), rg_over_a=rg.tolist(),
                              fractal_fit=None if fit is None else dataclasses.asdict(fit))))

    # a few aggregates: sizes spread over the library (largest, and evenly below it)
    order = np.argsort(n, kind="stable")
    k = max(1, min(n_draw, len(order)))
    pick = sorted({int(order[int(round(q * (len(order) - 1)))]) for q in np.linspace(0, 1, k + 1)[1:]})
    fig = plt.figure(figsize=(3.2 * len(pick), 3.4))
    u, v = np.mgrid[0:2 * np.pi:12j, 0:np.pi:8j]
    sx, sy, sz = np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)
    drawn = []
    for c, idx in enumerate(pick):
        ax = fig.add_subplot(1, len(pick), c + 1, projection="3d")
        P = np.asarray(aggs[idx].centres) / radius
        for p in P:
            ax.plot_surface(p[0] + sx, p[1] + sy, p[2] + sz, color="tab:blue", linewidth=0, shade=True)
        L = np.abs(P).max() + 1.0
        ax.set_xlim(-L, L)
        ax.set_ylim(-L, L)
        ax.set_zlim(-L, L)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"N = {rows[idx]['n']}, SA = {rows[idx]['sa']:.2f}", fontsize=9)
        ax.set_xlabel("x/a", fontsize=7)
        ax.set_ylabel("y/a", fontsize=7)
        ax.set_zlabel("z/a", fontsize=7)
        ax.tick_params(labelsize=6)
        drawn.append(rows[idx]["file"])
    written.append(_save(fig, os.path.join(fig_dir, "aggregates.png"),
                         dict(meta, figure="aggregates drawn (lengths in a)", files=drawn), dpi=110))
    return written


def _save(fig, path: str, payload: dict, dpi: int = 120) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    write_sidecar(path, payload)
    return path
