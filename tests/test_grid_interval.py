"""The grid map's interval (postproc/efficiency.py) against the exact error of the grid alpha on synthetic maps with
known alpha (tests/synthetic.py): it claims what the grid estimate errs by (orientation sampling + discretisation of
the continuous alpha), neither less nor grossly more.  The 200-seed coverage study: bench/bench_grid_coverage.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from postproc import efficiency as eff
import synthetic as syn

Z95 = 1.959964


def _claimed_sd(r):
    """The sd an interval claims (implementation-agnostic: from its half-width at 95 %)."""
    return (r.ci_high - r.ci_low) / (2 * Z95)


def _exact_mse(p_hit, alpha, n, reps):
    """Mean squared error of the grid alpha over the orientations: node variance + squared discretisation bias."""
    x = (np.arange(n) + 0.5) / n
    xx, yy = np.meshgrid(x, x, indexing="ij")
    p = p_hit(xx, yy)
    w = 3 * yy / n ** 2
    return float(np.sum(w ** 2 * p * (1 - p) / reps) + (np.sum(w * p) - alpha) ** 2)


@pytest.mark.parametrize("eps", [0.3, 0.6])
def test_interval_claims_the_true_error_of_an_orientation_dependent_map(eps):
    # the old bootstrap over 4 repetitions claims ~0.66 of the mean squared error (low by 3/4, blind to the grid)
    p_hit, alpha = syn.oriented_map(0.6, eps)
    mse = _exact_mse(p_hit, alpha, 20, 4)
    claimed = [_claimed_sd(eff.collision_efficiency(
        syn.synthetic_campaign(grid_n=20, reps=4, p_hit=p_hit, i="doublet", j="rod:3", seed=s), n_boot=400, seed=s)) ** 2
        for s in range(12)]
    assert 0.9 * mse <= np.mean(claimed) <= 2.0 * mse


def test_interval_of_an_orientation_free_disk_is_calibrated():
    # two spheres, 1 repetition: the error is the discretisation only, deterministic for a radius: over radii
    # whose boundary falls anywhere between the nodes, the claimed sd matches the rms error (the old boundary-cell
    # bound claims ~6x) and covers
    radii = np.random.default_rng(5).uniform(0.45, 0.85, 40)
    err, sd, cover = [], [], 0
    for r0 in radii:
        p_hit, alpha = syn.disk_map(r0)
        r = eff.collision_efficiency(syn.synthetic_campaign(grid_n=20, reps=1, p_hit=p_hit), n_boot=0)
        err.append(r.alpha - alpha)
        sd.append(_claimed_sd(r))
        cover += r.ci_low <= alpha <= r.ci_high
    rms = np.sqrt(np.mean(np.square(err)))
    assert 0.8 * rms <= np.mean(sd) <= 2.0 * rms
    assert cover >= 0.9 * len(radii)


def test_interval_parts_are_stated():
    p_hit, _ = syn.oriented_map(0.6, 0.3)
    r = eff.collision_efficiency(syn.synthetic_campaign(grid_n=10, reps=4, p_hit=p_hit, i="doublet", j="rod:3"))
    assert r.interval == "orientation+discretisation"
    assert r.sd == pytest.approx(np.hypot(r.sd_orientation, r.sd_discretisation))
    assert r.ci_high - r.ci_low == pytest.approx(2 * Z95 * r.sd)
    assert r.sd_orientation > 0 and r.sd_discretisation > 0
    assert "of the continuous alpha" in eff.format_result(r)
    # two spheres: no orientation part; an aggregate pair with 1 repetition: from the 3 x 3 node mean
    mono = eff.collision_efficiency(syn.synthetic_campaign(grid_n=10, reps=1, p_hit=p_hit, seed=2))
    agg1 = eff.collision_efficiency(syn.synthetic_campaign(grid_n=10, reps=1, p_hit=p_hit, i="doublet", j="rod:3",
                                                           seed=2))
    assert eff.orientation_free(mono_df := syn.synthetic_campaign(grid_n=2, reps=1)) and len(mono_df)
    assert mono.sd_orientation == 0 and agg1.sd_orientation > 0
    assert mono.alpha == agg1.alpha and mono.sd_discretisation > 0


def test_interval_lies_in_what_a_map_allows():
    full = eff.collision_efficiency(syn.synthetic_campaign(grid_n=10, reps=4, hit_radius=5.0, i="doublet", j="rod:3"))
    assert full.alpha == pytest.approx(1.5) and full.ci_high == 1.5 and full.sd == 0
    tiny = eff.collision_efficiency(syn.synthetic_campaign(
        grid_n=10, reps=4, p_hit=lambda x, y: 0.25 * ((x < 0.1) & (y < 0.1)), i="doublet", j="rod:3", seed=1))
    assert tiny.ci_low >= 0.0
