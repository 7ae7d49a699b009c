"""The shear aggregation kernel of the population balance: the radius law R_out(n), the collision
efficiency alpha(x_i, x_j) (a constant, the alpha table's correlation, or its particle-cluster pairs)
and what of the kernel lies outside the data it was built on.

Kernel (eq 10 of the paper with the efficiency, ``docs/pbe.md``), sizes x in primary spheres:

    beta(x_i, x_j) = alpha(x_i, x_j) (4/3) gamma (R(x_i) + R(x_j))^3      (m^3/s)

with R the enclosing-sphere radius R_out.  R(1) = a exactly (a lone primary sphere); for x >= 2 the
fractal law R(x) = a k_R x^(1/d_R) fitted to a library's R_out(n) over its sizes (n >= 2 only: the
monomer is no member of the fit).  Between 1 and 2 (no aggregate has such a size; a sectional grid
never asks) R is interpolated in log-log between the two.  With alpha depending on the mass ratio
only, beta is homogeneous of degree lambda = 3/d_R in the sizes: lambda > 1 is a gelling kernel
(Ernst, Ziff & Hendriks, J. Colloid Interface Sci. 97 (1984) 266; Leyvraz & Tschudi, J. Phys. A 14
(1981) 3389), e.g. lambda = 3 x 0.594 = 1.78 for the committed library.

Extrapolation: the radius law outside its fitted sizes, alpha outside the table's sizes and mass
ratios (held at the value of the nearest fitted point: the correlation's box is clipped, the
particle-cluster interpolation constant beyond its ends).  :meth:`AlphaModel.outside` and
:meth:`RadiusLaw.outside` say where.  Pure numpy; no ``yade``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

__all__ = ["RadiusLaw", "fit_radius_law", "AlphaModel", "constant_alpha", "alpha_from_correlation",
           "alpha_from_pairs", "sa_per_size", "shear_beta", "homogeneity"]


@dataclass(frozen=True)
class RadiusLaw:
    """R_out(x) (m) of an aggregate of x primary spheres of radius ``radius`` (m): a for x = 1
    (exactly), radius * prefactor * x^exponent for x >= 2 (exponent = 1/d_R), log-log
    interpolation between.  n_range: the sizes the law was fitted on (None: not fitted, a model
    choice); beyond them it is extrapolated."""

    radius: float
    prefactor: float = 1.0
    exponent: float = 1.0 / 3.0
    n_range: Optional[tuple] = None

    def __post_init__(self) -> None:
        for name in ("radius", "prefactor", "exponent"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RadiusLaw: {name} must be finite and > 0, got {v}")
        if self.n_range is not None and not (2 <= self.n_range[0] <= self.n_range[1]):
            raise ValueError(f"RadiusLaw: n_range must be sizes >= 2 (lo <= hi), got {self.n_range}")

    def __call__(self, x) -> np.ndarray:
        x = np.asarray(x, float)
        if np.any(~np.isfinite(x)) or np.any(x < 1):
            raise ValueError("aggregate sizes must be finite and >= 1 primary sphere")
        law = self.radius * self.prefactor * np.maximum(x, 2.0) ** self.exponent
        s = np.clip(np.log(x) / math.log(2.0), 0.0, 1.0)          # 0 at x = 1, 1 at x >= 2
        return np.exp((1.0 - s) * math.log(self.radius) + s * np.log(law))

    @property
    def r1_over_a(self) -> float:
        """R(1)/a: 1 by construction (a primary sphere is its own enclosing sphere)."""
        return float(self(1.0)) / self.radius

    def outside(self, x) -> np.ndarray:
        """True where the law is used beyond the sizes it was fitted on (x > the largest fitted size;
        x = 1 is exact, not extrapolated)."""
        x = np.asarray(x, float)
        if self.n_range is None:
            return np.zeros(x.shape, bool)
        return (x > self.n_range[1]) | ((x > 1) & (x < self.n_range[0]))

    def to_dict(self) -> dict:
        return {"law": f"R_out(n) = a {self.prefactor:.4g} n^{self.exponent:.4g} for n >= 2; R_out(1) = a exactly",
                "radius_m": self.radius, "prefactor": self.prefactor, "exponent": self.exponent,
                "valid_from_n": 2, "fitted_on_sizes": list(self.n_range) if self.n_range else None,
                "r1_over_a": self.r1_over_a, "homogeneity_of_kernel": homogeneity(self)}


def fit_radius_law(n: Sequence[int], r_out_m: Sequence[float], radius: float) -> RadiusLaw:
    """Least squares of ln(R_out/a) = ln k_R + (1/d_R) ln n over a library's aggregates of n >= 2
    spheres (e.g. its summary.csv columns n, r_out_m; rows with n = 1 are left out: R_out(1) = a
    exactly, no fit); needs two distinct sizes >= 2."""
    n = np.asarray(n, float)
    r = np.asarray(r_out_m, float)
    if n.shape != r.shape or n.size == 0:
        raise ValueError("n and r_out_m must be non-empty and of one length")
    if np.any(n < 1) or np.any(~np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("sizes must be >= 1 and R_out finite and > 0")
    keep = n >= 2
    n, r = n[keep], r[keep]
    if n.size == 0 or np.ptp(n) == 0:
        raise ValueError("need at least two distinct sizes >= 2 to fit R_out(n)")
    A = np.column_stack([np.ones_like(n), np.log(n)])
    (lk, e), *_ = np.linalg.lstsq(A, np.log(r / radius), rcond=None)
    return RadiusLaw(radius=float(radius), prefactor=float(np.exp(lk)), exponent=float(e),
                     n_range=(int(n.min()), int(n.max())))


def homogeneity(law: RadiusLaw) -> float:
    """lambda = 3 x exponent: beta(s x_i, s x_j) = s^lambda beta(x_i, x_j) for large sizes and an alpha of
    the mass ratio only; lambda > 1 gels (module doc)."""
    return 3.0 * law.exponent


@dataclass(frozen=True)
class AlphaModel:
    """alpha(x_i, x_j) of two sizes (a symmetric, vectorised function; values in [0, 1]) with what it
    was built from: ``label`` (for figures), ``source`` (one line), ``n_max`` (the largest aggregate
    size in the data; None: no data, a model choice), ``q_range`` (the mass ratios max/min >= 1 of
    the data)."""

    fn: Callable = field(repr=False, compare=False)
    label: str
    source: str
    n_max: Optional[float] = None
    q_range: Optional[tuple] = None

    def __call__(self, xi, xj) -> np.ndarray:
        xi, xj = np.broadcast_arrays(np.asarray(xi, float), np.asarray(xj, float))
        a = np.asarray(self.fn(xi, xj), float)
        if a.shape != xi.shape or np.any(~np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
            raise ValueError(f"alpha ({self.label}) must give finite values in [0, 1] of the sizes' shape")
        return a

    def outside(self, xi, xj) -> np.ndarray:
        """True for the pairs whose alpha lies outside the data: a size beyond ``n_max`` or a mass ratio
        outside ``q_range`` (False everywhere for a model without data)."""
        xi, xj = np.broadcast_arrays(np.asarray(xi, float), np.asarray(xj, float))
        out = np.zeros(xi.shape, bool)
        if self.n_max is not None:
            out |= np.maximum(xi, xj) > self.n_max * (1 + 1e-12)
        if self.q_range is not None:
            q = np.maximum(xi, xj) / np.minimum(xi, xj)
            out |= (q < self.q_range[0] * (1 - 1e-12)) | (q > self.q_range[1] * (1 + 1e-12))
        return out

    def to_dict(self) -> dict:
        return {"label": self.label, "source": self.source, "n_max": self.n_max,
                "q_range": list(self.q_range) if self.q_range else None}


def constant_alpha(value: float, label: Optional[str] = None) -> AlphaModel:
    """alpha = ``value`` for every pair (no data behind it: nothing is extrapolated)."""
    v = float(value)
    if not (math.isfinite(v) and 0 < v <= 1):
        raise ValueError(f"alpha must be a number in (0, 1], got {value!r}")
    return AlphaModel(fn=lambda xi, xj: np.full(np.shape(xi), v), label=label or f"alpha = {v:g}",
                      source=f"a constant alpha = {v:g}")


def sa_per_size(n: Sequence[float], sa: Sequence[float]) -> Callable:
    """S.A.(x) (eq 15): the mean S.A. per size of the data, interpolated in ln x (S.A.(1) = 1, a sphere;
    constant beyond the largest size)."""
    n, sa = np.asarray(n, float), np.asarray(sa, float)
    sizes = np.unique(n[n >= 2])
    mean = np.array([sa[n == s].mean() for s in sizes])
    xs, ys = np.log(np.r_[1.0, sizes]), np.r_[1.0, mean]
    return lambda x: np.interp(np.log(np.asarray(x, float)), xs, ys)


def alpha_from_correlation(corr, sa_of_size: Callable, n_max: float, label: str = "alpha from the correlation") -> AlphaModel:
    """alpha(x_i, x_j) = the alpha table's correlation (``postproc.alpha_table.Correlation``) at the mass
    ratio max/min and S.A.(x) of each size, both clipped into the correlation's fitted box (so alpha is
    held at the box's edge beyond it: extrapolation, see :meth:`AlphaModel.outside`)."""
    lq, (s_lo, s_hi) = corr.ranges["ln_q"], corr.ranges["sa"]

    def f(xi, xj):
        q = np.exp(np.clip(np.abs(np.log(xi / xj)), lq[0], lq[1]))
        return corr.predict(q, np.clip(sa_of_size(xi), s_lo, s_hi), np.clip(sa_of_size(xj), s_lo, s_hi))
    return AlphaModel(fn=f, label=label, n_max=float(n_max), q_range=(math.exp(lq[0]), math.exp(lq[1])),
                      source=f"the alpha table's correlation at the data's mean S.A. per size, clipped to its "
                             f"fitted box (mass ratio {math.exp(lq[0]):.3g}..{math.exp(lq[1]):.3g}, "
                             f"S.A. {s_lo:.3g}..{s_hi:.3g})")


def alpha_from_pairs(mass_ratio: Sequence[float], alpha: Sequence[float], n_max: float,
                     label: str = "alpha from the particle-cluster pairs") -> AlphaModel:
    """alpha(x_i, x_j) interpolated in ln(max/min) from pairs' (mass ratio, alpha) (their mean per mass
    ratio), constant beyond the data's ends (extrapolation)."""
    q = np.asarray(mass_ratio, float)
    a = np.asarray(alpha, float)
    if q.size < 2 or q.shape != a.shape or np.any(~np.isfinite(q)) or np.any(q <= 0):
        raise ValueError("need at least two pairs with finite mass ratios > 0")
    if np.any(~np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        raise ValueError("the pairs' alpha must lie in [0, 1]")
    q = np.maximum(q, 1.0 / q)
    qs = np.unique(q)
    mean = np.array([a[q == v].mean() for v in qs])
    x = np.log(qs)
    return AlphaModel(fn=lambda xi, xj: np.interp(np.abs(np.log(xi / xj)), x, mean), label=label,
                      n_max=float(n_max), q_range=(float(qs[0]), float(qs[-1])),
                      source=f"alpha of {q.size} pairs interpolated in ln(mass ratio) "
                             f"({qs[0]:.3g}..{qs[-1]:.3g}; constant beyond)")


def shear_beta(sizes, shear_rate: float, law: RadiusLaw, alpha: Optional[AlphaModel] = None) -> np.ndarray:
    """beta_ij = alpha(x_i, x_j) (4/3) gamma (R(x_i) + R(x_j))^3 (m^3/s) for the sizes x (primary spheres,
    >= 1): a symmetric (M, M) matrix.  alpha None: 1 (every collision sticks)."""
    if not (math.isfinite(shear_rate) and shear_rate > 0):
        raise ValueError(f"shear_rate must be finite and > 0, got {shear_rate}")
    x = np.asarray(sizes, float)
    R = law(x)
    b = (4.0 / 3.0) * shear_rate * (R[:, None] + R[None, :]) ** 3
    if alpha is not None:
        b = b * alpha(x[:, None], x[None, :])
    return 0.5 * (b + b.T)
