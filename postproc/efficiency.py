"""Collision efficiency of a pair of aggregates from a grid campaign (the paper's eq 11).

Input: one campaign CSV (one row per encounter, written by
``yade_scripts/collision_map.py``) with its JSON sidecar ``FILE.csv.json``.
Positions ``x0, y0`` are in units of R = R_out,i + R_out,j; the grid covers the
quadrant square [0, 1] x [0, 1] with ``grid_n`` x ``grid_n`` cells whose nodes sit
at the cell centres ((ix + 0.5)/grid_n, (iy + 0.5)/grid_n) (section 2.3).

Eq 11 of Frungieri & Vanni:

    alpha = int_{S_sh} gamma y omega(x, y) dS / int_{S_Smol} gamma y dS

with omega(x, y) the fraction of the repetitions started at (x, y) that
aggregated.  The numerator is evaluated cell by cell with omega constant over a
cell; since the flux gamma y is linear in y, int_cell gamma y dS = gamma y_c dA
exactly (y_c the cell centre, dA = 1/grid_n^2).  The denominator is the
Smoluchowski quarter-disc flux int_0^R int gamma y dS = gamma R^3 / 3 (= gamma/3
in these units).  gamma cancels, hence

    alpha = 3 sum_cells omega_c y_c dA           (dimensionless).

Note: a map with every cell of the unit square hit gives alpha = 3/2 exactly
(the square's flux 1/2 against the quarter disc's 1/3) for every grid_n; a map
hit exactly at the nodes inside the circle x^2 + y^2 < r^2 gives alpha -> r^3 as
the grid is refined.

Undetermined runs (neither contact nor a pass before the strain limit) and
error runs (encounters that failed to run: outcome "error", e.g. a numerical
failure recorded by the campaign) are undecided: they are counted and
reported; ``undetermined="exclude"`` (default) removes them from the
denominator of the node fraction, ``"miss"`` counts them as misses (lower end of
the bracket), ``"hit"`` as aggregations (upper end).  Every result also carries
alpha under "miss" and "hit", so the bracket is always visible.

Interval (the primary one, ``ci_low``..``ci_high``; ``interval = "orientation+discretisation"``):
what it covers is the continuous alpha of eq 11, omega(x, y) the orientation-averaged hit
probability, against two errors of the grid estimate, added in variance, alpha -+ z sd:

* orientation sampling: node c's fraction omega_c from its R_c decided repetitions is a
  binomial fraction, variance omega(1 - omega)/R_c, estimated without bias by
  omega_c(1 - omega_c)/(R_c - 1) (R_c >= 2); var_orientation = sum_c (3 y_c dA)^2 of these.
  (The bootstrap over repetitions below estimates omega(1 - omega)/R_c, low by (R_c - 1)/R_c,
  and ignores the discretisation.)
* discretisation (the nodes against the continuous alpha): between two neighbouring nodes c, c'
  (along x or along y) omega changes by d = omega_c - omega_c'; the midpoint rule gives each node
  half the span, so a change at a position uniform over the span errs by d h u, u uniform on
  [-1/2, 1/2]: variance (3 y dA d)^2 / 12 per pair (y: the pair's flux weight), with d^2 estimated
  without bias as d_hat^2 - var(omega_c) - var(omega_c') (floored at 0) and the pairs taken as
  independent.  A smooth omega errs far less (exact for linear omega): conservative there.

Measured coverage of the continuous alpha (``bench/bench_grid_coverage.py``, 200 seeds each):
docs/paper_results.md.  The interval is clipped to [0, 3/2] (the largest value a map allows) and
contains every value the undecided runs allow: it is widened to the bracket miss..hit where that
is wider (an all-undetermined campaign gives [0, 3/2], never a point).  Two single spheres ("monomer" for
both i and j) have no orientation part (their outcome does not depend on orientation); a node of
any other pair with 1 repetition takes omega(1 - omega) of the mean of its 3 x 3 neighbourhood.

Also reported, not primary: the bootstrap over repetitions (``bootstrap_low``, ``bootstrap_high``:
at each node the rows resampled with replacement, percentile interval of ``n_boot`` resamples,
seedable) and the worst-case boundary-cell bound (``grid_low``, ``grid_high``: a cell whose omega
differs from one of its 4 neighbours set to the min (lower) or max (upper) omega of itself and
its neighbours).

What is read, and refused (one line naming the file): postproc/campaign_file.py (:func:`load_campaign`;
its names are importable from here too).

Command line (any design: a map whose sidecar says ``"design": "adaptive"`` or ``"qmc"`` prints its
design's estimate, ``postproc.map_designs.design_estimate``, in the same layout, ``alpha = X`` then
``interval = [lo, hi]``): ``python3 -m postproc.efficiency FILE.csv [FILE2.csv ...] [--undetermined
exclude|miss|hit] [--n-boot 2000] [--seed 0] [--level 0.95] [--json OUT.json]
[--allow-partial] [--allow-duplicates]``; a file that cannot be read: one line, exit status 2.
No ``yade`` import: pure numpy/pandas.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Dict, List, Optional, Sequence

import numpy as np
import pandas as pd

from engines.cli import run_script
from engines.errors import InputError
from engines.outputs import atomic_write_text, json_default
from engines.studies.map_format import OUTCOMES, node_position

from .campaign_file import (REQUIRED_COLUMNS, Campaign, CampaignFileError, campaign_frame, cli_campaigns,
                            expand_paths, grid_caveats, grid_n_of, load_campaign, sidecar_caveats)

__all__ = [
    "OUTCOMES", "UNDETERMINED_POLICIES", "REQUIRED_COLUMNS", "Campaign", "CampaignFileError", "EfficiencyResult",
    "grid_caveats", "sidecar_caveats",
    "load_campaign", "expand_paths", "node_weights", "alpha_from_weights",
    "collision_efficiency", "orientation_free", "format_result", "format_design_result", "add_campaign_arguments",
    "cli_campaigns",
    "PARTIAL_LABEL", "main",
]

#: outcomes that decide nothing: bracketed by the ``undetermined`` policy
UNDECIDED = ("undetermined", "error")
UNDETERMINED_POLICIES = ("exclude", "miss", "hit")


# --------------------------------------------------------------------------- weights
def _check_policy(undetermined: str) -> str:
    if undetermined not in UNDETERMINED_POLICIES:
        raise ValueError(f"undetermined must be one of {UNDETERMINED_POLICIES}, got {undetermined!r}")
    return undetermined


def _omega(n_hit, n_und, n_rows, undetermined: str):
    """Node fraction omega from counts (arrays); NaN where the denominator is 0."""
    n_hit = np.asarray(n_hit, float)
    n_und = np.asarray(n_und, float)
    n_rows = np.asarray(n_rows, float)
    if undetermined == "exclude":
        num, den = n_hit, n_rows - n_und
    elif undetermined == "miss":
        num, den = n_hit, n_rows
    else:
        num, den = n_hit + n_und, n_rows
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def node_weights(data, undetermined: str = "exclude") -> pd.DataFrame:
    """Weights omega of eq 11 on the full grid, one row per node (ix, iy).

    Columns: ix, iy, x_c, y_c (cell centre = node, units of R_out,i + R_out,j),
    n_runs, n_aggregated, n_missed, n_undetermined, n_error, omega (fraction aggregated under
    the ``undetermined`` policy, undetermined and error runs alike; NaN where the node has no
    runs, or only undecided ones under "exclude"), has_data (the node has at least one run).
    """
    _check_policy(undetermined)
    df = campaign_frame(data)
    n = grid_n_of(df)
    node = df["ix"].to_numpy().astype(np.int64) * n + df["iy"].to_numpy().astype(np.int64)
    oc = df["outcome"].to_numpy()
    cnt = {o: np.bincount(node[oc == o], minlength=n * n) for o in OUTCOMES}
    k = np.arange(n * n)
    out = pd.DataFrame({"ix": k // n, "iy": k % n})
    out["x_c"] = node_position(out["ix"], n)
    out["y_c"] = node_position(out["iy"], n)
    out["n_aggregated"] = cnt["aggregated"]
    out["n_missed"] = cnt["missed"]
    out["n_undetermined"] = cnt["undetermined"]
    out["n_error"] = cnt["error"]
    out["n_runs"] = out["n_aggregated"] + out["n_missed"] + out["n_undetermined"] + out["n_error"]
    out["omega"] = _omega(out["n_aggregated"], out["n_undetermined"] + out["n_error"], out["n_runs"],
                          undetermined)
    out["has_data"] = out["n_runs"] > 0
    return out


def alpha_from_weights(omega, y_c, grid_n: int) -> float:
    """Eq 11 on the grid: alpha = sum_c omega_c y_c dA / (1/3), dA = 1/grid_n^2.

    omega: node fractions (NaN counts as 0); y_c: cell-centre y, units of R_out,i + R_out,j.
    """
    w = np.nan_to_num(np.asarray(omega, float), nan=0.0)
    return float(3.0 * np.sum(w * np.asarray(y_c, float)) / grid_n ** 2)


def _grid_bound(weights: pd.DataFrame, n: int):
    """Boundary-cell bound on alpha (see the module docstring); returns (low, high, n_boundary)."""
    w = np.zeros((n, n))
    w[weights["ix"].to_numpy(), weights["iy"].to_numpy()] = np.nan_to_num(weights["omega"].to_numpy(), nan=0.0)
    # 4-neighbours; outside the grid a neighbour equals the cell itself (no information)
    pad = np.pad(w, 1, mode="edge")
    nbs = [pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]]
    lo = np.minimum.reduce([w] + nbs)
    hi = np.maximum.reduce([w] + nbs)
    boundary = lo != hi
    y = np.broadcast_to(node_position(np.arange(n), n)[None, :], (n, n))
    return (alpha_from_weights(lo, y, n), alpha_from_weights(hi, y, n), int(boundary.sum()))


def _policy_counts(weights: pd.DataFrame, undetermined: str):
    """(hits, decided repetitions) per node under the ``undetermined`` policy (arrays)."""
    k = weights["n_aggregated"].to_numpy(float)
    und = (weights["n_undetermined"] + weights["n_error"]).to_numpy(float)
    n = weights["n_runs"].to_numpy(float)
    if undetermined == "exclude":
        return k, n - und
    return (k + und if undetermined == "hit" else k), n


def orientation_free(df: pd.DataFrame) -> bool:
    """Whether the map's outcome cannot depend on orientation: both bodies single spheres ("monomer").  A
    table without the i and j columns (synthetic maps) names no bodies: not known to be orientation-free."""
    if not {"i", "j"} <= set(df.columns):
        return False
    return all(str(v).strip().lower() == "monomer" for c in ("i", "j") for v in pd.unique(df[c]))


def _grid_variances(weights: pd.DataFrame, n: int, undetermined: str, spheres: bool):
    """(var_orientation, var_discretisation) of the grid alpha (see the module docstring)."""
    k, reps = _policy_counts(weights, undetermined)
    om = np.where(reps > 0, k / np.maximum(reps, 1.0), 0.0)
    v = np.where(reps > 1, om * (1.0 - om) / np.maximum(reps - 1.0, 1.0), 0.0)   # unbiased var of omega_c
    y = weights["y_c"].to_numpy(float)
    da = 1.0 / n ** 2
    if not spheres and (reps == 1).any():      # 1 repetition: omega(1 - omega) from the 3 x 3 node mean
        m = np.zeros((n, n))
        has = np.zeros((n, n))
        m[weights["ix"].to_numpy(), weights["iy"].to_numpy()] = np.where(reps > 0, om, 0.0)
        has[weights["ix"].to_numpy(), weights["iy"].to_numpy()] = reps > 0
        s_m, s_h = (sum(np.roll(np.pad(a, 1), (dx, dy), (0, 1))[1:-1, 1:-1] for dx in (-1, 0, 1)
                        for dy in (-1, 0, 1)) for a in (m, has))
        mean = (s_m / np.maximum(s_h, 1.0))[weights["ix"].to_numpy(), weights["iy"].to_numpy()]
        v = np.where(reps == 1, mean * (1.0 - mean), v)
    var_orient = float(np.sum((3.0 * y * da) ** 2 * v))
    grid = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for a, vals in zip(grid, (om, v, y)):
        a[weights["ix"].to_numpy(), weights["iy"].to_numpy()] = vals
    om2, v2, y2 = grid
    var_disc = 0.0
    for ax in (0, 1):                          # neighbour pairs along x (axis 0) and along y (axis 1)
        d2 = np.diff(om2, axis=ax) ** 2
        noise = np.delete(v2, -1, axis=ax) + np.delete(v2, 0, axis=ax)
        y_pair = (np.delete(y2, -1, axis=ax) + np.delete(y2, 0, axis=ax)) / 2.0
        var_disc += float(np.sum((3.0 * y_pair * da) ** 2 * np.maximum(d2 - noise, 0.0) / 12.0))
    return var_orient, var_disc


# --------------------------------------------------------------------------- result
@dataclass
class EfficiencyResult:
    """Collision efficiency alpha_ij of eq 11 with its intervals (all dimensionless).

    alpha: eq 11 under the ``undetermined`` policy.
    ci_low, ci_high: the primary interval, ``interval`` = "orientation+discretisation": alpha -+ z sd
        with sd^2 = sd_orientation^2 + sd_discretisation^2, clipped to [0, 3/2], widened to the
        undecided bracket (module docstring); it covers the continuous alpha.
    sd_orientation, sd_discretisation, sd: the two parts of the grid estimate's error and their sum
        in variance.
    bootstrap_low, bootstrap_high: percentile interval over repetitions (not primary: low by
        (R - 1)/R in variance and blind to the discretisation; collapses to alpha with 1
        repetition per node or n_boot = 0).
    grid_low, grid_high: worst-case boundary-cell bound (not primary), n_boundary_cells.
    alpha_undetermined_miss, alpha_undetermined_hit: the bracket over undecided (undetermined
        and error) runs.
    n_runs, counts (per outcome), n_undetermined, n_error, grid_n, n_nodes, n_nodes_with_data,
    n_nodes_no_weight (nodes whose omega is undefined, counted as 0), reps_min, reps_max,
    hit_on_grid_edge (a cell with omega > 0 touches x = 1 or y = 1: the grid may be too
    small), undetermined (policy), level, n_boot, seed, notes (method, in words),
    ci_widened_to_undecided (the primary interval was widened to the miss..hit bracket),
    caveats (what was read on purpose although the campaign is partial or has duplicated
    rows: such a result is labelled wherever it is printed).
    """

    alpha: float
    ci_low: float
    ci_high: float
    interval: str
    bootstrap_low: float
    bootstrap_high: float
    grid_low: float
    grid_high: float
    n_boundary_cells: int
    alpha_undetermined_miss: float
    alpha_undetermined_hit: float
    n_runs: int
    counts: Dict[str, int]
    n_undetermined: int
    n_error: int
    grid_n: int
    n_nodes: int
    n_nodes_with_data: int
    n_nodes_no_weight: int
    reps_min: int
    reps_max: int
    hit_on_grid_edge: bool
    undetermined: str
    level: float
    n_boot: int
    seed: Optional[int]
    notes: List[str] = field(default_factory=list)
    source: Optional[str] = None
    ci_widened_to_undecided: bool = False
    caveats: List[str] = field(default_factory=list)
    sd_orientation: float = 0.0
    sd_discretisation: float = 0.0
    sd: float = 0.0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _bootstrap(df: pd.DataFrame, n: int, undetermined: str, n_boot: int, seed, level: float):
    """Percentile interval of alpha over resampled repetitions (per node, with replacement)."""
    node = (df["ix"].to_numpy() * n + df["iy"].to_numpy()).astype(np.int64)
    order = np.argsort(node, kind="stable")
    node = node[order]
    hit = (df["outcome"].to_numpy()[order] == "aggregated").astype(float)
    und = np.isin(df["outcome"].to_numpy()[order], UNDECIDED).astype(float)
    uniq, start, k = np.unique(node, return_index=True, return_counts=True)
    row_node = np.repeat(np.arange(len(uniq)), k)          # node slot of each row
    y_c = node_position(uniq % n, n)
    rng = np.random.default_rng(seed)
    alphas = np.empty(n_boot)
    chunk = max(1, min(n_boot, 2_000_000 // max(1, len(node))))
    for b0 in range(0, n_boot, chunk):
        nb = min(chunk, n_boot - b0)
        pick = start[row_node][None, :] + np.floor(
            rng.random((nb, len(node))) * k[row_node][None, :]).astype(np.int64)
        h = hit[pick]
        u = und[pick]
        nh = np.zeros((nb, len(uniq)))
        nu = np.zeros((nb, len(uniq)))
        for arr, tgt in ((h, nh), (u, nu)):
            # sum per node slot: rows are grouped by node, use reduceat
            tgt[:] = np.add.reduceat(arr, start, axis=1)
        om = _omega(nh, nu, k[None, :], undetermined)
        alphas[b0:b0 + nb] = 3.0 * np.nansum(np.nan_to_num(om, nan=0.0) * y_c[None, :], axis=1) / n ** 2
    q = (1.0 - level) / 2.0
    return float(np.quantile(alphas, q)), float(np.quantile(alphas, 1.0 - q))


def collision_efficiency(data, undetermined: str = "exclude", n_boot: int = 2000,
                         seed: Optional[int] = 0, level: float = 0.95, allow_partial: bool = False,
                         allow_duplicates: bool = False) -> EfficiencyResult:
    """Collision efficiency alpha_ij, eq 11, of one campaign (Campaign or DataFrame).

    undetermined: "exclude" (default; out of the node's denominator), "miss" or "hit".
    n_boot: bootstrap resamples over repetitions (0 switches the bootstrap off);
    seed: of the bootstrap; level: of the intervals (0.95).
    allow_partial, allow_duplicates: for a DataFrame, accept an incomplete grid / duplicated
    (ix, iy, rep) rows (:func:`grid_caveats`; a Campaign was checked by :func:`load_campaign`
    and carries its caveats).
    """
    _check_policy(undetermined)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    df = campaign_frame(data)
    if len(df) == 0:
        raise ValueError("empty campaign")
    if isinstance(data, Campaign):
        caveats = list(data.caveats)
    else:
        caveats = grid_caveats(df, allow_partial, allow_duplicates, where="campaign DataFrame")
    n = grid_n_of(df)
    w = node_weights(df, undetermined)
    alpha = alpha_from_weights(w["omega"], w["y_c"], n)
    a_miss = alpha_from_weights(node_weights(df, "miss")["omega"], w["y_c"], n)
    a_hit = alpha_from_weights(node_weights(df, "hit")["omega"], w["y_c"], n)
    g_lo, g_hi, n_bd = _grid_bound(w, n)
    reps = w.loc[w["has_data"], "n_runs"]
    reps_min, reps_max = int(reps.min()), int(reps.max())
    if n_boot > 0 and reps_max > 1:
        b_lo, b_hi = _bootstrap(df, n, undetermined, int(n_boot), seed, level)
    else:
        b_lo = b_hi = alpha
    counts = {o: int((df["outcome"] == o).sum()) for o in OUTCOMES}
    om = np.nan_to_num(w["omega"].to_numpy(), nan=0.0)
    edge = bool(((om > 0) & ((w["ix"].to_numpy() == n - 1) | (w["iy"].to_numpy() == n - 1))).any())
    n_no_weight = int(w["omega"].isna().sum())
    notes = [
        "alpha = 3 sum_c omega_c y_c / grid_n^2 (eq 11; cell flux gamma y_c dA exact, "
        "Smoluchowski quarter-disc flux gamma R^3/3)",
        f"undetermined runs: {counts['undetermined']}, policy '{undetermined}'; "
        f"bracket miss..hit = [{a_miss:.4f}, {a_hit:.4f}]",
    ]
    if counts["error"]:
        notes.append(f"error runs (encounters that failed to run): {counts['error']}, bracketed like the "
                     f"undetermined ones (policy '{undetermined}')")
    spheres = orientation_free(df)
    var_o, var_d = _grid_variances(w, n, undetermined, spheres)
    sd = float(np.sqrt(var_o + var_d))
    z = NormalDist().inv_cdf(0.5 + level / 2.0)
    interval = "orientation+discretisation"
    lo, hi = max(0.0, alpha - z * sd), min(1.5, alpha + z * sd)
    notes.append(f"interval: alpha -+ {z:.3f} sd, {100 * level:g} %, of the continuous alpha: orientation "
                 f"sampling sd {np.sqrt(var_o):.4f} (unbiased binomial variance per node"
                 + ("; 0: two spheres, orientation-free" if spheres else
                    "; 1 repetition: omega(1 - omega) of the 3 x 3 node mean" if reps_min <= 1 else "")
                 + f") and discretisation sd {np.sqrt(var_d):.4f} (neighbour-pair step model), added in "
                 f"variance; clipped to [0, 3/2]")
    if reps_max > 1 and n_boot > 0:
        notes.append(f"bootstrap over repetitions (not primary): [{b_lo:.4f}, {b_hi:.4f}], {int(n_boot)} "
                     f"resamples, seed {seed}")
    notes.append(f"worst-case boundary-cell bound (not primary): [{g_lo:.4f}, {g_hi:.4f}], "
                 f"{n_bd} boundary cells")
    if n_no_weight:
        notes.append(f"{n_no_weight} nodes without a defined omega (no runs, or only undetermined "
                     f"ones under 'exclude') counted as omega = 0")
    if edge:
        notes.append("WARNING: hits on the grid's outer edge (x or y = 1): the collision section may "
                     "extend beyond the grid")
    widened = a_miss < lo or a_hit > hi        # every value the undecided runs allow
    if widened:
        lo, hi = min(lo, a_miss), max(hi, a_hit)
        notes.append(f"interval widened to contain the undecided bracket miss..hit "
                     f"[{a_miss:.4f}, {a_hit:.4f}]")
    if counts["aggregated"] + counts["missed"] == 0:
        notes.append("WARNING: no encounter was decided (all undetermined or error): alpha is not "
                     "determined by this campaign")
    for c in caveats:
        notes.append("CAVEAT: " + c)
    return EfficiencyResult(
        alpha=alpha, ci_low=lo, ci_high=hi, interval=interval,
        bootstrap_low=b_lo, bootstrap_high=b_hi, grid_low=g_lo, grid_high=g_hi,
        n_boundary_cells=n_bd, alpha_undetermined_miss=a_miss, alpha_undetermined_hit=a_hit,
        n_runs=int(len(df)), counts=counts, n_undetermined=counts["undetermined"], n_error=counts["error"],
        grid_n=n,
        n_nodes=n * n, n_nodes_with_data=int(w["has_data"].sum()), n_nodes_no_weight=n_no_weight,
        reps_min=reps_min, reps_max=reps_max, hit_on_grid_edge=edge, undetermined=undetermined,
        level=level, n_boot=int(n_boot), seed=seed, notes=notes,
        source=data.path if isinstance(data, Campaign) else None,
        ci_widened_to_undecided=widened, caveats=caveats,
        sd_orientation=float(np.sqrt(var_o)), sd_discretisation=float(np.sqrt(var_d)), sd=sd,
    )


PARTIAL_LABEL = "  [PARTIAL campaign, read on purpose: see CAVEAT]"


def format_result(r: EfficiencyResult) -> str:
    """Human-readable lines; the first is ``alpha = 0.xxxx`` (followed by :data:`PARTIAL_LABEL` when the
    result has caveats)."""
    pct = f"{100 * r.level:g} %"
    what = (f"{pct}, of the continuous alpha: orientation sd {r.sd_orientation:.4f}, "
            f"discretisation sd {r.sd_discretisation:.4f}")
    if r.ci_widened_to_undecided:
        what += "; widened to the undecided bracket"
    lines = [
        f"alpha = {r.alpha:.4f}" + (PARTIAL_LABEL if r.caveats else ""),
        f"  interval = [{r.ci_low:.4f}, {r.ci_high:.4f}] ({what})",
    ]
    if r.reps_max > 1 and r.n_boot > 0:
        lines.append(f"  bootstrap over repetitions = [{r.bootstrap_low:.4f}, {r.bootstrap_high:.4f}] "
                     f"(not primary: orientation only, {r.n_boot} resamples, seed {r.seed})")
    lines.append(f"  grid bound = [{r.grid_low:.4f}, {r.grid_high:.4f}] "
                 f"(worst case, boundary-cell bound, {r.n_boundary_cells} boundary cells)")
    lines.append(f"  undetermined = {r.n_undetermined} (policy '{r.undetermined}'; "
                 f"as miss..hit: [{r.alpha_undetermined_miss:.4f}, {r.alpha_undetermined_hit:.4f}])")
    if r.n_error:
        lines.append(f"  error = {r.n_error} (encounters that failed to run: bracketed like undetermined)")
    lines.append("  outcomes: " + ", ".join(f"{k}={v}" for k, v in r.counts.items() if v or k != "error")
                 + f" (n_runs={r.n_runs}, grid {r.grid_n}x{r.grid_n}, reps/node {r.reps_min}"
                 + (f"..{r.reps_max}" if r.reps_max != r.reps_min else "") + ")")
    for note in r.notes:
        if note.startswith(("WARNING", "CAVEAT")) or "without a defined omega" in note:
            lines.append("  " + note)
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI
def add_campaign_arguments(p: argparse.ArgumentParser, n_boot: int = 2000) -> None:
    """The campaign files and the eq 11 options shared by the post-processing command lines."""
    p.add_argument("files", nargs="+", help="campaign CSV(s) (globs allowed)")
    p.add_argument("--undetermined", choices=UNDETERMINED_POLICIES, default="exclude",
                   help="treatment of undetermined (and error) runs in omega (default: exclude)")
    p.add_argument("--n-boot", type=int, default=n_boot, help=f"bootstrap resamples (default {n_boot}; 0: off)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--allow-partial", action="store_true",
                   help="read a campaign that is not complete or does not match its sidecar, or an incomplete "
                        "grid, on purpose (results labelled PARTIAL)")
    p.add_argument("--allow-duplicates", action="store_true",
                   help="read duplicated (ix, iy, rep) rows as extra repetitions (results labelled)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.efficiency",
                                description="Collision efficiency alpha (eq 11) of campaign CSVs.")
    add_campaign_arguments(p, n_boot=2000)
    p.add_argument("--level", type=float, default=0.95, help="interval level (default 0.95)")
    p.add_argument("--json", default=None, help="also write all results to this JSON file")
    return p


def format_design_result(r, design: str, caveats: Sequence[str] = ()) -> str:
    """Lines of a sampling design's estimate (adaptive: ``EstimatorResult``, qmc: ``QmcResult``), in
    the grid's layout: ``alpha = X`` then ``interval = [lo, hi]``."""
    pct = f"{100 * r.level:g} %"
    if design == "qmc":
        what = (f"qmc: {'t over' if r.interval == 't' else r.interval + ','} {len(r.n_per_replicate)} "
                f"scrambled Sobol' replicates, {pct}")
    else:
        what = f"adaptive: stratified, Jeffreys with the effective sample size, {pct}, {r.n_strata} strata"
    lines = [f"alpha = {r.alpha:.4f}" + (PARTIAL_LABEL if caveats else ""),
             f"  interval = [{r.ci_low:.4f}, {r.ci_high:.4f}] ({what})",
             f"  undetermined = {r.counts.get('undetermined', 0)} (policy '{r.undetermined}'; "
             f"as miss..hit: [{r.bracket_low:.4f}, {r.bracket_high:.4f}])",
             "  outcomes: " + ", ".join(f"{k}={v}" for k, v in r.counts.items() if v or k != "error")
             + f" (n_runs={r.n_encounters}, design {design})"]
    lines += ["  " + n for n in r.notes if n.startswith(("WARNING", "ASSUMPTION"))]
    lines += ["  CAVEAT: " + c for c in caveats]
    return "\n".join(lines)


def _one(args, path: str):
    """(printed lines, JSON record) of one map, whatever its design (``postproc.map_designs.map_design``)."""
    from .map_designs import design_estimate, design_of_file

    try:
        design, meta = design_of_file(path)
        if design != "grid":
            r, caveats = design_estimate(path, meta, args.undetermined, args.allow_partial)
            return format_design_result(r, design, caveats), dict(r.to_dict(), design=design, source=path,
                                                                   caveats=list(caveats))
        c = load_campaign(path, args.allow_partial, args.allow_duplicates)
    except (ValueError, OSError, KeyError) as exc:       # CampaignFileError is a ValueError
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(msg if str(path) in msg else f"{path}: {msg}") from None
    r = collision_efficiency(c, undetermined=args.undetermined, n_boot=args.n_boot, seed=args.seed, level=args.level)
    return format_result(r), dict(r.to_dict(), design="grid")


def _main(argv) -> int:
    args = build_parser().parse_args(argv)
    files = expand_paths(args.files)
    if not files:
        raise InputError(f"no campaign files match {' '.join(args.files)!r}")
    done = [_one(args, f) for f in files]          # every file read before anything is printed
    for k, (f, (text, _)) in enumerate(zip(files, done)):
        if k:
            print()
        print(f)
        print(text)
    if args.json:
        atomic_write_text(args.json, json.dumps([d for _, d in done], indent=2, default=json_default))
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line (module doc); a file that cannot be read: one line, status 2."""
    return run_script("efficiency", _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
