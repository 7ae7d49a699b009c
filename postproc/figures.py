"""Figures and tables of a collision-map campaign (the paper's Figs 3 and 4, section 3.1).

* ``collision_map_figure``: Fig 3 - cells shaded by omega (fraction of repetitions
  aggregated, eq 11), black dots at the nodes, the Smoluchowski quarter circle
  x^2 + y^2 = R^2; axes in units of R = R_out,i + R_out,j.
* ``trajectories_figure``: Fig 4a - y against z of the missed trajectories of a
  monomer j relative to monomer i, units of the primary radius a.
* ``deflection_table`` / ``analyse_deflection`` / ``deflection_figure``: Fig 4b - the
  deflection max(y) - y0 (units of a) of missed runs released at x0 = 0 (the campaign's
  ``--extra-y0`` runs, as the paper's Fig 4), against y0, a log-log power-law fit over a
  stated window (default y0 >= 1, beyond the grid; the paper: about y0^-2.7) and the local
  slope d ln(max y - y0) / d ln y0.  A campaign without x0 = 0 runs gets a figure saying so,
  not a fit of the grid's off-axis runs.
* ``convergence_table`` / ``sensitivity_table``: alpha of several campaigns side by
  side (grid size, upstream distance; van der Waals cutoff, retardation form).

Every figure/table is written with a JSON sidecar ``FILE.json`` holding the
campaign sidecar's parameters and the figure's own choices.

Command line::

    python3 -m postproc.figures FILE.csv [FILE2.csv ...] --out DIR [--traj GLOB_OR_DIR ...]

No ``yade`` import; matplotlib with the Agg backend.  One file (~570 lines): the figures of one map share
its reading, their sidecar writer (:func:`save_figure`) and the command line that makes them together.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import textwrap
from dataclasses import dataclass
from typing import List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from engines.cli import run_script  # noqa: E402
from engines.outputs import atomic_write_text, write_sidecar  # noqa: E402

from .campaign_file import Campaign, cli_campaigns, expand_paths, load_campaign  # noqa: E402
from .efficiency import add_campaign_arguments, collision_efficiency, node_weights  # noqa: E402

__all__ = ["FigureOutput", "save_figure", "Trajectory", "PowerLawFit", "load_trajectories", "is_monomer_pair",
           "collision_map_figure", "trajectories_figure", "deflection_table", "fit_power_law",
           "local_slope", "DeflectionAnalysis", "analyse_deflection", "deflection_figure", "alpha_table", "convergence_table", "sensitivity_table",
           "write_table", "main"]

PAPER_DEFLECTION_EXPONENT = -2.7


@dataclass
class FigureOutput:
    """What a figure helper wrote: the PNG, its JSON sidecar, and the parameters recorded."""

    png: str
    sidecar: str
    params: dict


def save_figure(fig, png: str, params: dict, dpi: int) -> FigureOutput:
    """Save ``fig`` as ``png`` (folders made) with its JSON sidecar of ``params``; closes the figure."""
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return FigureOutput(png=png, sidecar=write_sidecar(png, params), params=params)


def _primary_radius(meta: dict, default: Optional[float] = None) -> Optional[float]:
    try:
        return float(meta["config"]["colloids"]["radius"])
    except (KeyError, TypeError, ValueError):
        return default


def is_monomer_pair(c: Campaign) -> bool:
    """Both aggregates are single primary particles (spec 'monomer'), section 3.1."""
    df = c.df
    if "i" in df.columns and "j" in df.columns:
        specs = set(df["i"].astype(str).str.lower()) | set(df["j"].astype(str).str.lower())
        return specs <= {"monomer", "1", "monomer:1"}
    return False


# --------------------------------------------------------------------------- Fig 3
def collision_map_figure(campaign: Campaign, png: str, undetermined: str = "exclude",
                         cmap: str = "Blues", dpi: int = 150, show_alpha: bool = True,
                         n_boot: int = 1000, seed: int = 0) -> FigureOutput:
    """Fig 3: collision map. Cells (side 1/grid_n, units of R_out,i + R_out,j) shaded by
    omega from 0 (white) to 1, black dots at the nodes, red crosses where a node had
    undetermined runs, the Smoluchowski quarter circle x^2 + y^2 = 1 (solid)."""
    df = campaign.df
    n = campaign.grid_n
    w = node_weights(df, undetermined)
    om = np.full((n, n), np.nan)
    om[w["ix"], w["iy"]] = w["omega"]
    edges = np.linspace(0.0, 1.0, n + 1)
    fig, ax = plt.subplots(figsize=(5.2, 4.4))
    mesh = ax.pcolormesh(edges, edges, om.T, cmap=cmap, vmin=0.0, vmax=1.0, shading="flat")
    fig.colorbar(mesh, ax=ax, label=r"$\omega$ (fraction aggregated)")
    ax.plot(w["x_c"], w["y_c"], "k.", ms=max(1.0, 6.0 * 20 / max(n, 20) * 0.6))
    und = w[w["n_undetermined"] > 0]
    if len(und):
        ax.plot(und["x_c"], und["y_c"], "rx", ms=4, label="undetermined run(s)")
        ax.legend(loc="upper right", fontsize=7)
    th = np.linspace(0.0, np.pi / 2, 200)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=1.5)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x / (R_{out,i} + R_{out,j})$")
    ax.set_ylabel(r"$y / (R_{out,i} + R_{out,j})$")
    res = collision_efficiency(campaign, undetermined=undetermined, n_boot=n_boot, seed=seed)
    pair = str(df["pair_id"].iloc[0]) if "pair_id" in df.columns else os.path.basename(campaign.path)
    title = pair
    if show_alpha:
        title += f"\n$\\alpha$ = {res.alpha:.3f} [{res.ci_low:.3f}, {res.ci_high:.3f}] ({res.interval})"
        if res.caveats:
            title += " PARTIAL"
    ax.set_title(title, fontsize=9)
    params = {
        "figure": "collision map (Fig 3)",
        "campaign": os.path.abspath(campaign.path),
        "campaign_params": campaign.meta,
        "choices": {"undetermined": undetermined, "cmap": cmap, "vmin": 0.0, "vmax": 1.0,
                    "dpi": dpi, "units": "R_out,i + R_out,j", "circle": "x^2 + y^2 = 1",
                    "n_boot": n_boot, "seed": seed},
        "efficiency": res.to_dict(),
    }
    return save_figure(fig, png, params, dpi)


# --------------------------------------------------------------------------- trajectories
@dataclass
class Trajectory:
    """One trajectory file: df (t_s, x_m, y_m, z_m, min_gap_m; j's centre relative to i's, SI),
    meta (its sidecar), path, and ix, iy, rep parsed from ``ix{ix}_iy{iy}_rep{rep}.csv``
    (None if the name does not follow it), outcome (from the sidecar or a campaign)."""

    df: pd.DataFrame
    meta: dict
    path: str
    ix: Optional[int] = None
    iy: Optional[int] = None
    rep: Optional[int] = None
    outcome: Optional[str] = None


_TRAJ_NAME = re.compile(r"ix(-?\d+)_iy(\d+)_rep(\d+)\.csv$")   # ix = -1: an --extra-y0 run


def load_trajectories(paths, campaign: Optional[Campaign] = None) -> List[Trajectory]:
    """Read trajectory CSVs: ``paths`` is a list of files, a glob, or a folder (all ``*.csv``
    in it).  The outcome comes from the sidecar's "outcome" key, else from ``campaign``
    (matched on ix, iy, rep)."""
    if isinstance(paths, (str, os.PathLike)) and os.path.isdir(str(paths)):
        paths = os.path.join(str(paths), "*.csv")
    files = expand_paths(paths)
    lookup = {}
    if campaign is not None:
        d = pd.concat([campaign.df, campaign.extra], ignore_index=True)
        lookup = {(int(a), int(b), int(c)): o for a, b, c, o in
                  zip(d["ix"], d["iy"], d["rep"], d["outcome"])}
    out = []
    for f in files:
        df = pd.read_csv(f)
        need = {"t_s", "x_m", "y_m", "z_m"}
        if not need <= set(df.columns):
            raise ValueError(f"{f}: trajectory needs columns {sorted(need)}")
        side = f + ".json"
        meta = json.load(open(side)) if os.path.exists(side) else {}
        m = _TRAJ_NAME.search(os.path.basename(f))
        ix, iy, rep = (int(m.group(1)), int(m.group(2)), int(m.group(3))) if m else (None, None, None)
        outcome = meta.get("outcome")
        if outcome is None and m:
            outcome = lookup.get((ix, iy, rep))
        out.append(Trajectory(df=df, meta=meta, path=f, ix=ix, iy=iy, rep=rep, outcome=outcome))
    return out


def trajectories_figure(trajectories: Sequence[Trajectory], png: str, radius: Optional[float] = None,
                        only_missed: bool = True, meta: Optional[dict] = None,
                        dpi: int = 150, x0_zero_only: bool = False) -> FigureOutput:
    """Fig 4a: y against z (units of the primary radius a, m given by ``radius`` or the
    sidecars' config.colloids.radius) of the missed trajectories (``only_missed``;
    trajectories with unknown outcome are drawn and counted in the sidecar); ``x0_zero_only``: only
    those released at x0 = 0 (the --extra-y0 runs, ix = -1), as the paper's Fig 4a, each labelled by y0."""
    trs = [t for t in trajectories if (not only_missed or t.outcome in (None, "missed"))
           and (not x0_zero_only or t.ix == -1)]
    if radius is None:
        radius = _primary_radius(meta or {}) or next(
            (r for r in (_primary_radius(t.meta) for t in trs) if r), None)
    if radius is None:
        raise ValueError("primary radius unknown: pass radius= (m)")
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for t in sorted(trs, key=lambda t: float(t.df["y_m"].iloc[0])):
        ax.plot(t.df["z_m"] / radius, t.df["y_m"] / radius, lw=1.0,
                label=f"$y_0$ = {float(t.df['y_m'].iloc[0]) / radius:.3g} a" if x0_zero_only else None)
    th = np.linspace(0, np.pi, 100)
    ax.plot(2 * np.cos(th), 2 * np.sin(th), "k--", lw=0.8, label="monomer contact, |r| = 2a")
    ax.set_xlabel("z / a")
    ax.set_ylabel("y / a")
    ax.set_title(f"missed trajectories of j relative to i ({len(trs)}" + (", all released at $x_0 = 0$)"
                                                                           if x0_zero_only else ")"), fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))       # off the data
    params = {
        "figure": "trajectories (Fig 4a)",
        "campaign_params": meta or (trs[0].meta if trs else {}),
        "choices": {"units": "primary radius a", "radius_m": radius, "only_missed": only_missed,
                    "x0_zero_only": x0_zero_only, "dpi": dpi},
        "files": [t.path for t in trs],
        "n_unknown_outcome": sum(t.outcome is None for t in trs),
    }
    return save_figure(fig, png, params, dpi)


# --------------------------------------------------------------------------- Fig 4b
#: where the default fit window of Fig 4b starts: beyond the grid square [0, 1]^2 (units of
#: R_out,i + R_out,j), which holds the capture region
FIG4B_Y0_MIN = 1.0
#: what a CSV without x0 = 0 runs needs (the paper's Fig 4b follows monomers released at x = 0)
NO_AXIS_RUNS = ("no x0 = 0 runs beyond the capture region in this campaign: Fig 4b needs them "
                "(collision_map.py --extra-y0 1.2,1.5,2,3,4,6); the grid's runs (x0 > 0) are not fitted")


def deflection_table(campaign: Optional[Campaign] = None,
                     trajectories: Sequence[Trajectory] = (), radius: Optional[float] = None,
                     r_sum: Optional[float] = None, on_axis_only: bool = True) -> pd.DataFrame:
    """Deflection max(y) - y0 of missed runs (Fig 4b, section 3.1).

    From the campaign: ``max_y_dev`` (units of a) of rows with outcome "missed", y0 as
    in the CSV (units of R_out,i + R_out,j): its ``--extra-y0`` rows (ix = -1, x0 = 0) and the
    grid's.  From trajectories: (max y_m - y_m[0])/a and y_m[0]/r_sum (r_sum = R_out,i + R_out,j
    in m, from ``r_sum`` or the campaign's r_out_i_m + r_out_j_m).  ``on_axis_only`` (default):
    only runs released at x0 = 0, as the paper's Fig 4 (the grid's nodes all have x0 > 0).
    Columns: x0, y0 (units of R_out,i + R_out,j), deflection_a, source ("campaign"/"trajectory"),
    on_axis (x0 = 0), y0_a (units of a, where r_sum and a are known).
    """
    rows = []
    if radius is None and campaign is not None:
        radius = _primary_radius(campaign.meta)
    if r_sum is None and campaign is not None and {"r_out_i_m", "r_out_j_m"} <= set(campaign.df.columns):
        r_sum = float((campaign.df["r_out_i_m"] + campaign.df["r_out_j_m"]).iloc[0])
    if campaign is not None and "max_y_dev" in campaign.df.columns:
        both = pd.concat([campaign.df, campaign.extra], ignore_index=True)
        d = both[(both["outcome"] == "missed") & both["max_y_dev"].notna()]
        for x0, y0, dev in zip(d["x0"], d["y0"], d["max_y_dev"]):
            rows.append({"x0": float(x0), "y0": float(y0), "deflection_a": float(dev), "source": "campaign"})
    for t in trajectories:
        if t.outcome not in (None, "missed"):
            continue
        a = radius or _primary_radius(t.meta)
        if a is None or r_sum is None:
            raise ValueError("trajectory deflection needs radius (a, m) and r_sum (R_out,i + R_out,j, m)")
        y = t.df["y_m"].to_numpy()
        rows.append({"x0": float(t.df["x_m"].iloc[0]) / r_sum, "y0": float(y[0]) / r_sum,
                     "deflection_a": float((y.max() - y[0]) / a), "source": "trajectory"})
    out = pd.DataFrame(rows, columns=["x0", "y0", "deflection_a", "source"])
    out["on_axis"] = np.isclose(out["x0"].to_numpy(float), 0.0, rtol=0.0, atol=1e-9)
    if on_axis_only:
        out = out[out["on_axis"]]
    out["y0_a"] = out["y0"] * r_sum / radius if (r_sum and radius) else np.nan
    return out.sort_values("y0").reset_index(drop=True)


@dataclass
class PowerLawFit:
    """Least-squares fit log(deflection) = log(prefactor) + exponent log(y0).

    exponent, exponent_se (standard error of the slope), prefactor (deflection at y0 = 1,
    same units as the data), y0_min, y0_max (fitted range, units of y0), n_points, r2,
    how (how the range was chosen)."""

    exponent: float
    exponent_se: float
    prefactor: float
    y0_min: float
    y0_max: float
    n_points: int
    r2: float
    how: str


def fit_power_law(y0, deflection, y0_min: Optional[float] = None, y0_max: Optional[float] = None,
                  min_points: int = 4) -> PowerLawFit:
    """Power law deflection = C y0^p over the far range (Fig 4b; paper p ~ -2.7).

    Points with deflection <= 0 are dropped (no log).  Default range: the far half of the
    distinct y0 values (y0 >= their median) - the near field, where the trajectory
    grazes i, is not a power law; pass y0_min to choose.  Standard error of p from the
    ordinary least-squares fit in log-log (scipy.stats.linregress)."""
    y0 = np.asarray(y0, float)
    d = np.asarray(deflection, float)
    ok = np.isfinite(y0) & np.isfinite(d) & (y0 > 0) & (d > 0)
    y0, d = y0[ok], d[ok]
    how = "given range"
    if y0_min is None:
        u = np.unique(y0)
        if len(u) == 0:
            raise ValueError("no positive data to fit")
        y0_min = float(np.median(u))
        how = "far half of the distinct y0 (y0 >= median)"
    if y0_max is None:
        y0_max = float(np.max(y0)) if len(y0) else np.inf
    sel = (y0 >= y0_min) & (y0 <= y0_max)
    if sel.sum() < min_points or len(np.unique(y0[sel])) < 2:
        raise ValueError(f"only {int(sel.sum())} points in [{y0_min}, {y0_max}] (need {min_points})")
    lr = stats.linregress(np.log(y0[sel]), np.log(d[sel]))
    return PowerLawFit(exponent=float(lr.slope), exponent_se=float(lr.stderr),
                       prefactor=float(np.exp(lr.intercept)), y0_min=float(y0_min),
                       y0_max=float(y0_max), n_points=int(sel.sum()), r2=float(lr.rvalue ** 2), how=how)


def local_slope(y0, deflection) -> pd.DataFrame:
    """Local slope d ln(deflection) / d ln y0 between consecutive distinct y0 (Fig 4b, 2nd panel).

    Repetitions at one y0 enter through their geometric mean; the slope between y0_k and y0_k+1
    is the secant in log-log, placed at their geometric midpoint (an exact power law C y0^p gives
    p everywhere).  Points with deflection <= 0 are dropped.  Columns: y0 (midpoint), y0_lo,
    y0_hi, slope."""
    y0 = np.asarray(y0, float)
    d = np.asarray(deflection, float)
    ok = np.isfinite(y0) & np.isfinite(d) & (y0 > 0) & (d > 0)
    u, inv = np.unique(y0[ok], return_inverse=True)
    ln_d = np.bincount(inv, np.log(d[ok]), minlength=len(u)) / np.bincount(inv, minlength=len(u))
    ln_y = np.log(u)
    slope = np.diff(ln_d) / np.diff(ln_y)
    return pd.DataFrame({"y0": np.exp(0.5 * (ln_y[1:] + ln_y[:-1])), "y0_lo": u[:-1], "y0_hi": u[1:],
                         "slope": slope})


@dataclass
class DeflectionAnalysis:
    """What Fig 4b shows: the x0 = 0 missed runs, the power-law fit over a stated window, the
    local slope.  status: "fitted", "no x0 = 0 runs" or "no fit" (why: ``note``); window:
    (y0_min, y0_max) of the fit (units of R_out,i + R_out,j) and ``window_how``; n_off_axis:
    missed grid runs (x0 > 0) left out."""

    table: pd.DataFrame
    fit: Optional[PowerLawFit]
    slope: pd.DataFrame
    status: str
    note: str
    window: tuple
    window_how: str
    n_off_axis: int = 0

    def to_dict(self) -> dict:
        return {"status": self.status, "note": self.note,
                "fit": dataclasses.asdict(self.fit) if self.fit else None,
                "fit_window": {"y0_min": self.window[0], "y0_max": self.window[1], "how": self.window_how,
                               "units": "R_out,i + R_out,j"},
                "runs": "missed runs released at x0 = 0 (collision_map.py --extra-y0, trajectories at x = 0)",
                "n_points": int(len(self.table)), "n_off_axis_not_used": int(self.n_off_axis),
                "local_slope": self.slope[["y0", "slope"]].to_dict("records")}


def analyse_deflection(table: pd.DataFrame, y0_min: Optional[float] = None, y0_max: Optional[float] = None,
                       min_points: int = 4) -> DeflectionAnalysis:
    """Fig 4b from a :func:`deflection_table`: only its x0 = 0 rows (``on_axis``) are used; the
    power law is fitted over [y0_min, y0_max] (default: y0 >= FIG4B_Y0_MIN = 1, beyond the grid
    square that holds the capture region, to the largest y0); the local slope over every x0 = 0 run."""
    on = table["on_axis"].to_numpy(bool) if "on_axis" in table.columns else np.ones(len(table), bool)
    axis = table[on & (table["deflection_a"].to_numpy(float) > 0)].reset_index(drop=True)
    how = "given range" if y0_min is not None else f"x0 = 0 runs with y0 >= {FIG4B_Y0_MIN:g} (beyond the grid)"
    lo = FIG4B_Y0_MIN if y0_min is None else float(y0_min)
    hi = float(axis["y0"].max()) if (y0_max is None and len(axis)) else (np.inf if y0_max is None else float(y0_max))
    slope = local_slope(axis["y0"], axis["deflection_a"])
    n_off = int((~on).sum())
    if not len(axis):
        return DeflectionAnalysis(axis, None, slope, "no x0 = 0 runs", NO_AXIS_RUNS, (lo, hi), how, n_off)
    try:
        fit = fit_power_law(axis["y0"], axis["deflection_a"], y0_min=lo, y0_max=hi, min_points=min_points)
    except ValueError as exc:
        return DeflectionAnalysis(axis, None, slope, "no fit", f"no power-law fit of the x0 = 0 runs: {exc}",
                                  (lo, hi), how, n_off)
    fit = dataclasses.replace(fit, how=how)
    return DeflectionAnalysis(axis, fit, slope, "fitted", "", (lo, hi), how, n_off)


def deflection_figure(table: pd.DataFrame, png: str, analysis: Optional[DeflectionAnalysis] = None,
                      meta: Optional[dict] = None, dpi: int = 150, **fit_kw) -> FigureOutput:
    """Fig 4b: deflection (max y - y0)/a of the x0 = 0 missed runs against y0/(R_out,i + R_out,j),
    log-log, with the power law fitted over the stated window (top; the paper's -2.7 is not drawn through
    our points: it belongs to its own set-up, postproc/start_distance.py), and the local slope
    d ln(max y - y0) / d ln y0 with the paper's -2.7 as a horizontal line (bottom).  ``analysis``: an
    :func:`analyse_deflection` of ``table`` (default: made here with ``fit_kw``).  Without x0 = 0
    runs the figure and its sidecar say so and nothing is fitted."""
    an = analysis if analysis is not None else analyse_deflection(table, **fit_kw)
    fig, (ax, axs) = plt.subplots(2, 1, figsize=(5.0, 6.0), sharex=True,
                                  gridspec_kw={"height_ratios": (3, 2)})
    fit = an.fit
    for src, mk in (("campaign", "o"), ("trajectory", "s")):
        s = an.table[an.table["source"] == src]
        if len(s):
            ax.loglog(s["y0"], s["deflection_a"], mk, ms=4, mfc="none", label=f"x0 = 0, {src} ({len(s)})")
    if fit is not None:
        yy = np.geomspace(fit.y0_min, fit.y0_max, 50)
        ax.loglog(yy, fit.prefactor * yy ** fit.exponent, "r-",
                  label=f"fit: $y_0^{{{fit.exponent:.2f} \\pm {fit.exponent_se:.2f}}}$, "
                        f"$y_0 \\in [{fit.y0_min:.3g}, {fit.y0_max:.3g}]$ ({fit.n_points})")
        for a in (ax, axs):
            a.axvspan(fit.y0_min, fit.y0_max, color="0.92", zorder=0)
    if len(an.slope):
        axs.semilogx(an.slope["y0"], an.slope["slope"], "o-", ms=4, mfc="none", label="local slope")
    axs.axhline(PAPER_DEFLECTION_EXPONENT, color="k", ls=":", lw=1, label="paper: -2.7")
    if fit is not None:
        axs.axhline(fit.exponent, color="r", lw=1, label=f"fit: {fit.exponent:.2f}")
    ref = [PAPER_DEFLECTION_EXPONENT] + ([fit.exponent] if fit is not None else []) + list(an.slope["slope"])
    axs.set_ylim(min(ref) - 0.5, max(ref) + 0.5)          # no offset axis for a constant slope
    axs.ticklabel_format(axis="y", useOffset=False)
    if an.status != "fitted":
        ax.text(0.5, 0.5, "\n".join(textwrap.wrap(an.note, 48)), transform=ax.transAxes, ha="center", va="center",
                fontsize=8, color="darkred", bbox={"fc": "white", "ec": "darkred"})
    if len(an.table):
        ax.legend(fontsize=7)
    axs.legend(fontsize=7)
    ax.set_ylabel(r"$(\max\, y - y_0) / a$")
    ax.set_title("deflection of missed runs released at $x_0 = 0$ (Fig 4b)", fontsize=9)
    axs.set_xlabel(r"$y_0 / (R_{out,i} + R_{out,j})$")
    axs.set_ylabel(r"$d \ln(\max y - y_0) / d \ln y_0$")
    params = {
        "figure": "deflection (Fig 4b)",
        "campaign_params": meta or {},
        "choices": {"units_y0": "R_out,i + R_out,j", "units_deflection": "primary radius a",
                    "dpi": dpi, **{k: v for k, v in fit_kw.items()}},
        **an.to_dict(),
    }
    return save_figure(fig, png, params, dpi)


# --------------------------------------------------------------------------- tables
def _params_row(c: Campaign) -> dict:
    col = c.colloids
    cut = col.get("vdw_cutoff")
    return {
        "file": c.path,
        "pair_id": str(c.df["pair_id"].iloc[0]) if "pair_id" in c.df.columns else None,
        "grid_n": c.grid_n,
        "upstream": float(c.meta.get("upstream", c.df["upstream"].iloc[0] if "upstream" in c.df else np.nan)),
        "reps": int(c.meta.get("reps", c.df.groupby(["ix", "iy"]).size().max())),
        "vdw_cutoff_nm": (None if cut is None else float(cut) * 1e9),
        "retardation": col.get("retardation"),
    }


def alpha_table(paths, labels: Optional[Sequence[str]] = None, undetermined: str = "exclude",
                n_boot: int = 1000, seed: int = 0) -> pd.DataFrame:
    """alpha (eq 11) and its intervals for each campaign, with the sidecar parameters."""
    cs = [p if isinstance(p, Campaign) else load_campaign(p) for p in
          (paths if not isinstance(paths, (str, os.PathLike)) else expand_paths(paths))]
    rows = []
    for k, c in enumerate(cs):
        r = collision_efficiency(c, undetermined=undetermined, n_boot=n_boot, seed=seed)
        row = _params_row(c)
        row.update({"label": labels[k] if labels else os.path.basename(c.path),
                    "alpha": r.alpha, "ci_low": r.ci_low, "ci_high": r.ci_high,
                    "interval": r.interval, "alpha_undet_miss": r.alpha_undetermined_miss,
                    "alpha_undet_hit": r.alpha_undetermined_hit, "n_runs": r.n_runs,
                    "n_undetermined": r.n_undetermined})
        rows.append(row)
    return pd.DataFrame(rows)


def convergence_table(paths, labels: Optional[Sequence[str]] = None, reference: int = -1,
                      **kw) -> pd.DataFrame:
    """Grid/upstream convergence: alpha of several campaigns (e.g. 20x20 vs 40x40, upstream 5
    vs 10) side by side, sorted by (grid_n, upstream), with delta_alpha = alpha - alpha of
    the ``reference`` row (default: the finest grid, farthest upstream)."""
    t = alpha_table(paths, labels, **kw).sort_values(["grid_n", "upstream"]).reset_index(drop=True)
    t["delta_alpha"] = t["alpha"] - t["alpha"].iloc[reference]
    cols = ["label", "pair_id", "grid_n", "upstream", "reps", "alpha", "ci_low", "ci_high",
            "interval", "delta_alpha", "alpha_undet_miss", "alpha_undet_hit", "n_runs",
            "n_undetermined", "vdw_cutoff_nm", "retardation", "file"]
    return t[cols]


def sensitivity_table(paths, labels: Optional[Sequence[str]] = None, **kw) -> pd.DataFrame:
    """alpha against the van der Waals cutoff (e.g. 20 nm, 50 nm, none) and the retardation
    form, read from the sidecars (config.colloids.vdw_cutoff in m, None = no cutoff;
    config.colloids.retardation); sorted by retardation, then cutoff (none last)."""
    t = alpha_table(paths, labels, **kw)
    t["_cut"] = t["vdw_cutoff_nm"].apply(lambda v: np.inf if v is None or pd.isna(v) else v)
    t = t.sort_values(["retardation", "_cut"]).drop(columns="_cut").reset_index(drop=True)
    t["vdw_cutoff"] = t["vdw_cutoff_nm"].apply(lambda v: "none" if v is None or pd.isna(v) else f"{v:g} nm")
    cols = ["label", "pair_id", "vdw_cutoff", "vdw_cutoff_nm", "retardation", "alpha", "ci_low",
            "ci_high", "interval", "alpha_undet_miss", "alpha_undet_hit", "n_runs", "n_undetermined",
            "grid_n", "upstream", "reps", "file"]
    return t[cols]


def write_table(table: pd.DataFrame, path: str, params: Optional[dict] = None) -> str:
    """Write ``table`` as CSV at ``path`` and a JSON sidecar ``path + '.json'`` (params + columns)."""
    atomic_write_text(path, table.to_csv(index=False))
    write_sidecar(path, {"params": params or {}, "columns": list(table.columns),
                         "n_rows": int(len(table))})
    return path


# --------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.figures",
                                description="Figures (Figs 3, 4a, 4b) and tables of campaign CSVs.")
    add_campaign_arguments(p, n_boot=1000)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--traj", nargs="*", default=None,
                   help="trajectory CSVs, globs or folders (default: FILE.csv.traj/ or FILE.traj/ beside each CSV)")
    p.add_argument("--y0-min", type=float, default=None,
                   help=f"lower end of the power-law fit window of Fig 4b (units of R_out,i + R_out,j; "
                        f"default {FIG4B_Y0_MIN:g}: beyond the grid)")
    p.add_argument("--y0-max", type=float, default=None,
                   help="upper end of the power-law fit window of Fig 4b (default: the largest x0 = 0 run)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; a file that cannot be read: one line, status 2."""
    return run_script("figures", _main, argv)


def _main(argv) -> int:
    from engines.outputs import check_writable
    from .map_designs import grid_only
    parser = build_parser()
    grid_only(expand_paths(parser.parse_args(argv).files), "postproc.figures")
    args, files, camps = cli_campaigns(parser, argv)
    check_writable(args.out, "--out", folder=True)      # before any figure: a folder that takes files
    os.makedirs(args.out, exist_ok=True)
    for c in camps:
        stem = os.path.splitext(os.path.basename(c.path))[0]
        o = collision_map_figure(c, os.path.join(args.out, f"{stem}_map.png"),
                                 undetermined=args.undetermined, n_boot=args.n_boot, seed=args.seed)
        print(f"wrote {o.png}")
        if not is_monomer_pair(c):
            continue
        trs: List[Trajectory] = []
        if args.traj is not None:
            for t in args.traj:
                trs.extend(load_trajectories(t, campaign=c))
        elif any(os.path.isdir(d) for d in (c.path + ".traj", os.path.splitext(c.path)[0] + ".traj")):
            d = next(d for d in (c.path + ".traj", os.path.splitext(c.path)[0] + ".traj") if os.path.isdir(d))
            trs = load_trajectories(d, campaign=c)
        if trs:         # Fig 4a: the x0 = 0 runs where the campaign has them, else every missed run
            axis = any(t.ix == -1 for t in trs)
            o = trajectories_figure(trs, os.path.join(args.out, f"{stem}_trajectories.png"), meta=c.meta,
                                    x0_zero_only=axis)
            print(f"wrote {o.png}")
        tab = deflection_table(c, trs, on_axis_only=False)
        an = analyse_deflection(tab, y0_min=args.y0_min, y0_max=args.y0_max)
        o = deflection_figure(tab, os.path.join(args.out, f"{stem}_deflection.png"), analysis=an, meta=c.meta)
        write_table(an.table, os.path.join(args.out, f"{stem}_deflection.csv"),
                    {"campaign": c.path, "campaign_params": c.meta, **an.to_dict()})
        if an.fit is None:
            print(f"wrote {o.png}: {an.note}")
        else:
            f = an.fit
            print(f"wrote {o.png} (x0 = 0 runs: exponent {f.exponent:.3f} +- {f.exponent_se:.3f}, "
                  f"fit window y0 in [{f.y0_min:.3g}, {f.y0_max:.3g}], {f.n_points} points)")
    if len(camps) > 1:
        rows = [_params_row(c) for c in camps]
        differs = lambda k: len({str(r[k]) for r in rows}) > 1  # noqa: E731
        kw = dict(undetermined=args.undetermined, n_boot=args.n_boot, seed=args.seed)
        if differs("grid_n") or differs("upstream"):
            p = write_table(convergence_table(camps, **kw), os.path.join(args.out, "convergence.csv"),
                            {"files": files, **kw})
            print(f"wrote {p}")
        if differs("vdw_cutoff_nm") or differs("retardation"):
            p = write_table(sensitivity_table(camps, **kw), os.path.join(args.out, "sensitivity.csv"),
                            {"files": files, **kw})
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
