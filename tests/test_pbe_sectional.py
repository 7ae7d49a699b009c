"""The sectional population balance (postproc/pbe_sectional.py, the growth run of postproc/pbe.py): the fixed
pivot technique against the analytic solutions of the constant, sum and (before gelation) product kernels, the
discrete equation on an all-integer grid, the product kernel's gel time, the shear kernel's mass balance and gel
times, the Monte Carlo of the same kernel, what lay outside the data, and the figure's record.

Tolerances from the grid: the fixed pivot conserves number and mass per event, so M0 and M1 of these three kernels
(whose dM0/dt closes on M0, M1) are exact to the solver's tolerance; sharing a product between two pivots spreads
it by at most (x_{i+1} - x_i)^2 / 4 = v^2 (r - 1)^2 / 4 in its second moment, so the distribution's errors are
second order in r - 1: the moments M_-1, M_1/2, M_2 asserted within a bound C (r - 1)^2 on r = 2^(1/4) and to fall
by >= 3 when r -> sqrt(r) (second order gives about 4.4; measured 3.7 to 10).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from postproc import pbe
from postproc import pbe_figure as pfig
from postproc import pbe_kernel as pk
from postproc import pbe_sectional as ps

A = 500e-9
GAMMA = 10.0
K_MAX = 200_000
R4, R8 = 2.0 ** 0.25, 2.0 ** 0.125

KERNELS = {   # name: (kernel of the pivots, N_k/N_0 at tau, taus)
    "constant": (lambda x: np.ones((x.size, x.size)), ps.constant_kernel_solution, (1.0, 10.0, 100.0)),
    "sum": (lambda x: x[:, None] + x[None, :], ps.sum_kernel_solution, (1.0, 2.0, 3.0)),
    "product": (lambda x: x[:, None] * x[None, :], ps.product_kernel_solution, (0.5, 0.8)),
}


def _errors(name, ratio):
    """Per tau: relative errors of the moments M_p = sum x^p N (p = -1, 0, 1/2, 2), M1's absolute error, the loss."""
    kern, exact, taus = KERNELS[name]
    x = ps.size_grid(1e5, ratio).x
    sol = ps.solve_sectional(x, kern(x), 1.0, np.array(taus), loss_limit=None, rtol=1e-11)
    k = np.arange(1, K_MAX + 1, dtype=float)
    out = []
    for n, tau in zip(sol.N, taus):
        e = exact(k, tau)
        out.append({**{p: (n @ x ** p) / (e @ k ** p) - 1 for p in (-1, 0, 0.5, 2)},
                    "m1": n @ x - e @ k, "lost": sol.lost[-1]})
    return out


def test_size_grid_reaches_the_largest_size_with_integers_first():
    g = ps.size_grid(1e4, R4)
    assert list(g.x[:6]) == [1, 2, 3, 4, 5, 6] and g.x[6] == pytest.approx(6 * R4)
    assert g.x[-1] >= 1e4 and g.x[-2] < 1e4 and np.allclose(g.x[7:] / g.x[6:-1], R4)
    assert g.to_dict()["integer_pivots"] == 6
    with pytest.raises(ValueError, match="ratio"):
        ps.size_grid(1e4, 2.5)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_moments_zero_and_one_are_exact(name):
    for e in _errors(name, R4):
        assert abs(e[0]) < 1e-7 and abs(e["m1"]) < 1e-9 and e["lost"] < 1e-9    # sum, tau = 3: 1.6e-11 beyond 1e5


@pytest.mark.parametrize("name, c", [("constant", 0.5), ("sum", 5.0), ("product", 1.0)])
def test_distribution_converges_at_second_order_in_the_grid_ratio(name, c):
    """The moments p = -1, 1/2, 2 (small, middle and large sizes): |error| <= c (r - 1)^2 on r = 2^(1/4), c the
    largest measured error / (r - 1)^2 rounded up (0.39, 4.9, 0.98: the sum kernel's tau = 3 has grown the
    mean size 20 times, the most events per aggregate), and a fall by >= 3 on r = 2^(1/8)."""
    coarse, fine = _errors(name, R4), _errors(name, R8)
    for co, fi in zip(coarse, fine):
        for p in (-1, 0.5, 2):
            assert abs(co[p]) <= c * (R4 - 1) ** 2 and abs(fi[p]) <= abs(co[p]) / 3, p
        assert co[2] >= -1e-9                        # the fixed pivot overstates M2 (shares are convex)


def test_an_integer_grid_is_the_discrete_equation():
    K = 30
    law = pk.RadiusLaw(A, prefactor=1.34, exponent=0.594)
    x = ps.size_grid(K, 1.02).x
    assert list(x) == list(range(1, K + 1))
    n0 = 1e14
    beta = pbe.shear_kernel(K, GAMMA, law, 0.3)
    t = np.linspace(0, 3.0, 7)[1:] / (beta[0, 0] * n0)
    a = ps.solve_sectional(x, beta, n0, t, loss_limit=None, rtol=1e-10)
    b = pbe.solve_pbe(beta, n0, t, rtol=1e-10)
    assert a.N == pytest.approx(b.N, rel=1e-6, abs=1e-9 * n0) and a.lost == pytest.approx(b.lost, rel=1e-5, abs=1e-9 * n0)


def test_the_product_kernel_gel_time():
    x = ps.size_grid(1e5, R4).x
    beta = x[:, None] * x[None, :]
    sol = ps.solve_sectional(x, beta, 1.0, np.array([0.5, 0.95]), loss_limit=None, rtol=1e-10)
    assert ps.gel_time_estimate(x, beta, sol) == pytest.approx(1.0, abs=0.02)      # exact: tau_gel = 1
    run = ps.solve_sectional(x, beta, 1.0, np.linspace(0, 2.0, 41)[1:], loss_limit=1e-3)
    assert run.stopped == "loss limit" and 0.95 < run.t[-1] < 1.1
    assert run.mass_retained[-1] == pytest.approx(1 - 1e-3, abs=1e-9)
    assert np.all(run.mass_retained + run.lost == pytest.approx(1.0, abs=1e-9))


def test_an_empty_system_needs_no_solver():
    x = ps.size_grid(1e4).x
    sol = ps.solve_sectional(x, np.ones((x.size, x.size)), 0.0, [1.0, 2.0])
    assert np.all(sol.N == 0) and sol.stopped == "end" and list(sol.mass_retained) == [1.0, 1.0]


LAW = pk.RadiusLaw(A, prefactor=1.34, exponent=0.594, n_range=(2, 70))


def test_shear_kernel_mass_balance_and_gel_time():
    p = pbe.GrowthParams(radius=A, shear_rate=GAMMA, times=50)
    curves = pbe.run_growth(p, LAW, {"alpha = 1": None, "alpha = 0.25": pk.constant_alpha(0.25)})
    one, quarter = curves["alpha = 1"], curves["alpha = 0.25"]
    for c in curves.values():
        assert c.sol.x[-1] >= 1e4 and c.sol.stopped == "loss limit"
        assert np.all(c.sol.mass_retained >= 1 - 1e-3 - 1e-9)              # <= 0.1 % lost over the run
        assert c.sol.mass_mean_size[-1] > 3 and c.sol.t[-1] <= c.gel_time_s <= 1.2 * c.sol.t[-1]
        g = c.gel_time_vs_max_size                 # beta(1, x) ~ x^1.78: the grid's gel time falls with its top
        assert g["10000"] > g["100000"] > g["1e+06"]
    # a constant alpha rescales time: everything 4 times later
    assert quarter.gel_time_s == pytest.approx(4 * one.gel_time_s, rel=1e-3)
    assert quarter.sol.t[-1] == pytest.approx(4 * one.sol.t[-1], rel=1e-3)
    assert pfig.time_ratios(curves, (1.1, 1.2))["alpha = 0.25"] == {"1.1": pytest.approx(4, rel=1e-2),
                                                                    "1.2": pytest.approx(4, rel=1e-2)}


def test_sectional_agrees_with_the_monte_carlo():
    """The untruncated Marcus-Lushnikov process of the same kernel (10 x 1000 particles) against the sectional
    solution: number concentration and number-average size within 4 standard errors + the O(1/particles)
    finite-size term, before the grid's gel point."""
    p = pbe.GrowthParams(radius=A, shear_rate=GAMMA, times=50)
    alpha = pk.alpha_from_pairs([1, 2, 10], [0.25, 0.13, 0.05], n_max=10)
    c = pbe.run_growth(p, LAW, {"table": alpha}, gel_trend=())["table"]
    t = np.linspace(0, 0.8, 5)[1:] * c.sol.t[-1]
    sec = ps.solve_sectional(c.sol.x, pk.shear_beta(c.sol.x, GAMMA, LAW, alpha), p.n0, t)
    mc = pbe.monte_carlo_check(p, LAW, alpha, t, particles=1000, runs=10, seed=1)
    tol = 4 * np.asarray(mc["stderr"]) + 2.0 / 1000
    assert np.all(np.abs(np.asarray(mc["mean_size"]) - sec.mean_size) <= tol)
    assert sec.mean_size[-1] > 1.3 and np.all(np.asarray(mc["stderr"]) > 0)


def test_the_kernel_outside_the_data_is_named(tmp_path):
    p = pbe.GrowthParams(radius=A, shear_rate=GAMMA, times=40)
    alpha = pk.alpha_from_pairs([2, 5], [0.2, 0.1], n_max=5)
    assert list(alpha.outside(np.array([1, 1, 2, 6, 1]), np.array([2, 6, 10, 6, 1]))) == [False, True, True, True, True]
    assert float(alpha(1.0, 50.0)) == pytest.approx(0.1) and float(alpha(1.0, 1.0)) == pytest.approx(0.2)
    curves = pbe.run_growth(p, LAW, {"alpha = 1": None, "pairs": alpha}, gel_trend=())
    ex = curves["pairs"].extrapolated
    assert ex["data_largest_size"] == 5 and ex["alpha"]["collision_rate_fraction_outside_at_end"] > 0.1
    assert ex["radius_law"]["data_largest_size"] == 70 and curves["alpha = 1"].extrapolated["alpha"]["data"] is None
    side = pfig.growth_figure(str(tmp_path / "g.png"), p, LAW, curves, meta={"scale": "test"})
    rec = json.load(open(tmp_path / "g.png.json"))
    assert (tmp_path / "g.png").stat().st_size > 5000 and rec["scale"] == "test"
    assert rec["radius_law"]["r1_over_a"] == pytest.approx(1.0) and rec["size_grid"]["largest_pivot"] >= 1e4
    assert set(rec["mass_retained"]) == {"alpha = 1", "pairs"} and min(rec["mass_retained"].values()) >= 0.999 - 1e-9
    assert rec["extrapolated"]["pairs"]["alpha"]["data_largest_size"] == 5
    assert side["kernel"]["gelling"] and side["kernel"]["homogeneity"] == pytest.approx(3 * 0.594)
    assert math.isfinite(rec["gel_time"]["pairs"]["gamma_t"])


def test_the_report_section_states_the_mass_balance(tmp_path):
    """make paper's section 7 without an alpha table: alpha = 1 only, its mass balance, gel time and the radius
    law's fit (n >= 2) in the table note; the figure and its record."""
    import pandas as pd
    from postproc import paper
    lib = tmp_path / "lib"
    lib.mkdir()
    n = np.array([1, 2, 3, 5, 8, 13])
    pd.DataFrame({"n": n, "r_out_m": np.where(n == 1, A, A * 1.34 * n ** 0.594), "sa": 1 + 0.1 * n}).to_csv(
        lib / "summary.csv", index=False)
    c = paper.Collected()
    paper.pbe_figure(paper.PaperInputs(out=str(tmp_path / "out"), library=str(lib), pbe_max_size=1e4), c, None)
    assert c.status[-1]["status"] == "ran" and len(c.figures) == 1
    table = c.tables[-1]
    assert "fitted on sizes (2, 13) (n >= 2; R_out(1) = a exactly)" in table.note and "gels at once" in table.note
    assert table.data["mass retained"].min() >= 0.999 - 1e-9 and "gel gamma t (this grid)" in table.data
    rec = json.load(open(tmp_path / "out" / "figures" / "pbe_growth.png.json"))
    assert list(rec["mass_retained"]) == ["alpha = 1"] and rec["mass_retained"]["alpha = 1"] >= 0.999 - 1e-9
    assert rec["radius_law"]["r1_over_a"] == pytest.approx(1.0) and rec["monte_carlo"]["alpha = 1"]["runs"] == 4
