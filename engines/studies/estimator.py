"""Adaptive stratified estimator of the collision efficiency alpha (eq 11), with an honest interval.

One file (~500 lines): the strata, the allocation and the estimate share one set of arrays and
formulas; the readers of its outputs are ``postproc.estimator``.

The same alpha as the grid of section 2.3 (``postproc.efficiency``), spending encounters where
the outcome is uncertain.  Method and equations: ``docs/paper_results.md`` (section "The
adaptive estimator").  Pure numpy, no ``yade``: encounters are run by a callback, so the
estimator is tested on synthetic capture regions with known alpha and driven by the real
encounter runner through ``engines.studies.adaptive_map``.

In units of R = R_out,i + R_out,j, on the grid's square [0, 1]^2 (x > 0, y > 0):

    alpha = 3 int_[0,1]^2 y omega(x, y) dx dy,   omega = P_orientations(aggregated | x, y)

(eq 11 with the Smoluchowski quarter-disc flux gamma R^3 / 3).  The square is cut into strata
h (rectangles); each has the flux weight W_h = 3 (x_hi - x_lo)(y_hi^2 - y_lo^2) / 2, and
alpha = sum_h W_h p_h with p_h the flux-weighted mean of omega over h.  A sample of stratum h
is a start point drawn with density proportional to the flux gamma y inside h (x uniform,
y = sqrt(y_lo^2 + v (y_hi^2 - y_lo^2))) and two uniform random orientations; its outcome is a
Bernoulli draw of p_h, so p_h^ = hits / decided samples is unbiased and

    alpha^ = sum_h W_h p_h^,   Var^ = sum_h W_h^2 p~_h (1 - p~_h) / n_h,
    p~_h = (k_h + 1/2) / (n_h + 1)

(the shrunk p~ keeps a stratum whose samples all agree from claiming zero variance).  The
interval (:func:`bounded_interval`) is the Jeffreys interval of the proportion alpha^ / W_max with
the effective sample size p (1 - p) / Var^(p), times W_max = the flux share of the strata not
retired: it never leaves [0, W_max] (the normal interval alpha^ -/+ z sd did at small budgets).
It is widened to the bracket of the undecided runs (below).

Stages:

1. pilot: ``pilot`` samples in each of ``strata`` x ``strata`` cells;
2. retirement: a cell whose pilot samples all missed, and the pilots of every cell within
   ``retire_reach`` cells too, is retired: ASSUMED omega = 0 on it (no capture island cut off from the capture
   region by a fully missing cell), so it adds W_h p_h = 0 with no variance.  The assumption is
   stated in the result, with the bound it would otherwise cost (``retired_upper``: the sum of
   one-sided per-cell upper bounds W_h (1 - (1 - level)^(1/n_h))).
3. refinement, until the half-width reaches ``target_half_width`` or the budget
   ``max_encounters`` is spent: (``max_depth`` > 0, for outcomes that depend on the start
   point only) a stratum with both hits and misses and at least ``split_at`` samples is cut
   into four (its samples go to the children they lie in, each child is topped up to
   ``min_per_stratum``), then a batch is
   allocated greedily to the largest variance reduction W_h^2 s_h^2 (1/n_h - 1/(n_h + 1))
   (Neyman-like: mixed strata near the capture boundary get the samples).

Undetermined and error outcomes decide nothing: with ``undetermined="exclude"`` (default) they
leave a stratum's denominator, ``"miss"``/``"hit"`` count them as misses/hits; every result
carries the interval under "miss" (low end) and "hit" (high end) as ``bracket_low/high``,
exactly as ``postproc.efficiency`` brackets them.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation
from scipy.stats import beta as beta_dist

from .map_format import OUTCOMES

__all__ = ["EstimatorParams", "SampleBatch", "Strata", "EstimatorResult", "flux_weight", "initial_strata",
           "run_estimator", "estimate", "bounded_interval", "check_sampling", "outcome_codes", "strata_records", "strata_from_records", "ESTIMATOR_NAME",
           "UNDETERMINED_POLICIES"]

ESTIMATOR_NAME = "adaptive-stratified"
UNDETERMINED_POLICIES = ("exclude", "miss", "hit")
#: outcome codes of the samples: 0 missed, 1 aggregated, 2 undetermined, 3 error
_CODES = {"missed": 0, "aggregated": 1, "undetermined": 2, "error": 3}
assert set(_CODES) == set(OUTCOMES)


def check_sampling(params, need) -> None:
    """The checks the parameters of every sampling design share (``need(ok, what)`` raises): the
    interval level, the undetermined policy, the seed."""
    need(0 < params.level < 1, f"level must be in (0, 1), got {params.level}")
    need(params.undetermined in UNDETERMINED_POLICIES,
         f"undetermined must be one of {UNDETERMINED_POLICIES}, got {params.undetermined!r}")
    need(int(params.seed) >= 0, f"seed must be >= 0, got {params.seed}")


@dataclass(frozen=True)
class EstimatorParams:
    """How the adaptive estimator spends encounters (every field enters a campaign's fingerprint).

    The defaults suit pairs whose outcome depends on the orientations (aggregates): no cuts
    (cutting strata whose mixed outcomes come from the orientations biases the estimate) and
    retirement only two cells away from any pilot hit.  :meth:`orientation_free` is the design
    for two monomers, whose outcome is a function of the start point alone.

    strata: initial strata per side (strata x strata cells of [0, 1]^2).
    pilot: pilot samples per initial stratum (>= 2).
    target_half_width: stop once the interval's half-width is at most this (None: spend the budget).
    max_encounters: budget (pilot included).
    batch_fraction: each refinement stage adds this fraction of the encounters so far ...
    min_batch: ... and at least this many.
    split_at: a mixed stratum with at least this many samples is cut into four ...
    max_depth: ... at most this many times below an initial stratum (0: never).
    min_per_stratum: samples every stratum made by a cut gets at least.
    retire: retire far-outside cells after the pilot (module docstring) ...
    retire_reach: ... those whose pilot and the pilots of all cells within this many cells missed.
    prior: of the shrunk p~ = (k + prior)/(n + 2 prior) in the variance (0.5: Jeffreys).
    level: interval level.
    undetermined: "exclude" | "miss" | "hit" (as postproc.efficiency).
    seed: of the start points and orientations (numpy SeedSequence(seed, spawn_key=(2,))).
    """

    strata: int = 10
    pilot: int = 2
    target_half_width: Optional[float] = None
    max_encounters: int = 1600
    batch_fraction: float = 0.25
    min_batch: int = 16
    split_at: int = 6
    max_depth: int = 0
    min_per_stratum: int = 2
    retire: bool = True
    retire_reach: int = 2
    prior: float = 0.5
    level: float = 0.95
    undetermined: str = "exclude"
    seed: int = 0

    @classmethod
    def orientation_free(cls, **kw) -> "EstimatorParams":
        """The design for an outcome that depends on the start point only (two monomers): 6 x 6
        strata, mixed strata cut down to 2 levels, retirement next to the capture region."""
        base = dict(strata=6, max_encounters=400, max_depth=2, retire_reach=1)
        base.update(kw)
        return cls(**base)

    def __post_init__(self) -> None:
        def need(ok, what):
            if not ok:
                raise ValueError(f"EstimatorParams: {what}")
        need(int(self.strata) >= 1, f"strata must be >= 1, got {self.strata}")
        need(int(self.pilot) >= 2, f"pilot must be >= 2, got {self.pilot}")
        need(self.target_half_width is None or (math.isfinite(self.target_half_width)
                                                and self.target_half_width > 0),
             f"target_half_width must be > 0 or None, got {self.target_half_width}")
        need(int(self.max_encounters) >= self.strata ** 2 * self.pilot,
             f"max_encounters ({self.max_encounters}) must cover the pilot "
             f"({self.strata}^2 x {self.pilot} = {self.strata ** 2 * self.pilot})")
        need(0 < self.batch_fraction <= 10, f"batch_fraction must be in (0, 10], got {self.batch_fraction}")
        need(int(self.min_batch) >= 1, f"min_batch must be >= 1, got {self.min_batch}")
        need(int(self.split_at) >= 2, f"split_at must be >= 2, got {self.split_at}")
        need(int(self.max_depth) >= 0, f"max_depth must be >= 0, got {self.max_depth}")
        need(int(self.min_per_stratum) >= 1, f"min_per_stratum must be >= 1, got {self.min_per_stratum}")
        need(int(self.retire_reach) >= 1, f"retire_reach must be >= 1, got {self.retire_reach}")
        need(math.isfinite(self.prior) and self.prior > 0, f"prior must be > 0, got {self.prior}")
        check_sampling(self, need)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SampleBatch:
    """Encounters to run: sample numbers, stage, start points (units of R_out,i + R_out,j) and
    orientations (quaternions (x, y, z, w), (n, 4)) of i and j, the stratum each was drawn in,
    and the initial cell (ix, iy) of that stratum."""

    sample: np.ndarray
    stage: int
    x0: np.ndarray
    y0: np.ndarray
    quat_i: np.ndarray
    quat_j: np.ndarray
    stratum: tuple
    cell_ix: np.ndarray
    cell_iy: np.ndarray

    def __len__(self) -> int:
        return len(self.sample)


@dataclass(frozen=True)
class Strata:
    """A partition of [0, 1]^2 into rectangles (arrays, one entry per stratum)."""

    x_lo: np.ndarray
    x_hi: np.ndarray
    y_lo: np.ndarray
    y_hi: np.ndarray
    depth: np.ndarray
    cell_ix: np.ndarray
    cell_iy: np.ndarray
    retired: np.ndarray
    name: tuple

    def __len__(self) -> int:
        return len(self.x_lo)

    @property
    def weight(self) -> np.ndarray:
        return flux_weight(self.x_lo, self.x_hi, self.y_lo, self.y_hi)

    def locate(self, x, y) -> np.ndarray:
        """Index of the stratum holding each point (half-open [lo, hi), the square's far edges closed)."""
        x, y = np.asarray(x, float)[:, None], np.asarray(y, float)[:, None]
        inside = (self._within(x, self.x_lo, self.x_hi) & self._within(y, self.y_lo, self.y_hi))
        found = inside.any(axis=1)
        if not found.all():
            bad = int(np.flatnonzero(~found)[0])
            raise ValueError(f"point ({x[bad, 0]}, {y[bad, 0]}) lies in no stratum (outside [0, 1]^2?)")
        return np.argmax(inside, axis=1)

    @staticmethod
    def _within(v, lo, hi):
        return (v >= lo) & ((v < hi) | ((hi >= 1.0) & (v <= hi)))

    def to_records(self) -> List[dict]:
        return [{"name": self.name[h], "x_lo": float(self.x_lo[h]), "x_hi": float(self.x_hi[h]),
                 "y_lo": float(self.y_lo[h]), "y_hi": float(self.y_hi[h]), "depth": int(self.depth[h]),
                 "cell_ix": int(self.cell_ix[h]), "cell_iy": int(self.cell_iy[h]),
                 "retired": bool(self.retired[h])} for h in range(len(self))]


def strata_records(result: "EstimatorResult") -> List[dict]:
    """The design of a result (its strata) as JSON-ready records (for a sidecar)."""
    return Strata(*(result.strata[c].to_numpy() for c in (
        "x_lo", "x_hi", "y_lo", "y_hi", "depth", "cell_ix", "cell_iy", "retired")),
        tuple(result.strata["name"])).to_records()


def strata_from_records(records: Sequence[dict]) -> Strata:
    """The inverse of :meth:`Strata.to_records` (a sidecar's ``strata`` list)."""
    if not records:
        raise ValueError("no strata")
    col = {k: np.array([r[k] for r in records]) for k in ("x_lo", "x_hi", "y_lo", "y_hi", "depth",
                                                          "cell_ix", "cell_iy", "retired")}
    s = Strata(col["x_lo"].astype(float), col["x_hi"].astype(float), col["y_lo"].astype(float),
               col["y_hi"].astype(float), col["depth"].astype(int), col["cell_ix"].astype(int),
               col["cell_iy"].astype(int), col["retired"].astype(bool), tuple(str(r["name"]) for r in records))
    total = float(np.sum((s.x_hi - s.x_lo) * (s.y_hi - s.y_lo)))
    if abs(total - 1.0) > 1e-9 or np.any(s.x_hi <= s.x_lo) or np.any(s.y_hi <= s.y_lo):
        raise ValueError(f"strata do not partition [0, 1]^2 (total area {total})")
    return s


def flux_weight(x_lo, x_hi, y_lo, y_hi):
    """W = 3 int_rect y dA = 3 (x_hi - x_lo)(y_hi^2 - y_lo^2)/2: the rectangle's share of alpha when
    omega = 1 on it (the quarter disc of radius 1 has flux 1/3)."""
    return 1.5 * (np.asarray(x_hi) - np.asarray(x_lo)) * (np.asarray(y_hi) ** 2 - np.asarray(y_lo) ** 2)


def initial_strata(m: int) -> Strata:
    """The m x m cells of [0, 1]^2 (depth 0, none retired), cell (ix, iy) named 'ix.iy'."""
    ix, iy = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    ix, iy = ix.ravel(), iy.ravel()
    return Strata(ix / m, (ix + 1) / m, iy / m, (iy + 1) / m, np.zeros(m * m, int), ix, iy,
                  np.zeros(m * m, bool), tuple(f"{a}.{b}" for a, b in zip(ix, iy)))


def outcome_codes(outcomes) -> np.ndarray:
    """Outcome strings -> codes (0 missed, 1 aggregated, 2 undetermined, 3 error); refuses others."""
    out = [str(o).strip().lower() for o in outcomes]
    bad = sorted(set(out) - set(_CODES))
    if bad:
        raise ValueError(f"unknown outcomes {bad} (expected {OUTCOMES})")
    return np.array([_CODES[o] for o in out], dtype=np.int8)


# --------------------------------------------------------------------------- the estimate
@dataclass
class EstimatorResult:
    """alpha from stratified samples with its interval (all dimensionless).

    alpha, ci_low, ci_high, half_width, sd: under the ``undetermined`` policy.
    bracket_low, bracket_high: the interval's low end with undecided runs as misses and its high
        end with them as hits (holds whatever the undecided runs are).
    retired_upper: what the retired strata could add if the assumption omega = 0 on them were
        dropped (sum of one-sided per-stratum upper bounds at ``level``).
    n_encounters, counts (per outcome), n_strata, n_retired, retired_weight (their flux share),
    n_stages, reached_target (None when no target), target_half_width, level, undetermined,
    notes; strata (DataFrame, one row per stratum) and samples (DataFrame, one row per encounter).
    """

    alpha: float
    ci_low: float
    ci_high: float
    half_width: float
    sd: float
    bracket_low: float
    bracket_high: float
    retired_upper: float
    n_encounters: int
    counts: Dict[str, int]
    n_strata: int
    n_retired: int
    retired_weight: float
    n_stages: int
    reached_target: Optional[bool]
    target_half_width: Optional[float]
    level: float
    undetermined: str
    estimator: str = ESTIMATOR_NAME
    notes: List[str] = field(default_factory=list)
    strata: pd.DataFrame = field(default=None, repr=False)
    samples: pd.DataFrame = field(default=None, repr=False)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("strata", "samples")}
        d["counts"] = dict(self.counts)
        return d


def _counts(leaf, codes, n_leaves):
    n = np.bincount(leaf, minlength=n_leaves).astype(float)
    k = np.bincount(leaf[codes == 1], minlength=n_leaves).astype(float)
    u = np.bincount(leaf[codes >= 2], minlength=n_leaves).astype(float)
    return n, k, u


def _policy_counts(n, k, u, policy):
    if policy == "exclude":
        return k, n - u
    if policy == "miss":
        return k, n
    return k + u, n


def _shrunk(num, den, prior):
    """p~ = (num + prior)/(den + 2 prior): a stratum whose samples all agree keeps a variance."""
    return (num + prior) / (den + 2.0 * prior)


def _alpha_var(W, retired, n, k, u, policy, prior):
    """(alpha^, Var^, p^, p~) of the stratified estimator under one undetermined policy."""
    num, den = _policy_counts(n, k, u, policy)
    p_hat = np.where(den > 0, num / np.maximum(den, 1.0), 0.0)
    p_til = _shrunk(num, den, prior)
    var = W ** 2 * p_til * (1.0 - p_til) / np.maximum(den, 1.0)
    var = np.where(retired, 0.0, var)
    return float(np.sum(W * p_hat)), float(np.sum(var)), p_hat, p_til


def bounded_interval(alpha: float, var: float, w_max: float, level: float):
    """(low, high) of a stratified estimate ``alpha`` with variance ``var`` inside [0, w_max] (the flux
    share of the strata not retired): the Jeffreys interval of a binomial proportion p = alpha / w_max
    with the effective sample size n* = p' (1 - p') / Var(p) (p' = p kept inside
    [1/(2 n*), 1 - 1/(2 n*)] by one fixed-point step; Korn and Graubard 1998, Dean and Pagano 2015),
    times w_max; its ends are 0 / w_max when p is 0 / 1.  Never outside [0, w_max]."""
    if w_max <= 0:
        return 0.0, 0.0
    p = min(max(alpha / w_max, 0.0), 1.0)
    vp = var / w_max ** 2
    if vp <= 0:
        return alpha, alpha
    n_eff = max(p * (1.0 - p) / vp, 1.0)
    pe = min(max(p, 0.5 / n_eff), 1.0 - 0.5 / n_eff)     # a stratum-shrunk variance with p at 0 or 1
    n_eff = max(pe * (1.0 - pe) / vp, 1.0)
    x, q = p * n_eff, (1.0 - level) / 2.0
    lo = 0.0 if p <= 0 else float(beta_dist.ppf(q, x + 0.5, n_eff - x + 0.5))
    hi = 1.0 if p >= 1 else float(beta_dist.ppf(1.0 - q, x + 0.5, n_eff - x + 0.5))
    return w_max * min(lo, p), w_max * max(hi, p)


def estimate(strata: Strata, x0, y0, outcomes, level: float = 0.95, undetermined: str = "exclude",
             target_half_width: Optional[float] = None, n_stages: int = 0, prior: float = 0.5) -> EstimatorResult:
    """The estimate and its interval from samples (start points in units of R_out,i + R_out,j,
    outcome strings) drawn by the stratified design ``strata`` (flux-weighted inside each stratum).

    Retired strata must hold only misses (they are assumed to have omega = 0)."""
    if undetermined not in UNDETERMINED_POLICIES:
        raise ValueError(f"undetermined must be one of {UNDETERMINED_POLICIES}, got {undetermined!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    codes = outcome_codes(outcomes)
    x0, y0 = np.asarray(x0, float), np.asarray(y0, float)
    if not (len(x0) == len(y0) == len(codes)):
        raise ValueError(f"x0, y0 and outcomes differ in length ({len(x0)}, {len(y0)}, {len(codes)})")
    leaf = strata.locate(x0, y0) if len(codes) else np.zeros(0, int)
    L = len(strata)
    W = strata.weight
    n, k, u = _counts(leaf, codes, L)
    ret = strata.retired
    if np.any(ret & (k + u > 0)):
        bad = strata.name[int(np.flatnonzero(ret & (k + u > 0))[0])]
        raise ValueError(f"retired stratum {bad} holds samples that did not miss")
    active = ~ret
    if np.any(active & (n == 0)):
        bad = strata.name[int(np.flatnonzero(active & (n == 0))[0])]
        raise ValueError(f"stratum {bad} has no samples")
    alpha, var, p_hat, p_til = _alpha_var(W, ret, n, k, u, undetermined, prior)
    a_lo, v_lo, _, _ = _alpha_var(W, ret, n, k, u, "miss", prior)
    a_hi, v_hi, _, _ = _alpha_var(W, ret, n, k, u, "hit", prior)
    sd = math.sqrt(var)
    w_max = float(np.sum(W[~ret]))
    lo, hi = bounded_interval(alpha, var, w_max, level)
    b_lo, _ = bounded_interval(a_lo, v_lo, w_max, level)
    _, b_hi = bounded_interval(a_hi, v_hi, w_max, level)
    lo, hi = min(lo, b_lo), max(hi, b_hi)           # every value the undecided runs allow
    hw = (hi - lo) / 2.0
    retired_upper = float(np.sum(np.where(ret, W * (1.0 - (1.0 - level) ** (1.0 / np.maximum(n, 1.0))), 0.0)))
    counts = {o: int(np.sum(codes == c)) for o, c in _CODES.items()}
    counts = {o: counts[o] for o in OUTCOMES}
    n_ret = int(ret.sum())
    notes = [
        "alpha = sum_h W_h p_h (eq 11 by flux-weighted stratified sampling; W_h = 3 int_h y dA); "
        f"interval at {100 * level:g} %: Jeffreys with the effective sample size p(1 - p)/Var inside "
        f"[0, {w_max:.4f}] (the strata not retired), Var = sum_h W_h^2 p~(1 - p~)/n_h, p~ = (k + 1/2)/(n + 1)",
        f"undetermined runs: {counts['undetermined']}, error runs: {counts['error']}, policy "
        f"'{undetermined}'; bracket miss..hit = [{b_lo:.4f}, {b_hi:.4f}]",
    ]
    if n_ret:
        notes.append(f"ASSUMPTION: {n_ret} retired strata (flux share {float(np.sum(W[ret])):.4f}) have omega = 0 "
                     "(their pilots and their neighbours' pilots all missed: no capture island beyond a fully "
                     f"missing stratum); without it the upper end could rise by up to {retired_upper:.4f}")
    reached = None if target_half_width is None else bool(hw <= target_half_width)
    if reached is False:
        notes.append(f"WARNING: target half-width {target_half_width:g} not reached (half-width {hw:.4g}; "
                     "budget spent)")
    st = pd.DataFrame({"name": strata.name, "x_lo": strata.x_lo, "x_hi": strata.x_hi, "y_lo": strata.y_lo,
                       "y_hi": strata.y_hi, "depth": strata.depth, "cell_ix": strata.cell_ix,
                       "cell_iy": strata.cell_iy, "weight": W, "retired": ret,
                       "n": n.astype(int), "n_aggregated": k.astype(int), "n_undecided": u.astype(int),
                       "p_hat": p_hat, "p_shrunk": p_til})
    samples = pd.DataFrame({"x0": x0, "y0": y0, "outcome": _decode(codes),
                            "stratum": [strata.name[h] for h in leaf]})
    return EstimatorResult(
        alpha=alpha, ci_low=lo, ci_high=hi, half_width=hw, sd=sd, bracket_low=b_lo, bracket_high=b_hi,
        retired_upper=retired_upper, n_encounters=int(len(codes)), counts=counts, n_strata=L, n_retired=n_ret,
        retired_weight=float(np.sum(W[ret])), n_stages=int(n_stages), reached_target=reached,
        target_half_width=target_half_width, level=level, undetermined=undetermined, notes=notes,
        strata=st, samples=samples)


def _decode(codes):
    names = {c: o for o, c in _CODES.items()}
    return [names[int(c)] for c in codes]


# --------------------------------------------------------------------------- the design
def _draw(strata: Strata, counts: np.ndarray, rng: np.random.Generator):
    """Flux-weighted start points: per stratum h, counts[h] points (x uniform, density ~ y in y)."""
    h = np.repeat(np.arange(len(strata)), counts)
    u, v = rng.random(len(h)), rng.random(len(h))
    x = strata.x_lo[h] + u * (strata.x_hi[h] - strata.x_lo[h])
    y = np.sqrt(strata.y_lo[h] ** 2 + v * (strata.y_hi[h] ** 2 - strata.y_lo[h] ** 2))
    qi = Rotation.random(len(h), random_state=rng).as_quat().reshape(-1, 4)
    qj = Rotation.random(len(h), random_state=rng).as_quat().reshape(-1, 4)
    return h, x, y, qi, qj


def _retire(strata: Strata, m: int, n, k, u, reach: int) -> Strata:
    """Retire the initial cells whose pilot, and the pilots of every cell within ``reach`` cells
    (Chebyshev distance), all missed."""
    r = int(reach)
    miss = np.ones((m + 2 * r, m + 2 * r), bool)
    miss[strata.cell_ix + r, strata.cell_iy + r] = (k + u) == 0
    nb = np.ones((m, m), bool)
    for dx in range(2 * r + 1):
        for dy in range(2 * r + 1):
            nb &= miss[dx:dx + m, dy:dy + m]
    return dataclasses.replace(strata, retired=nb[strata.cell_ix, strata.cell_iy] & (n > 0))


def _split(strata: Strata, which: np.ndarray) -> Strata:
    """Cut the strata ``which`` (bool) into four at their midpoints; the others are kept in order."""
    parts = {f: [] for f in ("x_lo", "x_hi", "y_lo", "y_hi", "depth", "cell_ix", "cell_iy", "retired", "name")}
    for h in range(len(strata)):
        xl, xh, yl, yh = strata.x_lo[h], strata.x_hi[h], strata.y_lo[h], strata.y_hi[h]
        if which[h]:
            xm, ym = 0.5 * (xl + xh), 0.5 * (yl + yh)
            kids = [(xl, xm, yl, ym), (xl, xm, ym, yh), (xm, xh, yl, ym), (xm, xh, ym, yh)]
            names = [f"{strata.name[h]}/{q}" for q in range(4)]
            depth = strata.depth[h] + 1
        else:
            kids, names, depth = [(xl, xh, yl, yh)], [strata.name[h]], strata.depth[h]
        for (a, b, c, d), nm in zip(kids, names):
            for f, v in zip(("x_lo", "x_hi", "y_lo", "y_hi", "depth", "cell_ix", "cell_iy", "retired", "name"),
                            (a, b, c, d, depth, strata.cell_ix[h], strata.cell_iy[h], strata.retired[h], nm)):
                parts[f].append(v)
    return Strata(*(np.array(parts[f]) for f in ("x_lo", "x_hi", "y_lo", "y_hi")),
                  np.array(parts["depth"], int), np.array(parts["cell_ix"], int), np.array(parts["cell_iy"], int),
                  np.array(parts["retired"], bool), tuple(parts["name"]))


def _allocate(W, s, n, batch: int, forced: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Forced top-ups, then the rest of the batch one sample at a time to the largest reduction of
    the variance W^2 s^2 / n (greedy Neyman allocation)."""
    add = forced.astype(int).copy()
    cur = n + add
    ws2 = np.where(active, (W * s) ** 2, -1.0)
    for _ in range(max(0, batch - int(add.sum()))):
        gain = ws2 * (1.0 / np.maximum(cur, 1) - 1.0 / (cur + 1))
        h = int(np.argmax(gain))
        if gain[h] <= 0:
            break
        add[h] += 1
        cur[h] += 1
    return add


def run_estimator(run: Callable[[SampleBatch], Sequence[str]], params: EstimatorParams = EstimatorParams(),
                  rng: Optional[np.random.Generator] = None) -> EstimatorResult:
    """Run the adaptive design (module docstring) with ``run(batch) -> outcome strings`` (one per
    sample of the batch, in order, each one of OUTCOMES); returns the estimate.

    rng: the generator of start points and orientations (default: SeedSequence(params.seed,
    spawn_key=(2,))).  The design is deterministic given the seed and the outcomes, so a driver
    that journals the encounters resumes by running it again.
    """
    p = params
    if rng is None:
        rng = np.random.default_rng(np.random.SeedSequence(int(p.seed), spawn_key=(2,)))
    m = int(p.strata)
    strata = initial_strata(m)
    xs, ys, codes, leaf = (np.zeros(0), np.zeros(0), np.zeros(0, np.int8), np.zeros(0, int))
    stage = 0

    def do(counts):
        nonlocal xs, ys, codes, leaf, stage
        h, x, y, qi, qj = _draw(strata, counts, rng)
        start = len(xs)
        batch = SampleBatch(sample=np.arange(start, start + len(h)), stage=stage, x0=x, y0=y, quat_i=qi, quat_j=qj,
                            stratum=tuple(strata.name[i] for i in h), cell_ix=strata.cell_ix[h],
                            cell_iy=strata.cell_iy[h])
        out = list(run(batch))
        if len(out) != len(h):
            raise ValueError(f"run() returned {len(out)} outcomes for {len(h)} encounters")
        xs, ys = np.concatenate([xs, x]), np.concatenate([ys, y])
        codes = np.concatenate([codes, outcome_codes(out)])
        leaf = np.concatenate([leaf, h])
        stage += 1

    do(np.full(len(strata), int(p.pilot)))
    if p.retire:
        n, k, u = _counts(leaf, codes, len(strata))
        strata = _retire(strata, m, n, k, u, p.retire_reach)
    while True:
        n, k, u = _counts(leaf, codes, len(strata))
        a_now, var, _, _ = _alpha_var(strata.weight, strata.retired, n, k, u, p.undetermined, p.prior)
        lo, hi = bounded_interval(a_now, var, float(np.sum(strata.weight[~strata.retired])), p.level)
        left = int(p.max_encounters) - len(xs)
        if (p.target_half_width is not None and (hi - lo) / 2.0 <= p.target_half_width) or left <= 0:
            break
        mixed = (k > 0) & (n - k - u > 0) & (n >= p.split_at) & (strata.depth < p.max_depth) & ~strata.retired
        if mixed.any():
            cut = _split(strata, mixed)
            new_leaf = cut.locate(xs, ys)
            cn, _, _ = _counts(new_leaf, codes, len(cut))
            need = int(np.sum(np.maximum(0, p.min_per_stratum - cn)))
            if need <= left:
                strata, leaf = cut, new_leaf
        n, k, u = _counts(leaf, codes, len(strata))
        num, den = _policy_counts(n, k, u, p.undetermined)
        pt = _shrunk(num, den, p.prior)
        forced = np.where(strata.retired, 0, np.maximum(0, p.min_per_stratum - n)).astype(int)
        batch = min(left, max(int(p.min_batch), int(math.ceil(p.batch_fraction * len(xs))), int(forced.sum())))
        add = _allocate(strata.weight, np.sqrt(pt * (1 - pt)), n, batch, forced, ~strata.retired)
        if add.sum() == 0:
            break
        do(add)
    return estimate(strata, xs, ys, _decode(codes), level=p.level, undetermined=p.undetermined,
                    target_half_width=p.target_half_width, n_stages=stage, prior=p.prior)
