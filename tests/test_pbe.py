"""The discrete population balance (postproc/pbe.py): constant kernel against the analytic solution, the shear
kernel's ODE against the Monte Carlo with the same kernel, mass conservation, the empty system, the radius law
(R_1 = a exactly) and the kernel (postproc/pbe_kernel.py).  The sectional solver: tests/test_pbe_sectional.py."""
from __future__ import annotations


import numpy as np
import pytest

from postproc import pbe
from postproc import pbe_kernel as pk

A = 500e-9          # primary radius, m (Table 1)
GAMMA = 10.0        # shear rate, 1/s
N0 = 1e-4 / (4.0 / 3.0 * np.pi * A ** 3)      # monomers per m^3 at solid fraction 1e-4 (sec 2.2)


def test_constant_kernel_matches_the_analytic_solution():
    K, beta0 = 80, 1e-17
    tau = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
    sol = pbe.solve_pbe(np.full((K, K), beta0), N0, tau / (beta0 * N0), rtol=1e-10)
    k = np.arange(1, 21)
    for n, ta in zip(sol.N, tau):
        exact = N0 * (ta / 2) ** (k - 1) / (1 + ta / 2) ** (k + 1)
        assert n[:20] == pytest.approx(exact, rel=1e-6, abs=1e-9 * N0)
        assert n.sum() == pytest.approx(N0 / (1 + ta / 2), rel=1e-6)
    assert sol.mass == pytest.approx(np.full(len(tau), N0), rel=1e-9)


def test_truncation_books_the_lost_mass():
    K = 6
    sol = pbe.solve_pbe(np.full((K, K), 1e-17), N0, np.linspace(0, 3 / (1e-17 * N0), 5))
    assert sol.lost[-1] > 0.05 * N0                       # real loss beyond K ...
    assert sol.mass == pytest.approx(np.full(5, N0), rel=1e-8)   # ... accounted for


def _shear_beta(K):
    law = pk.RadiusLaw(A, prefactor=1.0, exponent=1 / 2.2)
    return pbe.shear_kernel(K, GAMMA, law, alpha=lambda i, j: 0.28 * (np.minimum(i, j) / np.maximum(i, j)) ** 0.3)


def test_shear_kernel_ode_agrees_with_the_monte_carlo():
    K = 25
    beta = _shear_beta(K)
    t = np.array([0.0, 1.0, 2.0, 3.0]) / (beta[0, 0] * N0)
    ode = pbe.solve_pbe(beta, N0, t)
    vol = 1500 / N0
    runs = [pbe.monte_carlo(beta, N0, vol, t, np.random.default_rng(s)) for s in range(10)]
    for q, f in (("total", lambda N: N.sum(axis=1)), ("monomers", lambda N: N[:, 0]),
                 ("doublets", lambda N: N[:, 1]), ("mean size", pbe.mean_size)):
        mc = np.array([f(r.N) for r in runs])
        mean, se = mc.mean(axis=0), mc.std(axis=0, ddof=1) / np.sqrt(len(runs))
        ref = f(ode.N)
        assert np.all(np.abs(ref[1:] - mean[1:]) <= 4 * se[1:] + 1e-12 * N0), q
        assert np.all(se[1:] > 0), q
    for r in runs:    # each realisation conserves mass exactly
        assert (r.N @ np.arange(1, K + 1) + r.lost) * vol == pytest.approx(np.full(len(t), 1500.0), abs=1e-6)
    assert pbe.mean_size(ode.N)[-1] > 1.8               # the population did grow


def test_monte_carlo_constant_kernel_matches_the_analytic_total():
    K, beta0 = 60, 1e-17
    tau = np.array([1.0, 2.0])
    runs = [pbe.monte_carlo(np.full((K, K), beta0), N0, 2000 / N0, tau / (beta0 * N0), np.random.default_rng(s))
            for s in range(10)]
    tot = np.array([r.N.sum(axis=1) for r in runs])
    se = tot.std(axis=0, ddof=1) / np.sqrt(len(runs))
    assert np.all(np.abs(tot.mean(axis=0) - N0 / (1 + tau / 2)) <= 4 * se + 2 * N0 / 2000)


def test_radius_law_fit_and_kernel():
    n = np.array([1, 2, 4, 8, 16])
    r = 1.3 * A * n ** 0.55
    r[0] = A                                              # a lone sphere: R_out = a, no member of the fit
    law = pk.fit_radius_law(n, r, A)
    assert (law.prefactor, law.exponent, law.n_range) == (pytest.approx(1.3), pytest.approx(0.55), (2, 16))
    b = pbe.shear_kernel(3, GAMMA, pk.RadiusLaw(A), alpha=0.5)
    assert b[0, 0] == pytest.approx(0.5 * 4 / 3 * GAMMA * (2 * A) ** 3)     # eq 10 with alpha
    with pytest.raises(ValueError, match="symmetric"):
        pbe.shear_kernel(3, GAMMA, pk.RadiusLaw(A), alpha=lambda i, j: i / j)
    with pytest.raises(ValueError, match="two distinct sizes"):
        pk.fit_radius_law([1, 3, 3], [A, 1e-6, 1.1e-6], A)


def test_the_monomer_radius_is_a_and_the_law_holds_from_two():
    law = pk.RadiusLaw(A, prefactor=1.34, exponent=0.594, n_range=(2, 70))
    assert float(law(1)) == pytest.approx(A, rel=1e-14) and law.r1_over_a == pytest.approx(1.0, rel=1e-14)
    assert law([2, 10, 70]) == pytest.approx(A * 1.34 * np.array([2, 10, 70]) ** 0.594, rel=1e-12)
    assert list(law.outside([1, 2, 70, 71])) == [False, False, False, True]
    assert law.to_dict()["r1_over_a"] == pytest.approx(1.0) and law.to_dict()["valid_from_n"] == 2
    # beta_11 with R_1 = a: N_0 beta_11 = 8 phi gamma / pi, the monomer rate the runs are timed by; beta_12 likewise
    p = pbe.GrowthParams(radius=A, shear_rate=GAMMA)
    b = pbe.shear_kernel(2, GAMMA, law)
    assert b[0, 0] * p.n0 == pytest.approx(p.monomer_rate, rel=1e-12)
    assert b[0, 1] == pytest.approx(4 / 3 * GAMMA * (A + A * 1.34 * 2 ** 0.594) ** 3, rel=1e-12)
    assert pk.shear_beta([1.0, 2.0], GAMMA, law) == pytest.approx(b, rel=1e-12)
    with pytest.raises(ValueError, match="n_range"):
        pk.RadiusLaw(A, n_range=(1, 70))


def test_an_empty_system_is_the_trivial_answer(capfd):
    K = 5
    t = np.linspace(0, 100.0, 4)
    sol = pbe.solve_pbe(_shear_beta(K), 0.0, t)
    assert np.all(sol.N == 0) and np.all(sol.lost == 0) and sol.t == pytest.approx(t)
    out, err = capfd.readouterr()
    assert out == "" and err == ""                       # no Fortran messages from LSODA


def test_monte_carlo_takes_a_kernel_function():
    """The same kernel as a matrix and as a function: the same realisation, event by event."""
    m = 40
    law = pk.RadiusLaw(A, prefactor=1.34, exponent=0.594)
    beta = pbe.shear_kernel(m, GAMMA, law)
    t = np.array([0.0, 0.5, 1.5]) / (beta[0, 0] * N0)
    f = lambda i, j: 4 / 3 * GAMMA * (law(i) + law(j)) ** 3      # noqa: E731
    a = pbe.monte_carlo(beta, N0, m / N0, t, np.random.default_rng(3))
    b = pbe.monte_carlo(f, N0, m / N0, t, np.random.default_rng(3))
    assert a.events == b.events > 0 and np.allclose(a.N, b.N, rtol=0, atol=1e-9 * N0)
