"""Randomised quasi-Monte Carlo estimator of the collision efficiency alpha (eq 11), with a t-interval.

The outcome of an encounter is an indicator of the start point (2 dimensions) and the orientations
(3 per aggregate of more than one sphere: a monomer's orientation changes nothing).  In units of
R = R_out,i + R_out,j, on the grid's square [0, 1]^2 of the start plane (x > 0, y > 0;
``engines.studies.collision_map``, ``docs/designs.md``):

    alpha = 3 int_[0,1]^2 y omega(x, y) dx dy = (3/2) E[ 1_aggregated ],

the expectation over start points with density 2 y (x uniform, y = sqrt(u): the flux weight of eq 11
drawn, not multiplied) and orientations uniform on SO(3) (Haar).  Each of ``replicates``
independently scrambled Sobol' sequences (Owen / LMS + digital shift scrambling,
``scipy.stats.qmc.Sobol``; each point is uniform on the unit cube, so every replicate's mean is
unbiased) is mapped onto that space:

* u_0 -> x0, u_1 -> y0 = sqrt(u_1);
* three coordinates per oriented aggregate -> a unit quaternion by Shoemake's map (K. Shoemake,
  "Uniform random rotations", Graphics Gems III, 1992): q = (sqrt(1 - u1) sin 2 pi u2,
  sqrt(1 - u1) cos 2 pi u2, sqrt(u1) sin 2 pi u3, sqrt(u1) cos 2 pi u3) (x, y, z, w), uniform on S^3,
  i.e. Haar on SO(3); volume preserving, so the cube's equidistribution carries over;
* a monomer gets the identity (0, 0, 0, 1).

Replicate r gives alpha_r = (3/2) k_r / d_r (k_r hits of d_r decided encounters under the
``undetermined`` policy); the estimate is their mean, its standard error s / sqrt(R), the interval
alpha -/+ t_{R-1} s / sqrt(R), clipped to [0, 3/2] (alpha of the square's flux cannot leave it).
When every replicate gives the same value (all miss, all hit) the spread is 0 and the interval is
instead the Clopper-Pearson interval of all the encounters' hits (scaled by 3/2).

Sequential: stage 0 draws ``first_points`` points per replicate, each later stage doubles the
points per replicate (the Sobol' prefixes of length 2^m keep their balance) until the half-width is
at most ``target_half_width`` or the budget ``max_encounters`` is spent (the last stage is cut to
the budget: the points stay uniform, the estimate unbiased).  The design is deterministic given
the seed (replicate r's scrambling: numpy SeedSequence(seed, spawn_key=(3, r))) and the outcomes,
so a driver that journals encounters resumes by running it again (``engines.studies.qmc_map``).

Pure numpy/scipy, no ``yade``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np
from scipy.stats import beta as beta_dist
from scipy.stats import qmc, t as t_dist

from .estimator import UNDETERMINED_POLICIES, check_sampling, outcome_codes
from .map_format import OUTCOMES

__all__ = ["QMC_NAME", "QmcParams", "QmcBatch", "QmcResult", "shoemake", "map_points", "sobol_points",
           "stage_sizes", "qmc_estimate", "run_qmc", "ALPHA_MAX"]

QMC_NAME = "rqmc-sobol"
#: the largest alpha of a map over the square [0, 1]^2: its flux 1/2 against the quarter disc's 1/3
ALPHA_MAX = 1.5


@dataclass(frozen=True)
class QmcParams:
    """How the quasi-random design spends encounters (every field enters a campaign's fingerprint).

    replicates: independent scramblings R (>= 2; the t-interval has R - 1 degrees of freedom).
    first_points: points per replicate in stage 0 (a power of 2); each later stage doubles them.
    target_half_width: stop once the half-width is at most this (None: spend the budget).
    max_encounters: budget (all replicates together).
    level: interval level.
    undetermined: "exclude" | "miss" | "hit" (as postproc.efficiency).
    seed: of the scramblings (replicate r: numpy SeedSequence(seed, spawn_key=(3, r))).
    """

    replicates: int = 8
    first_points: int = 16
    target_half_width: Optional[float] = None
    max_encounters: int = 1600
    level: float = 0.95
    undetermined: str = "exclude"
    seed: int = 0

    def __post_init__(self) -> None:
        def need(ok, what):
            if not ok:
                raise ValueError(f"QmcParams: {what}")
        need(int(self.replicates) >= 2, f"replicates must be >= 2, got {self.replicates}")
        fp = int(self.first_points)
        need(fp >= 1 and fp & (fp - 1) == 0, f"first_points must be a power of 2, got {self.first_points}")
        need(self.target_half_width is None or (math.isfinite(self.target_half_width)
                                                and self.target_half_width > 0),
             f"target_half_width must be > 0 or None, got {self.target_half_width}")
        need(int(self.max_encounters) >= self.replicates * fp,
             f"max_encounters ({self.max_encounters}) must cover the first stage "
             f"({self.replicates} replicates x {fp} points = {self.replicates * fp})")
        check_sampling(self, need)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def shoemake(u) -> np.ndarray:
    """Unit quaternions (x, y, z, w), (n, 4), from uniforms u (n, 3) in [0, 1): Shoemake's map,
    uniform (Haar) on SO(3) when u is uniform on the cube (module docstring)."""
    u = np.asarray(u, float).reshape(-1, 3)
    a, b = np.sqrt(1.0 - u[:, 0]), np.sqrt(u[:, 0])
    t1, t2 = 2.0 * np.pi * u[:, 1], 2.0 * np.pi * u[:, 2]
    return np.stack([a * np.sin(t1), a * np.cos(t1), b * np.sin(t2), b * np.cos(t2)], axis=1)


def dimension(orient_i: bool, orient_j: bool) -> int:
    """The cube's dimension: 2 (start point) + 3 per oriented aggregate."""
    return 2 + 3 * (int(bool(orient_i)) + int(bool(orient_j)))


def map_points(u, orient_i: bool, orient_j: bool):
    """(x0, y0, quat_i, quat_j) of points u (n, d) of the unit cube: x0 = u0, y0 = sqrt(u1) (density
    2 y on [0, 1]), Shoemake's map for each oriented aggregate, the identity for a monomer."""
    u = np.asarray(u, float)
    n, k = len(u), 2
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    quats = []
    for on in (orient_i, orient_j):
        if on:
            quats.append(shoemake(u[:, k:k + 3]))
            k += 3
        else:
            quats.append(ident.copy())
    return u[:, 0].copy(), np.sqrt(u[:, 1]), quats[0], quats[1]


def sobol_points(seed: int, replicate: int, d: int, n: int) -> np.ndarray:
    """The first n points of replicate ``replicate``'s scrambled Sobol' sequence in d dimensions."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(3, int(replicate))))
    s = qmc.Sobol(d, scramble=True, seed=rng)
    m = max(0, int(math.ceil(math.log2(max(n, 1)))))
    return s.random_base2(m)[:n] if n else np.zeros((0, d))


def stage_sizes(params: QmcParams) -> List[int]:
    """Points per replicate after each stage: first_points, doubling, the last cut to the budget."""
    cap = int(params.max_encounters) // int(params.replicates)
    sizes, n = [], int(params.first_points)
    while n < cap:
        sizes.append(n)
        n *= 2
    sizes.append(cap)
    return sizes


@dataclass(frozen=True)
class QmcBatch:
    """Encounters to run: sample numbers, stage, replicate and point index within it, start points
    (units of R_out,i + R_out,j) and orientations (x, y, z, w) (n, 4) of i and j."""

    sample: np.ndarray
    stage: int
    replicate: np.ndarray
    point: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    quat_i: np.ndarray
    quat_j: np.ndarray

    def __len__(self) -> int:
        return len(self.sample)


@dataclass
class QmcResult:
    """alpha of the quasi-random design with its interval (all dimensionless).

    alpha, ci_low, ci_high, half_width, sd (standard error): under the ``undetermined`` policy;
    interval: "t" (t-interval over the replicates) or "clopper-pearson" (the replicates agree);
    bracket_low, bracket_high: the interval's low end with undecided runs as misses, high end as hits;
    level, undetermined; replicate_alpha: alpha_r; n_encounters, n_per_replicate, counts, n_stages,
    target_half_width, reached_target, notes.
    """

    alpha: float
    ci_low: float
    ci_high: float
    half_width: float
    sd: float
    interval: str
    bracket_low: float
    bracket_high: float
    level: float
    undetermined: str
    replicate_alpha: List[float]
    n_encounters: int
    n_per_replicate: List[int]
    counts: Dict[str, int]
    n_stages: int
    target_half_width: Optional[float]
    reached_target: Optional[bool]
    estimator: str = QMC_NAME
    notes: List[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _interval(k, dec, level):
    """(alpha, lo, hi, sd, kind) from per-replicate hits k and decided counts dec (arrays)."""
    R = len(k)
    if np.any(dec <= 0):
        return math.nan, 0.0, ALPHA_MAX, math.nan, "undetermined"
    a_r = ALPHA_MAX * k / dec
    alpha = float(np.mean(a_r))
    sd = float(np.std(a_r, ddof=1) / math.sqrt(R))
    q = 0.5 + level / 2.0
    if sd > 0:
        hw = float(t_dist.ppf(q, R - 1)) * sd
        return alpha, max(0.0, alpha - hw), min(ALPHA_MAX, alpha + hw), sd, "t"
    K, N = float(np.sum(k)), float(np.sum(dec))
    lo = 0.0 if K <= 0 else float(beta_dist.ppf(1.0 - q, K, N - K + 1))
    hi = 1.0 if K >= N else float(beta_dist.ppf(q, K + 1, N - K))
    return alpha, ALPHA_MAX * lo, ALPHA_MAX * hi, 0.0, "clopper-pearson"


def qmc_estimate(replicate, outcomes, n_replicates: int, level: float = 0.95, undetermined: str = "exclude",
                 target_half_width: Optional[float] = None, n_stages: int = 0) -> QmcResult:
    """The estimate and its interval (module docstring) from the encounters' replicate numbers
    (0 .. n_replicates - 1) and outcome strings."""
    if undetermined not in UNDETERMINED_POLICIES:
        raise ValueError(f"undetermined must be one of {UNDETERMINED_POLICIES}, got {undetermined!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    codes = outcome_codes(outcomes)
    rep = np.asarray(replicate, int)
    if len(rep) != len(codes):
        raise ValueError(f"replicate and outcomes differ in length ({len(rep)}, {len(codes)})")
    R = int(n_replicates)
    if R < 2 or (len(rep) and (rep.min() < 0 or rep.max() >= R)):
        raise ValueError(f"replicate numbers must lie in 0..{R - 1} (R >= 2)")
    n = np.bincount(rep, minlength=R).astype(float)
    k = np.bincount(rep[codes == 1], minlength=R).astype(float)
    u = np.bincount(rep[codes >= 2], minlength=R).astype(float)
    pol = {"exclude": (k, n - u), "miss": (k, n), "hit": (k + u, n)}
    alpha, lo, hi, sd, kind = _interval(*pol[undetermined], level)
    _, b_lo, _, _, _ = _interval(*pol["miss"], level)
    _, _, b_hi, _, _ = _interval(*pol["hit"], level)
    lo, hi = min(lo, b_lo), max(hi, b_hi)           # every value the undecided runs allow
    counts = {o: int(np.sum(codes == c)) for c, o in enumerate(("missed", "aggregated", "undetermined", "error"))}
    counts = {o: counts[o] for o in OUTCOMES}
    hw = (hi - lo) / 2.0
    notes = [f"alpha = (3/2) mean of the hits of {R} independently scrambled Sobol' replicates (start points "
             "with density ~ y, orientations uniform on SO(3) by Shoemake's map); "
             + ("interval: t_{R-1} over the replicates' alphas" if kind == "t" else
                f"interval: {kind} (the replicates agree)") + f" at {100 * level:g} %, within [0, 3/2]",
             f"undetermined runs: {counts['undetermined']}, error runs: {counts['error']}, policy '{undetermined}'; "
             f"bracket miss..hit = [{b_lo:.4f}, {b_hi:.4f}]"]
    if counts["aggregated"] + counts["missed"] == 0:
        notes.append("WARNING: no encounter was decided: alpha is not determined by this map")
    reached = None if target_half_width is None else bool(hw <= target_half_width)
    if reached is False:
        notes.append(f"WARNING: target half-width {target_half_width:g} not reached (half-width {hw:.4g}; "
                     "budget spent)")
    return QmcResult(alpha=alpha, ci_low=lo, ci_high=hi, half_width=hw, sd=sd, interval=kind, bracket_low=b_lo,
                     bracket_high=b_hi, replicate_alpha=[float(v) for v in ALPHA_MAX * pol[undetermined][0]
                                                         / np.maximum(pol[undetermined][1], 1)],
                     n_encounters=int(len(codes)), n_per_replicate=[int(v) for v in n], counts=counts,
                     n_stages=int(n_stages), reached_target=reached, target_half_width=target_half_width,
                     level=level, undetermined=undetermined, notes=notes)


def run_qmc(run: Callable[[QmcBatch], Sequence[str]], params: QmcParams = QmcParams(), orient_i: bool = True,
            orient_j: bool = True) -> QmcResult:
    """Run the sequential design (module docstring) with ``run(batch) -> outcome strings`` (one per
    encounter of the batch, in order); orient_i/j: whether aggregate i/j's orientation is sampled
    (False for a monomer).  Deterministic given the seed and the outcomes."""
    p = params
    R, d = int(p.replicates), dimension(orient_i, orient_j)
    sizes = stage_sizes(p)
    pts = [sobol_points(p.seed, r, d, sizes[-1]) for r in range(R)]
    reps, outs, have, result = [], [], 0, None
    for stage, n in enumerate(sizes):
        rr = np.repeat(np.arange(R), n - have)
        kk = np.tile(np.arange(have, n), R)
        u = np.concatenate([pts[r][have:n] for r in range(R)])
        x0, y0, qi, qj = map_points(u, orient_i, orient_j)
        batch = QmcBatch(sample=kk * R + rr, stage=stage, replicate=rr, point=kk, x0=x0, y0=y0,
                         quat_i=qi, quat_j=qj)
        out = list(run(batch))
        if len(out) != len(batch):
            raise ValueError(f"run() returned {len(out)} outcomes for {len(batch)} encounters")
        reps.extend(rr.tolist())
        outs.extend(out)
        have = n
        result = qmc_estimate(reps, outs, R, p.level, p.undetermined, p.target_half_width, stage + 1)
        if p.target_half_width is not None and result.half_width <= p.target_half_width:
            break
    return result
