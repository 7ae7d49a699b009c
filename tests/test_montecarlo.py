"""Tests of engines.aggregates.montecarlo (sec 2.2, eq 10; exact stochastic simulation).

Statistical tests use fixed seeds; tolerances are 4 standard errors computed
from the sampled data (or exactly, where known), so noise does not fail them
(two-sided p ~ 6e-5 per check) while O(1) bugs (factor 2 in the rate, wrong
pair weights, time not advancing) exceed them by many standard errors.
"""
import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.sparse import diags
from scipy.sparse.linalg import expm_multiply
from scipy.stats import chi2

from engines.aggregates import Aggregate, builtin_aggregate, validate_aggregate
from engines.aggregates.montecarlo import (
    MonteCarloParams, ShearKernel, instant_sticking, number_density,
    run_monte_carlo,
)
from engines.aggregates.morphology import outer_radius

A = 500e-9
GAMMA = 10.0


@dataclass(frozen=True)
class ConstantKernel:
    """k_ij = K (m^3/s), independent of the pair (the analytic N(t) of the tests below)."""

    K: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.K) and self.K > 0):
            raise ValueError(f"K must be finite and > 0, got {self.K!r}")

    def __call__(self, r_i, r_j, n_i, n_j):
        return np.full(np.broadcast(np.asarray(r_i), np.asarray(r_j)).shape, self.K, dtype=float)


def rod_merge(ai, aj, rng):
    """Cheap abstract merge (geometry irrelevant for a constant kernel): a straight rod."""
    n = ai.n + aj.n
    P = np.zeros((n, 3))
    P[:, 0] = 2 * ai.radius * (np.arange(n) - 0.5 * (n - 1))
    return Aggregate(P, ai.radius)


def always_miss(ai, aj, rng):
    return None


def exact_mean_count(N0, taus):
    """E[N(tau)]/N0 of the finite constant-kernel process (pure death chain,
    rate N(N-1)/N0 in units tau = K N0 t / (2V)), by the master equation."""
    N = np.arange(N0 + 1, dtype=float)
    lam = N * (N - 1) / N0
    Q = diags([-lam, lam[1:]], [0, 1]).tocsc()
    p0 = np.zeros(N0 + 1)
    p0[N0] = 1.0
    return np.array([(N * expm_multiply(Q * t, p0)).sum() / N0 for t in taus])


# --------------------------------------------------------------- conventions

def test_params_and_volume_convention():
    p = MonteCarloParams(n_particles=500, radius=A, volume_fraction=1e-4)
    n0 = 1e-4 / (4 / 3 * math.pi * A ** 3)
    assert p.number_density == pytest.approx(n0, rel=1e-14)
    assert number_density(1e-4, A) == pytest.approx(n0, rel=1e-14)
    assert p.volume == pytest.approx(500 / n0, rel=1e-14)
    # solid volume in V equals phi V
    assert 500 * 4 / 3 * math.pi * A ** 3 / p.volume == pytest.approx(1e-4, rel=1e-12)


@pytest.mark.parametrize("kw", [dict(n_particles=1), dict(n_particles=2.5), dict(radius=0.0),
                                dict(radius=np.nan), dict(shear_rate=-1.0), dict(volume_fraction=0.0),
                                dict(volume_fraction=0.5), dict(max_size=1), dict(min_aggregates=0),
                                dict(max_events=-1), dict(t_max=0.0), dict(max_consecutive_misses=0)])
def test_params_validation(kw):
    with pytest.raises(ValueError):
        MonteCarloParams(**kw)


def test_params_frozen():
    with pytest.raises(Exception):
        MonteCarloParams().radius = 1.0


def test_shear_kernel_is_eq10():
    k = ShearKernel(GAMMA)
    assert k(A, A, 1, 1) == pytest.approx(4 / 3 * GAMMA * (2 * A) ** 3, rel=1e-14)
    np.testing.assert_allclose(k(np.array([A, 2 * A]), 3 * A, 1, 2),
                               4 / 3 * GAMMA * np.array([4 * A, 5 * A]) ** 3, rtol=1e-14)
    with pytest.raises(ValueError):
        ShearKernel(np.inf)
    with pytest.raises(ValueError):
        ConstantKernel(0.0)


# --------------------------------------------------------------- statistics

def test_constant_kernel_mean_count_matches_analytic():
    """N(t)/N0 = 1/(1 + K N0 t/(2V)) (= 1/(1 + K n0 t/2)).

    Convention: pair rate K/V, total rate K N(N-1)/(2V).  The formula is the
    N0 -> infinity limit; the exact finite-N0 mean (master equation) exceeds
    it by a known bias <= 0.34/N0 (0.0017 here, ~1.6 standard errors of the
    120-run mean at tau = 9).  So the simulation is compared (a) with the
    exact master-equation mean within 4 se, (b) with the analytic formula
    within 4 se plus that exactly computed bias (checked to be O(1/N0)); an
    O(1) error (e.g. a factor 2 in the rate: 0.33 instead of 0.5 at tau = 1)
    fails both by ~100 se."""
    N0, K, R = 200, 1e-17, 120
    p0 = MonteCarloParams(n_particles=N0, radius=A, max_size=10 ** 9)
    V = p0.volume
    taus = np.array([0.25, 1.0, 3.0, 9.0])
    times = taus * 2 * V / (K * N0)
    params = MonteCarloParams(n_particles=N0, radius=A, max_size=10 ** 9, t_max=times[-1] * 1.001)
    counts = np.array([run_monte_carlo(params, rod_merge, seed=s, kernel=ConstantKernel(K)).count_at(times)
                       for s in range(R)]) / N0
    mean = counts.mean(axis=0)
    se = counts.std(axis=0, ddof=1) / np.sqrt(R)
    analytic = 1.0 / (1.0 + K * N0 * times / (2 * V))
    exact = exact_mean_count(N0, taus)
    assert np.all(4 * se < 0.05 * analytic)                   # the test has resolving power
    bias = np.abs(exact - analytic)
    assert np.all(bias < 0.5 / N0)                            # finite-N0 correction is O(1/N0)
    assert np.all(np.abs(mean - analytic) < 4 * se + bias), (mean, analytic, se)
    assert np.all(np.abs(mean - exact) < 4 * se), (mean, exact, se)


def test_misses_advance_time_and_are_recorded():
    """With a 50 % miss probability the merge rate halves: the mean count
    follows the exact master-equation mean at tau_eff = tau / 2."""
    N0, K, R = 100, 1e-17, 60

    def half(ai, aj, rng):
        return None if rng.random() < 0.5 else rod_merge(ai, aj, rng)

    p = MonteCarloParams(n_particles=N0, radius=A, max_size=10 ** 9)
    taus = np.array([1.0, 4.0])
    times = taus * 2 * p.volume / (K * N0)
    params = MonteCarloParams(n_particles=N0, radius=A, max_size=10 ** 9, t_max=times[-1] * 1.001)
    res = [run_monte_carlo(params, half, seed=1000 + s, kernel=ConstantKernel(K)) for s in range(R)]
    counts = np.array([r.count_at(times) for r in res]) / N0
    mean, se = counts.mean(axis=0), counts.std(axis=0, ddof=1) / np.sqrt(R)
    exact = exact_mean_count(N0, taus / 2)
    assert np.all(np.abs(mean - exact) < 4 * se), (mean, exact, se)
    n_ev = sum(len(r.events) for r in res)
    n_miss = sum(r.n_misses for r in res)
    assert abs(n_miss / n_ev - 0.5) < 4 * math.sqrt(0.25 / n_ev)
    r = res[0]
    assert r.miss_rate == pytest.approx(r.n_misses / len(r.events))
    for e_prev, e in zip(r.events, r.events[1:]):
        assert e.time > e_prev.time
        if e.outcome == "miss":
            assert e.new_id == -1 and e.n_aggregates == e_prev.n_aggregates
        else:
            assert e.new_id >= N0 and e.n_aggregates == e_prev.n_aggregates - 1


def test_shear_kernel_initial_monomer_rate():
    """First event: exponential waiting time with rate W = k11 N0 (N0-1)/(2V),
    i.e. per unit volume (4/3) gamma (2a)^3 n0^2 / 2 * (1 - 1/N0).
    The estimator R / sum(t1) has relative standard error 1/sqrt(R)."""
    N0, R = 200, 3000
    params = MonteCarloParams(n_particles=N0, radius=A, shear_rate=GAMMA, max_events=1)
    n0, V = params.number_density, params.volume
    t1 = []
    for s in range(R):
        ev = run_monte_carlo(params, instant_sticking, seed=s).events
        assert len(ev) == 1 and (ev[0].size_i, ev[0].size_j) == (1, 1)
        t1.append(ev[0].time)
    rate_per_volume = R / np.sum(t1) / V
    expected = 4 / 3 * GAMMA * (2 * A) ** 3 * n0 ** 2 / 2 * (1 - 1 / N0)
    assert rate_per_volume == pytest.approx(expected, rel=4 / math.sqrt(R))


def _mixed_population():
    mono = builtin_aggregate("monomer", A)
    return [mono, mono, mono, builtin_aggregate("doublet", A), builtin_aggregate("doublet", A),
            builtin_aggregate("rod:4", A), builtin_aggregate("tetrahedron", A), builtin_aggregate("rod:8", A)]


def test_pair_selection_proportional_to_kernel():
    """Always-miss realisation keeps the population fixed: pair frequencies must be
    k_ij / sum k (chi-square, 27 dof) and the mean waiting time V / sum_{i<j} k_ij."""
    pop = _mixed_population()
    n_events = 30000
    params = MonteCarloParams(n_particles=100, radius=A, shear_rate=GAMMA, max_events=n_events,
                              max_consecutive_misses=10 ** 9)
    res = run_monte_carlo(params, always_miss, seed=5, initial=pop)
    assert res.stop_reason == "max_events" and res.n_misses == n_events and res.miss_rate == 1.0
    Rout = np.array([outer_radius(a.centres, A) for a in pop])
    M = len(pop)
    iu = np.triu_indices(M, 1)
    k = (4 / 3 * GAMMA * (Rout[:, None] + Rout[None, :]) ** 3)[iu]
    prob = k / k.sum()
    obs = np.zeros((M, M))
    for e in res.events:
        obs[e.i, e.j] += 1
    assert np.all(np.tril(obs) == 0)                          # ids ordered i < j
    o = obs[iu]
    stat = np.sum((o - n_events * prob) ** 2 / (n_events * prob))
    assert chi2.sf(stat, len(prob) - 1) > 1e-4, stat
    # waiting times: mean V / sum k, relative se 1/sqrt(n)
    mean_dt = res.final_time / n_events
    assert mean_dt == pytest.approx(params.volume / k.sum(), rel=4 / math.sqrt(n_events))


def test_incremental_rates_stay_consistent():
    """After each merge the updated rate matrix equals one rebuilt from scratch
    (kernel depending on both R_out and size)."""
    def kern(ri, rj, ni, nj):
        return 4 / 3 * GAMMA * (np.asarray(ri) + rj) ** 3 * np.sqrt(np.asarray(ni) * nj)

    params = MonteCarloParams(n_particles=60, radius=A, max_size=40)
    res = run_monte_carlo(params, instant_sticking, seed=3, kernel=kern, check_consistency=True)
    assert res.n_merges >= 30
    res = run_monte_carlo(params, instant_sticking, seed=4, check_consistency=True,
                          initial=_mixed_population())
    assert res.n_merges >= 1


# --------------------------------------------------------------- bookkeeping

def test_seed_reproducibility():
    params = MonteCarloParams(n_particles=80, radius=A, max_size=12)
    r1 = run_monte_carlo(params, instant_sticking, seed=42)
    r2 = run_monte_carlo(params, instant_sticking, seed=np.random.default_rng(42))
    assert r1.events == r2.events
    assert r1.ids == r2.ids
    for a, b in zip(r1.aggregates, r2.aggregates):
        np.testing.assert_array_equal(a.centres, b.centres)
    r3 = run_monte_carlo(params, instant_sticking, seed=43)
    assert r3.events != r1.events


def test_stop_at_max_size_with_valid_aggregates():
    N0 = 120
    params = MonteCarloParams(n_particles=N0, radius=A, max_size=10)
    r = run_monte_carlo(params, instant_sticking, seed=8)
    assert r.stop_reason == "max_size"
    assert r.sizes.max() >= 10 and r.sizes.sum() == N0
    last = r.events[-1]
    assert last.outcome == "merge" and last.size_i + last.size_j == r.sizes.max()
    assert all(e.size_i + e.size_j < 10 for e in r.events[:-1])      # stopped at the first one
    assert len(r.aggregates) == N0 - r.n_merges == last.n_aggregates
    assert len(set(r.ids)) == len(r.ids)
    for agg in r.aggregates:
        validate_aggregate(agg.centres, A, overlap_tol=1e-9, contact_tol=1e-6)   # touching, no overlap
        np.testing.assert_allclose(agg.centre_of_mass, 0, atol=1e-12 * A)
    # genealogy: every merge product id appears once as new_id
    new_ids = [e.new_id for e in r.events]
    assert new_ids == list(range(N0, N0 + r.n_merges))


def test_other_stop_criteria():
    p = MonteCarloParams(n_particles=50, radius=A, max_size=10 ** 6, min_aggregates=7)
    r = run_monte_carlo(p, rod_merge, seed=1, kernel=ConstantKernel(1e-17))
    assert r.stop_reason == "min_aggregates" and len(r.aggregates) == 7
    p = MonteCarloParams(n_particles=50, radius=A, max_size=10 ** 6, max_events=5)
    r = run_monte_carlo(p, rod_merge, seed=1)
    assert r.stop_reason == "max_events" and len(r.events) == 5
    p = MonteCarloParams(n_particles=50, radius=A, max_size=10 ** 6, t_max=50.0)
    r = run_monte_carlo(p, rod_merge, seed=1)
    assert r.stop_reason == "t_max" and 0 < r.final_time <= 50.0
    p = MonteCarloParams(n_particles=50, radius=A, max_consecutive_misses=25)
    r = run_monte_carlo(p, always_miss, seed=1)
    assert r.stop_reason == "misses" and r.n_misses == 25 and len(r.aggregates) == 50
    p = MonteCarloParams(n_particles=50, radius=A, shear_rate=0.0)
    r = run_monte_carlo(p, rod_merge, seed=1)
    assert r.stop_reason == "no_rate" and len(r.events) == 0


def test_count_at():
    p = MonteCarloParams(n_particles=30, radius=A, max_size=10 ** 6)
    r = run_monte_carlo(p, rod_merge, seed=2)
    t = np.array([e.time for e in r.events])
    assert r.count_at(0.0) == 30
    np.testing.assert_array_equal(r.count_at(t), 30 - np.arange(1, len(t) + 1))
    assert r.count_at(t[-1] * 2) == len(r.aggregates) == 1


def test_bad_realisation_and_arguments():
    def wrong(ai, aj, rng):
        return ai
    p = MonteCarloParams(n_particles=10, radius=A)
    with pytest.raises(ValueError, match="primaries"):
        run_monte_carlo(p, wrong, seed=0)
    with pytest.raises(ValueError, match="non-finite"):
        run_monte_carlo(p, rod_merge, seed=0, kernel=lambda *a: -1.0)
    with pytest.raises(TypeError):
        run_monte_carlo({"n_particles": 10}, rod_merge)
    with pytest.raises(ValueError):
        run_monte_carlo(p, rod_merge, initial=[])


def test_instant_sticking_contact_geometry():
    rng = np.random.default_rng(9)
    a = builtin_aggregate("rod:5", A)
    b = builtin_aggregate("tetrahedron", A)
    for _ in range(20):
        m = instant_sticking(a, b, rng)
        assert m.n == 9
        P = m.centres
        d = np.linalg.norm(P[:5, None] - P[None, 5:], axis=-1)
        assert d.min() == pytest.approx(2 * A, rel=1e-9)         # one exact contact, no overlap
        validate_aggregate(P, A, overlap_tol=1e-9, contact_tol=1e-6)
