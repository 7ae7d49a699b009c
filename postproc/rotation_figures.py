"""The figures of the rotation runs, numbered as the paper's: Fig 7 the rod-like aggregate, Fig 8 the round one.

* ``fig{7,8}a_omega_x_<label>.png``: omega_x / (gamma/2) against the strain gamma t, every mode
  run (rigid, flexible) overlaid, Jeffery's equivalent spheroid dashed, the sphere's
  omega_x / (gamma/2) = 1 (the paper's dotted line) and the slow threshold drawn;
* ``fig{7,8}b_n1_z_<label>.png``: n1_z, the flow component of the longest principal axis
  (eq 14), against the strain, the band within 20 degrees of the flow shaded;
* ``fig{7,8}c_<label>.png``: a picture of the aggregate as its runs start (matplotlib 3D spheres,
  the axes as in the Fig 2 set-up of postproc/setup_figure.py: flow z across, vorticity x in
  depth, gradient y up), its n1 drawn.

Legends sit outside the axes (never on the data).  Each PNG has a JSON sidecar.  Used by
postproc.rotation (the analysis the rotation study is handed).  No ``yade`` import.
"""
from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from engines.outputs import write_sidecar  # noqa: E402

__all__ = ["FIGURE_NUMBER", "figure_number", "rotation_figures", "aggregate_picture"]

#: the paper's figure of each study aggregate (engines.studies.rotation.TARGETS' labels)
FIGURE_NUMBER = {"rod-like": 7, "round": 8}
_STYLE = {"rigid": dict(color="C0", lw=1.4), "flexible": dict(color="C3", lw=1.0, alpha=0.85)}


def figure_number(label: str) -> int:
    """7 for the rod-like aggregate, 8 for the round one (ValueError for another label)."""
    if label not in FIGURE_NUMBER:
        raise ValueError(f"no paper figure for the aggregate {label!r} (known: {sorted(FIGURE_NUMBER)})")
    return FIGURE_NUMBER[label]


def _save(fig, png: str, params: dict) -> str:
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=130, bbox_inches="tight")
    plt.close(fig)
    write_sidecar(png, params)
    return png


def rotation_figures(agg: dict, tables: dict, rate: float, out_dir: str, meta: dict, jeffery_orbit,
                     theta0: float = 0.0, note: str = "", align_deg: float = 20.0, slow: float = 0.5) -> list:
    """Panels a (omega_x / (gamma/2)) and b (n1_z) of the aggregate's figure (module doc), every mode
    in ``tables`` ({mode: DataFrame with t_s, omega_x, n1_z}) overlaid, ``jeffery_orbit(strain, r,
    theta0) -> (n1_z, omega_x / (gamma/2))`` dashed from the aggregate's start angle theta0 (radians).
    ``agg``: label, n, sa, aspect_ratio.  Returns the two PNG paths (sidecars beside them)."""
    no, r = figure_number(agg["label"]), agg["aspect_ratio"]
    g_max = max(float(t["t_s"].iloc[-1]) * rate for t in tables.values())
    gj = np.linspace(0.0, g_max, 2000)
    nz_j, om_j = jeffery_orbit(gj, r, theta0)
    title = f"{agg['label']}: N = {agg['n']}, S.A. = {agg['sa']:.2f}" + (f" ({note})" if note else "")
    written = []
    for panel, column, ylabel, jeff in (("a", "omega_x", r"$\omega_x / (\dot\gamma/2)$", om_j),
                                        ("b", "n1_z", r"$n_{1,z}$", nz_j)):
        fig, ax = plt.subplots(figsize=(7.4, 3.4))
        for mode, t in tables.items():
            y = t[column].to_numpy(dtype=float)
            if column == "omega_x":
                y = y / (rate / 2)
            ax.plot(t["t_s"].to_numpy(dtype=float) * rate, y, label=mode, **_STYLE.get(mode, {}))
        if column == "omega_x":
            ax.axhline(1.0, color="k", ls=":", lw=1.0, label=r"sphere: $\omega_x = \dot\gamma/2$")
            ax.axhline(slow, color="0.6", ls="-.", lw=0.7, label=f"slow: below {slow:g}")
        else:
            first = next(iter(tables.values()))["n1_z"].to_numpy(dtype=float)
            jeff = jeff * (np.sign(first[0]) * np.sign(np.cos(theta0)) or 1.0)   # n1 is an axis: match the sign
            c = np.cos(np.radians(align_deg))
            ax.axhspan(c, 1.0, color="0.9", zorder=0)
            ax.axhspan(-1.0, -c, color="0.9", zorder=0, label=f"within {align_deg:g} deg of the flow")
        ax.plot(gj, jeff, "k--", lw=0.8, label=f"Jeffery spheroid r = {r:.2f}")
        ax.set_xlabel(r"strain $\dot\gamma t$")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Fig {no}{panel}. {title}", fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        png = os.path.join(out_dir, f"fig{no}{panel}_{column}_{agg['label']}.png")
        written.append(_save(fig, png, dict(meta, figure=f"Fig {no}{panel}: {column} against strain",
                                            aggregate=agg, theta0_rad=theta0, modes=list(tables))))
    return written


def aggregate_picture(agg: dict, centres, radius: float, out_dir: str, meta: dict, n1=None) -> str:
    """Panel c: the aggregate's spheres (``centres`` (N, 3) m, primary ``radius`` m, as its runs start)
    in 3D, lengths in units of a, and its longest axis ``n1`` through the centre of mass (if given).
    ``agg``: label, n, sa.  Returns the PNG path (sidecar beside it)."""
    no = figure_number(agg["label"])
    x = (np.asarray(centres, dtype=float) - np.asarray(centres, dtype=float).mean(axis=0)) / radius
    fig = plt.figure(figsize=(5.6, 4.6))
    ax = fig.add_axes((0.0, 0.0, 0.8, 0.92), projection="3d")        # room on the right for the y label
    u, v = np.mgrid[0:2 * np.pi:18j, 0:np.pi:10j]
    for c in x:                               # world (x, y, z) -> the plot's (z, x, y), as in Fig 2
        ax.plot_surface(c[2] + np.cos(v), c[0] + np.cos(u) * np.sin(v), c[1] + np.sin(u) * np.sin(v),
                        color="C0" if no == 7 else "C1", linewidth=0, shade=True, alpha=0.95)
    ext = float(np.abs(x).max()) + 1.5
    if n1 is not None:
        d = np.asarray(n1, dtype=float) * ext
        ax.plot([-d[2], d[2]], [-d[0], d[0]], [-d[1], d[1]], "k--", lw=1.0, label="longest axis $n_1$")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 1.02))
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-ext, ext)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("z / a (flow)")
    ax.set_ylabel("x / a (vorticity)")
    ax.set_zlabel("y / a (gradient)", labelpad=2)
    ax.view_init(elev=15, azim=-60)
    ax.set_title(f"Fig {no}c. {agg['label']} aggregate: N = {agg['n']}, S.A. = {agg['sa']:.2f}", fontsize=9)
    png = os.path.join(out_dir, f"fig{no}c_{agg['label']}.png")
    return _save(fig, png, dict(meta, figure=f"Fig {no}c: the {agg['label']} aggregate as its runs start",
                                aggregate=agg, centres_over_a=x, n1=None if n1 is None else list(map(float, n1)),
                                units="lengths in units of the primary radius a; x vorticity, y gradient, z flow"))
