"""The plan of the paper's aggregate campaigns (the paper's sections 4-5), chosen from a library.

Pure and deterministic (no ``yade``, no randomness): the same library summary and
:class:`PlanParams` give the same plan, row for row.

* **Section 4, particle-cluster (Figs 5-6):** aggregates i of ``n_sizes`` sizes spanning the mass
  ratio 1..``core_max`` (size 1 = the builtin ``monomer``: the monomer-monomer pair) chosen
  geometrically (the available size nearest in log to each of ``geomspace(1, core_max, n_sizes)``,
  no size twice), plus ``n_beyond`` sizes in (core_max, beyond_max] where the library has them;
  ``per_size`` aggregates per size spread over its SA range (the aggregates at the evenly spaced
  ranks of the size's SA order: the smallest and largest SA for two), each i against a monomer
  j.  ``scatter_sizes`` (0: every size) limits the sizes that get ``per_size`` aggregates to
  those with the widest SA range (the others get the median-SA one).
* **Section 4 from a supplementary library** (optional, :func:`select_supplement`): a second library
  (another run of the same Monte Carlo + DEM process, e.g. more primaries to reach larger sizes)
  fills sizes the primary library lacks, never replaces one it has: ``n_supplement`` of the sizes
  in [2, ``beyond_max``] that only the supplement has (nearest in log to ``geomspace`` over their
  range), ``supplement_per_size`` aggregates each spread over SA, each against a monomer.  The
  primary's selection is unchanged by it (the plan with a supplement is the plan without it plus
  these rows, after the other section-4 rows).
* **Section 5, cluster-cluster (Fig 9):** central i = the ``rod-like`` aggregate of
  ``rod_n`` spheres with SA nearest ``rod_sa`` (paper: 12, 3.3) and the ``round`` one of
  ``round_n`` spheres with SA nearest ``round_sa`` (6, 1.5) (a library without that size: the
  nearest size in log, with a note); against the same ``n_j`` aggregates j of sizes
  ``j_sizes`` spanning SA (for each of ``linspace(min SA, max SA, n_j)`` the unused candidate of
  nearest SA; ties: smaller n, then smaller id), the centrals themselves excluded.
* **Estimator per pair** (:func:`choose_estimator`): the grid of ``grid_n`` x ``grid_n`` nodes x
  ``reps`` orientations, or the adaptive estimator (``engines.studies.estimator``), whichever needs
  fewer encounters for the grid's interval width, by the measured encounter ratios of
  ``docs/paper_results.md`` (:data:`ADAPTIVE_RATIO`) and the adaptive design's pilot minimum.
  Two monomers: about 0.28 of the grid's encounters (so the adaptive estimator at 20 x 20, the
  grid at 6 x 6 where the pilot alone, 72, exceeds the grid's 36); aggregates: 1551-1561 of a
  1600 budget and the target width reached in only 63-68 % of runs, i.e. never cheaper, so
  aggregate pairs take the grid.  The rule and the numbers are recorded per pair.

Outputs (:func:`write_plan`): ``plan.csv`` (:data:`PLAN_COLUMNS`, + sidecar with the parameters,
the library's digest and the selection notes), ``grid_pairs.txt`` and ``adaptive_pairs.txt``
(pair tables of ``yade_scripts/collision_map.py --table``: ``i j --pair-id ... --grid-n ...``;
the adaptive rows carry ``--est-*`` options for ``yade_scripts/adaptive_map.py``).
"""
from __future__ import annotations

import dataclasses
import math
import os
import shlex
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from .estimator import EstimatorParams

from .. import __version__
from ..errors import InputError
from ..outputs import atomic_write_text, file_sha256, write_frame, write_sidecar
from .collision_map import default_pair_id

__all__ = ["SCALES", "PlanParams", "LIBRARY_COLUMNS", "PLAN_COLUMNS", "ADAPTIVE_RATIO", "EstimatorChoice",
           "read_library", "choose_estimator", "select_particle_cluster", "select_supplement", "select_centrals",
           "select_cluster_cluster", "select_fig3_pair", "select_same_size_j", "select_j_ends", "select_more_centrals", "build_plan", "write_plan", "map_csv", "MAP_DIRS", "encounter_seconds",
           "check_pairs"]

SCALES = ("quick", "full")
#: the columns a library summary must have (file relative to the library folder)
LIBRARY_COLUMNS = ("file", "n", "r_out_m", "sa", "rg_m", "id")
PLAN_COLUMNS = ("section", "pair_id", "i", "j", "n_i", "n_j", "mass_ratio", "sa_i", "sa_j", "role",
                "estimator", "grid_n", "reps", "encounters", "encounters_grid", "encounters_adaptive",
                "est_cpu_s", "rule", "scale")

#: measured encounters of the adaptive estimator per grid encounter at the grid's interval width
#: (docs/paper_results.md, synthetic maps): two monomers 111/400 and 103/400 (<= 0.28); aggregates
#: 1551-1561 of a 1600 budget, target reached in 63-68 % of runs: not below 1
ADAPTIVE_RATIO = {"orientation-free": 0.28, "aggregates": 1.0}


@dataclass(frozen=True)
class PlanParams:
    """What the campaigns of sections 4-5 contain (module doc); :meth:`for_scale` gives the two scales.

    scale: "quick" (coarse, labelled so in every output) or "full" (the paper's resolution).
    grid_n, reps: grid nodes per side and orientations per node (monomer pairs: 1 orientation).
    n_sizes: sizes of i in 1..core_max (section 4), size 1 (the monomer) included.
    core_max: largest size of the paper's range (20).
    n_beyond, beyond_max: further sizes in (core_max, beyond_max] where the library has them.
    per_size: aggregates per size (morphology scatter); scatter_sizes: how many sizes get them (0: all).
    n_supplement, supplement_per_size: section-4 sizes taken from a supplementary library (sizes the
        primary lacks, in [2, beyond_max]) and aggregates per such size; unused without a supplement.
    rod_n, rod_sa, round_n, round_sa: the central aggregates of section 5 (paper: 12 / 3.3, 6 / 1.5).
    n_j: aggregates j against each central; j_min, j_max: their size range.
    target_half_width: the interval half-width an adaptive pair must reach (the grid's; None: its budget).
    seed: orientation seed of every map.
    fig3: plan the paper's Fig 3 pair (the library's aggregates of its sizes with R_out nearest its).
    fig3_n_i: spheres of the Fig 3 pair's i (paper: 6).
    fig3_r_out_i: R_out of the Fig 3 pair's i, m (paper: 1.7e-6).
    fig3_n_j: spheres of the Fig 3 pair's j (paper: 5).
    fig3_r_out_j: R_out of the Fig 3 pair's j, m (paper: 1.95e-6).
    n_shape_sizes: sizes of j with a smallest- and a largest-S.A. aggregate against both centrals (0: none).
    n_more_centrals: central aggregates beyond the two, S.A. spread, against the same j (0: none).
    j_ends: a j of j_min and of j_max spheres (or the nearest size) against both centrals where the j lack them.
    extra_grid_n: the grid of the Fig 3, same-size j, j-end and further-central rows (None: grid_n).
    """

    scale: str = field(default="full", metadata={"choices": SCALES})
    grid_n: int = 20
    reps: int = 4
    n_sizes: int = 10
    core_max: int = 20
    n_beyond: int = 4
    beyond_max: int = 50
    per_size: int = 2
    scatter_sizes: int = 0
    n_supplement: int = 5
    supplement_per_size: int = 2
    rod_n: int = 12
    rod_sa: float = 3.3
    round_n: int = 6
    round_sa: float = 1.5
    n_j: int = 8
    j_min: int = 2
    j_max: int = 20
    target_half_width: Optional[float] = 0.057
    seed: int = 0
    # the paper's Fig 3 pair; Fig 9's size and shape of j separated, the paper's j range, further centrals
    fig3_n_i: int = 6
    fig3_r_out_i: float = 1.7e-6
    fig3: bool = True
    fig3_n_j: int = 5
    fig3_r_out_j: float = 1.95e-6
    n_shape_sizes: int = 5
    j_ends: bool = True
    n_more_centrals: int = 2
    extra_grid_n: Optional[int] = None

    @classmethod
    def for_scale(cls, scale: str, **kw) -> "PlanParams":
        """full: 20 x 20 x 4, 10 + 4 sizes x 2 aggregates (+ 5 x 2 from a supplement), 8 j per central;
        quick: 6 x 6 x 2, 8 sizes (2 aggregates at 2 of them; + 2 x 1 from a supplement), 5 j per central
        (about 20 pairs, 1400 encounters)."""
        if scale not in SCALES:
            raise ValueError(f"scale must be one of {SCALES}, got {scale!r}")
        base = {} if scale == "full" else dict(grid_n=6, reps=2, n_sizes=8, n_beyond=0, scatter_sizes=2, n_j=5,
                                              n_supplement=2, supplement_per_size=1, target_half_width=None,
                                              n_shape_sizes=1, n_more_centrals=0, j_ends=False, extra_grid_n=4)
        base.update(kw)
        return cls(scale=scale, **base)

    def __post_init__(self) -> None:
        def need(ok, what):
            if not ok:
                raise ValueError(f"PlanParams: {what}")
        need(self.scale in SCALES, f"scale must be one of {SCALES}, got {self.scale!r}")
        for name in ("grid_n", "reps", "n_sizes", "per_size", "n_j", "rod_n", "round_n", "j_min",
                     "supplement_per_size"):
            need(int(getattr(self, name)) >= 1, f"{name} must be >= 1, got {getattr(self, name)}")
        need(int(self.n_beyond) >= 0, f"n_beyond must be >= 0, got {self.n_beyond}")
        need(int(self.n_supplement) >= 0, f"n_supplement must be >= 0, got {self.n_supplement}")
        need(self.core_max >= 2 and self.beyond_max >= self.core_max,
             f"need 2 <= core_max <= beyond_max, got {self.core_max}, {self.beyond_max}")
        need(self.j_max >= self.j_min, f"j_max ({self.j_max}) must be >= j_min ({self.j_min})")
        need(int(self.scatter_sizes) >= 0, f"scatter_sizes must be >= 0 (0: all), got {self.scatter_sizes}")
        for name in ("rod_sa", "round_sa"):
            need(math.isfinite(getattr(self, name)) and getattr(self, name) >= 1, f"{name} must be >= 1")
        need(self.target_half_width is None or (math.isfinite(self.target_half_width) and self.target_half_width > 0),
             f"target_half_width must be > 0 or None, got {self.target_half_width}")
        need(int(self.seed) >= 0, f"seed must be >= 0, got {self.seed}")
        need(int(self.fig3_n_i) >= 1 and int(self.fig3_n_j) >= 1, "fig3_n_i and fig3_n_j must be >= 1")
        for name in ("fig3_r_out_i", "fig3_r_out_j"):
            need(math.isfinite(getattr(self, name)) and getattr(self, name) > 0, f"{name} must be > 0 (m)")
        for name in ("n_shape_sizes", "n_more_centrals"):
            need(int(getattr(self, name)) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        need(self.extra_grid_n is None or int(self.extra_grid_n) >= 1,
             f"extra_grid_n must be >= 1 or None, got {self.extra_grid_n}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- the library
def read_library(folder: str) -> pd.DataFrame:
    """The library's summary.csv (:data:`LIBRARY_COLUMNS`) with ``path`` = folder/file; InputError
    for a missing summary, missing columns, bad values or a missing aggregate file."""
    summary = os.path.join(folder, "summary.csv")
    if not os.path.exists(summary):
        raise InputError(f"no aggregate library at {folder!r} (no summary.csv): make aggregates AGG_OUT={folder}")
    try:
        lib = pd.read_csv(summary, float_precision="round_trip")   # the exact SA: ties break the same way
    except (OSError, ValueError) as exc:
        raise InputError(f"{summary}: cannot read it: {exc}") from None
    missing = [c for c in LIBRARY_COLUMNS if c not in lib.columns]
    if missing:
        raise InputError(f"{summary}: missing columns {missing} (needs {list(LIBRARY_COLUMNS)})")
    if lib.empty:
        raise InputError(f"{summary}: no aggregates")
    n = pd.to_numeric(lib["n"], errors="coerce")
    sa = pd.to_numeric(lib["sa"], errors="coerce")
    if n.isna().any() or (n < 1).any() or (n != n.round()).any():
        raise InputError(f"{summary}: column n must hold whole numbers >= 1")
    if sa.isna().any() or (sa < 1 - 1e-9).any():
        raise InputError(f"{summary}: column sa must hold numbers >= 1 (eq 15)")
    lib = lib.assign(n=n.astype(int), sa=sa.astype(float), path=[os.path.join(folder, str(f)) for f in lib["file"]])
    absent = [p for p in lib["path"] if not os.path.exists(p)]
    if absent:
        raise InputError(f"{summary}: {len(absent)} aggregate file(s) missing, e.g. {absent[0]!r}")
    return lib.sort_values(["n", "id"], kind="stable").reset_index(drop=True)


# --------------------------------------------------------------------------- estimator choice
@dataclass(frozen=True)
class EstimatorChoice:
    """Which estimator a pair takes, the encounters each would need, and the rule in words."""

    estimator: str
    encounters_grid: int
    encounters_adaptive: int
    rule: str

    @property
    def encounters(self) -> int:
        return self.encounters_grid if self.estimator == "grid" else self.encounters_adaptive


def choose_estimator(n_i: int, n_j: int, grid_n: int, reps: int) -> EstimatorChoice:
    """Grid or adaptive, whichever needs fewer encounters for the grid's width (module doc); a tie is the grid."""
    free = n_i == 1 and n_j == 1
    kind = "orientation-free" if free else "aggregates"
    design = EstimatorParams.orientation_free() if free else EstimatorParams()
    grid = int(grid_n) ** 2 * (1 if free else int(reps))
    pilot = design.strata ** 2 * design.pilot
    adaptive = max(pilot, int(math.ceil(round(ADAPTIVE_RATIO[kind] * grid, 9))))   # 0.28 x 400 = 112, not 113
    est = "adaptive" if adaptive < grid else "grid"
    rule = (f"{kind}: adaptive needs max(pilot {pilot}, {ADAPTIVE_RATIO[kind]} x grid) = {adaptive} "
            f"vs grid {grid}: {est}")
    return EstimatorChoice(est, grid, adaptive, rule)


def encounter_seconds(n_spheres) -> np.ndarray:
    """CPU seconds of one encounter of n_i + n_j spheres (measured on the 2-core development box:
    2 spheres 0.4 s, 13 spheres 1.1 s, 24 spheres 1.6 s; a budget, not a promise)."""
    return 0.35 + 0.05 * np.asarray(n_spheres, float)


# --------------------------------------------------------------------------- selection
def _nearest_log(available: Sequence[int], targets, used=()) -> List[int]:
    """For each target the available size nearest in log (ties: smaller), no size twice."""
    chosen, pool = [], [int(a) for a in sorted(set(available)) if int(a) not in set(used)]
    for t in targets:
        if not pool:
            break
        best = min(pool, key=lambda a: (abs(math.log(a) - math.log(t)), a))
        chosen.append(best)
        pool.remove(best)
    return sorted(chosen)


def _spread_by_sa(rows: pd.DataFrame, k: int) -> pd.DataFrame:
    """k aggregates of one size at evenly spaced ranks of their SA order (k = 1: the median)."""
    s = rows.sort_values(["sa", "id"], kind="stable")
    m = len(s)
    if k >= m:
        return s
    idx = [(m - 1) // 2] if k == 1 else sorted(set(int(round(v)) for v in np.linspace(0, m - 1, k)))
    return s.iloc[idx]


def select_particle_cluster(lib: pd.DataFrame, p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """Section 4's aggregates i (rows of the library; size 1 = a 'monomer' row), and notes."""
    notes = []
    sizes_core = [s for s in lib["n"].unique() if 2 <= s <= p.core_max]
    core = _nearest_log([1] + sizes_core, np.geomspace(1, p.core_max, p.n_sizes))
    if len(core) < p.n_sizes:
        notes.append(f"section 4: the library has {len(core)} sizes in 1..{p.core_max}, fewer than {p.n_sizes}")
    beyond_avail = [s for s in lib["n"].unique() if p.core_max < s <= p.beyond_max]
    beyond = []
    if p.n_beyond and beyond_avail:
        lo = min(beyond_avail)
        beyond = _nearest_log(beyond_avail, np.geomspace(lo, max(beyond_avail), p.n_beyond))
    elif p.n_beyond:
        notes.append(f"section 4: the library has no sizes in ({p.core_max}, {p.beyond_max}]")
    sizes = [s for s in core + beyond if s > 1]
    by_size = {s: lib[lib["n"] == s] for s in sizes}
    ranges = sorted(sizes, key=lambda s: (-(by_size[s]["sa"].max() - by_size[s]["sa"].min()), s))
    multi = [s for s in ranges if len(by_size[s]) > 1]
    scatter = set(multi[:p.scatter_sizes] if p.scatter_sizes else multi)
    parts = [_spread_by_sa(by_size[s], p.per_size if s in scatter else 1) for s in sizes]
    short = [s for s in sizes if len(by_size[s]) < p.per_size and (s in scatter or not p.scatter_sizes)]
    if short:
        notes.append(f"section 4: sizes with fewer than {p.per_size} aggregates in the library: {short}")
    out = pd.concat(parts) if parts else lib.iloc[:0]
    if 1 in core:
        mono = pd.DataFrame([{"file": "monomer", "n": 1, "sa": 1.0, "id": -1, "path": "monomer"}])
        out = pd.concat([mono, out], ignore_index=True)
    return out.reset_index(drop=True), notes


def select_supplement(lib: pd.DataFrame, supplement: pd.DataFrame, p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """Section 4's aggregates i from a supplementary library (module doc): of the sizes in
    [2, beyond_max] the supplement has and ``lib`` lacks, ``n_supplement`` nearest in log to
    geomspace over their range, ``supplement_per_size`` each spread over SA; and notes."""
    notes = []
    have = set(int(s) for s in lib["n"].unique())
    avail = sorted(int(s) for s in supplement["n"].unique() if 2 <= s <= p.beyond_max and int(s) not in have)
    if not p.n_supplement:
        return supplement.iloc[:0], notes
    if not avail:
        notes.append(f"section 4: the supplementary library has no size in 2..{p.beyond_max} the library lacks")
        return supplement.iloc[:0], notes
    sizes = _nearest_log(avail, np.geomspace(avail[0], avail[-1], p.n_supplement))
    parts = [_spread_by_sa(supplement[supplement["n"] == s], p.supplement_per_size) for s in sizes]
    short = [s for s in sizes if (supplement["n"] == s).sum() < p.supplement_per_size]
    if short:
        notes.append(f"section 4: sizes with fewer than {p.supplement_per_size} aggregates in the supplement: {short}")
    notes.append(f"section 4: sizes {sizes} from the supplementary library (it adds sizes {avail})")
    return pd.concat(parts).reset_index(drop=True), notes


def select_centrals(lib: pd.DataFrame, p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """Section 5's central aggregates (rows with ``role`` rod-like / round), and notes."""
    rows, notes = [], []
    for role, n, sa in (("rod-like", p.rod_n, p.rod_sa), ("round", p.round_n, p.round_sa)):
        sizes = [s for s in lib["n"].unique() if s >= 2]
        if not sizes:
            raise InputError("the library has no aggregate of 2 or more spheres")
        size = _nearest_log(sizes, [n])[0]
        if size != n:
            notes.append(f"section 5: no {n}-sphere aggregate in the library; the {role} central has {size}")
        cand = lib[lib["n"] == size].assign(dsa=lambda d: (d["sa"] - sa).abs())
        best = cand.sort_values(["dsa", "id"], kind="stable").iloc[0]
        rows.append(dict(best.drop("dsa"), role=role))
    out = pd.DataFrame(rows)
    if out["path"].nunique() < len(out):
        raise InputError("section 5: the rod-like and the round central are the same aggregate (library too small)")
    return out, notes


def select_cluster_cluster(lib: pd.DataFrame, centrals: pd.DataFrame, p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """Section 5's aggregates j (the same for every central), spanning SA (module doc), and notes."""
    cand = lib[(lib["n"] >= p.j_min) & (lib["n"] <= p.j_max) & ~lib["path"].isin(set(centrals["path"]))]
    notes = []
    if len(cand) < p.n_j:
        notes.append(f"section 5: only {len(cand)} candidate aggregates j of {p.j_min}..{p.j_max} spheres "
                     f"(asked for {p.n_j})")
    if cand.empty:
        return cand, notes
    targets = np.linspace(cand["sa"].min(), cand["sa"].max(), min(p.n_j, len(cand)))
    left, picked = cand.copy(), []
    for t in targets:
        k = left.assign(d=(left["sa"] - t).abs()).sort_values(["d", "n", "id"], kind="stable").index[0]
        picked.append(left.loc[k])
        left = left.drop(index=k)
    return pd.DataFrame(picked).sort_values(["sa", "n", "id"], kind="stable").reset_index(drop=True), notes


#: the S.A. spread a size of j needs to enter the same-size rows (doublets all have S.A. 2.449)
SHAPE_MIN_SA_SPREAD = 0.3


def select_fig3_pair(lib: pd.DataFrame, p: PlanParams) -> Tuple[Optional[tuple], List[str]]:
    """The paper's Fig 3 pair: of each size (fig3_n_i, fig3_n_j) the aggregate with R_out nearest the paper's
    (ties: smaller id; i and j never the same file); (row_i, row_j) or None, and notes saying how near."""
    if not p.fig3:
        return None, []
    picked, notes = [], []
    for n, r in ((p.fig3_n_i, p.fig3_r_out_i), (p.fig3_n_j, p.fig3_r_out_j)):
        cand = lib[(lib["n"] == n) & ~lib["path"].isin([q["path"] for q in picked])]
        if cand.empty:
            return None, [f"Fig 3: no {n}-sphere aggregate in the library: the paper's pair is not planned"]
        best = cand.assign(d=(cand["r_out_m"] - r).abs()).sort_values(["d", "id"], kind="stable").iloc[0]
        picked.append(best.drop("d"))
        notes.append(f"Fig 3: the paper's {n}-sphere aggregate (R_out {r * 1e6:.3g} um): {best['file']} with R_out "
                     f"{best['r_out_m'] * 1e6:.3g} um ({(best['r_out_m'] - r) / r:+.1%})")
    return tuple(picked), notes


def select_same_size_j(lib: pd.DataFrame, excluded: Sequence[str], p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """Aggregates j of the same size with different S.A.: of the sizes in j_min..j_max whose aggregates (the
    ``excluded`` paths left out) span at least SHAPE_MIN_SA_SPREAD in S.A., ``n_shape_sizes`` nearest in log
    to geomspace over them, the smallest- and the largest-S.A. aggregate of each; and notes."""
    if not p.n_shape_sizes:
        return lib.iloc[:0], []
    cand = lib[(lib["n"] >= p.j_min) & (lib["n"] <= p.j_max) & ~lib["path"].isin(set(excluded))]
    spread = cand.groupby("n")["sa"].agg(lambda v: float(v.max() - v.min()))
    sizes = sorted(int(n) for n, v in spread.items() if v >= SHAPE_MIN_SA_SPREAD)
    if not sizes:
        return lib.iloc[:0], [f"section 5: no size of j in {p.j_min}..{p.j_max} spans {SHAPE_MIN_SA_SPREAD} in S.A."]
    chosen = _nearest_log(sizes, np.geomspace(sizes[0], sizes[-1], p.n_shape_sizes))
    out = pd.concat([_spread_by_sa(cand[cand["n"] == n], 2) for n in chosen]).reset_index(drop=True)
    return out, [f"section 5: j of the same size with the smallest and largest S.A. at sizes {chosen}"]


def select_more_centrals(lib: pd.DataFrame, centrals: pd.DataFrame, excluded: Sequence[str],
                         p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """``n_more_centrals`` central aggregates of round_n..rod_n spheres (``excluded`` paths and the centrals left
    out) with S.A. nearest the inner points of linspace over the S.A. range of the centrals and these
    candidates (ties: smaller n, then id); role central-3, central-4, ...; and notes."""
    if not p.n_more_centrals:
        return lib.iloc[:0].assign(role=[]), []
    lo_n, hi_n = sorted((p.round_n, p.rod_n))
    cand = lib[(lib["n"] >= lo_n) & (lib["n"] <= hi_n) & ~lib["path"].isin(set(excluded) | set(centrals["path"]))]
    notes = []
    if len(cand) < p.n_more_centrals:
        notes.append(f"section 5: only {len(cand)} further central candidates of {lo_n}..{hi_n} spheres")
    if cand.empty:
        return lib.iloc[:0].assign(role=[]), notes
    sa = np.concatenate([cand["sa"].to_numpy(float), centrals["sa"].to_numpy(float)])
    targets = np.linspace(sa.min(), sa.max(), min(p.n_more_centrals, len(cand)) + 2)[1:-1]
    left, picked = cand.copy(), []
    for k, t in enumerate(targets):
        i = left.assign(d=(left["sa"] - t).abs()).sort_values(["d", "n", "id"], kind="stable").index[0]
        picked.append(dict(left.loc[i], role=f"central-{k + 3}"))
        left = left.drop(index=i)
    out = pd.DataFrame(picked)
    notes.append(f"section 5: further centrals {list(out['file'])} (S.A. {', '.join(f'{v:.3g}' for v in out['sa'])})")
    return out, notes


def select_j_ends(lib: pd.DataFrame, used: pd.DataFrame, excluded: Sequence[str],
                  p: PlanParams) -> Tuple[pd.DataFrame, List[str]]:
    """The paper's j range 2-20 covered: for j_min and j_max, when no j in ``used`` has that size, the
    median-S.A. aggregate of it (``excluded`` paths left out), or of the size in j_min..j_max nearest in log
    the library has (a note says so; the supplement is not used: the plan with it stays the plan without
    it plus its own rows); and notes."""
    if not p.j_ends:
        return lib.iloc[:0], []
    have = set(int(n) for n in used["n"])
    pool = lib[(lib["n"] >= p.j_min) & (lib["n"] <= p.j_max) & ~lib["path"].isin(set(excluded))]
    parts, notes = [], []
    for n in (p.j_min, p.j_max):
        if pool.empty:
            break
        size = _nearest_log(pool["n"].unique(), [n])[0]
        if size != n:
            notes.append(f"section 5: no {n}-sphere j in the library; the j-range end has {size}")
        if size in have:
            continue
        parts.append(_spread_by_sa(pool[pool["n"] == size], 1))
        have.add(size)
    if not parts:
        return lib.iloc[:0], notes
    out = pd.concat(parts).reset_index(drop=True)
    notes.append(f"section 5: j-range ends {sorted(int(v) for v in out['n'])} against both centrals")
    return out, notes


def extra_rows(lib: pd.DataFrame, cen: pd.DataFrame, js: pd.DataFrame, p: PlanParams,
               have: Sequence[str]) -> Tuple[List[dict], List[str]]:
    """The rows after sections 4-5 (:func:`build_plan`): the same-size j and the j-range ends
    (:func:`select_j_ends`) against both centrals (cluster-cluster-shape), the further centrals against the j (cluster-cluster-centrals), the Fig 3 pair
    (fig3), on the extra_grid_n grid; a pair already planned is not repeated."""
    q = dataclasses.replace(p, grid_n=p.extra_grid_n) if p.extra_grid_n else p
    shape, n1 = select_same_size_j(lib, list(cen["path"]), p)
    ends, n0 = select_j_ends(lib, pd.concat([js, shape]), list(cen["path"]), p)
    shape = pd.concat([shape, ends], ignore_index=True)
    more, n2 = select_more_centrals(lib, cen, list(js["path"]) + list(shape["path"]), p)
    pair3, n3 = select_fig3_pair(lib, p)
    n1 = n1 + n0
    rows = [_pair("cluster-cluster-shape", c, r, q, c["role"]) for _, c in cen.iterrows() for _, r in shape.iterrows()]
    rows += [_pair("cluster-cluster-centrals", c, r, q, c["role"]) for _, c in more.iterrows() for _, r in js.iterrows()]
    if pair3 is not None:
        rows.append(_pair("fig3", pair3[0], pair3[1], q, "paper's pair"))
    seen, out = set(have), []
    for r in rows:
        if r["pair_id"] not in seen:
            seen.add(r["pair_id"])
            out.append(r)
    return out, n1 + n2 + n3


def _pair(section: str, ri, rj, p: PlanParams, role: str) -> dict:
    c = choose_estimator(int(ri["n"]), int(rj["n"]), p.grid_n, p.reps)
    reps = 1 if int(ri["n"]) == 1 and int(rj["n"]) == 1 else p.reps
    n_sph = int(ri["n"]) + int(rj["n"])
    return {"section": section, "pair_id": default_pair_id(str(ri["path"]), str(rj["path"])),
            "i": str(ri["path"]), "j": str(rj["path"]), "n_i": int(ri["n"]), "n_j": int(rj["n"]),
            "mass_ratio": int(ri["n"]) / int(rj["n"]), "sa_i": float(ri["sa"]), "sa_j": float(rj["sa"]),
            "role": role, "estimator": c.estimator, "grid_n": p.grid_n, "reps": reps, "encounters": c.encounters,
            "encounters_grid": c.encounters_grid, "encounters_adaptive": c.encounters_adaptive,
            "est_cpu_s": float(c.encounters * encounter_seconds(n_sph)), "rule": c.rule, "scale": p.scale}


def build_plan(lib: pd.DataFrame, p: PlanParams,
               supplement: Optional[pd.DataFrame] = None) -> Tuple[pd.DataFrame, List[str]]:
    """The plan (:data:`PLAN_COLUMNS`, one row per pair: section 4, its supplementary-library rows,
    section 5, then :func:`extra_rows`) and the selection notes; ``supplement``: a second library (:func:`read_library`)
    for the sizes ``lib`` lacks (:func:`select_supplement`), None: none."""
    monomer = {"path": "monomer", "n": 1, "sa": 1.0}
    pc, n1 = select_particle_cluster(lib, p)
    sup, n0 = (lib.iloc[:0], []) if supplement is None else select_supplement(lib, supplement, p)
    cen, n2 = select_centrals(lib, p)
    js, n3 = select_cluster_cluster(lib, cen, p)
    rows = [_pair("particle-cluster", r, monomer, p, "") for _, r in pc.iterrows()]
    rows += [_pair("particle-cluster", r, monomer, p, "supplement") for _, r in sup.iterrows()]
    for _, c in cen.iterrows():
        rows += [_pair("cluster-cluster", c, r, p, c["role"]) for _, r in js.iterrows()]
    more, n4 = extra_rows(lib, cen, js, p, [r["pair_id"] for r in rows])
    plan = pd.DataFrame(rows + more, columns=list(PLAN_COLUMNS))
    if plan["pair_id"].duplicated().any():
        raise InputError(f"the plan repeats pair ids {sorted(set(plan['pair_id'][plan['pair_id'].duplicated()]))}")
    return plan, n1 + n0 + n2 + n3 + n4


def check_pairs(plan: pd.DataFrame) -> pd.DataFrame:
    """The section-6 check of the adaptive estimator against the grid: one particle-cluster
    pair of an aggregate (the first: the smallest i) and one cluster-cluster pair (the cheapest by
    est_cpu_s, the first on ties), each at a third of its grid's encounters (the check's budget);
    plan rows with ``estimator`` = "adaptive", ``encounters`` = encounters_grid // 3 (their other
    columns, est_cpu_s, rule, grid_n, stay the grid's: only i, j, pair_id and encounters are used)."""
    grid = plan[plan["estimator"] == "grid"]
    pc = grid[(grid["section"] == "particle-cluster") & (grid["n_i"] >= 2)]
    cc = grid[grid["section"] == "cluster-cluster"]
    out = pd.concat([pc.iloc[:1], cc.sort_values("est_cpu_s", kind="stable").iloc[:1]])
    return out.assign(estimator="adaptive", encounters=out["encounters_grid"] // 3).reset_index(drop=True)


def _check_line(row, p: PlanParams) -> str:
    opts = ["--pair-id", row["pair_id"], "--est-max-encounters", str(int(row["encounters"])), "--est-seed", str(p.seed)]
    return " ".join(shlex.quote(str(t)) for t in [row["i"], row["j"]] + opts)


def _table_line(row, p: PlanParams) -> str:
    opts = ["--pair-id", row["pair_id"]]
    if row["estimator"] == "grid":
        opts += ["--grid-n", str(row["grid_n"]), "--reps", str(row["reps"]), "--seed", str(p.seed)]
    else:
        opts += ["--est-max-encounters", str(row["encounters_grid"]), "--est-seed", str(p.seed)]
        if p.target_half_width is not None:
            opts += ["--est-target-half-width", repr(p.target_half_width)]
    return " ".join(shlex.quote(str(t)) for t in [row["i"], row["j"]] + opts)


#: the folder (below the maps root) each estimator's CSVs go to
MAP_DIRS = {"grid": "campaign", "adaptive": "adaptive"}


def map_csv(maps_root: str, row) -> str:
    """Where a plan row's collision map goes: MAPS_ROOT/campaign/<pair_id>.csv (grid) or .../adaptive/."""
    return os.path.join(maps_root, MAP_DIRS[row["estimator"]], row["pair_id"] + ".csv")


def write_plan(out_dir: str, plan: pd.DataFrame, p: PlanParams, library: str, notes: Sequence[str] = (),
               maps_root: Optional[str] = None, supplement: Optional[str] = None) -> dict:
    """In out_dir: plan.csv (+ sidecar), grid_pairs.txt, adaptive_pairs.txt (pair tables), maps.txt (the
    map CSVs the campaigns write below maps_root, default out_dir's parent, one per line),
    setup_pair.txt ("i j" of the first cluster-cluster pair, for the set-up picture) and
    check_pairs.txt (:func:`check_pairs`, adaptive_map.py rows of make paper-check) and sphere_pairs.txt (the
    pairs of two single spheres: their alpha by limiting trajectories, yade_scripts/sphere_alpha.py, beside
    their map); returns the paths."""
    os.makedirs(out_dir, exist_ok=True)
    maps_root = maps_root if maps_root is not None else os.path.dirname(os.path.abspath(out_dir))
    paths = {k: os.path.join(out_dir, f) for k, f in (("plan", "plan.csv"), ("grid", "grid_pairs.txt"),
                                                      ("adaptive", "adaptive_pairs.txt"), ("maps", "maps.txt"),
                                                      ("setup", "setup_pair.txt"), ("check", "check_pairs.txt"),
                                                      ("sphere", "sphere_pairs.txt"))}
    write_frame(paths["plan"], plan[list(PLAN_COLUMNS)])
    for est in ("grid", "adaptive"):
        lines = ["i j options"] + [_table_line(r, p) for _, r in plan[plan["estimator"] == est].iterrows()]
        atomic_write_text(paths[est], "\n".join(lines) + "\n")
    atomic_write_text(paths["maps"], "".join(map_csv(maps_root, r) + "\n" for _, r in plan.iterrows()))
    atomic_write_text(paths["check"], "\n".join(["i j options"] + [_check_line(r, p) for _, r in
                                                                   check_pairs(plan).iterrows()]) + "\n")
    spheres = plan[(plan["n_i"] == 1) & (plan["n_j"] == 1)]       # limiting trajectories (sphere_alpha.py)
    atomic_write_text(paths["sphere"], "\n".join(["i j options"] + [" ".join(shlex.quote(str(t)) for t in (
        r["i"], r["j"], "--pair-id", r["pair_id"])) for _, r in spheres.iterrows()]) + "\n")
    cc = plan[plan["section"] == "cluster-cluster"]
    first = cc.iloc[0] if len(cc) else (plan.iloc[-1] if len(plan) else None)
    atomic_write_text(paths["setup"], "" if first is None else f"{shlex.quote(first['i'])} {shlex.quote(first['j'])}\n")
    summary = os.path.join(library, "summary.csv")
    sup_summary = os.path.join(supplement, "summary.csv") if supplement else None
    side = {"what": "plan of the particle-cluster (sec 4) and cluster-cluster (sec 5) campaigns, "
                    "engines/studies/paper_plan.py", "version": __version__, "params": p.to_dict(),
            "library": library, "library_summary_sha256": file_sha256(summary) if os.path.exists(summary) else None,
            "supplement": supplement,
            "supplement_summary_sha256": file_sha256(sup_summary) if sup_summary and os.path.exists(sup_summary) else None,
            "n_pairs": int(len(plan)), "pairs_by_section": plan["section"].value_counts().to_dict(),
            "pairs_by_estimator": plan["estimator"].value_counts().to_dict(),
            "encounters": int(plan["encounters"].sum()), "est_cpu_s": float(plan["est_cpu_s"].sum()),
            "adaptive_ratio": ADAPTIVE_RATIO, "maps_root": maps_root, "notes": list(notes), "files": paths}
    write_sidecar(paths["plan"], side)
    return paths
