"""Morphology of rigid aggregates of equal spheres (Frungieri & Vanni, sec 3.2).

Pure kernel: numpy/scipy only, no ``yade``.  Units SI (m, kg, kg m^2).

Contents
--------
* :func:`enclosing_sphere` - the outer radius R_out used in the shear kernel
  (eq 10 with a_i -> R_out,i): radius of the smallest sphere enclosing every
  primary sphere.  For equal spheres of radius a this is exactly
  ``R_out = rho + a`` where ``rho`` is the radius of the minimal enclosing ball
  (MEB) of the *centres*; the MEB is computed exactly (active-set method on
  support sets of at most 4 points, each solved by exhaustive enumeration -
  equivalent to Welzl's algorithm, but vectorised over the points).
* :func:`morphology` - centre of mass, inertia tensor (eqs 12-13), principal
  moments/axes, equivalent-ellipsoid semi-axes (eq 14), shape anisotropy
  (eq 15), the unit vector n1 along the longest semi-axis (Figs 7-8), the
  radius of gyration and R_out, in one frozen :class:`Morphology`.
* :func:`fit_fractal_dimension` - D_f and k_f from N = k_f (R_g/a)^D_f over a
  population.

Conventions and deviations from the printed paper (decided here)
----------------------------------------------------------------
* Eq 12 is printed with ``|r_alpha| delta_ij``; the parallel-axis theorem needs
  ``|r_alpha|^2 delta_ij`` (dimensionally required), which is what is used:
  ``I'_alpha = (2/5) m a^2 delta + m (|r_alpha|^2 delta - r_alpha r_alpha^T)``.
* Eq 14 as printed pairs ``a_1`` with ``I_2 + I_3 - I_1``; with the printed
  ordering I1 > I2 > I3 that would make a1 the *shortest* semi-axis,
  contradicting a1 > a2 > a3 and SA > 1 in eq 15.  For a solid ellipsoid the
  semi-axis along principal axis k is ``sqrt(5/2 (tr I - 2 I_k)/M)``, so the
  longest semi-axis lies along the axis of the *smallest* moment.  Here
  ``principal_moments`` are sorted I1 >= I2 >= I3 (as printed) and
  ``semi_axes`` are sorted a1 >= a2 >= a3 (as printed), i.e. a1 belongs to I3;
  SA = 2 a1 / (a2 + a3) >= 1.  With the sphere self-inertia included,
  ``a_k^2 = a^2 + 5 lambda_k`` where lambda_k are the eigenvalues of the
  gyration tensor (1/N) sum r r^T of the centres, so every semi-axis is >= a:
  a single sphere gives a1 = a2 = a3 = a and SA = 1 exactly (no NaN).
* ``n1`` (unit vector along a1) is an axis, defined up to sign.  Its sign is
  fixed so that ``n1 . reference_axis >= 0`` when a reference is given (pass
  the previous n1 to get a continuous time series for Figs 7-8), otherwise so
  that its largest-magnitude component is positive.  For degenerate shapes
  (sphere, tetrahedron: a1 = a2) n1 is an arbitrary but deterministic choice.
* Radius of gyration: ``R_g^2 = (1/N) sum |r_alpha - r_cm|^2`` over the
  *centres* (point masses; R_g = 0 for a monomer), the usual convention for
  the fractal law ``N = k_f (R_g/a)^D_f``.  ``radius_of_gyration_solid``
  adds the spheres' own 3/5 a^2.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "EnclosingSphere",
    "Morphology",
    "FractalFit",
    "enclosing_sphere",
    "outer_radius",
    "centre_of_mass",
    "inertia_tensor",
    "morphology",
    "fit_fractal_dimension",
]

#: Relative tolerance (of the aggregate size) for "point inside ball".
_REL_TOL = 1e-10


def _as_centres(centres) -> np.ndarray:
    P = np.array(centres, dtype=float)
    if P.ndim == 1 and P.shape == (3,):
        P = P[None, :]
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1:
        raise ValueError(f"centres must be an (N, 3) array with N >= 1, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("centres contain NaN or inf")
    return P


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not np.isfinite(r) or r <= 0.0:
        raise ValueError(f"radius must be finite and > 0 (m), got {radius!r}")
    return r


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------
# Minimal enclosing ball (exact)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class EnclosingSphere:
    """Smallest sphere enclosing all primary spheres of an aggregate.

    Attributes
    ----------
    centre : (3,) array, m - centre of the minimal enclosing ball.
    radius : float, m - R_out = centre_radius + a (outer radius, eq 10).
    centre_radius : float, m - radius of the minimal ball of the centres.
    support : tuple of int - indices of the centres on the ball's surface
        (1 to 4 affinely independent points determining the ball).
    """

    centre: np.ndarray
    radius: float
    centre_radius: float
    support: tuple


def _circumball(P: np.ndarray):
    """Ball with all k <= 4 points on its surface, centre in their affine hull.

    Returns (centre, radius) or None for an affinely dependent set (such a set
    is never needed: an MEB always has an affinely independent support).
    """
    p0 = P[0]
    if len(P) == 1:
        return p0.copy(), 0.0
    D = P[1:] - p0
    scale = np.max(np.abs(D))
    if scale == 0.0:
        return None
    s = np.linalg.svd(D / scale, compute_uv=False)
    if s[-1] < 1e-9 * s[0]:
        return None
    A = 2.0 * (D @ D.T)
    b = np.einsum("ij,ij->i", D, D)
    lam = np.linalg.solve(A, b)
    c = p0 + lam @ D
    return c, float(np.max(np.linalg.norm(P - c, axis=1)))


def _meb_small(P: np.ndarray, tol: float):
    """Exact MEB of <= 5 points by enumeration of all support subsets.

    Every candidate is an enclosing ball, the true MEB is one of the
    candidates, hence the smallest candidate is the MEB.
    Returns (centre, radius, subset indices).
    """
    best = None
    n = len(P)
    for k in range(1, min(n, 4) + 1):
        for sub in combinations(range(n), k):
            cb = _circumball(P[list(sub)])
            if cb is None:
                continue
            c, r = cb
            if best is not None and r >= best[1]:
                continue
            if np.all(np.linalg.norm(P - c, axis=1) <= r + tol):
                best = (c, r, sub)
    assert best is not None  # the diameter ball of the farthest pair is always a candidate
    return best


def _meb(P: np.ndarray):
    """Exact minimal enclosing ball of points P (N, 3).

    Active-set iteration: solve the MEB of the current support set plus the
    farthest violating point exactly (<= 5 points), keep its support, repeat.
    The radius increases strictly at each step and the number of support sets
    is finite, so the loop terminates at the exact MEB (in practice in a few
    steps).  Cost O(N) numpy work per step.
    """
    scale = float(np.max(np.linalg.norm(P - P.mean(axis=0), axis=1)))
    tol = _REL_TOL * max(scale, 1e-300)
    support = [int(np.argmax(np.linalg.norm(P - P[0], axis=1)))]
    c, r = P[support[0]].copy(), 0.0
    for _ in range(10 * len(P) + 100):
        d = np.linalg.norm(P - c, axis=1)
        k = int(np.argmax(d))
        if d[k] <= r + tol:
            return c, r, tuple(sorted(support))
        cand = support + [k]
        c, r, sub = _meb_small(P[cand], tol)
        support = [cand[i] for i in sub]
    raise RuntimeError("minimal enclosing ball did not converge")  # pragma: no cover


def enclosing_sphere(centres, radius: float) -> EnclosingSphere:
    """Smallest sphere enclosing N equal spheres of ``radius`` (m) at ``centres`` (N, 3), m.

    Exact (to round-off): R_out = MEB(centres) + radius.  Used as R_out,i in
    the shear kernel (eq 10).  A monomer gives R_out = a, a touching doublet
    R_out = 2a.
    """
    P = _as_centres(centres)
    a = _check_radius(radius)
    c, rho, sup = _meb(P)
    return EnclosingSphere(centre=_readonly(c), radius=float(rho + a),
                           centre_radius=float(rho), support=sup)


def outer_radius(centres, radius: float) -> float:
    """R_out (m): radius of the smallest sphere enclosing all primary spheres."""
    return enclosing_sphere(centres, radius).radius


# ---------------------------------------------------------------------------
# Inertia ellipsoid (eqs 12-15)
# ---------------------------------------------------------------------------

def centre_of_mass(centres) -> np.ndarray:
    """Centre of mass (m) of equal spheres: the mean of the centres."""
    return _as_centres(centres).mean(axis=0)


def inertia_tensor(centres, radius: float, density: float = 1000.0) -> np.ndarray:
    """Inertia tensor (kg m^2) about the centre of mass, eqs 12-13.

    ``I = sum_alpha [(2/5) m a^2 delta + m (|r_alpha|^2 delta - r_alpha r_alpha^T)]``
    with ``m = 4/3 pi density a^3`` and r_alpha measured from the centre of
    mass (eq 12 with the |r_alpha|^2 of the parallel-axis theorem).
    """
    P = _as_centres(centres)
    a = _check_radius(radius)
    if not np.isfinite(density) or density <= 0:
        raise ValueError(f"density must be finite and > 0 (kg/m^3), got {density!r}")
    m = 4.0 / 3.0 * np.pi * density * a ** 3
    r = P - P.mean(axis=0)
    n = len(P)
    eye = np.eye(3)
    return m * (n * 0.4 * a * a * eye + np.sum(r * r) * eye - r.T @ r)


@dataclass(frozen=True)
class Morphology:
    """Morphological descriptors of a rigid aggregate of N equal spheres (SI).

    Attributes
    ----------
    n_primary : number of primary spheres N.
    radius : primary radius a, m.
    mass : total mass sum m_alpha, kg (density as given, default 1000 kg/m^3, Table 1).
    centre_of_mass : (3,), m.
    inertia_tensor : (3, 3), kg m^2, about the centre of mass (eqs 12-13).
    principal_moments : (3,), I1 >= I2 >= I3, kg m^2.
    principal_axes : (3, 3), column k is the unit axis of principal_moments[k].
    semi_axes : (3,), a1 >= a2 >= a3, m (eq 14; a1 lies along the axis of I3).
    shape_anisotropy : SA = 2 a1 / (a2 + a3) >= 1 (eq 15).
    n1 : (3,), unit vector along the longest semi-axis a1 (sign convention in module doc).
    radius_of_gyration : R_g of the centres, m (0 for a monomer).
    radius_of_gyration_solid : sqrt(R_g^2 + 3/5 a^2), m (includes the spheres' own extent).
    outer : :class:`EnclosingSphere`; ``outer.radius`` is R_out, m.
    """

    n_primary: int
    radius: float
    mass: float
    centre_of_mass: np.ndarray
    inertia_tensor: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    semi_axes: np.ndarray
    shape_anisotropy: float
    n1: np.ndarray
    radius_of_gyration: float
    radius_of_gyration_solid: float
    outer: EnclosingSphere

    @property
    def outer_radius(self) -> float:
        """R_out, m."""
        return self.outer.radius


def morphology(centres, radius: float, density: float = 1000.0,
               reference_axis=None) -> Morphology:
    """All morphological descriptors of an aggregate (eqs 10, 12-15).

    Parameters
    ----------
    centres : (N, 3) array, m - centres of the primary spheres (any frame).
    radius : float, m - common primary radius a (> 0).
    density : float, kg/m^3 - only scales the inertia tensor and mass; the
        semi-axes and SA are independent of it.
    reference_axis : optional (3,) - fixes the sign of n1 (n1 . ref >= 0).
    """
    P = _as_centres(centres)
    a = _check_radius(radius)
    n = len(P)
    m = 4.0 / 3.0 * np.pi * density * a ** 3
    M = n * m
    com = P.mean(axis=0)
    I = inertia_tensor(P, a, density)
    I = 0.5 * (I + I.T)
    w, V = np.linalg.eigh(I)               # ascending
    order = np.argsort(w)[::-1]            # I1 >= I2 >= I3
    w = w[order]
    V = V[:, order]
    # eq 14: semi-axis along principal axis k: sqrt(5/2 (tr I - 2 I_k)/M)
    sq = 2.5 * (np.sum(w) - 2.0 * w) / M
    ax = np.sqrt(np.clip(sq, 0.0, None))   # ax[k] belongs to w[k]; ascending since w descending
    semi = ax[::-1]                        # a1 >= a2 >= a3
    sa = float(2.0 * semi[0] / (semi[1] + semi[2]))
    n1 = V[:, 2].copy()                    # axis of the smallest moment = longest semi-axis
    if reference_axis is not None:
        ref = np.asarray(reference_axis, dtype=float)
        if ref.shape != (3,) or not np.all(np.isfinite(ref)):
            raise ValueError("reference_axis must be a finite 3-vector")
        if n1 @ ref < 0:
            n1 = -n1
    elif n1[np.argmax(np.abs(n1))] < 0:
        n1 = -n1
    r = P - com
    rg2 = float(np.sum(r * r) / n)
    return Morphology(
        n_primary=n,
        radius=a,
        mass=float(M),
        centre_of_mass=_readonly(com),
        inertia_tensor=_readonly(I),
        principal_moments=_readonly(w),
        principal_axes=_readonly(V),
        semi_axes=_readonly(semi),
        shape_anisotropy=sa,
        n1=_readonly(n1),
        radius_of_gyration=float(np.sqrt(rg2)),
        radius_of_gyration_solid=float(np.sqrt(rg2 + 0.6 * a * a)),
        outer=enclosing_sphere(P, a),
    )


# ---------------------------------------------------------------------------
# Fractal dimension over a population
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FractalFit:
    """Least-squares fit of ``log N = log k_f + D_f log(R_g/a)``.

    ``df_stderr`` is the ordinary least-squares standard error of the slope
    (NaN when only two distinct points are used); ``n_used`` aggregates with
    N >= 2 entered the fit.
    """

    fractal_dimension: float
    prefactor: float
    df_stderr: float
    n_used: int


def fit_fractal_dimension(n_primary: Iterable[int] | Sequence["Morphology"],
                          radius_of_gyration: Iterable[float] | None = None,
                          radius: float | None = None) -> FractalFit:
    """Fractal dimension D_f and prefactor k_f of a population, N = k_f (R_g/a)^D_f.

    Call either with a sequence of :class:`Morphology` objects, or with
    arrays ``n_primary``, ``radius_of_gyration`` (m) and ``radius`` a (m).
    Monomers (R_g = 0) are excluded.  Needs at least two aggregates with
    distinct R_g.  Validity: meaningful only for populations spanning a
    decade or so in N; D_f = 1 for rods, -> 3 for compact clusters.
    """
    items = list(n_primary)
    if radius_of_gyration is None:
        if not items or not all(isinstance(x, Morphology) for x in items):
            raise ValueError("pass Morphology objects, or n_primary with radius_of_gyration and radius")
        N = np.array([x.n_primary for x in items], dtype=float)
        rg = np.array([x.radius_of_gyration for x in items], dtype=float)
        a = items[0].radius
        if any(abs(x.radius - a) > 1e-9 * a for x in items):
            raise ValueError("all aggregates must share the primary radius")
    else:
        if radius is None:
            raise ValueError("radius is required with radius_of_gyration")
        a = _check_radius(radius)
        N = np.asarray(items, dtype=float)
        rg = np.asarray(list(radius_of_gyration), dtype=float)
        if N.shape != rg.shape:
            raise ValueError("n_primary and radius_of_gyration differ in length")
    keep = (N >= 2) & (rg > 0)
    if not np.all(np.isfinite(rg)):
        raise ValueError("radius_of_gyration contains NaN or inf")
    x = np.log(rg[keep] / a)
    y = np.log(N[keep])
    if x.size < 2 or np.ptp(x) <= 1e-12:
        raise ValueError("need at least two aggregates (N >= 2) with distinct R_g")
    A = np.vstack([x, np.ones_like(x)]).T
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    df, logk = coef
    if x.size > 2:
        resid = y - A @ coef
        s2 = float(resid @ resid) / (x.size - 2)
        se = float(np.sqrt(s2 / np.sum((x - x.mean()) ** 2)))
    else:
        se = float("nan")
    return FractalFit(float(df), float(np.exp(logk)), se, int(x.size))
