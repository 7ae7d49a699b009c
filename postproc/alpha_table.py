"""The alpha table a population balance can use, and a fitted correlation alpha(mass ratio, SA_i, SA_j).

``alpha_table.csv`` (+ JSON sidecar ``alpha_table.csv.json``): one row per pair (:data:`TABLE_COLUMNS`),
built from each pair's collision-map CSV and sidecar (a grid map, ``postproc.efficiency``, or an
adaptive map, ``postproc.estimator``) and the aggregates it names (morphology from
``engines.aggregates.morphology``: SA eq 15, R_out).  ``model_hash`` identifies the physics and
numerics the efficiency was computed with (the map's RunConfig with the vdW cutoff and the
retardation law, the stop criteria and the start distance; not the code version): rows with
different hashes are not one data set, and :func:`fit_correlation` refuses to mix them.

The kernel alpha multiplies (the table's sidecar states it): the shear-induced collision rate of
Smoluchowski, beta_ij = alpha_ij (4/3) gamma (R_out,i + R_out,j)^3, R_out the radius of the sphere
enclosing each aggregate (columns r_out_i_m, r_out_j_m; the radii the maps' start plane is scaled by).
alpha holds for the conditions the maps ran at (:func:`conditions`, read from every map's sidecar:
gamma, A_H, a, the vdW cutoff, the retardation law and its wavelength, no double layer, rigid
aggregates, the start distance, the contact rule); :func:`build_table` refuses maps of different
conditions, the same pair twice (same aggregates, same model hash) and maps of different code
versions, each unless asked (``allow_mixed_conditions``, ``allow_duplicate_pairs``,
``allow_mixed_versions``; the sidecar then says which rows differ).  A map none of whose encounters
was decided gives alpha = NaN with its bracket [alpha_bracket_lo, alpha_bracket_hi] and a note; the
correlation leaves it out and says so.

``mass_ratio`` is m_i/m_j = n_i/n_j (aggregates of equal spheres) everywhere: in the table, the
campaign plan and Figs 5-6.  Correlation (``docs/paper_results.md``): with
ln q = |ln mass_ratio| (= ln(max(n_i, n_j)/min(n_i, n_j)), symmetric in i and j) and s = SA - 1,

    logit alpha = b0 + b1 ln q + b2 (s_i + s_j) + b3 s_i s_j

(symmetric in i and j, as alpha_ij = alpha_ji; alpha in (0, 1)), fitted by weighted least squares
on alpha with each pair's standard error (interval half-width / z).  It records its residuals and
the box it was fitted on; :meth:`Correlation.predict` refuses (or warns, on request) outside it.
Pure pandas/scipy; no ``yade``.

Command line (``make alpha-table CSV="a.csv b.csv"``)::

    python3 -m postproc.alpha_table MAP.csv [MAP2.csv ...] [--out alpha_table.csv] [--allow-partial]
        [--allow-duplicates] [--allow-duplicate-pairs] [--allow-mixed-versions] [--allow-mixed-conditions]

writes the table, its sidecar, and the correlation ``<stem>.correlation.json`` (+ sidecar), or says
plainly why none could be fitted (too few pairs, alpha 0 or 1, mixed model hashes).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Dict, Optional, Sequence

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from scipy.special import expit, logit
from scipy.stats import norm

from engines.aggregates import resolve_aggregate
from engines.aggregates.morphology import morphology
from engines.campaign import fingerprint
from engines.outputs import atomic_write_text, json_default, write_frame, write_sidecar
from engines.studies.map_format import aggregate_digest

from . import efficiency as eff
from . import estimator as est

__all__ = ["TABLE_COLUMNS", "TERMS", "model_hash", "table_row", "build_table", "write_table", "read_table",
           "Correlation", "fit_correlation", "OutsideFitRange", "correlation_path", "main"]

#: the columns of alpha_table.csv, in order
TABLE_COLUMNS = ("pair_id", "file_i", "file_j", "n_i", "n_j", "mass_ratio", "sa_i", "sa_j", "r_out_i_m", "r_out_j_m",
                 "alpha", "alpha_lo", "alpha_hi", "alpha_bracket_lo", "alpha_bracket_hi", "level", "interval",
                 "encounters", "estimator", "n_undetermined", "n_error", "vdw_cutoff_m", "retardation",
                 "model_hash", "code_version", "notes", "source_csv")

COLUMN_DOC = {
    "pair_id": "name of the pair (the map's)", "file_i": "aggregate i (file or builtin name)", "file_j": "aggregate j",
    "n_i": "primary spheres in i", "n_j": "primary spheres in j",
    "mass_ratio": "m_i / m_j = n_i / n_j (equal spheres; the correlation uses |ln mass_ratio|)",
    "sa_i": "shape anisotropy of i (eq 15)", "sa_j": "shape anisotropy of j (eq 15)",
    "r_out_i_m": "R_out of i, m", "r_out_j_m": "R_out of j, m",
    "alpha": "collision efficiency (eq 11) multiplying beta_ij = (4/3) gamma (R_out,i + R_out,j)^3; NaN: not "
             "determined (no encounter decided: see alpha_bracket_lo/hi and notes)", "alpha_lo": "interval, low end", "alpha_hi": "interval, high end",
    "alpha_bracket_lo": "low end with undetermined/error runs as misses",
    "alpha_bracket_hi": "high end with undetermined/error runs as hits",
    "level": "interval level", "interval": "what the interval is (orientation+discretisation: a grid map's, of the continuous "
                "alpha; stratified: an adaptive map's; replicates: a qmc map's)",
    "encounters": "encounters spent", "estimator": "grid (sec 2.3), adaptive-stratified or rqmc-sobol",
    "n_undetermined": "undetermined runs", "n_error": "runs that failed", "vdw_cutoff_m": "vdW cutoff, m (None: none)",
    "retardation": "vdW retardation law", "model_hash": "sha256 (16 hex) of the model parameters (see module doc)",
    "code_version": "the code version the map was computed with (its sidecar's)",
    "notes": "what the row is on purpose (PARTIAL map, alpha not determined; empty: nothing)",
    "source_csv": "the collision-map CSV",
}

#: the kernel alpha multiplies (the table's sidecar)
KERNEL = {"formula": "beta_ij = alpha_ij (4/3) gamma (R_out,i + R_out,j)^3",
          "what": "the shear-induced collision rate of Smoluchowski for simple shear u = gamma y e_z; R_out the "
                  "radius of the sphere enclosing each aggregate (columns r_out_i_m, r_out_j_m), gamma the shear "
                  "rate of 'conditions'",
          "alpha": "the fraction of the Smoluchowski flux through the quarter disc of radius R_out,i + R_out,j "
                   "that aggregates (eq 11), at the conditions of 'conditions' only"}

#: the terms of the correlation's linear predictor (besides the intercept)
TERMS = ("ln_q", "sa_sum", "sa_prod")


# --------------------------------------------------------------------------- one row
def model_hash(sidecar: dict) -> str:
    """sha256 (16 hex digits) of what determines alpha: the RunConfig (vdW cutoff, retardation and every
    other model and numerical parameter; without the code version and the kernels' backend), the stop criteria and the
    start distance."""
    cfg = {k: v for k, v in dict(sidecar.get("config") or {}).items() if k != "version"}
    if isinstance(cfg.get("hydro"), dict):   # the kernels' backend is not a model choice (round-off)
        cfg["hydro"] = {k: v for k, v in cfg["hydro"].items() if k != "backend"}
    rec = {"config": cfg, **{k: sidecar.get(k) for k in ("contact_gap_m", "miss_factor", "max_strain", "max_steps",
                                                         "upstream")}}
    if "recede_factor" in sidecar:   # maps written before the criterion existed keep their hash
        rec["recede_factor"] = sidecar["recede_factor"]
    return fingerprint(rec)[:16]


def _read_sidecar(path: str) -> dict:
    side = path + ".json"
    if not os.path.exists(side):
        raise ValueError(f"{path}: no sidecar {side}")
    with open(side) as fh:
        return json.load(fh)


def conditions(sidecar: dict) -> dict:
    """The physical conditions alpha holds for, read from a map's sidecar (SI units): shear rate gamma, Hamaker
    constant A_H, primary radius a, the vdW cutoff, the retardation law and its wavelength, the double layer (none:
    not modelled), the aggregates' mode (rigid), the start distance (upstream, units of R_out,i + R_out,j), the
    contact rule (gap at contact and the stop rule)."""
    cfg = dict(sidecar.get("config") or {})
    col = dict(cfg.get("colloids") or {})
    model = dict(sidecar.get("model") or {})
    return {"shear_rate_1_s": cfg.get("shear_rate"), "flow": cfg.get("flow"), "hamaker_J": col.get("hamaker"),
            "radius_m": sidecar.get("radius_m") or col.get("radius"), "viscosity_Pa_s": col.get("viscosity"),
            "vdw_cutoff_m": col.get("vdw_cutoff"), "retardation": col.get("retardation"),
            "retardation_wavelength_m": col.get("wavelength"), "double_layer": "none (not modelled)",
            "aggregates": model.get("mode"), "start_distance_R": sidecar.get("upstream"),
            "contact_gap_m": sidecar.get("contact_gap_m"), "contact_rule": "the encounter stops at the first "
            "surface gap below contact_gap_m (aggregated); missed once j has passed i (miss_factor)",
            "miss_factor": sidecar.get("miss_factor")}


def code_version(sidecar: dict) -> Optional[str]:
    """The code version a map was computed with (its RunConfig's, else the sidecar's)."""
    v = (sidecar.get("config") or {}).get("version") or sidecar.get("version")
    return None if v is None else str(v)


def _morph(spec: str, radius: float, record: Optional[dict], base: str):
    s = spec if os.path.isabs(spec) or not os.path.exists(os.path.join(base, spec)) else os.path.join(base, spec)
    agg = resolve_aggregate(s, radius)
    if record and record.get("sha256") and record["sha256"] != aggregate_digest(agg):
        raise ValueError(f"aggregate {spec!r} differs from the one the map ran with (sha256 mismatch)")
    m = morphology(agg.centres, radius)
    return agg.n, m.shape_anisotropy, m.outer_radius


def table_row(csv_path: str, undetermined: str = "exclude", n_boot: int = 2000, seed: int = 0,
              level: float = 0.95, allow_partial: bool = False, allow_duplicates: bool = False) -> dict:
    """One row of the alpha table from a collision-map CSV (grid, adaptive or qmc) and its sidecar; the
    aggregates are read from the files the sidecar names (relative to the CSV's folder or the
    working directory) and checked against the map's digests.  allow_partial, allow_duplicates: read a
    grid map that is not complete / has duplicated rows on purpose (``postproc.campaign_file``; the row's
    notes say PARTIAL).  A map without one decided encounter: alpha NaN, its bracket kept, a note."""
    csv_path = str(csv_path)
    side = _read_sidecar(csv_path)
    col = dict((side.get("config") or {}).get("colloids") or {})
    radius = side.get("radius_m") or col.get("radius")
    if not radius:
        raise ValueError(f"{csv_path}.json: no primary radius (radius_m)")
    base = os.path.dirname(os.path.abspath(csv_path))
    n_i, sa_i, r_i = _morph(side["i"], radius, side.get("agg_i"), base)
    n_j, sa_j, r_j = _morph(side["j"], radius, side.get("agg_j"), base)
    notes = []
    design = est.map_design(side)
    if design != "grid":        # adaptive or qmc (postproc.map_designs)
        r = (est.estimate_from_files if design == "adaptive" else est.qmc_from_files)(csv_path, undetermined=undetermined)
        vals = dict(alpha=r.alpha, alpha_lo=r.ci_low, alpha_hi=r.ci_high, alpha_bracket_lo=r.bracket_low,
                    alpha_bracket_hi=r.bracket_high, level=r.level,
                    interval="stratified" if design == "adaptive" else "replicates", encounters=r.n_encounters,
                    estimator=r.estimator, n_undetermined=r.counts["undetermined"], n_error=r.counts["error"])
        decided = r.counts["aggregated"] + r.counts["missed"]
    else:
        r = eff.collision_efficiency(eff.load_campaign(csv_path, allow_partial, allow_duplicates),
                                     undetermined=undetermined, n_boot=n_boot, seed=seed, level=level)
        vals = dict(alpha=r.alpha, alpha_lo=r.ci_low, alpha_hi=r.ci_high,
                    alpha_bracket_lo=min(r.ci_low, r.alpha_undetermined_miss),
                    alpha_bracket_hi=max(r.ci_high, r.alpha_undetermined_hit), level=level, interval=r.interval,
                    encounters=r.n_runs, estimator="grid", n_undetermined=r.n_undetermined, n_error=r.n_error)
        decided = r.counts["aggregated"] + r.counts["missed"]
        notes += ["PARTIAL: " + c for c in r.caveats]
    if decided == 0:
        vals["alpha"] = float("nan")
        notes.append(f"alpha not determined: no encounter decided (all undetermined or error); bracket "
                     f"[{vals['alpha_bracket_lo']:.4g}, {vals['alpha_bracket_hi']:.4g}]")
    row = {"pair_id": side.get("pair_id") or os.path.splitext(os.path.basename(csv_path))[0],
           "file_i": side["i"], "file_j": side["j"], "n_i": int(n_i), "n_j": int(n_j), "mass_ratio": n_i / n_j,
           "sa_i": sa_i, "sa_j": sa_j, "r_out_i_m": r_i, "r_out_j_m": r_j, **vals,
           "vdw_cutoff_m": col.get("vdw_cutoff"), "retardation": col.get("retardation"),
           "model_hash": model_hash(side), "code_version": code_version(side), "notes": "; ".join(notes),
           "source_csv": csv_path}
    return {c: row[c] for c in TABLE_COLUMNS}


def _pair_key(side: dict, row: dict) -> tuple:
    """The pair's identity (aggregate digests where recorded, else names; unordered: alpha_ij = alpha_ji) and
    the model hash."""
    ids = sorted(str((side.get(k) or {}).get("sha256") or row[f]) for k, f in (("agg_i", "file_i"), ("agg_j", "file_j")))
    return (*ids, row["model_hash"])


def _groups(table: pd.DataFrame, col: str) -> Dict[str, list]:
    return {str(k): list(g["pair_id"]) for k, g in table.groupby(table[col].astype(str), sort=True)}


def build_table(csv_paths: Sequence[str], allow_duplicate_pairs: bool = False, allow_mixed_versions: bool = False,
                allow_mixed_conditions: bool = False, **kw) -> pd.DataFrame:
    """The alpha table of several maps (one row each, in order); kw as :func:`table_row`.  Refuses (ValueError,
    one line naming the files and the option that accepts it) the same pair twice with the same model hash,
    maps of different code versions and maps of different :func:`conditions`, each unless asked."""
    paths = eff.expand_paths(csv_paths)
    rows = [table_row(p, **kw) for p in paths]
    if not rows:
        raise ValueError("no collision maps")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    sides = [_read_sidecar(p) for p in paths]
    seen: Dict[tuple, list] = {}
    for side, row in zip(sides, rows):
        seen.setdefault(_pair_key(side, row), []).append(row["source_csv"])
    dup = [v for v in seen.values() if len(v) > 1]
    if dup and not allow_duplicate_pairs:
        raise ValueError(f"the same pair with the same model hash appears {len(dup[0])} times ({', '.join(dup[0])}"
                         f"{f'; and {len(dup) - 1} more pairs' if len(dup) > 1 else ''}): it would weigh "
                         f"{len(dup[0])}-fold in the correlation; --allow-duplicate-pairs (allow_duplicate_pairs) "
                         f"keeps every row")
    versions = _groups(table, "code_version")
    if len(versions) > 1 and not allow_mixed_versions:
        raise ValueError("the maps come from code versions " + ", ".join(f"{v} ({len(p)} maps)" for v, p in
                         versions.items()) + ": --allow-mixed-versions (allow_mixed_versions) keeps them, the "
                         "sidecar naming each version's rows")
    conds = [conditions(sd) for sd in sides]
    differ = sorted(k for k in conds[0] if len({json.dumps(c[k], sort_keys=True) for c in conds}) > 1)
    if differ and not allow_mixed_conditions:
        other = next(p for p, c in zip(paths, conds) if any(c[k] != conds[0][k] for k in differ))
        raise ValueError(f"the maps ran at different conditions ({', '.join(differ)}: {paths[0]} and {other}): "
                         f"alpha holds for one set; --allow-mixed-conditions (allow_mixed_conditions) keeps them")
    return table


def table_conditions(table: pd.DataFrame) -> dict:
    """The conditions of the table's maps (:func:`conditions`, from their sidecars): {"conditions": the common
    set} or, for a table that mixes them, {"conditions_by_source": per source CSV}."""
    conds = {src: conditions(_read_sidecar(src)) for src in table["source_csv"]}
    if len({json.dumps(c, sort_keys=True) for c in conds.values()}) <= 1:
        return {"conditions": next(iter(conds.values()), {})}
    return {"conditions_by_source": conds, "warning_conditions": "the rows hold for different conditions"}


def _versions_note(table: pd.DataFrame) -> dict:
    versions = _groups(table, "code_version")
    out = {"code_versions": versions}
    if len(versions) > 1:
        hashes = sorted(set(table["model_hash"]))
        out["versions_comparable"] = (
            f"rows of {len(versions)} code versions kept on purpose (allow_mixed_versions); they share "
            f"{'the model hash ' + hashes[0] if len(hashes) == 1 else str(len(hashes)) + ' model hashes'}: every "
            "recorded physical and numerical parameter of their maps is the same (the hash leaves out the code "
            "version); that the versions give the same outcomes at the same parameters is not in the hash: "
            "docs/paper_results.md (the alpha table) says what was checked")
    return out


def write_table(path: str, table: pd.DataFrame, meta: Optional[dict] = None) -> str:
    """Write the table (CSV, 17 digits) and its sidecar (columns, the kernel alpha multiplies, the conditions it
    holds for, the code versions, model hashes, sources); returns path."""
    missing = [c for c in TABLE_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"alpha table lacks columns {missing}")
    write_frame(path, table[list(TABLE_COLUMNS)])
    hashes = sorted(set(table["model_hash"]))
    side = {"what": "collision efficiencies alpha_ij per pair (Frungieri & Vanni eq 11), docs/paper_results.md",
            "kernel": KERNEL, **table_conditions(table), **_versions_note(table),
            "mass_ratio": COLUMN_DOC["mass_ratio"],
            "columns": {c: COLUMN_DOC[c] for c in TABLE_COLUMNS}, "n_pairs": int(len(table)),
            "model_hashes": hashes, "sources": list(table["source_csv"]), **(meta or {})}
    if len(hashes) > 1:
        side["warning"] = f"{len(hashes)} different model parameter sets: do not fit them together"
    write_sidecar(path, side)
    return path


def read_table(path: str) -> pd.DataFrame:
    """Read alpha_table.csv (checks the columns)."""
    df = pd.read_csv(path, dtype={"pair_id": str, "file_i": str, "file_j": str, "retardation": str,
                                  "code_version": str, "notes": str}, keep_default_na=True)
    if "notes" in df.columns:
        df["notes"] = df["notes"].fillna("")
    for c, fill in (("code_version", None), ("notes", "")):      # tables written before these columns existed
        if c not in df.columns:
            df[c] = fill
    missing = [c for c in TABLE_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    return df[list(TABLE_COLUMNS) + [c for c in df.columns if c not in TABLE_COLUMNS]]


# --------------------------------------------------------------------------- the correlation
class OutsideFitRange(ValueError):
    """A prediction asked for outside the range the correlation was fitted on."""


def _features(mass_ratio, sa_i, sa_j) -> Dict[str, np.ndarray]:
    q = np.asarray(mass_ratio, float)
    if np.any(~np.isfinite(q)) or np.any(q <= 0):
        raise ValueError("mass_ratio must be finite and > 0")
    si, sj = np.asarray(sa_i, float) - 1.0, np.asarray(sa_j, float) - 1.0
    if np.any(si < -1e-9) or np.any(sj < -1e-9):
        raise ValueError("shape anisotropy SA must be >= 1 (eq 15)")
    return {"ln_q": np.abs(np.log(q)), "sa_sum": si + sj, "sa_prod": si * sj}


@dataclass(frozen=True)
class Correlation:
    """logit alpha = b0 + sum_t b_t f_t (f: ln q, (SA_i - 1) + (SA_j - 1), (SA_i - 1)(SA_j - 1)).

    coef: (b0, b_t...) in the order ("intercept",) + terms; stderr: their standard errors (scaled by
    sqrt(chi2/dof) when that exceeds 1); ranges: the fitted box {ln_q, sa} ((lo, hi); sa covers both
    SA_i and SA_j); n_pairs, chi2_dof, rms_residual (of alpha), residuals (per pair: alpha, fit,
    residual, normalised residual), model_hash, notes.
    """

    terms: tuple
    coef: tuple
    stderr: tuple
    ranges: dict
    n_pairs: int
    chi2_dof: float
    rms_residual: float
    residuals: tuple
    model_hash: Optional[str]
    notes: tuple = ()
    excluded: tuple = ()

    def predict(self, mass_ratio, sa_i, sa_j, outside: str = "raise") -> np.ndarray:
        """alpha at (mass_ratio = m_i/m_j, either order: the fit sees |ln mass_ratio|; SA_i, SA_j); outside the
        fitted box: "raise" (OutsideFitRange), "warn"
        (a warning, the extrapolated value) or "nan"."""
        if outside not in ("raise", "warn", "nan"):
            raise ValueError(f"outside must be raise, warn or nan, got {outside!r}")
        f = _features(mass_ratio, sa_i, sa_j)
        lq_lo, lq_hi = self.ranges["ln_q"]
        s_lo, s_hi = self.ranges["sa"]
        tol = 1e-9
        sa_i, sa_j = np.asarray(sa_i, float), np.asarray(sa_j, float)
        ok = ((f["ln_q"] >= lq_lo - tol) & (f["ln_q"] <= lq_hi + tol) & (sa_i >= s_lo - tol) & (sa_i <= s_hi + tol)
              & (sa_j >= s_lo - tol) & (sa_j <= s_hi + tol))
        eta = self.coef[0] + sum(b * f[t] for b, t in zip(self.coef[1:], self.terms))
        a = expit(eta)
        if not np.all(ok):
            msg = (f"outside the fitted range of the alpha correlation (mass ratio {math.exp(lq_lo):.3g}.."
                   f"{math.exp(lq_hi):.3g}, SA {s_lo:.3g}..{s_hi:.3g})")
            if outside == "raise":
                raise OutsideFitRange(msg)
            if outside == "warn":
                warnings.warn(msg, stacklevel=2)
            else:
                a = np.where(ok, a, np.nan)
        return a

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def write(self, path: str) -> str:
        """The correlation as JSON (atomic)."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=2, default=json_default))
        return path


def fit_correlation(table: pd.DataFrame, terms: Sequence[str] = TERMS) -> Correlation:
    """Weighted least-squares fit of the correlation (module doc) to an alpha table.

    Each pair weighs 1/sigma^2, sigma = (alpha_hi - alpha_lo)/(2 z) (floored at 1e-4); terms whose
    feature does not vary over the table are dropped (a note says so).  A pair whose alpha is not determined
    (NaN: no encounter of its map was decided) is left out, its reason in ``excluded`` and the notes.  Refuses
    mixed model hashes, alpha outside (0, 1) and fewer pairs than parameters + 1."""
    terms = tuple(terms)
    bad = [t for t in terms if t not in TERMS]
    if bad:
        raise ValueError(f"unknown terms {bad} (known: {TERMS})")
    undet = table["alpha"].isna().to_numpy()
    excluded = tuple({"pair_id": str(r["pair_id"]), "reason": "alpha not determined (no encounter decided): bracket "
                      f"[{float(r.get('alpha_bracket_lo', np.nan)):.4g}, {float(r.get('alpha_bracket_hi', np.nan)):.4g}]"}
                     for _, r in table[undet].iterrows())
    df = table[~undet]
    hashes = sorted(set(df["model_hash"].astype(str)))
    if len(hashes) > 1:
        raise ValueError(f"the table mixes {len(hashes)} model parameter sets ({', '.join(hashes)}): fit one at a time")
    a = df["alpha"].to_numpy(float)
    if np.any(~np.isfinite(a)) or np.any(a <= 0) or np.any(a >= 1):
        raise ValueError("alpha must lie in (0, 1) for the logistic correlation (a pair with alpha 0 or 1 "
                         "cannot be fitted on the logit scale)")
    f = _features(df["mass_ratio"], df["sa_i"], df["sa_j"])
    notes = [f"left out of the fit: {e['pair_id']}: {e['reason']}" for e in excluded]
    used = tuple(t for t in terms if np.ptp(f[t]) > 1e-12)
    if len(used) < len(terms):
        notes.append(f"dropped terms without variation in the table: {sorted(set(terms) - set(used))}")
    X = np.column_stack([np.ones(len(a))] + [f[t] for t in used])
    if len(a) < X.shape[1] + 1:
        raise ValueError(f"{len(a)} pairs for {X.shape[1]} parameters: need at least {X.shape[1] + 1}")
    z = norm.ppf(0.5 + df["level"].to_numpy(float) / 2.0)
    sig = np.maximum((df["alpha_hi"].to_numpy(float) - df["alpha_lo"].to_numpy(float)) / (2 * z), 1e-4)
    b0 = np.linalg.lstsq(X, logit(a), rcond=None)[0]
    sol = least_squares(lambda b: (expit(X @ b) - a) / sig, b0, method="lm")
    res = sol.fun
    dof = len(a) - X.shape[1]
    chi2 = float(res @ res) / dof
    J = sol.jac
    cov = np.linalg.pinv(J.T @ J) * max(1.0, chi2)
    fit = expit(X @ sol.x)
    s = np.concatenate([df["sa_i"].to_numpy(float), df["sa_j"].to_numpy(float)])
    resid = tuple({"pair_id": str(p), "alpha": float(x), "fit": float(y), "residual": float(x - y),
                   "normalised": float(r)} for p, x, y, r in zip(df["pair_id"], a, fit, res))
    poor = [r["pair_id"] for r in resid if abs(r["normalised"]) > 3]
    if poor:
        notes.append(f"does not hold (|residual| > 3 sigma) for: {', '.join(poor)}")
    return Correlation(terms=used, coef=tuple(float(v) for v in sol.x), stderr=tuple(float(v) for v in np.sqrt(np.diag(cov))),
                       ranges={"ln_q": (float(f["ln_q"].min()), float(f["ln_q"].max())), "sa": (float(s.min()), float(s.max()))},
                       n_pairs=int(len(a)), chi2_dof=chi2, rms_residual=float(np.sqrt(np.mean((a - fit) ** 2))),
                       residuals=resid, model_hash=hashes[0] if hashes else None, notes=tuple(notes),
                       excluded=excluded)


# --------------------------------------------------------------------------- command line
PROG = "python3 -m postproc.alpha_table"


def correlation_path(table_path: str) -> str:
    """Where the command line writes the correlation of ``table_path``: ``<stem>.correlation.json``."""
    return os.path.splitext(table_path)[0] + ".correlation.json"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The alpha table of collision maps (grid or adaptive) and "
                                "its fitted correlation alpha(mass ratio, SA_i, SA_j): docs/paper_results.md.")
    eff.add_campaign_arguments(p, n_boot=2000)     # the maps (one pair each), --undetermined, --n-boot, --seed,
    #                                               --allow-partial (row notes: PARTIAL), --allow-duplicates
    p.add_argument("--out", default="alpha_table.csv",
                   help="the table (+ .json sidecar); the correlation goes to <stem>.correlation.json (+ .json) "
                        "(default: alpha_table.csv)")
    p.add_argument("--level", type=float, default=0.95, help="interval level (default 0.95)")
    p.add_argument("--allow-duplicate-pairs", action="store_true",
                   help="keep the same pair given twice with the same model hash (it weighs twice in the fit)")
    p.add_argument("--allow-mixed-versions", action="store_true",
                   help="keep maps of different code versions (the sidecar names each version's rows)")
    p.add_argument("--allow-mixed-conditions", action="store_true",
                   help="keep maps of different conditions (gamma, A_H, a, cutoff, retardation, start, contact: "
                        "the sidecar lists each map's)")
    return p


def _main(argv) -> int:
    from engines.errors import InputError
    from engines.cli import input_errors
    from engines.outputs import check_writable

    args = build_parser().parse_args(argv)
    files = eff.expand_paths(args.files)
    if not files:
        raise InputError(f"no collision maps match {' '.join(args.files)!r}")
    if not 0 < args.level < 1:
        raise InputError(f"--level must be in (0, 1), got {args.level}")
    corr_path = correlation_path(args.out)
    check_writable(args.out, "--out")
    check_writable(corr_path, "the correlation file")
    kw = dict(undetermined=args.undetermined, n_boot=args.n_boot, seed=args.seed, level=args.level)
    allow = dict(allow_partial=args.allow_partial, allow_duplicates=args.allow_duplicates,
                 allow_duplicate_pairs=args.allow_duplicate_pairs, allow_mixed_versions=args.allow_mixed_versions,
                 allow_mixed_conditions=args.allow_mixed_conditions)
    with input_errors():
        try:
            table = build_table(files, **kw, **allow)
        except OSError as exc:
            raise InputError(str(exc)) from None
    try:
        corr = fit_correlation(table)
    except ValueError as exc:
        corr, note = None, f"no correlation fitted: {exc}"
    if corr is None:
        corr_meta = {"note": note}
    else:
        corr.write(corr_path)
        write_sidecar(corr_path, {"what": "fitted correlation of the alpha table (docs/paper_results.md)",
                                  "table": os.path.abspath(args.out), "sources": list(table["source_csv"]), **kw})
        corr_meta = {"file": corr_path, "terms": list(corr.terms), "coef": list(corr.coef),
                     "n_pairs": corr.n_pairs, "chi2_dof": corr.chi2_dof, "ranges": corr.ranges,
                     "notes": list(corr.notes), "excluded": list(corr.excluded)}
    write_table(args.out, table, {"options": {**kw, **{k: v for k, v in allow.items() if v}},
                                  "correlation": corr_meta})
    print(f"wrote {args.out}: {len(table)} pairs, {len(set(table['model_hash']))} model parameter set(s)")
    for pid, row_note in zip(table["pair_id"], table["notes"]):
        if row_note:
            print(f"note: {pid}: {row_note}")
    if corr is None:
        print(note)
        return 0
    lq, sa = corr.ranges["ln_q"], corr.ranges["sa"]
    terms = " ".join(f"{b:+.3g} {t}" for b, t in zip(corr.coef[1:], corr.terms))
    print(f"wrote {corr_path}: correlation logit alpha = {corr.coef[0]:.3g} {terms} ({corr.n_pairs} pairs, "
          f"chi2/dof {corr.chi2_dof:.3g}; fitted on max/min mass ratio {math.exp(lq[0]):.3g}..{math.exp(lq[1]):.3g}, "
          f"SA {sa[0]:.3g}..{sa[1]:.3g})")
    for n in corr.notes:
        print(f"note: {n}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    from engines.cli import run_script
    return run_script(PROG, _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
