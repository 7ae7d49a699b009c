"""One aggregate tumbling in shear: the paper's Figs 7-8 and what they say (the rotation runs of make paper).

Analysis of the time series of ``engines.yade.runs.run_shear_single`` (columns SHEAR_COLUMNS:
t_s, omega_x, ..., n1_x, n1_y, n1_z) in the paper's flow u = gamma y e_z (flow z, gradient y,
vorticity x):

* :func:`zero_crossings` / :func:`measure_period`: the Jeffery period in strain units from the
  crossings of n1_z through zero (n1 passes the gradient direction twice per orbit, once each
  way; the period is the mean spacing of crossings in the same direction), with fallbacks that
  say what they measured (twice the spacing of successive n1_z crossings; twice the period of
  omega_x, which repeats every half orbit);
* :func:`fraction_within`: the fraction of the orbit that n1 spends within 20 degrees of the
  flow direction (|n1_z| >= cos 20 deg), time-weighted over the complete orbits measured (or,
  short of one, the complete half orbits: each holds one aligned phase);
* Jeffery's theory for a spheroid of aspect ratio r tumbling in the shear plane:
  :func:`jeffery_period` 2 pi (r + 1/r) (strain units), :func:`jeffery_fraction`
  2 atan(r tan 20 deg) / pi, :func:`jeffery_orbit` n1_z(strain) and omega_x / (gamma/2);
  ``equivalent_aspect_ratio`` (engines.studies.rotation) r = a1 / sqrt(a2 a3) of the
  inertia-equivalent ellipsoid (semi-axes from the principal moments, eq 14);
* :func:`analyse_run` (one table -> one summary dict), :func:`rotation_figures` (Fig 7:
  omega_x / (gamma/2) against strain, Fig 8: n1_z against strain, rigid and flexible overlaid,
  Jeffery's spheroid dashed; PNG + JSON sidecar each), :func:`write_summary`
  (rotation_summary.json + rotation_summary.csv, sidecars).

The simulations are run by ``yade_scripts/rotation.py`` (engines.studies.rotation); methods in
docs/paper_results.md.  No ``yade`` import; matplotlib with the Agg backend.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from engines.outputs import atomic_write_text, json_default, write_csv_rows, write_sidecar  # noqa: E402
from engines.studies.rotation import equivalent_aspect_ratio  # noqa: E402

__all__ = ["zero_crossings", "PeriodEstimate", "measure_period", "fraction_within", "jeffery_period",
           "jeffery_fraction", "jeffery_orbit", "equivalent_aspect_ratio", "analyse_run", "rotation_figures",
           "write_summary", "SUMMARY_COLUMNS", "ALIGN_DEG"]

#: the angle to the flow direction within which n1 counts as aligned (the paper's 20 degrees)
ALIGN_DEG = 20.0
#: columns of rotation_summary.csv (one row per aggregate and mode)
SUMMARY_COLUMNS = ("label", "file", "n", "sa", "mode", "strain", "jeffery_period_strain", "period_sd_strain",
                   "period_method", "orbits", "orbits_measured", "frac_within_20deg", "fraction_window",
                   "aspect_ratio", "jeffery_theory_period_strain", "jeffery_theory_frac_within_20deg",
                   "steps", "wall_s", "table")


# --------------------------------------------------------------------------- signal analysis
def zero_crossings(x, s, hysteresis: float = 0.2):
    """Crossings of the signal ``s`` (sampled at increasing ``x``) through zero.

    Returns (where, direction): the interpolated x of each crossing (linear between the last
    sample on the old side and the next one) and +1 (upward) / -1 (downward).  A crossing counts
    only once the signal has gone past +-hysteresis * max|s| on the new side (a Schmitt trigger:
    jitter about zero is one crossing, not several); the first sample is on the side of its sign.  NaN samples are dropped.
    """
    x = np.asarray(x, dtype=float)
    s = np.asarray(s, dtype=float)
    if x.shape != s.shape or x.ndim != 1:
        raise ValueError(f"x and s must be 1-D arrays of one length, got {x.shape} and {s.shape}")
    keep = np.isfinite(x) & np.isfinite(s)
    x, s = x[keep], s[keep]
    if x.size < 2 or not np.any(s):
        return np.empty(0), np.empty(0, dtype=int)
    h = hysteresis * float(np.max(np.abs(s)))
    side = np.where(s > h, 1, np.where(s < -h, -1, 0))
    if side[0] == 0:
        side[0] = int(np.sign(s[0]))            # a start inside the band is on its own side
    decided = np.flatnonzero(side)
    where, direction = [], []
    for k_prev, k in zip(decided[:-1], decided[1:]):
        if side[k] == side[k_prev]:
            continue
        old = side[k_prev]
        on_old = np.flatnonzero(s[k_prev:k] * old > 0)
        j = k_prev + int(on_old[-1])             # the last sample on the old side before the new side
        where.append(x[j] + s[j] * (x[j + 1] - x[j]) / (s[j] - s[j + 1]))
        direction.append(int(side[k]))
    return np.asarray(where, dtype=float), np.asarray(direction, dtype=int)


@dataclass(frozen=True)
class PeriodEstimate:
    """A period measured from a signal.

    period: the period (units of x; NaN: none could be measured); sd: the standard deviation of
    the single-orbit periods (NaN with fewer than two); n_periods: the complete orbits between
    the first and last crossing of one direction (0 for a fallback); window: (x_a, x_b), the
    complete orbits measured, or with n_periods = 0 the complete half orbits, or None; method:
    how it was measured, in words.
    """

    period: float
    sd: float
    n_periods: int
    window: Optional[tuple]
    method: str


def _same_direction_periods(where, direction):
    spans = [np.diff(where[direction == d]) for d in (1, -1)]
    d = np.concatenate(spans)
    best = max((1, -1), key=lambda dd: int(np.sum(direction == dd)))
    w = where[direction == best]
    return d, (float(w[0]), float(w[-1])) if w.size >= 2 else None, w.size - 1


def measure_period(x, n1z, omega=None, hysteresis: float = 0.2) -> PeriodEstimate:
    """The orbit period of a tumbling aggregate from n1_z(x) (and omega_x(x) as a fallback).

    1. n1_z crossings (:func:`zero_crossings`) in the same direction are one orbit apart: the
       period is the mean of their spacings (both directions pooled), sd their spread; the window
       of complete orbits is that of the direction with more crossings.
    2. Only one crossing each way: twice the spacing of successive crossings (half orbits).
    3. Fewer than two n1_z crossings: omega_x repeats every half orbit, so twice the mean spacing
       of same-direction crossings of omega_x - mean(omega_x).
    Otherwise NaN, and the method says why.
    """
    where, direction = zero_crossings(x, n1z, hysteresis)
    if where.size >= 2:
        d, window, n = _same_direction_periods(where, direction)
        if d.size:
            return PeriodEstimate(float(d.mean()), float(d.std(ddof=1)) if d.size > 1 else float("nan"), int(n),
                                  window, f"mean spacing of same-direction n1_z zero crossings ({d.size} spacings, "
                                  f"up and down pooled)")
        half = np.diff(where)
        return PeriodEstimate(float(2 * half.mean()), float("nan"), 0, (float(where[0]), float(where[-1])),
                              f"twice the spacing of successive n1_z zero crossings ({half.size} half orbit(s))")
    if omega is not None:
        om = np.asarray(omega, dtype=float)
        wo, do = zero_crossings(x, om - np.nanmean(om), hysteresis)
        if wo.size >= 2:
            d, _, _ = _same_direction_periods(wo, do)
            if d.size:
                return PeriodEstimate(float(2 * d.mean()), float(2 * d.std(ddof=1)) if d.size > 1 else float("nan"),
                                      0, None, f"twice the period of omega_x ({d.size} half orbit(s); "
                                               f"fewer than two n1_z crossings)")
    return PeriodEstimate(float("nan"), float("nan"), 0, None,
                          "no period: fewer than two n1_z zero crossings and no repeating omega_x")


def fraction_within(x, n1z, window: Optional[tuple] = None, deg: float = ALIGN_DEG, samples: int = 20001) -> float:
    """Fraction of ``window`` (default: the whole record) in which |n1_z| >= cos(deg): n1 within
    ``deg`` degrees of the flow direction (either way: n1 is an axis).  Time-weighted: n1_z is
    interpolated linearly between the samples onto ``samples`` uniform points of the window."""
    x = np.asarray(x, dtype=float)
    s = np.abs(np.asarray(n1z, dtype=float))
    keep = np.isfinite(x) & np.isfinite(s)
    x, s = x[keep], s[keep]
    if x.size < 2:
        return float("nan")
    a, b = (x[0], x[-1]) if window is None else window
    if not (b > a):
        raise ValueError(f"the window must have b > a, got {window}")
    xs = np.linspace(a, b, samples)
    return float(np.mean(np.interp(xs, x, s) >= np.cos(np.radians(deg))))


# --------------------------------------------------------------------------- Jeffery's theory
def jeffery_period(r: float) -> float:
    """Jeffery's period of a spheroid of aspect ratio r in simple shear, strain units: 2 pi (r + 1/r)."""
    r = _aspect(r)
    return float(2 * np.pi * (r + 1 / r))


def jeffery_fraction(r: float, deg: float = ALIGN_DEG) -> float:
    """Fraction of a Jeffery orbit in the shear plane with the axis within ``deg`` of the flow:
    tan(theta) = tan(psi) / r with psi uniform in time, so 2 atan(r tan deg) / pi (r = 1: deg/90)."""
    r = _aspect(r)
    return float(2 * np.arctan(r * np.tan(np.radians(deg))) / np.pi)


def jeffery_orbit(strain, r: float, theta0: float = 0.0):
    """Jeffery's orbit in the shear plane: (n1_z, omega_x / (gamma/2)) at ``strain`` (gamma t).

    theta is the axis' angle from the flow direction (theta0 at strain 0), psi = atan2(r sin theta,
    cos theta) advances at the uniform rate r / (r^2 + 1) per unit strain, theta = atan2(sin psi,
    r cos psi), n1_z = cos theta, omega_x / (gamma/2) = 2 (cos^2 theta + r^2 sin^2 theta) / (r^2 + 1).
    """
    r = _aspect(r)
    g = np.asarray(strain, dtype=float)
    psi = np.arctan2(r * np.sin(theta0), np.cos(theta0)) + g * r / (r * r + 1)
    th = np.arctan2(np.sin(psi), r * np.cos(psi))
    c, s = np.cos(th), np.sin(th)
    return c, 2 * (c * c + r * r * s * s) / (r * r + 1)


def _aspect(r) -> float:
    r = float(r)
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"aspect ratio must be finite and > 0, got {r}")
    return r


# --------------------------------------------------------------------------- one run
def analyse_run(table, rate: float, aspect_ratio: float, deg: float = ALIGN_DEG) -> dict:
    """Period (strain units), aligned fraction and orbit count of one shear run's table (a DataFrame
    with t_s, omega_x, n1_z), beside Jeffery's spheroid of ``aspect_ratio``."""
    g = table["t_s"].to_numpy(dtype=float) * rate
    n1z = table["n1_z"].to_numpy(dtype=float)
    est = measure_period(g, n1z, table["omega_x"].to_numpy(dtype=float))
    window = est.window
    if window is None:
        label = "whole record (no complete half orbit measured)"
    else:
        label = "complete orbits measured" if est.n_periods else "complete half orbits measured"
    strain = float(g[-1]) if g.size else 0.0
    return {
        "jeffery_period_strain": est.period, "period_sd_strain": est.sd, "period_method": est.method,
        "orbits": strain / est.period if np.isfinite(est.period) and est.period > 0 else float("nan"),
        "orbits_measured": est.n_periods, "frac_within_20deg": fraction_within(g, n1z, window, deg),
        "fraction_window": label, "strain": strain, "aspect_ratio": aspect_ratio,
        "jeffery_theory_period_strain": jeffery_period(aspect_ratio),
        "jeffery_theory_frac_within_20deg": jeffery_fraction(aspect_ratio, deg),
    }


# --------------------------------------------------------------------------- figures
def _save(fig, png: str, params: dict) -> str:
    os.makedirs(os.path.dirname(os.path.abspath(png)), exist_ok=True)
    fig.savefig(png, dpi=130, bbox_inches="tight")
    plt.close(fig)
    write_sidecar(png, params)
    return png


_STYLE = {"rigid": dict(color="C0", lw=1.4), "flexible": dict(color="C3", lw=1.0, alpha=0.85)}


def rotation_figures(agg: dict, tables: dict, rate: float, out_dir: str, meta: dict,
                     theta0: float = 0.0, note: str = "") -> list:
    """Fig 7 (omega_x / (gamma/2) against strain) and Fig 8 (n1_z against strain) of one aggregate,
    every mode in ``tables`` ({mode: DataFrame}) overlaid, Jeffery's equivalent spheroid dashed
    (started at the aggregate's initial angle theta0 to the flow, radians).  ``agg``: label, file,
    n, sa, aspect_ratio.  Returns the two PNG paths (JSON sidecars beside them)."""
    r = agg["aspect_ratio"]
    g_max = max(float(t["t_s"].iloc[-1]) * rate for t in tables.values())
    gj = np.linspace(0.0, g_max, 2000)
    nz_j, om_j = jeffery_orbit(gj, r, theta0)
    title = f"{agg['label']}: N = {agg['n']}, S.A. = {agg['sa']:.2f}" + (f" ({note})" if note else "")
    written = []
    for fig_no, column, ylabel, jeff in ((7, "omega_x", r"$\omega_x / (\dot\gamma/2)$", om_j),
                                         (8, "n1_z", r"$n_{1,z}$", nz_j)):
        fig, ax = plt.subplots(figsize=(6.4, 3.4))
        for mode, t in tables.items():
            y = t[column].to_numpy(dtype=float)
            if column == "omega_x":
                y = y / (rate / 2)
            ax.plot(t["t_s"].to_numpy(dtype=float) * rate, y, label=mode, **_STYLE.get(mode, {}))
        if column == "n1_z":
            first = next(iter(tables.values()))["n1_z"].to_numpy(dtype=float)
            jeff = jeff * (np.sign(first[0]) * np.sign(np.cos(theta0)) or 1.0)   # n1 is an axis: match the sign
            ax.axhspan(np.cos(np.radians(ALIGN_DEG)), 1.0, color="0.9", zorder=0)
            ax.axhspan(-1.0, -np.cos(np.radians(ALIGN_DEG)), color="0.9", zorder=0,
                       label=f"within {ALIGN_DEG:g} deg of the flow")
        ax.plot(gj, jeff, "k--", lw=0.8, label=f"Jeffery spheroid r = {r:.2f}")
        ax.set_xlabel(r"strain $\dot\gamma t$")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Fig {fig_no}. {title}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
        png = os.path.join(out_dir, f"fig{fig_no}_{column}_{agg['label']}.png")
        written.append(_save(fig, png, dict(meta, figure=f"Fig {fig_no}: {column} against strain",
                                            aggregate=agg, theta0_rad=theta0, modes=list(tables))))
    return written


# --------------------------------------------------------------------------- outputs
def write_summary(out_dir: str, aggregates: Sequence[dict], scale: str, wall_s: float, meta: dict) -> str:
    """rotation_summary.json ({"aggregates": [...], "scale", "wall_s"}; the interface the report
    builder reads: per aggregate label, file (as given or library folder + summary.csv's name),
    n, sa, modes {mode: {jeffery_period_strain, frac_within_20deg, orbits, ...}}, figures (paths
    relative to ``out_dir``); NaN as null) and rotation_summary.csv (SUMMARY_COLUMNS, one row per
    aggregate and mode), each with a JSON sidecar of ``meta``.  Returns the JSON's path."""
    path = os.path.join(out_dir, "rotation_summary.json")
    payload = {"aggregates": list(aggregates), "scale": scale, "wall_s": float(wall_s)}
    atomic_write_text(path, json.dumps(_no_nan(payload), indent=2, default=json_default) + "\n")
    write_sidecar(path, meta)
    rows = [dict(label=a["label"], file=a["file"], n=a["n"], sa=a["sa"], mode=m, **v)
            for a in aggregates for m, v in a["modes"].items()]
    csv = os.path.join(out_dir, "rotation_summary.csv")
    write_csv_rows(csv, SUMMARY_COLUMNS, rows)
    write_sidecar(csv, meta)
    return path


def _no_nan(o):
    """JSON has no NaN: non-finite floats become None, recursively."""
    if isinstance(o, dict):
        return {k: _no_nan(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_no_nan(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if np.isfinite(o) else None
    return o
