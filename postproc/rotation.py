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

import numpy as np

from engines.outputs import atomic_write_text, json_default, write_csv_rows, write_sidecar
from engines.aggregates.morphology import morphology
from engines.studies.rotation import equivalent_aspect_ratio

__all__ = ["zero_crossings", "PeriodEstimate", "measure_period", "fraction_within", "jeffery_period",
           "jeffery_fraction", "jeffery_orbit", "jeffery_omega", "equivalent_aspect_ratio", "orbit_windows",
           "orbit_stats", "spread", "analyse_run", "rotation_figures", "write_summary", "reanalyse", "main",
           "SUMMARY_COLUMNS", "ALIGN_DEG", "SLOW", "ORBIT_QUANTITIES"]

#: the angle to the flow direction within which n1 counts as aligned (the paper's 20 degrees)
ALIGN_DEG = 20.0
#: omega_x / (gamma/2) below which the rotation counts as slow (the rod's long slow phase, Fig 7a)
SLOW = 0.5
#: the per-orbit descriptors of :func:`orbit_stats` (Figs 7-8: what the paper compares)
ORBIT_QUANTITIES = ("omega_mean", "omega_min", "omega_max", "omega_range", "slow_fraction", "n1z_max",
                    "n1z_mean", "n1z_slow", "aligned_when_slow", "within_20deg", "n1x_max")
#: columns of rotation_summary.csv (one row per aggregate and mode)
SUMMARY_COLUMNS = ("label", "file", "n", "sa", "mode", "strain", "jeffery_period_strain", "period_sd_strain",
                   "period_method", "orbits", "orbits_measured", "frac_within_20deg", "fraction_window",
                   "aspect_ratio", "jeffery_theory_period_strain", "jeffery_theory_frac_within_20deg",
                   "steps", "wall_s", "table", "orbit_unit", "orbits_analysed", "omega_mean_record")
#: + per-orbit descriptor q of ORBIT_QUANTITIES: q (mean over the orbits), q_lo, q_hi (their range)
SUMMARY_COLUMNS = SUMMARY_COLUMNS + tuple(f"{q}{e}" for q in ORBIT_QUANTITIES for e in ("", "_lo", "_hi"))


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


# --------------------------------------------------------------------------- per orbit
def orbit_windows(x, n1z, hysteresis: float = 0.2):
    """The complete orbits of a record: ([(x_a, x_b), ...], unit).

    An orbit runs from one n1_z zero crossing (:func:`zero_crossings`) to the next in the same
    direction (the direction with more crossings); unit "orbit", when the record holds two or more.
    Otherwise its complete half orbits (successive crossings: omega_x repeats every half orbit,
    and each half holds one aligned phase), unit "half orbit", so that a short record still shows
    a spread where it has two; none: ([], "none").
    """
    where, direction = zero_crossings(x, n1z, hysteresis)
    if where.size >= 2:
        best = max((1, -1), key=lambda d: int(np.sum(direction == d)))
        c = where[direction == best]
        if c.size >= 3:
            return [(float(a), float(b)) for a, b in zip(c[:-1], c[1:])], "orbit"
        return [(float(a), float(b)) for a, b in zip(where[:-1], where[1:])], "half orbit"
    return [], "none"


def orbit_stats(x, omega_ratio, n1z, n1x, windows, slow: float = SLOW, deg: float = ALIGN_DEG,
                samples: int = 20001) -> dict:
    """The paper's descriptors of Figs 7-8, one value per window (lists, in the order of ``windows``).

    x: strain; omega_ratio: omega_x / (gamma/2); n1z, n1x: n1's flow and vorticity components.
    Time-weighted (linear interpolation onto ``samples`` uniform points of each window):
    omega_mean, omega_min, omega_max, omega_range (max - min: the fluctuation's amplitude, Figs 7a/8a);
    slow_fraction (time with omega_x / (gamma/2) < ``slow``: how long the rotation stays slow);
    n1z_max (max |n1_z|: the best alignment with the flow), n1z_mean, n1z_slow (mean |n1_z| while
    slow; NaN if never slow), aligned_when_slow (n1z_slow - n1z_mean: > 0 when the slow phase is
    the aligned one, Fig 7b); within_20deg (|n1_z| >= cos 20 deg); n1x_max (max |n1_x|: how
    far n1 has left the shear plane).
    """
    x = np.asarray(x, dtype=float)
    cols = [np.asarray(v, dtype=float) for v in (omega_ratio, n1z, n1x)]
    keep = np.isfinite(x) & np.all([np.isfinite(v) for v in cols], axis=0)
    x, (w, z, nx) = x[keep], [v[keep] for v in cols]
    out = {k: [] for k in ORBIT_QUANTITIES}
    for a, b in windows:
        xs = np.linspace(a, b, samples)
        ws, zs, xx = np.interp(xs, x, w), np.abs(np.interp(xs, x, z)), np.abs(np.interp(xs, x, nx))
        is_slow = ws < slow
        z_slow = float(zs[is_slow].mean()) if is_slow.any() else float("nan")
        for k, v in (("omega_mean", ws.mean()), ("omega_min", ws.min()), ("omega_max", ws.max()),
                     ("omega_range", ws.max() - ws.min()), ("slow_fraction", is_slow.mean()),
                     ("n1z_max", zs.max()), ("n1z_mean", zs.mean()), ("n1z_slow", z_slow),
                     ("aligned_when_slow", z_slow - zs.mean()),
                     ("within_20deg", np.mean(zs >= np.cos(np.radians(deg)))), ("n1x_max", xx.max())):
            out[k].append(float(v))
    return out


def spread(values) -> dict:
    """{mean, lo, hi, n} of per-orbit values (lo, hi: their range; NaN ignored; empty: NaN, n 0).
    A deterministic run has no sampling interval: what varies is the orbit, so its range is the interval."""
    v = np.asarray([u for u in values if u is not None and np.isfinite(u)], dtype=float)
    if v.size == 0:
        return {"mean": float("nan"), "lo": float("nan"), "hi": float("nan"), "n": 0}
    return {"mean": float(v.mean()), "lo": float(v.min()), "hi": float(v.max()), "n": int(v.size)}


def jeffery_omega(r: float, slow: float = SLOW) -> dict:
    """Jeffery's spheroid (aspect ratio r) tumbling in the shear plane, omega_x / (gamma/2) over its
    orbit (Jeffery 1922, Proc. R. Soc. Lond. A 102, 161-179; :func:`jeffery_orbit`): mean 2r/(r^2 + 1)
    (the orbit's 2 pi over its period), min 2/(r^2 + 1) (axis along the flow), max 2r^2/(r^2 + 1)
    (along the gradient), and the time fraction below ``slow`` (quadrature over one period)."""
    r = _aspect(r)
    g = np.linspace(0.0, jeffery_period(r), 200001)
    om = jeffery_orbit(g, r)[1]
    return {"omega_mean": 2 * r / (r * r + 1), "omega_min": 2 / (r * r + 1), "omega_max": 2 * r * r / (r * r + 1),
            "slow_fraction": float(np.mean(om < slow))}


# --------------------------------------------------------------------------- one run
def analyse_run(table, rate: float, aspect_ratio: float, deg: float = ALIGN_DEG) -> dict:
    """Period (strain units), aligned fraction and orbit count of one shear run's table (a DataFrame
    with t_s, omega_x, n1_x, n1_z), beside Jeffery's spheroid of ``aspect_ratio``; and the paper's
    descriptors per complete orbit (:func:`orbit_stats`: ``per_orbit`` {quantity: [one per orbit]},
    ``orbit_unit``, ``orbit_windows``; ``<quantity>`` {mean, lo, hi, n}: :func:`spread`), with
    ``omega_mean_record`` (mean omega_x / (gamma/2) over the whole record, time-weighted)."""
    g = table["t_s"].to_numpy(dtype=float) * rate
    n1z = table["n1_z"].to_numpy(dtype=float)
    om = table["omega_x"].to_numpy(dtype=float) / (rate / 2)
    est = measure_period(g, n1z, om)
    window = est.window
    if window is None:
        label = "whole record (no complete half orbit measured)"
    else:
        label = "complete orbits measured" if est.n_periods else "complete half orbits measured"
    strain = float(g[-1]) if g.size else 0.0
    windows, unit = orbit_windows(g, n1z)
    per = orbit_stats(g, om, n1z, table["n1_x"].to_numpy(dtype=float), windows, deg=deg)
    jeff = jeffery_omega(aspect_ratio)
    res = {
        "jeffery_period_strain": est.period, "period_sd_strain": est.sd, "period_method": est.method,
        "orbits": strain / est.period if np.isfinite(est.period) and est.period > 0 else float("nan"),
        "orbits_measured": est.n_periods, "frac_within_20deg": fraction_within(g, n1z, window, deg),
        "fraction_window": label, "strain": strain, "aspect_ratio": aspect_ratio,
        "jeffery_theory_period_strain": jeffery_period(aspect_ratio),
        "jeffery_theory_frac_within_20deg": jeffery_fraction(aspect_ratio, deg),
        "omega_mean_record": (float(np.sum(0.5 * (om[1:] + om[:-1]) * np.diff(g)) / (g[-1] - g[0]))
                              if g.size > 1 else float("nan")),
        "orbit_unit": unit, "orbit_windows": windows, "per_orbit": per, "slow_threshold": SLOW,
    }
    res.update({k: spread(v) for k, v in per.items()})
    res.update({f"jeffery_theory_{k}": v for k, v in jeff.items()})
    return res


# --------------------------------------------------------------------------- figures
def rotation_figures(agg: dict, tables: dict, rate: float, out_dir: str, meta: dict, theta0: float = 0.0,
                     note: str = "", start=None) -> list:
    """The aggregate's paper figure (Fig 7: rod-like, Fig 8: round; postproc.rotation_figures): panels
    a (omega_x / (gamma/2)) and b (n1_z) against strain, every mode of ``tables`` overlaid, Jeffery's
    spheroid from the start angle theta0 (radians); and, with ``start`` = (centres (N, 3) m, radius
    m) of the aggregate as its runs start, panel c (its picture).  Returns the PNG paths."""
    from . import rotation_figures as rf
    pngs = rf.rotation_figures(agg, tables, rate, out_dir, meta, jeffery_orbit, theta0, note, ALIGN_DEG, SLOW)
    if start is not None:
        centres, radius = start
        n1 = morphology(centres, radius).n1 if len(centres) > 1 else None
        pngs.append(rf.aggregate_picture(agg, centres, radius, out_dir, meta, n1))
    return pngs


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
    rows = [dict(label=a["label"], file=a["file"], n=a["n"], sa=a["sa"], mode=m, **_flat(v))
            for a in aggregates for m, v in a["modes"].items()]
    csv = os.path.join(out_dir, "rotation_summary.csv")
    write_csv_rows(csv, SUMMARY_COLUMNS, rows)
    write_sidecar(csv, meta)
    return path


def _flat(mode: dict) -> dict:
    """A mode's summary as one CSV row: each per-orbit spread as q, q_lo, q_hi."""
    row = {k: v for k, v in mode.items() if not isinstance(v, (dict, list))}
    for q in ORBIT_QUANTITIES:
        sp = mode.get(q) if isinstance(mode.get(q), dict) else {}
        row.update({q: sp.get("mean"), f"{q}_lo": sp.get("lo"), f"{q}_hi": sp.get("hi")})
    row["orbits_analysed"] = len(mode.get("orbit_windows") or [])
    return row


def _no_nan(o):
    """JSON has no NaN: non-finite floats become None, recursively."""
    if isinstance(o, dict):
        return {k: _no_nan(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_no_nan(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if np.isfinite(o) else None
    return o


# --------------------------------------------------------------------------- analysis again, from the tables
def reanalyse(out_dir: str) -> str:
    """The analysis of a finished rotation study (``OUT`` of yade_scripts/rotation.py) again from its
    tables, nothing run: each aggregate's modes, figures (panels a-c) and rotation_summary.json/.csv
    rewritten by this code.  The aggregates, their tables, the shear rate and the start orientation are
    read from the summary and the tables' sidecars; the aggregate files from the summary's paths
    (relative to the current folder, as written).  Returns the summary's path; ValueError (one line)
    for a folder that is not a finished study."""
    from scipy.spatial.transform import Rotation

    import pandas as pd

    from engines.aggregates import load_aggregate

    path = os.path.join(out_dir, "rotation_summary.json")
    if not os.path.isfile(path):
        raise ValueError(f"{path!r} does not exist: not a finished rotation study (make rotation)")
    with open(path, encoding="utf-8") as fh:
        old = json.load(fh)
    with open(path + ".json", encoding="utf-8") as fh:
        meta = json.load(fh)
    records = []
    for a in old["aggregates"]:
        tables, sides, modes = {}, {}, {}
        for mode, m in a["modes"].items():
            tab = os.path.join(out_dir, m["table"])
            tables[mode] = pd.read_csv(tab)
            with open(tab + ".json", encoding="utf-8") as fh:
                sides[mode] = json.load(fh)
        rate = float(next(iter(sides.values()))["task"]["config"]["shear_rate"])
        r = float(a["aspect_ratio"])
        for mode, m in a["modes"].items():
            modes[mode] = dict(analyse_run(tables[mode], rate, r), steps=m["steps"], wall_s=m["wall_s"], table=m["table"])
        agg = load_aggregate(a["file"])
        quat = next(iter(sides.values()))["task"]["quat"]
        start = Rotation.from_quat(quat).apply(np.asarray(agg.centres) - np.asarray(agg.centres).mean(axis=0))
        info = {k: a[k] for k in ("label", "file", "n", "sa", "aspect_ratio")}
        scale = meta.get("scale") or {}
        note = "" if scale.get("name", "full") == "full" else (
            f"{scale['name']}: rigid {scale['rigid_orbits']:g} orbits, flexible {scale['flexible_orbits']:g}")
        pngs = rotation_figures(info, tables, rate, out_dir, meta, float(np.radians(scale.get("tilt_deg", 70.0))),
                                note, start=(start, agg.radius))
        for f in a.get("figures", []):                      # the figures this code no longer writes
            old_png = os.path.join(out_dir, f)
            if os.path.abspath(old_png) not in {os.path.abspath(p) for p in pngs}:
                for stale in (old_png, old_png + ".json"):
                    if os.path.exists(stale):
                        os.unlink(stale)
        records.append(dict(info, modes=modes, figures=[os.path.relpath(p, out_dir) for p in pngs],
                            jeffery=dict(a.get("jeffery") or {}, **jeffery_omega(r))))
    return write_summary(out_dir, records, old["scale"], float(old["wall_s"]),
                         dict(meta, reanalysed_by="postproc.rotation (from the tables, nothing rerun)"))


def _main(argv) -> int:
    import argparse

    from engines.cli import input_errors

    p = argparse.ArgumentParser(prog="postproc.rotation", description=reanalyse.__doc__)
    p.add_argument("folder", help="the output folder of a finished rotation study (its rotation_summary.json)")
    args = p.parse_args(argv)
    with input_errors():
        try:
            print(f"summary: {reanalyse(args.folder)}")
        except (OSError, KeyError) as exc:
            raise ValueError(f"{args.folder!r} is not a finished rotation study: {exc!r}") from None
    return 0


def main(argv=None) -> int:
    """``python3 -m postproc.rotation OUT``: :func:`reanalyse` (exit 2 with one line for a bad folder)."""
    import sys

    from engines.cli import run_script
    return run_script("postproc.rotation", _main, sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
