"""Tests for engines/hydrodynamics/farfield.py (RPY-level FTS grand mobility, a = mu = 1).

Conventions under test (module docstring; DBB 1987 eq 2.13):
[V - V_inf; Omega - Omega_inf; -e_inf] = M . [F; L; S], F, L, S exerted on the fluid.
"""
from __future__ import annotations

import numpy as np
import pytest

from engines.hydrodynamics import farfield, levels
from engines.hydrodynamics.basis import BASIS, to_5, from_5
from engines.hydrodynamics.farfield import grand_mobility, pair_mobility

PI = np.pi
LEVEL_K = {"F": 3, "FT": 6, "FTS": 11}
EPS = np.zeros((3, 3, 3))
EPS[0, 1, 2] = EPS[1, 2, 0] = EPS[2, 0, 1] = 1.0
EPS[0, 2, 1] = EPS[2, 1, 0] = EPS[1, 0, 2] = -1.0


# ----------------------------------------------------------------------------- helpers
def random_config(n, rng, min_dist=2.0, box=None):
    """Random non-overlapping centres (random sequential addition)."""
    box = box if box is not None else 2.5 * n ** (1 / 3) + 2
    pts = []
    while len(pts) < n:
        p = rng.uniform(-box, box, 3)
        if all(np.linalg.norm(p - q) >= min_dist for q in pts):
            pts.append(p)
    return np.array(pts)


def self_mobility(level: str = "FTS") -> np.ndarray:
    """Single-sphere mobility (a = mu = 1): diag(I3/(6 pi), I3/(8 pi), 3/(20 pi) I5), the expected
    self blocks of the grand mobility."""
    n = levels.level(level).unknowns
    diag = np.concatenate([np.full(3, 1.0 / (6 * np.pi)), np.full(3, 1.0 / (8 * np.pi)),
                           np.full(5, 3.0 / (20 * np.pi))])[:n]
    return np.diag(diag)


def touching_aggregate(n, rng):
    """Aggregate of n spheres built by attaching each new sphere in contact (distance
    exactly 2) with a random existing one, rejecting overlaps: many touching pairs."""
    pts = [np.zeros(3)]
    while len(pts) < n:
        base = pts[rng.integers(len(pts))]
        d = rng.normal(size=3)
        p = base + 2.0 * d / np.linalg.norm(d)
        if all(np.linalg.norm(p - q) >= 2.0 - 1e-12 for q in pts):
            pts.append(p)
    return np.array(pts)


def sphere_index(i, n, level):
    """Global indices of sphere i's unknowns, in the order (U, Omega, e) restricted to level."""
    if level == "F":
        return np.arange(3 * i, 3 * i + 3)
    ft = np.arange(6 * i, 6 * i + 6)
    if level == "FT":
        return ft
    return np.r_[ft, 6 * n + 5 * i: 6 * n + 5 * i + 5]


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))  # proper rotation


def rotation5(Q):
    """Induced rotation of 5-vectors: (Q5)_mn = B^(m) : (Q B^(n) Q^T)."""
    return np.einsum("mij,ia,nab,jb->mn", BASIS, Q, BASIS, Q)


def frame_matrix(Q, n, level):
    """T with M(Q x) = T M(x) T^T: Q on U and Omega of every sphere, Q5 on e."""
    k = LEVEL_K[level]
    T = np.zeros((k * n, k * n))
    Q5 = rotation5(Q)
    for i in range(n):
        idx = sphere_index(i, n, level)
        T[np.ix_(idx[0:3], idx[0:3])] = Q
        if k >= 6:
            T[np.ix_(idx[3:6], idx[3:6])] = Q
        if k == 11:
            T[np.ix_(idx[6:], idx[6:])] = Q5
    return T


# ----------------------------------------------------------------------------- single sphere
@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_single_sphere(level):
    M = grand_mobility(np.array([[0.3, -1.0, 2.0]]), level)
    diag = np.r_[np.full(3, 1 / (6 * PI)), np.full(3, 1 / (8 * PI)), np.full(5, 3 / (20 * PI))]
    np.testing.assert_allclose(M, np.diag(diag[:LEVEL_K[level]]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(self_mobility(level), M, atol=1e-15)


def test_single_sphere_strain_sign():
    """A free sphere in strain: S = -(20 pi/3) e_inf (S exerted on the fluid, S_H = -S)."""
    M = grand_mobility(np.zeros((1, 3)))
    e_inf = to_5(np.array([[0.2, 0.1, 0.0], [0.1, -0.5, 0.3], [0.0, 0.3, 0.3]]))
    S = np.linalg.solve(M[6:, 6:], -e_inf)
    np.testing.assert_allclose(S, -(20 * PI / 3) * e_inf, rtol=1e-14)


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_self_blocks_unchanged_by_neighbours(level):
    """RPY: the (i, i) blocks are the single-sphere ones whatever the configuration."""
    rng = np.random.default_rng(1)
    x = random_config(6, rng)
    M = grand_mobility(x, level)
    S = self_mobility(level)
    for i in range(6):
        idx = sphere_index(i, 6, level)
        np.testing.assert_allclose(M[np.ix_(idx, idx)], S, atol=1e-15)


# ----------------------------------------------------------------------------- shapes / errors
def test_shapes_and_level_nesting():
    rng = np.random.default_rng(2)
    x = random_config(5, rng)
    M = grand_mobility(x)
    assert M.shape == (55, 55)
    assert grand_mobility(x, "FT").shape == (30, 30)
    assert grand_mobility(x, "F").shape == (15, 15)
    np.testing.assert_array_equal(grand_mobility(x, "FT"), M[:30, :30])
    ut = np.r_[[np.arange(6 * i, 6 * i + 3) for i in range(5)]].ravel()
    np.testing.assert_array_equal(grand_mobility(x, "F"), M[np.ix_(ut, ut)])


def test_refuses_bad_input():
    with pytest.raises(ValueError):
        grand_mobility(np.array([[0.0, 0.0, np.nan], [3.0, 0.0, 0.0]]))
    with pytest.raises(ValueError):
        grand_mobility(np.array([[0.0, 0.0, np.inf]]))
    with pytest.raises(ValueError):
        grand_mobility(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        grand_mobility(np.zeros(3))
    with pytest.raises(ValueError):
        grand_mobility(np.zeros((0, 3)))
    with pytest.raises(ValueError):
        grand_mobility(np.zeros((2, 3)))  # coincident centres
    with pytest.raises(ValueError):
        grand_mobility(np.array([[0.0, 0, 0], [3.0, 0, 0]]), level="FTSx")
    with pytest.raises(ValueError):
        pair_mobility(np.array([2.0, np.nan]))
    with pytest.raises(ValueError):
        pair_mobility(np.array([0.0]))
    with pytest.raises(ValueError):
        pair_mobility(np.ones((2, 2)))


# ----------------------------------------------------------------------------- symmetry / PD
@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_symmetric(level):
    rng = np.random.default_rng(3)
    x = random_config(12, rng)
    M = grand_mobility(x, level)
    assert np.abs(M - M.T).max() <= 1e-15 * np.abs(M).max()
    assert np.all(np.isfinite(M))


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_positive_definite_random(level, seed):
    rng = np.random.default_rng(10 + seed)
    x = random_config(20, rng, box=5.0)
    assert np.linalg.eigvalsh(grand_mobility(x, level)).min() > 0


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_positive_definite_touching_aggregate(level, seed):
    rng = np.random.default_rng(20 + seed)
    x = touching_aggregate(30, rng)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(30, 1)]
    assert np.isclose(d.min(), 2.0) and d.min() >= 2.0 - 1e-12
    M = grand_mobility(x, level)
    assert np.linalg.eigvalsh(M).min() > 0
    np.linalg.cholesky(M)  # what resistance.py does (dpotrf)


def test_positive_definite_touching_pair_and_dense_cluster():
    P = pair_mobility(np.array([2.0, 2.0 + 1e-9, 2.01, 2.5, 3.0, 10.0, 1e3]))
    assert np.linalg.eigvalsh(P).min() > 0
    # close-packed (fcc) cluster: 13 spheres, 12 touching the centre one and each other
    a = np.sqrt(2.0)
    fcc = [np.zeros(3)] + [np.array(v) * a for v in
                           [(1, 1, 0), (1, -1, 0), (-1, 1, 0), (-1, -1, 0), (1, 0, 1), (1, 0, -1),
                            (-1, 0, 1), (-1, 0, -1), (0, 1, 1), (0, 1, -1), (0, -1, 1), (0, -1, -1)]]
    assert np.linalg.eigvalsh(grand_mobility(np.array(fcc))).min() > 0


# ----------------------------------------------------------------------------- invariances
@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_rotation_covariance(level):
    rng = np.random.default_rng(4)
    x = random_config(7, rng)
    Q = rotation(rng)
    Q5 = rotation5(Q)
    np.testing.assert_allclose(Q5 @ Q5.T, np.eye(5), atol=1e-14)
    # Q5 really is the rotation of symmetric traceless tensors in this basis
    E = from_5(rng.normal(size=5))
    np.testing.assert_allclose(Q5 @ to_5(E), to_5(Q @ E @ Q.T), atol=1e-14)
    T = frame_matrix(Q, 7, level)
    M = grand_mobility(x, level)
    Mr = grand_mobility(x @ Q.T, level)
    np.testing.assert_allclose(Mr, T @ M @ T.T, atol=1e-14 * np.abs(M).max())


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_translation_invariance(level):
    rng = np.random.default_rng(5)
    x = random_config(7, rng)
    M = grand_mobility(x, level)
    np.testing.assert_allclose(grand_mobility(x + np.array([13.0, -7.5, 2.25]), level), M,
                               atol=1e-13 * np.abs(M).max())


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_label_permutation(level):
    rng = np.random.default_rng(6)
    n = 8
    x = random_config(n, rng)
    perm = rng.permutation(n)
    M = grand_mobility(x, level)
    Mp = grand_mobility(x[perm], level)
    g = np.concatenate([sphere_index(i, n, level) for i in perm])   # new order in old indices
    gnew = np.concatenate([sphere_index(i, n, level) for i in range(n)])
    P = np.zeros_like(M)
    P[gnew, g] = 1.0
    np.testing.assert_allclose(Mp, P @ M @ P.T, atol=1e-16)


def test_pair_mobility_matches_grand_mobility():
    s = np.array([2.0, 2.7, 5.0, 31.0])
    for level, k in LEVEL_K.items():
        P = pair_mobility(s, level)
        assert P.shape == (4, 2 * k, 2 * k)
        for p, sp in enumerate(s):
            x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, sp]])
            np.testing.assert_array_equal(P[p], grand_mobility(x, level))
    assert pair_mobility(3.0).shape == (1, 22, 22)


# ----------------------------------------------------------------------------- independent derivation
def _sphere_rule(nt, nph):
    c, wc = np.polynomial.legendre.leggauss(nt)
    ph = (np.arange(nph) + 0.5) * 2 * PI / nph
    st = np.sqrt(1 - c ** 2)
    n = np.stack([np.outer(st, np.cos(ph)), np.outer(st, np.sin(ph)),
                  np.outer(c, np.ones(nph))], -1).reshape(-1, 3)
    return n, np.outer(wc, np.full(nph, 2 * PI / nph)).ravel()


def _oseen(r):
    rr = np.linalg.norm(r, axis=-1)[..., None, None]
    return (np.eye(3) / rr + r[..., :, None] * r[..., None, :] / rr ** 3) / (8 * PI)


def _quadrature_pair_block(xi, xj, nt=16, nph=32):
    """(11 x 11) block (U, Om, e)_i <- (F, L, S)_j from the Oseen tensor alone.

    Source j: single-sphere surface tractions f = F/(4 pi), (3/(8 pi)) L x n,
    (3/(4 pi)) S.n (their moments are F, L, S).  Receiver i: Faxén laws as surface
    moments U = <u>, Om = (3/(8 pi)) int n x u, e = (3/(4 pi)) int sym(n u) (exact for a
    Stokes field regular in sphere i).  Hence block = sum_pq w_p w_q W_p J(x_p - y_q) W_q^T,
    with no derivative and no Faxén operator written by hand.
    """
    n, w = _sphere_rule(nt, nph)
    W = np.zeros((len(n), 11, 3))
    W[:, 0:3, :] = np.eye(3) / (4 * PI)
    W[:, 3:6, :] = 3 / (8 * PI) * np.einsum("abc,pb->pac", EPS, n)
    W[:, 6:, :] = 3 / (4 * PI) * np.einsum("mab,pb->pma", BASIS, n)
    W *= w[:, None, None]
    J = _oseen((xi + n)[:, None, :] - (xj + n)[None, :, :])
    return np.einsum("qnb,qmb->nm", np.einsum("pna,pqab->qnb", W, J), W)


@pytest.mark.parametrize("rho", [3.0, 5.0])
def test_closed_forms_match_oseen_surface_quadrature(rho):
    rng = np.random.default_rng(7)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    x = np.array([[0.4, -0.3, 1.1], [0.4, -0.3, 1.1] + rho * d])
    M = grand_mobility(x)
    for i, j in ((0, 1), (1, 0)):
        got = M[np.ix_(sphere_index(i, 2, "FTS"), sphere_index(j, 2, "FTS"))]
        ref = _quadrature_pair_block(x[i], x[j])
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
        # every sub-block must be non-trivial (so a zeroed block cannot pass)
        for rs in (slice(0, 3), slice(3, 6), slice(6, 11)):
            for cs in (slice(0, 3), slice(3, 6), slice(6, 11)):
                assert np.abs(ref[rs, cs]).max() > 1e-4


# ----------------------------------------------------------------------------- mobility functions
def _pair_functions(s):
    """Mobility functions (1,2) of the pair x1 = 0, x2 = s e_z (d = e_z), normalised as in
    the module docstring: U = a.F/(6pi), Om = b.F/(4pi), Om = c.L/(8pi), e = g:F/(4pi),
    e = h.L/(8pi), e = m:S/(20pi/3) (x^m, y^m, z^m: eigenvalues on the axisymmetric,
    (xz, yz) and (xx - yy, xy) modes)."""
    M = pair_mobility(np.atleast_1d(s))
    U1, O1, F2, L2 = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
    E1, S2 = slice(12, 17), slice(17, 22)
    out = {}
    out["xa"] = 6 * PI * M[:, 2, 8]
    out["ya"] = 6 * PI * M[:, 0, 6]
    out["yb"] = 4 * PI * M[:, 3, 7]          # b_xy = y^b eps_xyz d_z
    out["xc"] = 8 * PI * M[:, 5, 11]
    out["yc"] = 8 * PI * M[:, 3, 9]
    Ez = np.einsum("pn,nij->pij", M[:, E1, 8], BASIS)    # strain at 1 from F2 = e_z
    Ex = np.einsum("pn,nij->pij", M[:, E1, 6], BASIS)    # from F2 = e_x
    out["xg"] = 4 * PI * 1.5 * Ez[:, 2, 2]
    out["yg"] = 4 * PI * Ex[:, 0, 2]
    EL = np.einsum("pn,nij->pij", M[:, E1, 9], BASIS)    # from L2 = e_x
    out["yh"] = -8 * PI * EL[:, 1, 2]        # h_yzx = y^h eps_yxz = -y^h
    m = M[:, E1, S2] * (20 * PI / 3)
    out["xm"], out["ym"], out["zm"] = m[:, 1, 1], m[:, 3, 3], m[:, 0, 0]
    out["offdiag_m"] = m - np.einsum("pn,nm->pnm", np.einsum("pnn->pn", m), np.eye(5))
    out["other"] = [M[:, U1, F2], M[:, O1, F2], M[:, O1, L2]]
    return out


def test_mobility_functions_far_field_series():
    """Pair (1,2) mobility functions vs the exact two-sphere far-field series, to the order
    at which RPY + Faxén is exact (Jeffrey & Onishi 1984 for a, b, c; Kim & Karrila 1991
    ch. 11 form for g, h, m)."""
    s = np.array([2.0, 3.0, 7.5, 40.0])
    f = _pair_functions(s)
    exp = {
        "xa": 3 / (2 * s) - 1 / s ** 3,
        "ya": 3 / (4 * s) + 1 / (2 * s ** 3),
        "yb": -1 / (2 * s ** 2),
        "xc": 1 / s ** 3,
        "yc": -1 / (2 * s ** 3),
        "xg": 3 / (2 * s ** 2) - 12 / (5 * s ** 4),
        "yg": 4 / (5 * s ** 4),
        "yh": -3 / (2 * s ** 3),
        "xm": -5 / s ** 3 + 12 / s ** 5,
        "ym": 5 / (2 * s ** 3) - 8 / s ** 5,
        "zm": 2 / s ** 5,
    }
    for key, val in exp.items():
        np.testing.assert_allclose(f[key], val, rtol=1e-13, err_msg=key)
    # along e_z the 5x5 strain block is diagonal in this basis
    assert np.abs(f["offdiag_m"]).max() < 1e-14


def test_mobility_tensor_structure_along_z():
    """Axisymmetry about d = e_z: a, c diagonal with xx = yy; b = y^b eps.d."""
    f = _pair_functions(np.array([4.0]))
    a, b, c = (blk[0] for blk in f["other"])
    for t in (a, c):
        np.testing.assert_allclose(t, np.diag(np.diag(t)), atol=1e-16)
        assert np.isclose(t[0, 0], t[1, 1])
    np.testing.assert_allclose(b, f["yb"][0] / (4 * PI) * np.einsum("ijk,k->ij", EPS, [0, 0, 1]),
                               atol=1e-16)


# ----------------------------------------------------------------------------- strain-induced motion
def _free_pair_in_strain(s, E):
    """Force- and torque-free rigid pair x1 = 0, x2 = s e_z in the pure strain E: returns the
    disturbance velocities (V - u_inf(x)) (6,) = (U1, U2) and the stresslets."""
    M = pair_mobility(np.array([s]))[0]
    e5 = to_5(E)
    S = np.linalg.solve(M[12:, 12:], -np.r_[e5, e5])   # F = L = 0: -e_inf = M_SS S
    V = M[:12, 12:] @ S
    return np.r_[V[0:3], V[6:9]], S


@pytest.mark.parametrize("s", [2.0, 2.05, 3.0, 10.0])
def test_strain_induced_velocity_sign(s):
    """Extension along the line of centres: each sphere is held back (its disturbance
    velocity points towards the other sphere); compression: pushed apart less than the
    flow, i.e. its disturbance velocity points away.  Stresslet opposes the strain."""
    E = np.diag([-0.5, -0.5, 1.0])
    U, S = _free_pair_in_strain(s, E)
    assert U[5] < 0 < U[2]            # sphere 2 (at +z) moves back toward 1, sphere 1 toward 2
    np.testing.assert_allclose(U[[0, 1, 3, 4]], 0, atol=1e-15)
    assert from_5(S[:5])[2, 2] < 0    # S = -S_H: the particle resists the extension
    U2, _ = _free_pair_in_strain(s, -E)
    np.testing.assert_allclose(U2, -U, rtol=1e-12)


def test_batchelor_green_A_far_field():
    """Relative velocity of a free pair in strain along the line of centres:
    V_rel = (1 - A) E.r, Batchelor & Green (1972) A(s) = 5/s^3 - 8/s^5 + 25/s^6 + O(s^-8)."""
    E = np.diag([-0.5, -0.5, 1.0])
    for s in (20.0, 40.0, 80.0):
        U, _ = _free_pair_in_strain(s, E)
        A = -(U[5] - U[2]) / s
        series = 5 / s ** 3 - 8 / s ** 5 + 25 / s ** 6
        assert abs(A - series) < 150 / s ** 8


# ----------------------------------------------------------------------------- chunked assembly
@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_chunked_assembly_identical(level, monkeypatch):
    """Receivers are assembled in cache-sized chunks; the result must not depend on it
    (N = 90 crosses the default chunk size; 1 byte forces one receiver per chunk)."""
    rng = np.random.default_rng(8)
    x = random_config(90, rng)
    ref = grand_mobility(x, level)
    for nbytes in (1, 5000 * LEVEL_K[level] ** 2, 1 << 40):
        monkeypatch.setattr(farfield, "_CHUNK_BYTES", nbytes)
        np.testing.assert_array_equal(grand_mobility(x, level), ref)
    # and the big matrix still has the structure checked above at small N
    assert np.abs(ref - ref.T).max() <= 1e-15 * np.abs(ref).max()
    for i in (0, 45, 89):
        idx = sphere_index(i, 90, level)
        np.testing.assert_allclose(ref[np.ix_(idx, idx)], self_mobility(level), atol=1e-15)
