"""Fig 4b's start-distance study: the monomer's deflection against y0 when it starts 5, 20 or 100
(R_i + R_j) upstream, from the far-field two-sphere relative motion, beside the far-field asymptote.

Two equal force- and torque-free spheres (radius a) in the paper's shear u = gamma y e_z (eq 1) move
relative to each other as (Batchelor & Green 1972, J. Fluid Mech. 56, 375, eq 2.4 and sec 5)

    dr/dt = Omega x r + E.r - [A(s) r r / s^2 + B(s) (I - r r / s^2)] . E.r,   s = |r| / a,

with the far-field mobility functions A(s) = 5/s^3 - 8/s^5 + 25/s^6 and B(s) = 16/(3 s^5) (the
terms through s^-6 that engines/hydrodynamics/farfield.py reproduces; valid for s >> 2, in
practice s >= 4: y0 >= 2 a beyond the grazing runs).  A monomer released at x0 = 0, height y0,
z0 = -L stays in x = 0; its height rises to a maximum at z = 0 (the motion is symmetric in z), so
the deflection max(y) - y0 is the rise from z = -L to z = 0 (:func:`deflection`, an integration in z).

To first order in A = 5/s^3 (B and the 1/s^5 terms dropped) the rise is

    max(y) - y0 = (5/3) a^3 y0 [1/y0^3 - 1/(y0^2 + L^2)^(3/2)]          (:func:`first_order_deflection`)

which tends to the far-field asymptote (5/3) a^3 / y0^2 (exponent -2) for a start far upstream
(L >> y0), and falls off faster for a start close by: from L = 5 (R_i + R_j) = 10 a the local slope
d ln(max y - y0) / d ln y0 at y0 = 5 (R_i + R_j) is about -2.8.  The paper's Fig 4b exponent, -2.7,
is what its 5 (R_i + R_j) start gives over its window; the physical exponent is -2.

Units: r, y0, L and the deflection in units of a; the figure's y0 in units of R_i + R_j = 2 a (two
monomers).  Cheap (no YADE): a few hundred ODE solves.  Pure numpy/scipy/matplotlib.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

__all__ = ["START_DISTANCES", "far_field_a", "far_field_b", "relative_velocity", "deflection",
           "first_order_deflection", "asymptote", "deflection_curves", "local_slopes", "start_distance_study",
           "start_distance_figure"]

#: start distances upstream of the study, units of R_i + R_j (the paper's set-up: 5)
START_DISTANCES = (5.0, 20.0, 100.0)
#: y0 of the study's curves, units of R_i + R_j (the demo's x0 = 0 runs span 1.2-6)
Y0_GRID = tuple(np.geomspace(1.0, 10.0, 25))
#: R_i + R_j of two monomers, units of a
R_SUM_A = 2.0


def far_field_a(s):
    """A(s) = 5/s^3 - 8/s^5 + 25/s^6 (Batchelor & Green 1972; s = r/a, equal spheres)."""
    s = np.asarray(s, float)
    return 5.0 / s ** 3 - 8.0 / s ** 5 + 25.0 / s ** 6


def far_field_b(s):
    """B(s) = 16/(3 s^5) (Batchelor & Green 1972, leading far-field term; s = r/a)."""
    return 16.0 / (3.0 * np.asarray(s, float) ** 5)


def relative_velocity(r, a_fn=far_field_a, b_fn=far_field_b) -> np.ndarray:
    """dr/dt of j relative to i (module doc) at r = (x, y, z) (units of a; gamma = 1), shape (..., 3)."""
    r = np.asarray(r, float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    s2 = x * x + y * y + z * z
    s = np.sqrt(s2)
    er = np.stack([np.zeros_like(x), 0.5 * z, 0.5 * y], axis=-1)           # E.r, E_yz = E_zy = 1/2
    u = np.stack([np.zeros_like(x), np.zeros_like(x), y], axis=-1)         # Omega x r + E.r = y e_z
    radial = (y * z / s2)[..., None] * r                                   # (r r / s^2) . E.r
    return u - a_fn(s)[..., None] * radial - b_fn(s)[..., None] * (er - radial)


def deflection(y0_a: float, start_a: float, a_fn=far_field_a, b_fn=far_field_b, rtol: float = 1e-10) -> float:
    """max(y) - y0 (units of a) of a monomer released at x0 = 0, y0 = ``y0_a``, z0 = -``start_a`` (units of
    a): dy/dz = v_y / v_z integrated from z0 to 0 (module doc)."""
    if not (y0_a > 0 and start_a > 0):
        raise ValueError(f"y0 and the start distance must be > 0, got {y0_a}, {start_a}")

    def rhs(z, y):
        v = relative_velocity(np.array([0.0, y[0], z]), a_fn, b_fn)
        return [v[1] / v[2]]
    sol = solve_ivp(rhs, (-float(start_a), 0.0), [float(y0_a)], rtol=rtol, atol=1e-14 * y0_a, method="DOP853")
    return float(sol.y[0, -1] - y0_a)


def first_order_deflection(y0_a, start_a):
    """The first-order rise (module doc): (5/3) y0 [y0^-3 - (y0^2 + L^2)^-3/2], units of a."""
    y, L = np.asarray(y0_a, float), np.asarray(start_a, float)
    return 5.0 / 3.0 * y * (y ** -3 - (y * y + L * L) ** -1.5)


def asymptote(y0_a):
    """The far-field asymptote (5/3) a^3 / y0^2 of a start far upstream, units of a."""
    return 5.0 / 3.0 / np.asarray(y0_a, float) ** 2


def deflection_curves(starts: Sequence[float] = START_DISTANCES, y0: Sequence[float] = Y0_GRID) -> pd.DataFrame:
    """The deflection for each start distance and y0 (both units of R_i + R_j): columns start_R, y0,
    deflection_a, asymptote_a."""
    rows = [{"start_R": float(L), "y0": float(y), "deflection_a": deflection(R_SUM_A * y, R_SUM_A * L),
             "asymptote_a": float(asymptote(R_SUM_A * y))} for L in starts for y in y0]
    return pd.DataFrame(rows)


def local_slopes(curves: pd.DataFrame) -> pd.DataFrame:
    """d ln(deflection) / d ln y0 per start distance (secants at the geometric midpoints): start_R, y0, slope."""
    out = []
    for L, d in curves.groupby("start_R", sort=True):
        d = d.sort_values("y0")
        ly, ld = np.log(d["y0"].to_numpy()), np.log(d["deflection_a"].to_numpy())
        out.append(pd.DataFrame({"start_R": L, "y0": np.exp(0.5 * (ly[1:] + ly[:-1])),
                                 "slope": np.diff(ld) / np.diff(ly)}))
    return pd.concat(out, ignore_index=True)


def start_distance_study(window=(2.0, 6.0), starts: Sequence[float] = START_DISTANCES) -> dict:
    """The numbers of the study: per start distance the secant slope between the ends of ``window`` (y0,
    units of R_i + R_j; placed at their geometric mean ``y0_mid``), the range of the local slope over it and
    the slope at its far end, and the asymptote's exponent (-2)."""
    curves = deflection_curves(starts)
    sl = local_slopes(curves)
    per = {}
    for L, d in sl.groupby("start_R", sort=True):
        w = d[(d["y0"] >= window[0]) & (d["y0"] <= window[1])]
        d_lo, d_hi = (deflection(R_SUM_A * y, R_SUM_A * L) for y in window)
        per[f"{L:g}"] = {"start_R": float(L), "secant_slope": float(math.log(d_hi / d_lo) / math.log(window[1] / window[0])),
                         "y0_mid": float(math.sqrt(window[0] * window[1])), "slope_min": float(w["slope"].min()),
                         "slope_max": float(w["slope"].max()), "slope_at_window_end": float(w["slope"].iloc[-1]),
                         "y0_at_window_end": float(w["y0"].iloc[-1])}
    return {"window": list(window), "window_units": "R_i + R_j", "starts_R": [float(s) for s in starts],
            "asymptote": "(5/3) a^3 / y0^2", "asymptote_exponent": -2.0, "per_start": per,
            "curves": curves, "slopes": sl,
            "model": "far-field two-sphere relative motion (Batchelor & Green 1972): A = 5/s^3 - 8/s^5 + 25/s^6, "
                     "B = 16/(3 s^5); x0 = 0, integrated in z from -start to 0"}


def start_distance_figure(png: str, study: Optional[dict] = None, demo: Optional[pd.DataFrame] = None,
                          paper_exponent: float = -2.7, meta: Optional[dict] = None, dpi: int = 130):
    """The study as a figure: deflection (units of a) against y0 (units of R_i + R_j) for each start distance
    with the asymptote (top) and their local slopes with the paper's -2.7 and the asymptote's -2 as
    horizontal lines (bottom); ``demo``: the demo's x0 = 0 runs (postproc.figures.deflection_table columns y0,
    deflection_a) drawn as points (the paper's line is not drawn through them)."""
    import matplotlib.pyplot as plt

    from engines.outputs import plain

    from .figures import local_slope, save_figure
    st = study or start_distance_study()
    curves, sl = st["curves"], st["slopes"]
    fig, (ax, axs) = plt.subplots(2, 1, figsize=(5.2, 6.4), sharex=True, gridspec_kw={"height_ratios": (3, 2)})
    for k, (L, d) in enumerate(curves.groupby("start_R", sort=True)):
        ax.loglog(d["y0"], d["deflection_a"], "-", color=f"C{k}", label=f"start {L:g} $(R_i + R_j)$ upstream")
        s = sl[sl["start_R"] == L]
        axs.semilogx(s["y0"], s["slope"], "-", color=f"C{k}")
    d0 = curves[curves["start_R"] == curves["start_R"].max()]
    ax.loglog(d0["y0"], d0["asymptote_a"], "k--", lw=1, label=r"asymptote $(5/3)\,a^3/y_0^2$")
    if demo is not None and len(demo):
        ax.loglog(demo["y0"], demo["deflection_a"], "ko", mfc="none", ms=4, label="our x0 = 0 runs (full SD, 5 R)")
        ds = local_slope(demo["y0"], demo["deflection_a"])
        axs.semilogx(ds["y0"], ds["slope"], "ko", mfc="none", ms=4)
    axs.axhline(paper_exponent, color="r", ls=":", lw=1, label=f"paper: {paper_exponent:g}")
    axs.axhline(-2.0, color="k", ls="--", lw=1, label="asymptote: -2")
    axs.axvspan(*st["window"], color="0.92", zorder=0)
    ax.set_ylabel(r"$(\max\, y - y_0) / a$")
    ax.set_title("Fig 4b: the deflection depends on the start distance", fontsize=9)
    axs.set_xlabel(r"$y_0 / (R_i + R_j)$ ($x_0 = 0$)")
    axs.set_ylabel(r"$d \ln(\max y - y_0) / d \ln y_0$")
    ax.legend(fontsize=7, loc="lower left")
    axs.legend(fontsize=7, loc="lower left")
    params = dict(meta or {}, figure="Fig 4b start-distance study", model=st["model"], window=st["window"],
                  starts_R=st["starts_R"], per_start=st["per_start"], asymptote=st["asymptote"],
                  curves=[plain(r) for r in curves.to_dict("records")],
                  slopes=[plain(r) for r in sl.to_dict("records")], paper_exponent=paper_exponent,
                  demo_points=0 if demo is None else int(len(demo)))
    return save_figure(fig, png, params, dpi)
