"""Figures 5, 6 and 9 of the paper's aggregate results, from the alpha table, the campaign plan and
the collision-map CSVs (the particle-cluster and cluster-cluster campaigns; methods: ``docs/paper_results.md``).

* Fig 5 (:func:`particle_cluster_data`, :func:`fig5`): alpha_{i,1} of aggregates i against a
  monomer vs the mass ratio n_i/n_j, with each pair's interval, coloured by SA_i (the morphology
  scatter at one size), and the weighted trend d alpha / d ln(mass ratio) with its interval.
* Fig 6 (:func:`deflection_data`, :func:`fig6`): mean +- SD of the monomer's max(y) - y0 (units of
  the primary radius a) over each map's missed encounters vs the mass ratio, and the trend of the
  mean against ln(mass ratio) (standard errors SD/sqrt(n)).
* Fig 9 (:func:`cluster_cluster_data`, :func:`fig9`): alpha vs SA_j for each central aggregate i
  (rod-like, round) with intervals, n_j beside each point, and the trend d alpha / d SA_j per central;
  :func:`anisotropy_effect`: the mean over the common j of alpha(rod-like i) - alpha(round i).

Trends (:func:`weighted_trend`): weighted least squares y = b0 + b1 x with sigma from each point's
interval (half-width / z, at least the rule-of-three 3/(1.645 N) of its N encounters: a map whose
encounters all missed has a collapsed interval, not a certain alpha = 0), the slope's standard error scaled by sqrt(chi2/dof) when above 1
(the scatter between pairs, e.g. morphology, is then part of the error), interval b1 -+ t sigma.
Every figure: PNG + JSON sidecar with its data points and trend.  Pure pandas/matplotlib; no ``yade``.
"""
from __future__ import annotations

import json
import math
from typing import Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from engines.outputs import plain  # noqa: E402

from .figures import FigureOutput, save_figure  # noqa: E402

__all__ = ["weighted_trend", "particle_cluster_data", "deflection_data", "cluster_cluster_data",
           "anisotropy_effect", "fig5", "fig6", "fig9"]

SIGMA_FLOOR = 1e-4


def _sigma(lo, hi, level: float = 0.95, encounters=None) -> np.ndarray:
    """sigma of each point: interval half-width / z, at least the rule-of-three bound 3/(1.645 N) of
    its N encounters (an interval that collapsed because all encounters agreed is not certainty)."""
    z = stats.norm.ppf(0.5 + level / 2)
    floor = SIGMA_FLOOR if encounters is None else np.maximum(3.0 / (1.645 * np.asarray(encounters, float)),
                                                              SIGMA_FLOOR)
    return np.maximum((np.asarray(hi, float) - np.asarray(lo, float)) / (2 * z), floor)


def weighted_trend(x, y, sigma, level: float = 0.95) -> dict:
    """Slope of y on x by weighted least squares (module doc): slope, low, high, intercept, n, chi2_dof,
    or slope None with a note when there are fewer than 3 points or fewer than 2 distinct x."""
    x, y, s = (np.asarray(v, float) for v in (x, y, sigma))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(s) & (s > 0)
    x, y, s = x[ok], y[ok], s[ok]
    base = {"n": int(x.size), "level": level}
    if x.size < 3 or np.ptp(x) == 0:
        return dict(base, slope=None, low=None, high=None, intercept=None, chi2_dof=None,
                    note=f"no trend: {x.size} point(s), {np.unique(x).size} distinct x (need 3 and 2)")
    w = 1.0 / s ** 2
    X = np.column_stack([np.ones_like(x), x])
    cov = np.linalg.inv(X.T @ (w[:, None] * X))
    b = cov @ (X.T @ (w * y))
    dof = x.size - 2
    chi2 = float(np.sum(w * (y - X @ b) ** 2) / dof)
    se = math.sqrt(cov[1, 1] * max(1.0, chi2))
    t = stats.t.ppf(0.5 + level / 2, dof)
    return dict(base, slope=float(b[1]), low=float(b[1] - t * se), high=float(b[1] + t * se),
                intercept=float(b[0]), slope_se=se, chi2_dof=chi2, note="")


def _with_plan(table: pd.DataFrame, plan: Optional[pd.DataFrame]) -> pd.DataFrame:
    if plan is None:
        return table.assign(section=np.where(table["n_j"] == 1, "particle-cluster", "cluster-cluster"), role="")
    keep = plan[["pair_id", "section", "role"]]
    return table.merge(keep, on="pair_id", how="inner")


def particle_cluster_data(table: pd.DataFrame, plan: Optional[pd.DataFrame] = None) -> pd.DataFrame:
    """Section 4's pairs of the alpha table (the plan's particle-cluster rows; without a plan: j a
    monomer), sorted by mass ratio: pair_id, n_i, mass_ratio, sa_i, alpha, alpha_lo, alpha_hi, estimator, encounters."""
    d = _with_plan(table, plan)
    d = d[d["section"] == "particle-cluster"]
    cols = ["pair_id", "n_i", "mass_ratio", "sa_i", "alpha", "alpha_lo", "alpha_hi", "level", "estimator",
            "encounters"]
    return d[cols].sort_values(["mass_ratio", "sa_i"], kind="stable").reset_index(drop=True)


def deflection_data(csv_paths: Sequence[str]) -> pd.DataFrame:
    """Per map (grid or adaptive CSV with its sidecar): mean, SD and count of max_y_dev (units of a)
    over the missed encounters of the map itself (the grid's nodes, or the adaptive samples; never
    the x0 = 0 extra runs), with n_i, n_j and the mass ratio from the sidecar."""
    rows = []
    for p in csv_paths:
        with open(str(p) + ".json") as fh:
            side = json.load(fh)
        df = pd.read_csv(p)
        miss = df[(df["outcome"] == "missed") & (df["ix"] >= 0) & df["max_y_dev"].notna()]["max_y_dev"]
        n_i, n_j = int(side["agg_i"]["n"]), int(side["agg_j"]["n"])
        rows.append({"pair_id": side.get("pair_id"), "n_i": n_i, "n_j": n_j, "mass_ratio": n_i / n_j,
                     "mean_dev": float(miss.mean()) if len(miss) else math.nan,
                     "sd_dev": float(miss.std(ddof=1)) if len(miss) > 1 else math.nan,
                     "n_missed": int(len(miss)), "source_csv": str(p)})
    cols = ["pair_id", "n_i", "n_j", "mass_ratio", "mean_dev", "sd_dev", "n_missed", "source_csv"]
    return pd.DataFrame(rows, columns=cols).sort_values("mass_ratio", kind="stable").reset_index(drop=True)


def cluster_cluster_data(table: pd.DataFrame, plan: pd.DataFrame) -> pd.DataFrame:
    """Section 5's pairs (the plan's cluster-cluster rows, with its same-size j and further centrals:
    sections cluster-cluster-shape, -centrals): role (rod-like / round / central-k), pair_id, n_i, n_j,
    sa_i, sa_j, file_j, alpha, alpha_lo, alpha_hi, sorted by role and SA_j."""
    d = _with_plan(table, plan)
    d = d[d["section"].astype(str).str.startswith("cluster-cluster")]
    cols = ["role", "pair_id", "n_i", "n_j", "sa_i", "sa_j", "file_j", "alpha", "alpha_lo", "alpha_hi", "level",
            "estimator", "encounters"]
    return d[cols].sort_values(["role", "sa_j"], kind="stable").reset_index(drop=True)


def anisotropy_effect(cc: pd.DataFrame, elongated: str = "rod-like", compact: str = "round") -> dict:
    """Mean over the j common to both centrals of alpha(elongated i, j) - alpha(compact i, j), with its
    interval (independent pairs: sigma^2 summed); None with a note when no j is common."""
    a = cc[cc["role"] == elongated].set_index("file_j")
    b = cc[cc["role"] == compact].set_index("file_j")
    common = sorted(set(a.index) & set(b.index))
    level = float(cc["level"].iloc[0]) if len(cc) else 0.95
    if not common:
        return {"difference": None, "low": None, "high": None, "n": 0, "note": "no aggregate j met both centrals"}
    a, b = a.loc[common], b.loc[common]
    d = a["alpha"].to_numpy(float) - b["alpha"].to_numpy(float)
    var = (_sigma(a["alpha_lo"], a["alpha_hi"], level, a["encounters"]) ** 2
           + _sigma(b["alpha_lo"], b["alpha_hi"], level, b["encounters"]) ** 2)
    m = float(d.mean())
    half = stats.norm.ppf(0.5 + level / 2) * math.sqrt(var.sum()) / len(d)
    return {"difference": m, "low": m - half, "high": m + half, "n": len(d), "level": level, "note": ""}


def _errorbars(ax, x, y, lo, hi, **kw):
    ax.errorbar(x, y, yerr=[np.asarray(y) - np.asarray(lo), np.asarray(hi) - np.asarray(y)], fmt="none",
                ecolor=kw.pop("ecolor", "0.5"), elinewidth=0.8, capsize=2, zorder=1)


def _scale_tag(scale: str) -> str:
    return "" if scale == "full" else f" [{scale} scale]"


def _trend_line(ax, xs, trend, what: str, transform=lambda v: v, **kw):
    """The fitted trend as a line labelled with its slope and interval (nothing without a trend)."""
    if trend.get("slope") is None:
        return
    xx = np.linspace(min(xs), max(xs), 50)
    ax.plot(xx, trend["intercept"] + trend["slope"] * transform(xx), label=_trend_label(trend, what), **kw)


def fig5(data: pd.DataFrame, png: str, scale: str = "full", meta: Optional[dict] = None, dpi: int = 130) -> FigureOutput:
    """Fig 5: alpha_{i,1} vs mass ratio (log axis), intervals, colour = SA_i, trend in ln(mass ratio)."""
    trend = weighted_trend(np.log(data["mass_ratio"]), data["alpha"],
                           _sigma(data["alpha_lo"], data["alpha_hi"], _level(data), data["encounters"]), _level(data))
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    if len(data):
        _errorbars(ax, data["mass_ratio"], data["alpha"], data["alpha_lo"], data["alpha_hi"])
        sc = ax.scatter(data["mass_ratio"], data["alpha"], c=data["sa_i"], cmap="viridis", zorder=2, s=30)
        fig.colorbar(sc, ax=ax, label=r"S.A.$_i$ (eq 15)")
        _trend_line(ax, data["mass_ratio"], trend, r"d$\alpha$/d ln($m_i/m_j$)", np.log, color="r", lw=1)
        ax.set_xscale("log")
    else:
        ax.text(0.5, 0.5, "no particle-cluster pairs", ha="center", transform=ax.transAxes)
    ax.set_xlabel(r"mass ratio $m_i/m_j$ (j: a monomer)")
    ax.set_ylabel(r"$\alpha_{i,1}$ (95 % interval)")
    ax.set_title("Fig 5: particle-cluster efficiency" + _scale_tag(scale))
    if trend.get("slope") is not None:
        ax.legend(fontsize=8)
    return save_figure(fig, png, _params(meta, scale, data, trend=trend), dpi)


def fig6(data: pd.DataFrame, png: str, scale: str = "full", meta: Optional[dict] = None, dpi: int = 130) -> FigureOutput:
    """Fig 6: mean +- SD of the monomer's max(y) - y0 over missed encounters vs mass ratio; trend of
    the mean in ln(mass ratio) with standard errors SD/sqrt(n)."""
    d = data[data["n_missed"] > 1]
    se = d["sd_dev"] / np.sqrt(d["n_missed"])
    trend = weighted_trend(np.log(d["mass_ratio"]), d["mean_dev"], np.maximum(se, SIGMA_FLOOR))
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    if len(d):
        ax.errorbar(d["mass_ratio"], d["mean_dev"], yerr=d["sd_dev"], fmt="o", capsize=3, label="mean ± SD")
        _trend_line(ax, d["mass_ratio"], trend, "d mean / d ln($m_i/m_j$)", np.log, color="r", lw=1)
        ax.set_xscale("log")
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no missed encounters", ha="center", transform=ax.transAxes)
    ax.set_xlabel(r"mass ratio $m_i/m_j$")
    ax.set_ylabel(r"max($y$) $-$ $y_0$ of the monomer (units of $a$)")
    ax.set_title("Fig 6: deflection of the monomer over missed encounters" + _scale_tag(scale))
    return save_figure(fig, png, _params(meta, scale, data, trend=trend), dpi)


def fig9(data: pd.DataFrame, png: str, scale: str = "full", meta: Optional[dict] = None, dpi: int = 130) -> FigureOutput:
    """Fig 9: alpha vs SA_j per central i (rod-like, round) with intervals and a trend per central; each point
    labelled with n_j (the size of j varies along S.A._j: postproc/shape_size.py separates the two)."""
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    trends = {}
    for k, (role, d) in enumerate(data.groupby("role", sort=True)):
        lev = _level(d)
        trends[role] = weighted_trend(d["sa_j"], d["alpha"], _sigma(d["alpha_lo"], d["alpha_hi"], lev, d["encounters"]),
                                      lev)
        col = f"C{k}"
        _errorbars(ax, d["sa_j"], d["alpha"], d["alpha_lo"], d["alpha_hi"], ecolor=col)
        sa_i, n_i = float(d["sa_i"].iloc[0]), int(d["n_i"].iloc[0])
        ax.plot(d["sa_j"], d["alpha"], "os^v"[k % 4], color=col, mfc="none" if k else col, label=f"i = {role} ({n_i} spheres, S.A. {sa_i:.2f})")
        _trend_line(ax, d["sa_j"], trends[role], r"d$\alpha$/dS.A.$_j$", color=col, lw=1, ls="--")
        for x, y, nj in zip(d["sa_j"], d["alpha"], d["n_j"]):       # the size of j beside each point
            ax.annotate(f"{int(nj)}", (x, y), xytext=(3, 3 if k % 2 == 0 else -9), textcoords="offset points",
                        fontsize=6, color=col)
    if not len(data):
        ax.text(0.5, 0.5, "no cluster-cluster pairs", ha="center", transform=ax.transAxes)
    else:
        ax.legend(fontsize=7, title="beside each point: n_j", title_fontsize=7)
    ax.set_xlabel(r"S.A.$_j$ (eq 15)")
    ax.set_ylabel(r"$\alpha_{i,j}$ (95 % interval)")
    ax.set_title("Fig 9: cluster-cluster efficiency" + _scale_tag(scale))
    return save_figure(fig, png, _params(meta, scale, data, trends=trends, anisotropy=anisotropy_effect(data)), dpi)


def _level(d: pd.DataFrame) -> float:
    return float(d["level"].iloc[0]) if "level" in d.columns and len(d) else 0.95


def _trend_label(trend: dict, what: str) -> str:
    return f"{what} = {trend['slope']:.3g} [{trend['low']:.3g}, {trend['high']:.3g}]"


def _params(meta, scale, data, **extra) -> dict:
    return dict(meta or {}, scale=scale, points=[plain(r) for r in data.to_dict("records")], **extra)
