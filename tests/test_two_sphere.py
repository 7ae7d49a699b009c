"""Tests of engines/hydrodynamics/two_sphere.py (equal-sphere exact resistance).

References used for the checked numbers:
  Jeffrey & Onishi 1984 (JFM 139) [JO84]; Jeffrey 1992 (Phys Fluids A 4) [J92];
  Townsend 2023 (Phys Fluids 35, arXiv:1802.08226) [T23];
  Stimson & Jeffery 1926 (Proc R Soc A 111) exact doublet drag along the axis;
  Kim & Karrila 1991 sec 11.3 (X^C, bispherical);  Batchelor & Green 1972 (JFM 56)
  A, B;  Batchelor 1976 (JFM 74) G, H.
Run:  cd /work/main && /usr/bin/python3 -m pytest tests/test_two_sphere.py -q
"""

import numpy as np
import pytest

from engines.hydrodynamics import two_sphere as ts
from engines.hydrodynamics.basis import BASIS, to_5
from engines.hydrodynamics.near_contact import fit_basis

PI = np.pi
EZ = np.array([[0.0, 0.0, 1.0]])


def S(s):
    return ts.resistance_scalars(np.atleast_1d(np.asarray(s, dtype=float)))


def arr(s):
    return S(s).as_array()          # (22, P)


def idx(name):
    return ts.SCALAR_NAMES.index(name)


@pytest.fixture(scope="module")
def table():
    with np.load(ts.TABLE_PATH) as z:
        return {k: z[k] for k in z.files}


def series_reference(s, table):
    """Direct evaluation of the stored far-field-minus-singular series (320 terms)
    plus the closed-form singular part: the 'exact' value wherever the series
    converges (xi >= ~0.04).  X^C rows come from the exact bispherical sum."""
    s = np.asarray(s, dtype=float)
    t = 1.0 / s
    r = table["r_coeffs"]
    reg = np.zeros((22, s.size))
    for k in range(r.shape[1] - 1, -1, -1):
        reg = reg * t + r[:, k:k + 1]
    out = ts._singular(s).T + reg
    out[6], out[7] = xc_bispherical(s)
    return out


def xc_bispherical(s, K=200000):
    """Kim & Karrila sec 11.3: X^C_11 = sinh^3 a sum_n csch^3((2n+1)a), X^C_12 = -sinh^3 a sum csch^3(2n a)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out11, out12 = [], []
    for sv in s:
        al = np.arccosh(sv / 2.0)
        kmax = int(min(K, 60.0 / (3.0 * al) + 50))
        k = np.arange(1, kmax + 1)
        ratio = np.exp(-(k - 1) * al) * (-np.expm1(-2 * al)) / (-np.expm1(-2 * k * al))
        r3 = ratio ** 3
        out11.append(r3[0::2].sum())
        out12.append(-r3[1::2].sum())
    return np.array(out11), np.array(out12)


def stimson_jeffery(s):
    """Exact drag factor of two equal spheres translating together along their line
    of centres (Stimson & Jeffery 1926): lambda = X^A_11 + X^A_12."""
    out = []
    for sv in np.atleast_1d(s):
        al = np.arccosh(sv / 2.0)
        nmax = int(80.0 / al) + 20
        n = np.arange(1, nmax + 1, dtype=float)
        x = (n + 0.5) * al
        e2 = np.exp(-2 * x)
        num = (1 - e2) ** 2 - (2 * n + 1) ** 2 * np.sinh(al) ** 2 * e2
        den = (1 - e2 * e2) + (2 * n + 1) * np.sinh(2 * al) * e2
        term = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (1 - num / den)
        out.append(4.0 / 3.0 * np.sinh(al) * term.sum())
    return np.array(out)


# ---------------------------------------------------------------------------
# input validation and dataclass
# ---------------------------------------------------------------------------
def test_refuses_overlap_and_nan():
    for bad in ([1.999], [2.5, np.nan], [-3.0]):
        with pytest.raises(ValueError):
            ts.resistance_scalars(np.array(bad))
    sc = ts.resistance_scalars(np.array([2.0 + 1e-8, 3.0, np.inf]))
    assert np.all(np.isfinite(sc.as_array()))


def test_dataclass_arithmetic():
    a, b = S([2.1, 5.0]), S([3.0, 40.0])
    np.testing.assert_allclose((a - b).as_array(), a.as_array() - b.as_array())
    np.testing.assert_allclose((a + b).XM12, a.XM12 + b.XM12)
    np.testing.assert_allclose((2.0 * a).YB11, 2 * a.YB11)
    with pytest.raises(Exception):
        a.XA11 = b.XA11          # frozen


# ---------------------------------------------------------------------------
# far field: series coefficients of JO84 / J92 and the single-sphere limit
# ---------------------------------------------------------------------------
def test_single_sphere_limit():
    R = ts.pair_resistance(np.array([1e7, np.inf]), np.array([[0.3, -0.4, 0.5], [1.0, 0, 0]]))
    diag = np.concatenate([[6 * PI] * 3, [8 * PI] * 3, [6 * PI] * 3, [8 * PI] * 3, [20 * PI / 3] * 10])
    for Rp in R:
        np.testing.assert_allclose(Rp, np.diag(diag), atol=1e-5)


def test_far_field_series_leading_terms():
    """JO84 table 1 (f_k at lambda = 1): X^A_11 = 1 + 9/4 s^-2 + 93/16 s^-4 ...,
    X^A_12 = -3/2 s^-1 - 19/8 s^-3 ..., Y^A_11 = 1 + 9/16 s^-2 ..., Y^C_12 = 1/2 s^-3 ...,
    X^C_12 = -s^-3 (rotlet), Z^M_12 = -2 s^-5 ...  (checked at s = 30)."""
    s = 30.0
    a = arr(s)[:, 0]
    assert a[idx("XA11")] == pytest.approx(1 + 9 / 4 / s**2 + 93 / 16 / s**4 + 18.703125 / s**6, rel=1e-9)
    assert a[idx("XA12")] == pytest.approx(-1.5 / s - 19 / 8 / s**3 - 12.09375 / s**5 - 41.6484375 / s**7, rel=1e-9)
    assert a[idx("YA11")] == pytest.approx(1 + 9 / 16 / s**2 + 1.81640625 / s**4, rel=1e-8)
    assert a[idx("YC12")] == pytest.approx(0.5 / s**3, rel=1e-2)
    assert a[idx("XC12")] == pytest.approx(-1 / s**3, rel=1e-5)
    assert a[idx("ZM12")] == pytest.approx(-2 / s**5, rel=1e-3)


def test_far_field_matches_rotne_prager_mobility():
    """Inverting the exact FT resistance at large s gives the RPY pair mobility
    (1/6pi)[(3/4s)(I + dd) + (1/2s^3)(I - 3dd)] + O(s^-7), and self x^a_11 = 1 - 15/(4 s^4)."""
    s = 40.0
    R = ts.pair_resistance(np.array([s]), EZ)[0]
    Mob = np.linalg.inv(R[:12, :12]) * 6 * PI
    x12 = 1.5 / s - 1 / s**3
    y12 = 0.75 / s + 0.5 / s**3
    assert Mob[2, 8] == pytest.approx(x12, rel=1e-6)
    assert Mob[0, 6] == pytest.approx(y12, rel=1e-6)
    assert Mob[2, 2] == pytest.approx(1 - 15 / 4 / s**4, abs=1e-8)


# ---------------------------------------------------------------------------
# exact solutions and published values
# ---------------------------------------------------------------------------
XI = np.array([1e-8, 1e-6, 1e-4, 1e-3, 0.01, 0.03, 0.08, 0.1, 0.3, 1.0, 3.0, 10.0, 50.0])


def test_stimson_jeffery_exact_doublet_along_axis():
    """X^A_11 + X^A_12 = Stimson-Jeffery (1926) exact series, at every separation."""
    s = 2 + XI[2:]          # the exact sum needs ~80/sqrt(xi) terms
    a = arr(s)
    np.testing.assert_allclose(a[idx("XA11")] + a[idx("XA12")], stimson_jeffery(s), rtol=2e-6)
    # touching doublet: 0.645 (Stimson & Jeffery 1926; Kim & Karrila table 11.?)
    c = arr([2 + 1e-8])
    assert c[idx("XA11"), 0] + c[idx("XA12"), 0] == pytest.approx(0.6452, abs=2e-4)


def test_xc_exact_bispherical_and_contact_values():
    """X^C from the exact bispherical solution (Kim & Karrila 11.3); contact values
    7 zeta(3)/8 and -zeta(3)/8 (T23 eqs 26-27)."""
    from scipy.special import zeta
    s = 2 + XI[2:]
    a = arr(s)
    x11, x12 = xc_bispherical(s)
    np.testing.assert_allclose(a[idx("XC11")], x11, rtol=1e-6)
    np.testing.assert_allclose(a[idx("XC12")], x12, rtol=1e-6)
    c = arr([2.0])
    assert c[idx("XC11"), 0] == pytest.approx(7 * zeta(3) / 8, rel=1e-6)
    assert c[idx("XC12"), 0] == pytest.approx(-zeta(3) / 8, rel=1e-6)


def test_published_contact_constants():
    """Near-contact constants of JO84 (table of A^X_11, A^X_12, A^Y_11, A^Y_12, C^Y_11 at
    lambda = 1, 4 decimals; also T23): X^A_11 = 1/(4xi) + 9/40 log(1/xi) + 0.9954 + ...,
    X^A_12 = -[1/(4xi) + 9/40 log(1/xi)] - 0.3502 ..., Y^A_11 = 1/6 log(1/xi) + 0.9983,
    Y^A_12 = -1/6 log(1/xi) - 0.2737, Y^C_11 = 1/5 log(1/xi) + 0.7028 (+ xi log xi terms)."""
    xi = (2 + 1e-9) - 2.0                   # the gap actually represented by s
    a = arr([2 + xi])[:, 0]
    L = np.log(1 / xi)
    xl = xi * L
    assert a[idx("XA11")] - (0.25 / xi + 9 / 40 * L + 3 / 112 * xl) == pytest.approx(0.9954, abs=1e-4)
    assert a[idx("XA12")] + (0.25 / xi + 9 / 40 * L + 3 / 112 * xl) == pytest.approx(-0.3502, abs=1e-4)
    assert a[idx("YA11")] - L / 6 == pytest.approx(0.9983, abs=1e-4)
    assert a[idx("YA12")] + L / 6 == pytest.approx(-0.2737, abs=1e-4)
    assert a[idx("YC11")] - L / 5 - 47 / 250 * xl == pytest.approx(0.7028, abs=1e-4)
    # rigid touching doublet moving broadside, no rotation: 0.9983 - 0.2737
    assert a[idx("YA11")] + a[idx("YA12")] == pytest.approx(0.7247, abs=2e-4)


def test_near_field_singular_coefficients():
    """Leading near-contact forms of T23 eqs 16-46 at lambda = 1, e.g. X^A_11 ~ 1/(4 xi),
    X^G_11 ~ 3/(8 xi), X^M_11 ~ 3/(20 xi), Y^A_11 ~ (1/6) log(1/xi), Y^B_11 ~ -(1/4) log(1/xi)."""
    x1, x2 = (2 + 1e-8) - 2.0, (2 + 1e-7) - 2.0
    a1, a2 = arr([2 + x1])[:, 0], arr([2 + x2])[:, 0]
    # 1/xi coefficient: (f(x1) - f(x2)) / (1/x1 - 1/x2)  (log terms negligible)
    for n, g1 in (("XA11", 0.25), ("XA12", -0.25), ("XG11", 3 / 8), ("XM11", 3 / 20), ("XM12", 3 / 20)):
        assert (a1[idx(n)] - a2[idx(n)]) / (1 / x1 - 1 / x2) == pytest.approx(g1, rel=1e-6)
    for n, g2 in (("YA11", 1 / 6), ("YA12", -1 / 6), ("YB11", -0.25), ("YC11", 0.2), ("YC12", 0.05),
                  ("YG11", 1 / 8), ("YH11", 1 / 40), ("YH12", 0.1), ("YM11", 3 / 25), ("YM12", 3 / 100)):
        assert (a1[idx(n)] - a2[idx(n)]) / np.log(x2 / x1) == pytest.approx(g2, rel=1e-5)


# ---------------------------------------------------------------------------
# accuracy and continuity of the joins
# ---------------------------------------------------------------------------
def test_table_matches_series_everywhere_it_converges(table):
    """Hermite table + singular part vs direct 320-term series for xi in [0.04, 6]
    (the series converges there to < 1e-8); and raw series region s > 8."""
    rng = np.random.default_rng(1)
    s = np.concatenate([2 + np.geomspace(0.04, 6, 400), 2.08 + 5.92 * rng.random(400),
                        np.geomspace(8.0, 1e4, 100)])
    ref = series_reference(s, table)
    got = arr(s)
    err = np.abs(got - ref)
    assert np.all(err <= 1e-6 * np.abs(ref) + 1e-9), (err / (np.abs(ref) + 1e-9)).max()


def test_continuity_at_joins():
    """No jump at the near-field/table join (xi = 0.08) and table/series join (s = 8)."""
    T = ts._table()
    for s0 in (2 + T["xi_c"], T["s_far"]):
        lo, hi = arr([s0 * (1 - 1e-12)]), arr([s0 * (1 + 1e-12)])
        assert np.all(np.abs(lo - hi) <= 1e-8 * np.abs(lo) + 1e-10)


def test_near_field_model_vs_series_overlap(table):
    """The near-contact model (xi < 0.08) continued into xi in [0.04, 0.25] agrees with
    the converging series (T23 near-field forms + fitted regular part)."""
    xi = np.linspace(0.04, 0.25, 30)
    s = 2 + xi
    model = ts._singular(s) + fit_basis(xi, ts._table()["fit"].shape[1]) @ ts._table()["fit"].T
    ref = series_reference(s, table)
    err = np.abs(model.T - ref)
    assert np.all(err <= 1e-6 * np.abs(ref) + 1e-8)


def test_high_precision_spot_check_mpmath(table):
    """A few values of the series in 50-digit arithmetic (mpmath) vs the module."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 50
    r = table["r_coeffs"]
    for sv in (2.1, 3.0, 6.5):
        got = arr([sv])[:, 0]
        sing = ts._singular(np.array([sv]))[0]
        t = mpmath.mpf(1) / mpmath.mpf(sv)
        for i, n in enumerate(ts.SCALAR_NAMES):
            if n.startswith("XC"):
                continue
            reg = mpmath.fsum(mpmath.mpf(float(c)) * t**k for k, c in enumerate(r[i]))
            ref = float(reg) + sing[i]
            assert got[i] == pytest.approx(ref, rel=1e-7, abs=1e-10), n


# ---------------------------------------------------------------------------
# Batchelor mobility functions (invert the exact 22x22)
# ---------------------------------------------------------------------------
def batchelor(s):
    s = np.atleast_1d(np.asarray(s, dtype=float))
    P = s.size
    R = ts.pair_resistance(s, np.repeat(EZ, P, axis=0))
    RUU, RUE = R[:, :12, :12], R[:, :12, 12:]
    # G, H: equal and opposite external forces, torque free (Batchelor 1976)
    F = np.zeros((P, 12, 2))
    F[:, 2, 0], F[:, 8, 0] = -1.0, 1.0     # along d
    F[:, 0, 1], F[:, 6, 1] = -1.0, 1.0     # across d
    V = np.linalg.solve(RUU, F)
    G = (V[:, 8, 0] - V[:, 2, 0]) * 6 * PI / 2
    H = (V[:, 6, 1] - V[:, 0, 1]) * 6 * PI / 2
    # A, B: force- and torque-free spheres in a pure strain (Batchelor & Green 1972)
    E_ax = np.diag([-0.5, -0.5, 1.0])
    E_sh = np.zeros((3, 3))
    E_sh[0, 2] = E_sh[2, 0] = 1.0
    out = []
    for E in (E_ax, E_sh):
        e = to_5(E)
        dV = np.linalg.solve(RUU, RUE @ np.concatenate([e, e]))   # V - V_inf
        out.append(dV)
    A = -(out[0][:, 8] - out[0][:, 2]) / s          # (V2 - V1).d = (1 - A) d.E.r
    B = -(out[1][:, 6] - out[1][:, 0]) / s          # perpendicular: (1 - B) (E.r)_perp
    return A, B, G, H


def test_batchelor_far_field():
    s = np.array([20.0, 40.0])
    A, B, G, H = batchelor(s)
    np.testing.assert_allclose(A, 5 / s**3 - 8 / s**5 + 25 / s**6, atol=2e-8)
    np.testing.assert_allclose(G, 1 - 1.5 / s + 1 / s**3 - 15 / 4 / s**4, atol=1e-7)
    np.testing.assert_allclose(H, 1 - 0.75 / s - 0.5 / s**3, atol=1e-6)
    np.testing.assert_allclose(B, 16 / 3 / s**5, rtol=0.05)


def batchelor_from_scalars(arr22):
    """H and B (torque-free, perpendicular subsystem) from scalars (22, P), d = e_z."""
    P = arr22.shape[1]
    R = ts.assemble_pair_blocks(np.repeat(EZ, P, axis=0), ts.TwoSphereScalars.from_array(arr22))
    ii = [0, 4, 6, 10]                       # U1x, Omega1y, U2x, Omega2y
    sub = R[:, ii][:, :, ii]
    V = np.linalg.solve(sub, np.array([-1.0, 0, 1.0, 0])[None, :, None].repeat(P, 0))[..., 0]
    H = (V[:, 2] - V[:, 0]) * 6 * PI / 2
    E = np.zeros((3, 3))
    E[0, 2] = E[2, 0] = 1.0
    e = to_5(E)
    rhs = (R[:, :12, 12:] @ np.concatenate([e, e]))[:, ii]
    dV = np.linalg.solve(sub, rhs[..., None])[..., 0]
    B = -(dV[:, 2] - dV[:, 0]) / 2.0
    return H, B


def test_batchelor_near_contact():
    xi = np.array([1e-8, 1e-6, 1e-5])
    A, B, G, H = batchelor(2 + xi)
    assert np.allclose(G / (2 * xi), 1, rtol=2e-3)          # G ~ 2 xi (Batchelor 1976)
    slope = (A[2] - A[1]) / (xi[2] - xi[1])
    assert A[0] == pytest.approx(1.0, abs=1e-6)
    assert slope == pytest.approx(-4.077, abs=0.01)          # A ~ 1 - 4.077 xi (B&G 1972)
    # H and B tend to their contact values like 1/log(1/xi): take the limit with
    # the near-contact forms at astronomically small gaps and extrapolate in 1/log.
    xs = np.array([1e-150, 1e-300])
    Hs, Bs = batchelor_from_scalars(ts._scalars_from_gap(xs).T)
    w = 1 / np.log(1 / xs)
    H0 = Hs[1] - (Hs[0] - Hs[1]) / (w[0] - w[1]) * w[1]
    B0 = Bs[1] - (Bs[0] - Bs[1]) / (w[0] - w[1]) * w[1]
    assert H0 == pytest.approx(0.401, abs=2e-3)              # Batchelor 1976: H(2) = 0.401
    assert B0 == pytest.approx(0.406, abs=2e-3)              # Batchelor & Green 1972: B(2) = 0.406
    # consistency of the gap entry point with resistance_scalars
    sg = 2 + np.array([1e-6, 0.5])
    np.testing.assert_allclose(ts._scalars_from_gap(sg - 2).T, arr(sg), rtol=1e-12)


def test_pure_extension_spheres_separate_slower_than_fluid():
    """On the stretching axis of a pure extension, force- and torque-free spheres
    separate with (1 - A) E.r, 0 < A < 1: slower than the fluid."""
    s = 2 + np.geomspace(1e-6, 30, 40)
    A, _, _, _ = batchelor(s)
    assert np.all(A > 0) and np.all(A < 1)
    assert np.all(np.diff(A) < 0)            # monotone decay with distance


# ---------------------------------------------------------------------------
# structure of the assembled matrix
# ---------------------------------------------------------------------------
def rand_dirs(n, seed=0):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_symmetric_positive_definite():
    s = 2 + np.concatenate([np.geomspace(1e-8, 98, 60)])
    R = ts.pair_resistance(s, rand_dirs(s.size))
    np.testing.assert_allclose(R, np.swapaxes(R, 1, 2), rtol=0, atol=1e-10 * np.abs(R).max())
    for Rp in R:
        np.linalg.cholesky(Rp)               # raises if not positive definite
        w = np.linalg.eigvalsh(Rp)
        assert w.min() > 0


def five_rot(Q):
    return np.einsum("mij,ik,jl,nkl->mn", BASIS, Q, Q, BASIS)


def test_frame_invariance():
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    d = rand_dirs(5, 4)
    s = np.array([2.001, 2.3, 3.0, 7.0, 15.0])
    R = ts.pair_resistance(s, d)
    Rq = ts.pair_resistance(s, d @ Q.T)
    Q5 = five_rot(Q)
    Big = np.zeros((22, 22))
    for k in range(4):
        Big[3 * k:3 * k + 3, 3 * k:3 * k + 3] = Q
    Big[12:17, 12:17] = Big[17:22, 17:22] = Q5
    np.testing.assert_allclose(Rq, Big @ R @ Big.T, atol=1e-9 * np.abs(R).max())


def test_midplane_reflection_symmetry():
    """Equal spheres: reflection in the mid-plane swaps the spheres (parity rules
    X_22 = X_11 for A, C, H, M; Y^B_22 = -Y^B_11, X^G_22 = -X^G_11 ..., JO84 eq 1.8)."""
    d = rand_dirs(4, 5)
    s = np.array([2.01, 2.5, 4.0, 9.0])
    R = ts.pair_resistance(s, d)
    for Rp, dv in zip(R, d):
        P = np.eye(3) - 2 * np.outer(dv, dv)
        P5 = five_rot(P)
        Big = np.zeros((22, 22))
        Big[0:3, 6:9] = P           # U1' = P U2
        Big[3:6, 9:12] = -P         # Omega is a pseudo-vector
        Big[6:9, 0:3] = P
        Big[9:12, 3:6] = -P
        Big[12:17, 17:22] = P5
        Big[17:22, 12:17] = P5
        np.testing.assert_allclose(Big @ Rp @ Big.T, Rp, atol=1e-9 * np.abs(Rp).max())


def test_newton_third_law_relative_motion():
    d = rand_dirs(6, 7)
    s = 2 + np.geomspace(1e-6, 10, 6)
    R = ts.pair_resistance(s, d)
    U = np.random.default_rng(8).normal(size=(6, 3))
    x = np.zeros((6, 22))
    x[:, 0:3], x[:, 6:9] = U, -U
    F = np.einsum("pij,pj->pi", R, x)
    np.testing.assert_allclose(F[:, 0:3], -F[:, 6:9], atol=1e-9 * np.abs(F).max())


def test_assemble_extract_round_trip_and_linearity():
    s = np.array([2 + 1e-6, 2.2, 3.0, 11.0])
    a, b = S(s), S(s * 1.3)
    back = ts.scalars_from_pair_blocks(ts.assemble_pair_blocks(np.repeat(EZ, 4, axis=0), a))
    np.testing.assert_allclose(back.as_array(), a.as_array(), rtol=1e-10, atol=1e-12)
    d = rand_dirs(4, 9)
    np.testing.assert_allclose(ts.assemble_pair_blocks(d, a - b),
                               ts.assemble_pair_blocks(d, a) - ts.assemble_pair_blocks(d, b),
                               atol=1e-9 * np.abs(ts.assemble_pair_blocks(d, a)).max())


def test_closed_form_tensors_match_index_definitions():
    d = rand_dirs(7, 11)
    fast, ref = ts._tensors(d), ts._tensors_generic(d)
    for k in ref:
        np.testing.assert_allclose(fast[k], ref[k], atol=1e-13, err_msg=k)


def test_vectorised_evaluation_matches_one_by_one():
    """1000 separations (all three regions) in one call equal the same separations one at a
    time (the vectorised path has no per-pair branch; its speed is a benchmark, not a test)."""
    s = 2 + np.geomspace(1e-8, 50, 1000)
    many = ts.resistance_scalars(s).as_array()                                   # (22, 1000)
    one = np.hstack([ts.resistance_scalars(s[k:k + 1]).as_array() for k in range(0, 1000, 37)])
    np.testing.assert_allclose(many[:, ::37], one, rtol=1e-13, atol=0)
