"""Tests of engines.aggregates.morphology (R_out, eqs 12-15, fractal fit)."""
from itertools import combinations

import numpy as np
import pytest
from scipy.optimize import minimize, nnls
from scipy.spatial.transform import Rotation

from engines.aggregates.morphology import (
    enclosing_sphere, fit_fractal_dimension, inertia_tensor, morphology, outer_radius,
)

A = 500e-9          # Table 1 primary radius, m
RHO = 1000.0
M1 = 4.0 / 3.0 * np.pi * RHO * A ** 3


def rod(n, a=A):
    P = np.zeros((n, 3))
    P[:, 0] = 2 * a * (np.arange(n) - 0.5 * (n - 1))
    return P


def random_aggregate(n, rng, a=A):
    """Random connected aggregate grown by attaching touching spheres at random."""
    P = [np.zeros(3)]
    while len(P) < n:
        base = P[rng.integers(len(P))]
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        q = base + 2 * a * u
        if np.all(np.linalg.norm(np.array(P) - q, axis=1) >= 2 * a * (1 - 1e-12)):
            P.append(q)
    return np.array(P)


# --------------------------------------------------------------- simple shapes

def test_monomer_is_a_sphere_without_nan():
    m = morphology([[1e-6, 2e-6, -3e-6]], A)
    assert m.n_primary == 1
    assert m.shape_anisotropy == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(m.semi_axes, A, rtol=1e-14)
    assert m.radius_of_gyration == 0.0
    assert m.outer_radius == pytest.approx(A, rel=1e-14)
    np.testing.assert_allclose(m.outer.centre, [1e-6, 2e-6, -3e-6], rtol=1e-14)
    np.testing.assert_allclose(m.inertia_tensor, 0.4 * M1 * A ** 2 * np.eye(3), rtol=1e-12)
    assert np.all(np.isfinite(m.n1)) and np.linalg.norm(m.n1) == pytest.approx(1.0)
    assert m.radius_of_gyration_solid == pytest.approx(np.sqrt(0.6) * A)


def test_touching_doublet_analytic():
    P = np.array([[-A, 0, 0], [A, 0, 0]]) + [3e-6, 0, 1e-6]
    m = morphology(P, A)
    # semi-axes^2 = a^2 + 5 <r_k^2>: (a^2 + 5 a^2, a^2, a^2)
    np.testing.assert_allclose(m.semi_axes, [np.sqrt(6) * A, A, A], rtol=1e-12)
    assert m.shape_anisotropy == pytest.approx(np.sqrt(6), rel=1e-12)
    # eq 12-13 with |r|^2: I_xx = 2 (2/5 m a^2), I_yy = I_zz = 2 m (2/5 a^2 + a^2)
    np.testing.assert_allclose(m.principal_moments,
                               [2 * M1 * 1.4 * A ** 2, 2 * M1 * 1.4 * A ** 2, 0.8 * M1 * A ** 2],
                               rtol=1e-12)
    np.testing.assert_allclose(np.abs(m.n1), [1, 0, 0], atol=1e-12)
    assert m.outer_radius == pytest.approx(2 * A, rel=1e-14)
    assert m.radius_of_gyration == pytest.approx(A, rel=1e-14)
    assert m.mass == pytest.approx(2 * M1)
    np.testing.assert_allclose(m.centre_of_mass, [3e-6, 0, 1e-6], rtol=1e-14)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13])
def test_straight_chain_analytic(n):
    P = rod(n)
    m = morphology(P, A)
    x2 = A ** 2 * (n * n - 1) / 3.0                     # <x^2> of the centres
    Ixx = n * 0.4 * M1 * A ** 2
    Iyy = n * M1 * (0.4 * A ** 2 + x2)
    np.testing.assert_allclose(m.inertia_tensor, np.diag([Ixx, Iyy, Iyy]), rtol=1e-12, atol=1e-12 * Iyy)
    np.testing.assert_allclose(m.semi_axes, [np.sqrt(A ** 2 + 5 * x2), A, A], rtol=1e-12)
    assert m.shape_anisotropy == pytest.approx(np.sqrt(1 + 5 * (n * n - 1) / 3.0), rel=1e-12)
    assert m.outer_radius == pytest.approx(n * A, rel=1e-12)
    assert m.radius_of_gyration == pytest.approx(np.sqrt(x2), rel=1e-12, abs=1e-20)
    if n > 1:
        np.testing.assert_allclose(m.n1, [1, 0, 0], atol=1e-12)  # largest component positive


def test_regular_tetrahedron_is_isotropic():
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) * A / np.sqrt(2)
    d = np.linalg.norm(v[:, None] - v[None], axis=-1)
    np.testing.assert_allclose(d[np.triu_indices(4, 1)], 2 * A, rtol=1e-14)
    m = morphology(v, A)
    assert m.shape_anisotropy == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(m.principal_moments, m.principal_moments[0], rtol=1e-12)
    # circumradius of edge 2a is a sqrt(3/2)
    assert m.outer_radius == pytest.approx(A * (1 + np.sqrt(1.5)), rel=1e-12)
    assert len(m.outer.support) == 4


def test_ordering_and_eq14_consistency():
    P = random_aggregate(12, np.random.default_rng(3))
    m = morphology(P, A)
    I1, I2, I3 = m.principal_moments
    a1, a2, a3 = m.semi_axes
    assert I1 >= I2 >= I3 and a1 >= a2 >= a3
    Mt = m.mass
    # eq 14 with a1 belonging to the smallest moment I3 (see module docstring)
    assert a1 == pytest.approx(np.sqrt(2.5 * (I1 + I2 - I3) / Mt), rel=1e-12)
    assert a3 == pytest.approx(np.sqrt(2.5 * (I2 + I3 - I1) / Mt), rel=1e-12)
    assert m.shape_anisotropy == pytest.approx(2 * a1 / (a2 + a3), rel=1e-14)
    # n1 is the eigenvector of the smallest moment
    np.testing.assert_allclose(m.inertia_tensor @ m.n1, I3 * m.n1, rtol=1e-9, atol=1e-9 * I1)
    V = m.principal_axes
    np.testing.assert_allclose(V.T @ m.inertia_tensor @ V, np.diag(m.principal_moments),
                               atol=1e-10 * I1)
    # density only scales I and mass
    m2 = morphology(P, A, density=2500.0)
    np.testing.assert_allclose(m2.semi_axes, m.semi_axes, rtol=1e-12)
    np.testing.assert_allclose(m2.inertia_tensor, 2.5 * m.inertia_tensor, rtol=1e-12)


def test_default_sign_of_n1():
    """Without a reference the largest-magnitude component of n1 is positive."""
    rng = np.random.default_rng(21)
    for _ in range(10):
        P = random_aggregate(8, rng)
        n1 = morphology(P, A).n1
        assert n1[np.argmax(np.abs(n1))] > 0
        n1m = morphology(-P, A).n1                       # inverted aggregate: same axis, same sign rule
        np.testing.assert_allclose(n1m, n1, atol=1e-9)


def test_reference_axis_fixes_sign():
    P = rod(4)
    assert morphology(P, A, reference_axis=[-1, 0.1, 0]).n1[0] == pytest.approx(-1.0)
    assert morphology(P, A, reference_axis=[1, 0.1, 0]).n1[0] == pytest.approx(1.0)


# --------------------------------------------------------------- R_out exact

def _brute_force_meb(P):
    """Exhaustive: every ball through 1-4 points (centre in their affine hull)
    that contains all points; return the smallest radius."""
    best = np.inf
    n = len(P)
    for k in range(1, 5):
        for sub in combinations(range(n), k):
            Q = P[list(sub)]
            if k == 1:
                c = Q[0]
            else:
                B = (Q[1:] - Q[0]).T                     # 3 x (k-1)
                G = B.T @ B
                if np.linalg.matrix_rank(G, tol=1e-9 * np.abs(G).max()) < k - 1:
                    continue
                lam = np.linalg.solve(G, 0.5 * np.diag(G))
                c = Q[0] + B @ lam
            r = np.linalg.norm(Q - c, axis=1).max()
            if r < best and np.all(np.linalg.norm(P - c, axis=1) <= r * (1 + 1e-9)):
                best = r
    return best


def _check_certificate(P, es):
    """KKT optimality certificate of a minimal enclosing ball: all points inside,
    support points on the surface, centre in the convex hull of the support."""
    rho = es.centre_radius
    d = np.linalg.norm(P - es.centre, axis=1)
    assert np.all(d <= rho * (1 + 1e-9) + 1e-20)
    S = P[list(es.support)]
    assert 1 <= len(S) <= 4
    np.testing.assert_allclose(np.linalg.norm(S - es.centre, axis=1), rho, rtol=1e-9)
    # convex weights w >= 0, sum w = 1, S^T w = centre  (nnls on the augmented system)
    scale = max(rho, 1e-30)
    Aug = np.vstack([(S / scale).T, 1e3 * np.ones(len(S))])
    b = np.concatenate([es.centre / scale, [1e3]])
    w, res = nnls(Aug, b)
    assert res < 1e-7


@pytest.mark.parametrize("seed", range(12))
def test_outer_radius_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    P = random_aggregate(n, rng) if seed % 2 else rng.normal(size=(n, 3)) * 3 * A
    es = enclosing_sphere(P, A)
    assert es.centre_radius == pytest.approx(_brute_force_meb(P), rel=1e-9)
    assert es.radius == pytest.approx(es.centre_radius + A, rel=1e-14)
    _check_certificate(P, es)


@pytest.mark.parametrize("seed", range(6))
def test_outer_radius_larger_aggregates_against_optimiser(seed):
    rng = np.random.default_rng(100 + seed)
    n = 40
    P = random_aggregate(n, rng) / A                    # dimensionless for the optimiser
    es = enclosing_sphere(P, 1.0)
    _check_certificate(P, es)
    # independent: minimise max distance (epigraph form, SLSQP)
    x0 = np.concatenate([P.mean(axis=0), [np.max(np.linalg.norm(P - P.mean(0), axis=1)) ** 2]])
    cons = {"type": "ineq", "fun": lambda x: x[3] - np.sum((P - x[:3]) ** 2, axis=1)}
    opt = minimize(lambda x: x[3], x0, constraints=[cons], method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    # SLSQP may report "positive directional derivative" at its precision limit:
    # judge it by its result, the max distance from its centre
    r_opt = np.max(np.linalg.norm(P - opt.x[:3], axis=1))
    assert r_opt >= es.centre_radius * (1 - 1e-12)            # nobody beats the exact ball
    assert es.centre_radius == pytest.approx(r_opt, rel=1e-6)
    # and no sampled centre does better than the exact ball (dense-sampling bound)
    trial = es.centre + rng.normal(size=(20000, 3)) * 0.05
    worst = np.max(np.linalg.norm(P[None] - trial[:, None], axis=-1), axis=1)
    assert worst.min() >= es.centre_radius * (1 - 1e-12)


def test_outer_radius_degenerate_sets():
    assert outer_radius(rod(7), A) == pytest.approx(7 * A, rel=1e-12)       # collinear
    sq = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [2, 2, 0]]) * A           # coplanar, cocircular
    assert outer_radius(sq, A) == pytest.approx(A + np.sqrt(2) * A, rel=1e-12)
    dup = np.array([[0, 0, 0], [0, 0, 0], [2 * A, 0, 0]])
    assert outer_radius(dup, A) == pytest.approx(2 * A, rel=1e-12)


def test_small_set_solver_handles_affinely_dependent_subsets():
    """The <= 5-point exhaustive solver meets duplicate, collinear and coplanar
    subsets; they must be skipped (not crash, not win)."""
    from engines.aggregates.morphology import _meb_small
    cases = [
        (np.array([[0, 0, 0], [0, 0, 0], [2, 0, 0.0]]), 1.0),                     # duplicate
        (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0.0]]), 2.0),  # collinear
        (np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [2, 2, 0], [1, 1, 0.0]]), np.sqrt(2)),  # coplanar
    ]
    for P, r in cases:
        c, rho, sub = _meb_small(P, 1e-12)
        assert rho == pytest.approx(r, rel=1e-12)
        assert np.all(np.linalg.norm(P - c, axis=1) <= rho * (1 + 1e-12))


# --------------------------------------------------------------- invariance

@pytest.mark.parametrize("seed", range(4))
def test_rotation_translation_invariance(seed):
    rng = np.random.default_rng(seed)
    P = random_aggregate(15, rng)
    Rm = Rotation.random(random_state=rng).as_matrix()
    shift = rng.normal(size=3) * 1e-5
    Q = P @ Rm.T + shift
    m, q = morphology(P, A), morphology(Q, A)
    for name in ("semi_axes", "principal_moments"):
        np.testing.assert_allclose(getattr(q, name), getattr(m, name), rtol=1e-10)
    assert q.shape_anisotropy == pytest.approx(m.shape_anisotropy, rel=1e-10)
    assert q.radius_of_gyration == pytest.approx(m.radius_of_gyration, rel=1e-12)
    assert q.outer_radius == pytest.approx(m.outer_radius, rel=1e-10)
    np.testing.assert_allclose(q.centre_of_mass, Rm @ m.centre_of_mass + shift, rtol=1e-10, atol=1e-18)
    np.testing.assert_allclose(q.outer.centre, Rm @ m.outer.centre + shift, rtol=1e-8, atol=1e-15)
    np.testing.assert_allclose(q.inertia_tensor, Rm @ m.inertia_tensor @ Rm.T,
                               atol=1e-10 * m.principal_moments[0])
    assert abs(q.n1 @ (Rm @ m.n1)) == pytest.approx(1.0, abs=1e-8)


# --------------------------------------------------------------- fractal fit

def test_fractal_fit_recovers_power_law():
    N = np.array([2, 3, 5, 8, 13, 21, 34, 55])
    kf, Df = 1.3, 1.8
    rg = A * (N / kf) ** (1 / Df)
    fit = fit_fractal_dimension(N, rg, A)
    assert fit.fractal_dimension == pytest.approx(Df, rel=1e-12)
    assert fit.prefactor == pytest.approx(kf, rel=1e-12)
    assert fit.n_used == len(N)
    assert fit.df_stderr < 1e-10


def test_fractal_fit_rods_tend_to_one_and_accepts_morphologies():
    ms = [morphology(rod(n), A) for n in (1, 30, 60, 120, 240)]     # monomer excluded
    fit = fit_fractal_dimension(ms)
    assert fit.n_used == 4
    # Rg/a = sqrt((N^2-1)/3): slope of log N vs log Rg over N >= 30 is 1 within 1e-3
    assert fit.fractal_dimension == pytest.approx(1.0, abs=1e-3)
    assert fit.prefactor == pytest.approx(np.sqrt(3), rel=1e-2)


def test_fractal_fit_errors():
    with pytest.raises(ValueError):
        fit_fractal_dimension([1, 1], [0.0, 0.0], A)
    with pytest.raises(ValueError):
        fit_fractal_dimension([2, 3], [A], A)
    with pytest.raises(ValueError):
        fit_fractal_dimension([2, 3], [A, 2 * A])             # radius missing


def test_input_validation():
    with pytest.raises(ValueError):
        morphology(np.zeros((3, 2)), A)
    with pytest.raises(ValueError):
        morphology([[0, 0, np.nan]], A)
    with pytest.raises(ValueError):
        morphology([[0, 0, 0]], 0.0)
    with pytest.raises(ValueError):
        inertia_tensor([[0, 0, 0]], A, density=-1)
    m = morphology([[0, 0, 0]], A)
    with pytest.raises(Exception):
        m.semi_axes[0] = 1.0                                        # frozen arrays
