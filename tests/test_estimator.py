"""The adaptive stratified estimator of alpha (engines/studies/estimator.py; the readers of postproc/estimator.py) on synthetic capture regions
with known alpha: coverage of its interval, cost against the grid, bracket, retirement, validation.

Synthetic maps (no physics): outcomes are a function of the start point (x0, y0) (units of
R_out,i + R_out,j) and, for the orientation-dependent map, of j's orientation.  Exact alpha =
3 int y omega dA over [0, 1]^2.  The grid reference is ``tests/synthetic.py`` + ``postproc.efficiency``
(the same hit probability at the nodes).
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from postproc import efficiency as eff
from engines.studies import estimator as est
from postproc import estimator as pest
import synthetic as syn
from engines.studies.collision_map import EncounterJob
from fakes import DISK_RADIUS, disk_encounter


class DiskJob(EncounterJob):
    """A fake encounter (no yade): aggregated inside the disk of fakes.disk_encounter (see disk())."""

    __call__ = disk_encounter


# --------------------------------------------------------------------------- synthetic maps
def disk(r):
    """omega = 1 inside x^2 + y^2 < r^2 (r <= 1): alpha = r^3."""
    def run(b):
        return np.where(b.x0 ** 2 + b.y0 ** 2 < r * r, "aggregated", "missed")
    return run, r ** 3, lambda x, y: (x * x + y * y < r * r).astype(float)


def ellipse(a, b):
    """omega = 1 inside (x/a)^2 + (y/b)^2 < 1 (a, b <= 1): alpha = 3 int y dA = a b^2."""
    def run(s):
        return np.where((s.x0 / a) ** 2 + (s.y0 / b) ** 2 < 1, "aggregated", "missed")
    return run, a * b * b, lambda x, y: ((x / a) ** 2 + (y / b) ** 2 < 1).astype(float)


def oriented(r0, eps):
    """Capture radius r0 (1 + eps (n_z^2 - 1/3)) with n = R(q_j) e_x (an elongated j whose cross
    section depends on its orientation): alpha = E[r^3] = r0^3 (1 + 3 eps^2 E[w^2] + eps^3 E[w^3]),
    w = u^2 - 1/3, u uniform on [-1, 1]; omega(rho) = 1 - sqrt(t), t = (rho/r0 - 1)/eps + 1/3."""
    def run(b):
        nz = Rotation.from_quat(b.quat_j).apply([1.0, 0.0, 0.0])[:, 2]
        return np.where(np.hypot(b.x0, b.y0) < r0 * (1 + eps * (nz ** 2 - 1 / 3)), "aggregated", "missed")
    ew2, ew3 = 1 / 5 - 1 / 9, 1 / 7 - 1 / 5 + 1 / 9 - 1 / 27
    alpha = r0 ** 3 * (1 + 3 * eps ** 2 * ew2 + eps ** 3 * ew3)

    def p_hit(x, y):
        t = (np.hypot(x, y) / r0 - 1) / eps + 1 / 3
        return np.where(t <= 1, 1 - np.sqrt(np.clip(t, 0, 1)), 0.0)
    return run, alpha, p_hit


def covers(r, alpha):
    return r.ci_low <= alpha <= r.ci_high


def grid_reference(p_hit, reps):
    """The grid's alpha and interval (20 x 20 x reps, as collision_map.py writes it); 1 repetition: two monomers
    (orientation-free), else an aggregate pair (the interval's orientation part is estimated)."""
    names = {} if reps == 1 else {"i": "doublet", "j": "rod:3"}
    return eff.collision_efficiency(syn.synthetic_campaign(grid_n=20, reps=reps, p_hit=p_hit, seed=1, **names),
                                    n_boot=2000)


def test_oriented_map_alpha_is_exact():
    run, alpha, p_hit = oriented(0.6, 0.3)
    rng = np.random.default_rng(0)
    n = 400_000
    x, y = rng.random(n), np.sqrt(rng.random(n))       # density 2y on the square: alpha = 1.5 E[omega]
    q = Rotation.random(n, random_state=rng).as_quat()
    b = est.SampleBatch(np.arange(n), 0, x, y, q, q, (), x, y)
    mc = 1.5 * np.mean(run(b) == "aggregated")
    assert mc == pytest.approx(alpha, abs=4 * 1.5 * 0.5 / np.sqrt(n))
    assert 1.5 * np.mean(p_hit(x, y)) == pytest.approx(alpha, abs=4 * 1.5 * 0.5 / np.sqrt(n))


# --------------------------------------------------------------------------- coverage and cost
@pytest.mark.parametrize("shape", ["disk", "ellipse"])
def test_orientation_free_covers_and_costs_a_third_of_the_grid(shape):
    # two monomers: the outcome is a function of the start point; 1 encounter per node on the grid
    run, alpha, p_hit = disk(DISK_RADIUS) if shape == "disk" else ellipse(0.85, 0.55)
    g = grid_reference(p_hit, reps=1)
    hw = (g.grid_high - g.grid_low) / 2     # the grid's worst-case boundary-cell bound (its honest interval: ~1/6)
    seeds = 200
    cover, n_used = 0, []
    for s in range(seeds):
        r = est.run_estimator(run, est.EstimatorParams.orientation_free(target_half_width=hw, seed=s))
        cover += r.ci_low <= alpha <= r.ci_high
        n_used.append(r.n_encounters)
        assert r.reached_target
    # measured (docs/paper_results.md): disk 0.98 coverage, 111 encounters of 400; ellipse 1.00, 103
    assert cover / seeds >= 0.93
    assert np.mean(n_used) <= g.n_runs / 3


def test_orientation_dependent_covers_at_a_fixed_budget():
    run, alpha, _ = oriented(0.6, 0.6)
    seeds = 200
    cover = sum(covers(est.run_estimator(run, est.EstimatorParams(max_encounters=500, seed=s)), alpha)
                for s in range(seeds))
    # measured: 0.965 over 200 seeds (the shrunk variance of strata whose samples all agree)
    assert cover / seeds >= 0.93


def test_orientation_dependent_against_the_grid():
    # a fuzzy capture boundary (orientation variance in a whole band): the honest interval reaches
    # the grid's bootstrap width only with about the grid's encounters (docs/paper_results.md:
    # 1561 of 1600 for eps = 0.3, target reached in 63 % of 60 seeds), NOT with a third of them;
    # it stays within the budget and covers
    run, alpha, p_hit = oriented(0.6, 0.3)
    g = grid_reference(p_hit, reps=4)
    hw = (g.ci_high - g.ci_low) / 2
    res = [est.run_estimator(run, est.EstimatorParams(target_half_width=hw, seed=s)) for s in range(10)]
    assert max(r.n_encounters for r in res) <= g.n_runs
    assert all(r.half_width <= 1.3 * hw for r in res)
    assert sum(covers(r, alpha) for r in res) >= 8


# --------------------------------------------------------------------------- the estimate
def test_flux_weights_partition_the_square_flux():
    s = est.initial_strata(7)
    assert s.weight.sum() == pytest.approx(1.5, abs=1e-12)   # square flux 1/2 over the quarter disc's 1/3


def test_all_hit_and_all_miss_are_exact():
    for outcome, expected in (("aggregated", 1.5), ("missed", 0.0)):
        r = est.run_estimator(lambda b: [outcome] * len(b), est.EstimatorParams(strata=3, max_encounters=18,
                                                                                  retire=False))
        assert r.alpha == pytest.approx(expected, abs=1e-12)
        assert r.n_encounters == 18
        assert r.ci_low < r.alpha or expected == 0.0     # a stratum of agreeing samples keeps a variance


def test_undetermined_bracket_and_policies():
    rng = np.random.default_rng(3)

    def run(b):
        hit = b.x0 ** 2 + b.y0 ** 2 < 0.5
        und = rng.random(len(b)) < 0.2
        return np.where(und, "undetermined", np.where(hit, "aggregated", "missed"))
    res = {pol: est.run_estimator(run, est.EstimatorParams(strata=4, max_encounters=200, undetermined=pol, seed=1))
           for pol in ("exclude", "miss", "hit")}
    r = res["exclude"]
    assert r.counts["undetermined"] > 0
    assert r.bracket_low <= r.ci_low and r.ci_high <= r.bracket_high
    assert res["miss"].alpha < r.alpha < res["hit"].alpha
    # the bracket is computed from the same samples: recompute it from the stored samples
    again = est.estimate(est.strata_from_records(est.strata_records(r)), r.samples["x0"], r.samples["y0"],
                         r.samples["outcome"], undetermined="exclude")
    assert again.alpha == pytest.approx(r.alpha, abs=1e-15)
    assert (again.bracket_low, again.bracket_high) == pytest.approx((r.bracket_low, r.bracket_high), abs=1e-15)


def test_retirement_is_stated_and_bounded():
    run, alpha, _ = disk(0.4)
    r = est.run_estimator(run, est.EstimatorParams(max_encounters=400, seed=2))
    assert r.n_retired > 0
    assert r.retired_weight > 0 and r.retired_upper > 0
    assert any(n.startswith("ASSUMPTION") for n in r.notes)
    st = r.strata
    assert (st.loc[st["retired"], "n_aggregated"] == 0).all()
    assert (st.loc[st["retired"], "n"] == 2).all()        # nothing spent on them after the pilot
    r_off = est.run_estimator(run, est.EstimatorParams(max_encounters=400, seed=2, retire=False))
    assert r_off.n_retired == 0 and not any(n.startswith("ASSUMPTION") for n in r_off.notes)


def test_refinement_spends_on_mixed_strata():
    run, _, _ = disk(DISK_RADIUS)
    r = est.run_estimator(run, est.EstimatorParams.orientation_free(max_encounters=300, seed=0))
    st = r.strata
    area = (st["x_hi"] - st["x_lo"]) * (st["y_hi"] - st["y_lo"])
    cut = st["depth"] >= 1
    assert cut.any()                                  # mixed strata were cut ...
    density = lambda m: st.loc[m, "n"].sum() / area[m].sum()   # noqa: E731
    assert density(cut) > 2 * density(~cut & ~st["retired"])    # ... and got the encounters


def test_same_seed_same_design_and_result():
    run, _, _ = oriented(0.6, 0.3)
    a = est.run_estimator(run, est.EstimatorParams(max_encounters=300, seed=5))
    b = est.run_estimator(run, est.EstimatorParams(max_encounters=300, seed=5))
    assert a.alpha == b.alpha and a.n_encounters == b.n_encounters
    assert a.samples.equals(b.samples)


def test_bad_callback_and_params_are_refused():
    with pytest.raises(ValueError, match="unknown outcomes"):
        est.run_estimator(lambda b: ["hit"] * len(b), est.EstimatorParams(strata=2, max_encounters=8))
    with pytest.raises(ValueError, match="returned 1 outcomes"):
        est.run_estimator(lambda b: ["missed"], est.EstimatorParams(strata=2, max_encounters=8))
    with pytest.raises(ValueError, match="pilot must be >= 2"):
        est.EstimatorParams(pilot=1)
    with pytest.raises(ValueError, match="must cover the pilot"):
        est.EstimatorParams(strata=10, max_encounters=50)
    with pytest.raises(ValueError, match="undetermined must be"):
        est.EstimatorParams(undetermined="ignore")


# --------------------------------------------------------------------------- the encounter adapter
def test_adaptive_map_runs_through_the_campaign_and_resumes(tmp_path):
    import dataclasses

    from engines.campaign import CampaignOptions
    from engines.studies import adaptive_map as am
    from engines.studies.collision_map import MapSpec
    from postproc.efficiency import load_campaign

    out = str(tmp_path / "m__m.csv")
    params = est.EstimatorParams.orientation_free(max_encounters=120, seed=4)
    pp = am.prepare_adaptive(MapSpec(i="monomer", j="monomer", out=out), params)
    pp = dataclasses.replace(pp, job=DiskJob(**{f.name: getattr(pp.job, f.name)
                                                for f in dataclasses.fields(pp.job)}))
    opts = CampaignOptions(executor="serial", quiet=True)
    r = am.run_adaptive(pp, params, opts)
    direct = est.run_estimator(disk(DISK_RADIUS)[0], params)        # the same design without the campaign
    assert r.alpha == direct.alpha and r.n_encounters == direct.n_encounters == 120
    again = pest.estimate_from_files(out)
    assert again.alpha == r.alpha and (again.ci_low, again.ci_high) == (r.ci_low, r.ci_high)
    df = __import__("pandas").read_csv(out)
    assert list(df.columns) == list(am.ADAPTIVE_COLUMNS) and len(df) == 120
    assert (df["grid_n"] == 0).all()
    with pytest.raises(ValueError, match="grid_n must be >= 1"):
        load_campaign(out)                                      # not mistaken for a grid
    side = __import__("json").load(open(out + ".json"))
    assert side["status"] == "complete" and side["estimator"]["name"] == est.ESTIMATOR_NAME
    # resume: a second run replays the design from the journal and runs nothing
    r2 = am.run_adaptive(pp, params, opts)
    assert r2.alpha == r.alpha
    assert __import__("json").load(open(out + ".json"))["ran_this_session"] == 0
    # a finished map is its CSV and sidecar: without the journal the design replays from the CSV,
    # nothing runs, nothing is written
    side = __import__("json").load(open(out + ".json"))
    assert side["n_rows"] == 120 and side["csv_sha256"] == __import__("hashlib").sha256(open(out, "rb").read()).hexdigest()
    os.unlink(out + ".journal")
    before = open(out, "rb").read(), open(out + ".json", "rb").read()
    r3 = am.run_adaptive(pp, params, opts)
    assert (r3.alpha, r3.ci_low, r3.ci_high, r3.n_encounters) == (r.alpha, r.ci_low, r.ci_high, r.n_encounters)
    assert (open(out, "rb").read(), open(out + ".json", "rb").read()) == before
    assert not os.path.exists(out + ".journal")


# --------------------------------------------------------------------------- the floor of any such design
def _node_spread(p_hit, n):
    """I = sum_c 3 y_c sqrt(omega_c (1 - omega_c)) / n^2 at the grid's nodes, from the exact omega."""
    c = (np.arange(n) + 0.5) / n
    x, y = np.meshgrid(c, c, indexing="ij")
    om = p_hit(x, y)
    return float(np.sum(3 * y * np.sqrt(om * (1 - om))) / n ** 2)


def test_sampling_floor_is_the_neyman_bound_of_the_orientation_variance():
    # many repetitions: the low estimate of I converges to the exact node sum; the high one keeps
    # the smoothing's excess (the band is a few nodes wide: omega(1 - omega) of a 3 x 3 mean is larger)
    _, _, p_hit = oriented(0.6, 0.3)
    df = syn.synthetic_campaign(grid_n=20, reps=64, p_hit=p_hit, seed=3)
    f = pest.sampling_floor(df, half_width=0.01)
    exact = _node_spread(p_hit, 20)
    assert f.spread_low == pytest.approx(exact, rel=0.05)
    assert exact < f.spread_high < 1.6 * exact
    assert f.n_floor_low == pytest.approx((1.959964 * exact / 0.01) ** 2, rel=0.1)
    assert f.grid_encounters == 20 * 20 * 64 and f.reps == 64
    assert f.fraction_low == pytest.approx(f.n_floor_low / f.grid_encounters)
    assert f.n_mixed_nodes > 0


@pytest.mark.parametrize("eps", [0.3, 0.6])
def test_sampling_floor_brackets_the_exact_floor_with_four_repetitions(eps):
    _, _, p_hit = oriented(0.6, eps)
    exact = _node_spread(p_hit, 20)
    for seed in range(5):
        f = pest.sampling_floor(syn.synthetic_campaign(grid_n=20, reps=4, p_hit=p_hit, seed=seed), half_width=0.01)
        assert f.spread_low < exact < f.spread_high


def test_sampling_floor_of_a_sharp_boundary_is_zero_and_needs_repetitions():
    df = syn.synthetic_campaign(grid_n=10, reps=4, hit_radius=0.6, seed=0)   # omega 0 or 1 at every node
    f = pest.sampling_floor(df, half_width=0.01)
    assert f.spread_low == 0.0 and f.n_floor_low == 0 and f.n_mixed_nodes == 0
    with pytest.raises(ValueError, match="2 decided runs per node"):
        pest.sampling_floor(syn.synthetic_campaign(grid_n=10, reps=1, seed=0), half_width=0.01)
    g = eff.collision_efficiency(df, n_boot=0)   # the grid's own interval: the discretisation only here
    assert g.ci_high > g.ci_low and pest.sampling_floor(df).half_width == pytest.approx((g.ci_high - g.ci_low) / 2)


def test_sampling_floor_of_the_fuzzy_maps_against_a_third_of_the_grid():
    # at the grid's honest width (orientation + discretisation, postproc/efficiency.py) the floor of any
    # start-point-stratified estimator drawing orientations at random is ~11 % of the grid's encounters for
    # eps = 0.3 and ~24 % for eps = 0.6 (against the old bootstrap width, which was too narrow: 21 % and 40 %):
    # a third of the grid is within reach of such an estimator only with near-perfect allocation.
    # The exact floor: I from omega itself, the grid's width from 4 reps
    frac = {}
    for eps in (0.3, 0.6):
        _, _, p_hit = oriented(0.6, eps)
        g = grid_reference(p_hit, reps=4)
        hw = (g.ci_high - g.ci_low) / 2
        frac[eps] = (1.959964 * _node_spread(p_hit, 20) / hw) ** 2 / 1600
    assert 0.08 < frac[0.3] < frac[0.6] < 1 / 3


def test_grid_map_without_journal_resumes_from_its_csv(tmp_path):
    """A grid map's finished CSV and sidecar are recognised without the journal (its rows matched by
    node, repetition, start and orientations): a rerun runs nothing and writes nothing; with one more
    extra-y0 run, only that runs and the CSV keeps every earlier row."""
    import dataclasses
    import json

    from engines.campaign import CampaignOptions, ExecutorPool
    from engines.studies import collision_map as cm

    out = str(tmp_path / "g.csv")

    def prepared(**kw):
        pp = cm.prepare_pair(cm.MapSpec(i="monomer", j="doublet", grid_n=3, reps=2, out=out, **kw))
        return dataclasses.replace(pp, job=DiskJob(**{f.name: getattr(pp.job, f.name) for f in dataclasses.fields(pp.job)}))

    opts = CampaignOptions(executor="serial", quiet=True)
    with ExecutorPool("serial") as pool:
        r = cm.run_prepared(prepared(), opts, pool)
        assert r.complete and r.ran == 18
        side = json.load(open(out + ".json"))
        assert side["status"] == "complete" and side["n_rows"] == 18 and side["reps"] == 2 and side["grid_n"] == 3
        assert "blas_core" in side and "hydro_backend_resolved" in side and side["outcome_counts"]
        os.unlink(out + ".journal")
        before = open(out, "rb").read(), open(out + ".json", "rb").read()
        again = cm.run_prepared(prepared(), opts, pool)
        assert again.from_csv and again.ran == 0 and not os.path.exists(out + ".journal")
        assert (open(out, "rb").read(), open(out + ".json", "rb").read()) == before
        more = cm.run_prepared(prepared(extra_y0=(1.5,)), opts, pool)
        assert more.complete and more.ran == 2 and more.skipped == 18
        rows = open(out).read().splitlines()
        assert len(rows) == 21 and set(before[0].decode().splitlines()) <= set(rows)
