"""What a grid map says about any stratified design, and (re-exported from ``postproc.map_designs``) the
readers of the sampling designs' maps.

* :func:`sampling_floor`: the fewest encounters any start-point-stratified estimator with random
  orientations needs for a grid map's interval width;
* ``estimate_from_files``, ``qmc_from_files``, ``map_design``, ``design_estimate``: ``postproc.map_designs``.

The estimators themselves (samplers: strata, allocation, the estimate) are
``engines.studies.estimator`` and ``engines.studies.qmc``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.stats import norm

from .map_designs import (DESIGNS, design_estimate, design_of_file, estimate_from_files, map_design,  # noqa: F401
                          qmc_from_files)

__all__ = ["DESIGNS", "map_design", "design_of_file", "estimate_from_files", "qmc_from_files", "design_estimate",
           "SamplingFloor", "sampling_floor"]

# --------------------------------------------------------------------------- the floor of any such design
@dataclass(frozen=True)
class SamplingFloor:
    """The fewest encounters any start-point-stratified design with random orientations needs for
    a grid map's interval width (:func:`sampling_floor`), estimated two ways.

    alpha, half_width: the grid's eq 11 value and the target half-width (default: the grid's
    primary interval); spread_low, spread_high: the integral I = sum_nodes 3 y_c dA sigma_c
    (sigma_c^2 = the orientation variance of the outcome at node c) from the node's own runs
    (low) and from the 3 x 3 node average of omega (high); n_floor_low/high = (z I / half_width)^2;
    grid_encounters: the grid's decided runs; fraction_low/high = n_floor / grid_encounters;
    n_mixed_nodes: nodes with both hits and misses; reps: the smallest decided runs per node
    (nodes with fewer than 2 count sigma = 0 in the low estimate; a grid of 1 repetition is refused).
    """

    alpha: float
    half_width: float
    spread_low: float
    spread_high: float
    n_floor_low: int
    n_floor_high: int
    grid_encounters: int
    fraction_low: float
    fraction_high: float
    n_mixed_nodes: int
    reps: int
    notes: tuple

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["notes"] = list(self.notes)
        return d


def _box3(a: np.ndarray) -> np.ndarray:
    """3 x 3 mean with the grid's edges x = 0 and y = 0 mirrored (the capture region is symmetric
    about them) and the far edges repeated."""
    p = np.pad(a, 1, mode="edge")
    p[0, :], p[:, 0] = p[1, :], p[:, 1]     # mirror across x = 0 and y = 0: the node's own row/column
    n0, n1 = a.shape
    return sum(p[i:i + n0, j:j + n1] for i in range(3) for j in range(3)) / 9.0


def sampling_floor(data, level: float = 0.95, half_width: Optional[float] = None) -> SamplingFloor:
    """What the grid map ``data`` (a Campaign or its DataFrame, >= 2 repetitions per node) says about
    the cost of ANY estimator of its alpha that samples start points (stratified, adaptively or not)
    and draws the two orientations at random, as this module's does.

    At a start point c the outcome is a Bernoulli draw of omega_c over the orientations, variance
    sigma_c^2 = omega_c (1 - omega_c), which no stratification of the start point removes.  With N
    encounters allocated optimally (Neyman allocation to the finest strata with sigma known in
    advance, n_c proportional to y_c sigma_c; Cochran, Sampling Techniques, ch. 5) the estimate of
    alpha = 3 int y omega dA has the variance (3 int y sigma dA)^2 / N, so the half-width h at
    ``level`` needs at least N = (z I / h)^2, I = sum_c 3 y_c sigma_c / n^2 over the grid's nodes.
    Pilots, unknown sigma and honest variances of strata whose samples agree only add to it.

    sigma_c from a grid's few repetitions is uncertain, so I is estimated twice: *low* from each
    node's own runs (sigma^2 = omega^(1 - omega^) k/(k - 1), unbiased, but its square root is low,
    and a node of small omega often shows no hit at all) and *high* from the 3 x 3 node mean of
    omega (smoothing across the band raises omega(1 - omega)).  On the synthetic fuzzy maps of
    tests/test_estimator.py with 4 repetitions the exact I lies between the two (low 0.6-0.8 I,
    high 1.0-1.4 I; with 64 repetitions low -> I, high stays ~1.4 I).  half_width: the target (default: the grid's primary interval,
    ``postproc.efficiency``).  Undetermined and error runs are left out.
    """
    from postproc import efficiency as eff

    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    r = eff.collision_efficiency(data, n_boot=2000 if half_width is None else 0, level=level)
    w = eff.node_weights(data)
    n = r.grid_n
    k = (w["n_runs"] - w["n_undetermined"] - w["n_error"]).to_numpy().astype(float)
    if np.median(k) < 2:
        raise ValueError(f"sampling_floor needs >= 2 decided runs per node (median: {np.median(k):g}): the "
                         "orientation variance at a node cannot be estimated from one run")
    om = np.nan_to_num(w["omega"].to_numpy(float), nan=0.0)
    y = w["y_c"].to_numpy(float)
    few = k < 2                                   # nodes left with < 2 decided runs: sigma_low = 0 there
    s2_low = np.where(few, 0.0, om * (1.0 - om) * k / np.maximum(k - 1.0, 1.0))
    grid = np.zeros((n, n))
    grid[w["ix"].to_numpy(), w["iy"].to_numpy()] = om
    sm = np.clip(_box3(grid), 0.0, 1.0)[w["ix"].to_numpy(), w["iy"].to_numpy()]
    spread_low = float(np.sum(3.0 * y * np.sqrt(s2_low)) / n ** 2)
    spread_high = float(np.sum(3.0 * y * np.sqrt(sm * (1.0 - sm))) / n ** 2)
    hw = (r.ci_high - r.ci_low) / 2.0 if half_width is None else float(half_width)
    if not (math.isfinite(hw) and hw > 0):
        raise ValueError(f"half-width must be > 0 (the grid's interval has width 0: every node agrees; "
                         f"pass half_width), got {hw}")
    z = float(norm.ppf(0.5 + level / 2.0))
    n_low, n_high = (int(math.ceil((z * s / hw) ** 2)) for s in (spread_low, spread_high))
    decided = int(k.sum())
    mixed = int(np.sum((w["n_aggregated"].to_numpy() > 0) & (w["n_missed"].to_numpy() > 0)))
    notes = (f"floor of any start-point-stratified estimator with random orientations (N >= (z I / h)^2, "
             f"h = {hw:.4g} at {100 * level:g} %): {n_low} (I from each node's runs) to {n_high} (I from "
             f"3 x 3 node means) encounters; the grid used {decided}",) + \
        ((f"{int(few.sum())} nodes with < 2 decided runs count sigma = 0 in the low estimate",) if few.any() else ())
    return SamplingFloor(alpha=float(r.alpha), half_width=float(hw), spread_low=spread_low,
                         spread_high=spread_high, n_floor_low=n_low, n_floor_high=n_high,
                         grid_encounters=decided, fraction_low=n_low / decided, fraction_high=n_high / decided,
                         n_mixed_nodes=mixed, reps=int(k.min()), notes=notes)
