"""The population balance's figure and the record of its run (``docs/pbe.md``).

:func:`growth_figure`: (a) the number-average size M1/M0 (solid) and the mass-average size M2/M1
(dashed) against gamma t for each kernel, each curve ending where its run stopped (a cross: 0.1 % of
the mass reached the grid's top, the model's end) and a dotted vertical line at the finite grid's gel
time; the sizes beyond the data (the largest aggregate the alpha table and the radius law were built
on) shaded, with a line at that size; the Monte Carlo of the same kernel as points where given.
(b) the mass distribution x N(x) / (N_0 d ln x) (the fraction of the mass per unit of ln x) at each curve's last time, the same sizes shaded.
:func:`summary`: the JSON record of a run (also the CSV's sidecar of the command line): radius_law
(r1_over_a = 1), size_grid, mass_retained and extrapolated per curve, gel times, the curves.
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Optional, Sequence

import numpy as np

from engines.outputs import write_sidecar

from . import pbe_kernel as pk
from . import pbe_sectional as ps

__all__ = ["summary", "time_ratios", "growth_figure", "CAPTION"]

CAPTION = ("Sectional population balance (fixed pivot, geometric grid), shear kernel beta = alpha (4/3) gamma "
           "(R_i + R_j)^3 with R_1 = a and R_out(n) fitted for n >= 2: (a) number-average (solid) and mass-average "
           "(dashed) size against gamma t, each run ending (x) where 0.1 % of the mass reached the grid's top; dotted: "
           "the grid's gel time; shaded: sizes beyond the data (extrapolated kernel); (b) mass distribution at each "
           "curve's last time")


def time_ratios(curves: dict, targets: Sequence[float]) -> dict:
    """How much later each curve reaches the number-average sizes ``targets`` than the first curve (None:
    not reached by one of them)."""
    def when(c, m):
        return ps.time_to_mean_size(c.sol.t, c.sol.mean_size, m)
    labels = list(curves)
    ref = {m: when(curves[labels[0]], m) for m in targets}
    out = {}
    for lab in labels:
        out[lab] = {}
        for m in targets:
            t = when(curves[lab], m)
            out[lab][str(m)] = t / ref[m] if math.isfinite(t) and math.isfinite(ref[m]) and ref[m] > 0 else None
    return out


def summary(params, law: pk.RadiusLaw, curves: dict, targets: Sequence[float] = (1.05, 1.1, 1.2)) -> dict:
    """The record of a run (module doc); ``params``: ``pbe.GrowthParams``, ``curves``: label -> ``pbe.Curve``."""
    g = params.shear_rate
    lam = pk.homogeneity(law)
    first = next(iter(curves.values()))
    out = {"method": "fixed pivot technique (Kumar & Ramkrishna, Chem. Eng. Sci. 51 (1996) 1311) on a geometric grid",
           "params": dataclasses.asdict(params), "n0_m3": params.n0, "monomer_rate_1_s": params.monomer_rate,
           "radius_law": law.to_dict(),
           "size_grid": ps.size_grid(params.max_size, params.grid_ratio).to_dict(),
           "kernel": {"beta": "alpha (4/3) gamma (R_i + R_j)^3", "homogeneity": lam, "gelling": lam > 1,
                      "nu": lam, "note": "beta(1, x) ~ x^nu for x >> 1 (alpha held constant beyond the data); nu > 1: "
                      "the untruncated equation gels at once (van Dongen, J. Phys. A 20 (1987) L1389), the gel time of "
                      "a grid falls like 1/ln(max size) (Ball et al., Phys. Rev. E 84 (2011) 011111): see gel_time"},
           "mass_retained": {lab: float(c.sol.mass_retained[-1]) for lab, c in curves.items()},
           "extrapolated": {lab: c.extrapolated for lab, c in curves.items()},
           "gel_time": {lab: {"gamma_t": g * c.gel_time_s, "gamma_t_by_max_size": c.gel_time_vs_max_size,
                              "method": "t + M2/(dM2/dt) at the run's last state (pbe_sectional.gel_time_estimate)"}
                        for lab, c in curves.items()},
           "reference": next(iter(curves)), "time_ratio_to_reference": time_ratios(curves, targets),
           "gel_time_ratio_to_reference": {lab: c.gel_time_s / first.gel_time_s for lab, c in curves.items()},
           "curves": {}}
    for lab, c in curves.items():
        s = c.sol
        out["curves"][lab] = {"alpha": c.alpha.to_dict() if c.alpha is not None else "alpha = 1",
                              "stopped": s.stopped, "gamma_t_end": float(g * s.t[-1]),
                              "mean_size_end": float(s.mean_size[-1]), "mass_mean_size_end": float(s.mass_mean_size[-1]),
                              "mass_retained": float(s.mass_retained[-1]), "gel_gamma_t": g * c.gel_time_s,
                              "gamma_t": (g * s.t).tolist(), "mean_size": s.mean_size.tolist(),
                              "mass_mean_size": s.mass_mean_size.tolist(), "mass_retained_t": s.mass_retained.tolist()}
    return out


def growth_figure(path: str, params, law: pk.RadiusLaw, curves: dict, meta: Optional[dict] = None,
                  monte_carlo: Optional[dict] = None) -> dict:
    """The figure of the module doc (PNG + JSON sidecar: :func:`summary`, ``meta``, the Monte Carlo); returns
    the sidecar.  ``monte_carlo``: label -> ``pbe.monte_carlo_check`` of that curve's kernel."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not curves:
        raise ValueError("no curves to plot")
    g = params.shear_rate
    side = dict(meta or {}, **summary(params, law, curves), figure="pbe growth", caption=CAPTION,
                monte_carlo=monte_carlo or {})
    data_max = [c.extrapolated.get("data_largest_size") for c in curves.values()]
    data_max = min([v for v in data_max if v], default=None)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 6.2))
    top = max(float(np.max(c.sol.mass_mean_size)) for c in curves.values())
    peak = 1.0
    for k, (lab, c) in enumerate(curves.items()):
        col = f"C{k}"
        s = c.sol
        ax.plot(g * s.t[1:], s.mean_size[1:], color=col, label=f"{lab}: number average")
        ax.plot(g * s.t[1:], s.mass_mean_size[1:], color=col, ls="--", label="mass average")
        if s.stopped == "loss limit":
            ax.plot(g * s.t[-1], s.mass_mean_size[-1], "x", color=col)
        if math.isfinite(c.gel_time_s):
            ax.axvline(g * c.gel_time_s, color=col, ls=":", lw=1)
        dlnx = np.gradient(np.log(s.x))
        dist = s.N[-1] * s.x / (s.n0 * dlnx) if s.n0 > 0 else np.zeros_like(s.x)
        peak = max(peak, float(dist.max()))
        bx.loglog(s.x, np.maximum(dist, 1e-12), color=col,
                  label=f"{lab}, gamma t = {g * s.t[-1]:.3g}")
        mc = (monte_carlo or {}).get(lab)
        if mc:
            ax.errorbar(g * np.asarray(mc["t_s"]), mc["mean_size"], yerr=mc["stderr"], fmt="o", ms=3, color=col,
                        label=f"Monte Carlo ({mc['runs']} x {mc['particles']} particles)")
    if data_max:
        where = "; ".join(sorted({f"{w.replace('_', ' ')} to {v['data_largest_size']:g}" for c in curves.values()
                                  for w, v in c.extrapolated.items() if isinstance(v, dict) and "data_largest_size" in v}))
        ax.axhline(data_max, color="0.4", lw=0.8)
        ax.axhspan(data_max, max(top, data_max) * 1.5, color="0.85", zorder=0,
                   label=f"sizes > {data_max:g}: beyond the data ({where})")
        bx.axvline(data_max, color="0.4", lw=0.8)
        bx.axvspan(data_max, float(next(iter(curves.values())).sol.x[-1]), color="0.85", zorder=0,
                   label="beyond the data (extrapolated kernel)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel("mean size (primary spheres)")
    ax.set_title("(a) mean sizes", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1)
    bx.set_ylim(1e-6, 2 * peak)
    bx.set_xlim(1, None)
    bx.set_xlabel("aggregate size x (primary spheres)")
    bx.set_ylabel(r"mass fraction per $\ln x$: $x N(x) / (N_0\, \Delta\ln x)$")
    bx.set_title("(b) mass distribution at the last time", fontsize=10)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    write_sidecar(path, side)
    return side
