"""The quasi-random design (engines/studies/qmc.py, qmc_map.py, designs.py) and the readers of every design
(postproc/estimator.py, postproc.efficiency's command line): Shoemake's map uniform on SO(3), the flux-weighted
start points, the estimator's coverage on synthetic indicator functions with known alpha, the campaign run and its
resume, the bounded adaptive interval at small budgets.  No yade here (the tiny real map: test_qmc_real.py)."""
from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import kstest

from engines.campaign import CampaignOptions
from engines.studies import estimator as est
from engines.studies import qmc
from engines.studies.collision_map import MapSpec
from engines.studies.map_format import QMC_COLUMNS
from postproc import efficiency as eff
from postproc import estimator as pest
from fakes import DISK_RADIUS
from test_estimator import DiskJob, disk, oriented


# --------------------------------------------------------------------------- the maps onto the start plane and SO(3)
def test_shoemake_is_haar_on_so3():
    """Haar invariants of R(q): E[R] = 0, E[R_ab R_cd] = delta_ac delta_bd / 3, trace(R) has the Haar
    density (1 - cos theta)/pi of the rotation angle: E[tr] = 0, E[tr^2] = 1; q is a unit quaternion."""
    u = qmc.sobol_points(seed=3, replicate=0, d=3, n=4096)
    q = qmc.shoemake(u)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    R = Rotation.from_quat(q).as_matrix()
    assert np.abs(R.mean(axis=0)).max() < 0.01
    second = np.einsum("nab,ncd->acbd", R, R) / len(R)          # E[R_ab R_cd] indexed (a, c, b, d)
    assert np.allclose(second, np.einsum("ac,bd->acbd", np.eye(3), np.eye(3)) / 3.0, atol=0.01)
    tr = np.trace(R, axis1=1, axis2=2)
    assert abs(tr.mean()) < 0.01 and abs((tr ** 2).mean() - 1.0) < 0.02
    # the rotation angle theta has the Haar density (1 - cos theta)/pi on [0, pi]
    theta = np.arccos(np.clip((tr - 1) / 2, -1, 1))
    assert kstest(theta, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.01
    # invariance: rotating every sample by a fixed rotation keeps the angle distribution
    g = Rotation.from_euler("xyz", [0.3, -1.1, 2.0])
    th2 = (g * Rotation.from_quat(q)).magnitude()
    assert kstest(th2, lambda t: (t - np.sin(t)) / np.pi).pvalue > 0.01


def test_start_points_have_the_flux_density_and_monomers_keep_the_identity():
    u = qmc.sobol_points(seed=0, replicate=1, d=5, n=4096)
    x0, y0, qi, qj = qmc.map_points(u, orient_i=False, orient_j=True)
    assert kstest(x0, "uniform").pvalue > 0.01
    assert kstest(y0, lambda y: np.clip(y, 0, 1) ** 2).pvalue > 0.01      # density 2 y on [0, 1]
    assert abs(1.5 * np.mean(x0 ** 2 + y0 ** 2 < 0.36) - 0.6 ** 3) < 0.005   # alpha of a disk: r^3
    assert np.all(qi == [0, 0, 0, 1]) and np.allclose(np.linalg.norm(qj, axis=1), 1)
    assert qmc.dimension(False, False) == 2 and qmc.dimension(True, False) == 5 and qmc.dimension(True, True) == 8


def test_stage_sizes_double_and_stop_at_the_budget():
    assert qmc.stage_sizes(qmc.QmcParams(replicates=8, first_points=16, max_encounters=1600)) == [16, 32, 64, 128,
                                                                                                    200]
    assert qmc.stage_sizes(qmc.QmcParams(replicates=4, first_points=8, max_encounters=32)) == [8]


# --------------------------------------------------------------------------- the estimator on known alpha
@pytest.mark.parametrize("case", ["disk", "eps0.3", "eps0.6"])
def test_interval_covers_known_alpha_over_seeds(case):
    run, alpha = disk(0.6)[:2] if case == "disk" else oriented(0.6, float(case[3:]))[:2]
    n_seeds, hits, hw = 200, 0, []
    for s in range(n_seeds):
        r = qmc.run_qmc(run, qmc.QmcParams(max_encounters=256, seed=s), orient_i=False, orient_j=True)
        hits += r.ci_low <= alpha <= r.ci_high
        hw.append(r.half_width)
        assert 0.0 <= r.ci_low <= r.alpha <= r.ci_high <= qmc.ALPHA_MAX
    assert hits / n_seeds >= 0.93, hits
    assert np.mean(hw) < 0.06


def test_variance_falls_faster_than_monte_carlo_on_a_sharp_boundary():
    # an orientation-free disk: RQMC error ~ N^-3/4 (Owen, d = 2) against N^-1/2 of plain Monte Carlo
    run, alpha = disk(0.6)[:2]
    sd = {}
    for n in (256, 4096):
        sd[n] = np.std([qmc.run_qmc(run, qmc.QmcParams(replicates=2, first_points=n // 2, max_encounters=n, seed=s),
                                    False, False).alpha - alpha for s in range(60)])
    assert np.log(sd[256] / sd[4096]) / np.log(16) > 0.6


def test_target_half_width_stops_early_and_degenerate_maps_keep_an_interval():
    run, alpha = disk(0.6)[:2]
    r = qmc.run_qmc(run, qmc.QmcParams(target_half_width=0.02, max_encounters=20000), False, False)
    assert r.reached_target and r.half_width <= 0.02 and r.n_encounters < 20000
    miss = qmc.run_qmc(lambda b: ["missed"] * len(b), qmc.QmcParams(max_encounters=128))
    assert miss.alpha == 0 and miss.interval == "clopper-pearson" and 0 == miss.ci_low < miss.ci_high < 0.1
    und = qmc.qmc_estimate([0, 1, 0, 1], ["undetermined"] * 4, 2)
    assert (und.ci_low, und.ci_high) == (0.0, qmc.ALPHA_MAX) and any("not determined" in n for n in und.notes)
    with pytest.raises(ValueError, match="power of 2"):
        qmc.QmcParams(first_points=12)
    with pytest.raises(ValueError, match="replicates must be >= 2"):
        qmc.QmcParams(replicates=1)


# --------------------------------------------------------------------------- the campaign: run, resume, read back
def _fake_qmc(tmp_path, params, name="m__m.csv"):
    from engines.studies import qmc_map
    out = str(tmp_path / name)
    pp = qmc_map.prepare_qmc(MapSpec(i="monomer", j="monomer", out=out), params)
    pp = dataclasses.replace(pp, job=DiskJob(**{f.name: getattr(pp.job, f.name) for f in dataclasses.fields(pp.job)}))
    return out, pp


def test_qmc_map_runs_through_the_campaign_resumes_and_reads_back(tmp_path, capsys):
    from engines.studies import qmc_map
    params = qmc.QmcParams(replicates=4, first_points=8, max_encounters=96, seed=2)
    out, pp = _fake_qmc(tmp_path, params)
    opts = CampaignOptions(executor="serial", quiet=True)
    r = qmc_map.run_qmc_prepared(pp, params, opts)
    direct = qmc.run_qmc(disk(DISK_RADIUS)[0], params, False, False)
    assert (r.alpha, r.ci_low, r.ci_high, r.n_encounters) == (direct.alpha, direct.ci_low, direct.ci_high, 96)
    df = pd.read_csv(out)
    assert list(df.columns) == list(QMC_COLUMNS) and len(df) == 96 and (df["grid_n"] == 0).all()
    side = json.load(open(out + ".json"))
    assert side["design"] == "qmc" and side["status"] == "complete" and side["qmc"]["name"] == qmc.QMC_NAME
    again = pest.qmc_from_files(out)
    assert (again.alpha, again.ci_low, again.ci_high) == (r.alpha, r.ci_low, r.ci_high)
    # resume: the journal replays the design, nothing runs
    assert qmc_map.run_qmc_prepared(pp, params, opts).alpha == r.alpha
    assert json.load(open(out + ".json"))["ran_this_session"] == 0
    # a finished map without its journal: replayed from the CSV, nothing written
    os.unlink(out + ".journal")
    before = open(out, "rb").read(), open(out + ".json", "rb").read()
    assert qmc_map.run_qmc_prepared(pp, params, opts).alpha == r.alpha
    assert (open(out, "rb").read(), open(out + ".json", "rb").read()) == before
    # postproc.efficiency prints the design's estimate, in the grid's layout
    assert eff.main([out]) == 0
    text = capsys.readouterr().out
    assert f"alpha = {r.alpha:.4f}" in text and f"interval = [{r.ci_low:.4f}, {r.ci_high:.4f}]" in text


def test_a_killed_qmc_map_resumes_where_it_stopped(tmp_path):
    from engines.campaign import CampaignError
    from engines.studies import qmc_map
    params = qmc.QmcParams(replicates=2, first_points=4, max_encounters=32, seed=1)
    out, pp = _fake_qmc(tmp_path, params)
    opts = CampaignOptions(executor="serial", quiet=True)
    calls = []

    class Dies(DiskJob):
        def __call__(self, task):
            calls.append(task.key)
            if len(calls) == 12:
                raise KeyboardInterrupt
            return super().__call__(task)
    dying = dataclasses.replace(pp, job=Dies(**{f.name: getattr(pp.job, f.name) for f in dataclasses.fields(pp.job)}))
    with pytest.raises((KeyboardInterrupt, CampaignError)):
        qmc_map.run_qmc_prepared(dying, params, opts)
    r = qmc_map.run_qmc_prepared(pp, params, opts)
    side = json.load(open(out + ".json"))
    assert side["ran_this_session"] == 32 - 11 and r.n_encounters == 32


# --------------------------------------------------------------------------- the adaptive interval's bounds
@pytest.mark.parametrize("budget", [8, 12, 24])
def test_adaptive_interval_lies_in_the_maps_range_at_small_budgets(budget):
    """The normal interval of the stratified estimate left [0, W_max] here (e.g. [-0.03, 0.63] at 12
    encounters in 2 x 2 strata); the Jeffreys interval with the effective sample size stays inside and covers
    (at these tiny budgets 92.5-100 % over 200 seeds, the normal interval's 93.5-100 %; the >= 93 % of the designs'
    working budgets: test_estimator.py)."""
    for r0 in (0.3, 0.651, 0.9):
        run, alpha = disk(r0)[:2]
        cover = 0
        for s in range(200):
            p = est.EstimatorParams(strata=2, pilot=2, max_encounters=budget, min_batch=4, retire=False, seed=s)
            res = est.run_estimator(run, p)
            assert 0.0 <= res.ci_low <= res.alpha <= res.ci_high <= 1.5
            cover += res.ci_low <= alpha <= res.ci_high
        assert cover >= 0.90 * 200, (r0, cover)


def test_bounded_interval_ends():
    assert est.bounded_interval(0.0, 0.01, 1.5, 0.95)[0] == 0.0
    assert est.bounded_interval(1.5, 0.01, 1.5, 0.95)[1] == 1.5
    lo, hi = est.bounded_interval(0.3, 0.0909, 1.5, 0.95)        # sd 0.3015: the normal interval goes below 0
    assert 0.0 <= lo < 0.3 < hi <= 1.5


# --------------------------------------------------------------------------- a tiny real map, end to end
def test_tiny_real_qmc_map_end_to_end(tmp_path):
    """collision_map.py --design qmc on a doublet and a monomer (8 real encounters, YADE), resumed (nothing
    reruns), then read by postproc.efficiency."""
    import subprocess
    from paths import ENV, PY, ROOT
    out = str(tmp_path / "q.csv")
    argv = [PY, os.path.join(ROOT, "yade_scripts", "collision_map.py"), "--design", "qmc", "--i", "monomer",
            "--j", "doublet", "--est-replicates", "2", "--est-first-points", "2", "--est-max-encounters", "8",
            "--out", out, "--executor", "serial", "--quiet"]
    r = subprocess.run(argv, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "design qmc" in r.stdout
    df = pd.read_csv(out)
    assert len(df) == 8 and set(df["outcome"]) <= {"aggregated", "missed"} and (df["qi_w"] == 1).all()
    assert sorted(df["replicate"]) == [0] * 4 + [1] * 4 and (df["stage"].max() == 1)
    side = json.load(open(out + ".json"))
    assert side["design"] == "qmc" and side["status"] == "complete"
    before = open(out, "rb").read()
    r2 = subprocess.run(argv, env=ENV, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0 and json.load(open(out + ".json"))["ran_this_session"] == 0    # resumed: nothing ran
    assert open(out, "rb").read() == before
    e = subprocess.run([PY, "-m", "postproc.efficiency", out], env=ENV, capture_output=True, text=True, cwd=ROOT,
                       timeout=120)
    est_ = pest.qmc_from_files(out)
    assert e.returncode == 0 and f"alpha = {est_.alpha:.4f}" in e.stdout and "interval = [" in e.stdout
