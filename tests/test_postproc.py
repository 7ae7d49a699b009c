"""Post-processing of collision-map campaigns: eq 11, intervals, figures, CLI, notebook.

Synthetic campaign files of the exact shape ``yade_scripts/collision_map.py`` writes
(``tests/synthetic.py``); no yade needed.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from postproc import efficiency as eff
from postproc import figures as figs
import synthetic as syn

from paths import ROOT


def _disc_alpha(n, r):
    """Independent eq 11 for a map hit exactly at the nodes inside x^2 + y^2 < r^2."""
    s = 0.0
    for ix in range(n):
        for iy in range(n):
            x, y = (ix + 0.5) / n, (iy + 0.5) / n
            if x * x + y * y < r * r:
                s += y * (1.0 / n) ** 2
    return s / (1.0 / 3.0)


# --------------------------------------------------------------------------- eq 11
@pytest.mark.parametrize("n", [1, 5, 20])
def test_all_hit_is_square_flux_over_quarter_disc(n):
    # every cell hit: 3 sum y_c dA = 3 * 1/2 = 3/2 exactly (midpoint rule exact for gamma y)
    df = syn.synthetic_campaign(grid_n=n, reps=2, p_hit=lambda x, y: np.ones_like(x))
    r = eff.collision_efficiency(df, n_boot=0)
    expected = 3.0 * sum((iy + 0.5) / n * n for iy in range(n)) / n ** 2
    assert r.alpha == pytest.approx(expected, abs=1e-12)
    assert r.alpha == pytest.approx(1.5, abs=1e-12)
    assert r.counts == {"aggregated": 2 * n * n, "missed": 0, "undetermined": 0, "error": 0}


@pytest.mark.parametrize("radius", [0.5, 0.8, 1.0])
def test_disc_map_exact_and_tends_to_r_cubed(radius):
    errs = []
    for n in (10, 40, 160):
        df = syn.synthetic_campaign(grid_n=n, reps=1, hit_radius=radius)
        a = eff.collision_efficiency(df).alpha
        assert a == pytest.approx(_disc_alpha(n, radius), abs=1e-12)
        errs.append(abs(a - radius ** 3))
    assert errs[-1] < 0.01 * radius ** 3 + 1e-3
    assert errs[-1] < errs[0]


def test_half_the_reps_hit_gives_half():
    n, r0 = 20, 0.8
    df = syn.synthetic_campaign(grid_n=n, reps=2, hit_radius=r0)
    df.loc[df["rep"] == 1, "outcome"] = "missed"
    w = eff.node_weights(df)
    assert set(np.round(w["omega"], 12)) <= {0.0, 0.5}
    a = eff.collision_efficiency(df, n_boot=0).alpha
    assert a == pytest.approx(0.5 * _disc_alpha(n, r0), abs=1e-12)


def test_node_weights_full_grid_and_centres():
    df = syn.synthetic_campaign(grid_n=4, reps=3, hit_radius=0.6)
    df = df[~((df["ix"] == 3) & (df["iy"] == 3))]           # a node without runs
    w = eff.node_weights(df)
    assert len(w) == 16
    row = w[(w["ix"] == 1) & (w["iy"] == 2)].iloc[0]
    assert row["x_c"] == pytest.approx(1.5 / 4) and row["y_c"] == pytest.approx(2.5 / 4)
    empty = w[(w["ix"] == 3) & (w["iy"] == 3)].iloc[0]
    assert empty["n_runs"] == 0 and np.isnan(empty["omega"]) and not empty["has_data"]
    assert eff.collision_efficiency(df, n_boot=0, allow_partial=True).n_nodes_no_weight == 1


# --------------------------------------------------------------------------- undetermined
def _undetermined_map():
    # one node (ix=0, iy=1 of a 2x2 grid, y_c = 0.75), 4 reps: 1 hit, 1 missed, 2 undetermined
    df = syn.synthetic_campaign(grid_n=2, reps=4, p_hit=lambda x, y: np.zeros_like(x))
    sel = (df["ix"] == 0) & (df["iy"] == 1)
    df.loc[sel, "outcome"] = ["aggregated", "missed", "undetermined", "undetermined"]
    return df


def test_undetermined_policies_bracket():
    df = _undetermined_map()
    f = 3.0 * 0.75 / 4.0                                    # alpha of that node with omega = 1
    ex = eff.collision_efficiency(df, undetermined="exclude", n_boot=0)
    mi = eff.collision_efficiency(df, undetermined="miss", n_boot=0)
    hi = eff.collision_efficiency(df, undetermined="hit", n_boot=0)
    assert ex.alpha == pytest.approx(f * 1 / 2)
    assert mi.alpha == pytest.approx(f * 1 / 4)
    assert hi.alpha == pytest.approx(f * 3 / 4)
    for r in (ex, mi, hi):
        assert r.n_undetermined == 2 and r.counts["undetermined"] == 2
        assert r.alpha_undetermined_miss == pytest.approx(mi.alpha)
        assert r.alpha_undetermined_hit == pytest.approx(hi.alpha)
    assert ex.undetermined == "exclude"
    with pytest.raises(ValueError):
        eff.collision_efficiency(df, undetermined="ignore")


def test_error_rows_are_counted_and_bracketed_like_undetermined(tmp_path):
    """A campaign with failed encounters (outcome "error", as collision_map writes them) is read:
    errors count, are reported, and enter the bracket exactly as undetermined runs do."""
    df = _undetermined_map()
    ref = {pol: eff.collision_efficiency(df, undetermined=pol, n_boot=0) for pol in eff.UNDETERMINED_POLICIES}
    df.loc[df["outcome"] == "undetermined", "outcome"] = ["undetermined", "error"]
    path = syn.write_campaign(str(tmp_path / "err.csv"), df)
    c = eff.load_campaign(path)
    for pol, r0 in ref.items():
        r = eff.collision_efficiency(c, undetermined=pol, n_boot=0)
        assert (r.alpha, r.alpha_undetermined_miss, r.alpha_undetermined_hit) == pytest.approx(
            (r0.alpha, r0.alpha_undetermined_miss, r0.alpha_undetermined_hit))
        assert r.n_error == 1 and r.n_undetermined == 1 and r.counts["error"] == 1
        assert "error = 1" in eff.format_result(r)
    assert eff.main([path, "--n-boot", "0"]) == 0


def test_all_undetermined_node_has_no_weight_under_exclude():
    df = syn.synthetic_campaign(grid_n=2, reps=2, p_hit=lambda x, y: np.zeros_like(x))
    df.loc[(df["ix"] == 1) & (df["iy"] == 1), "outcome"] = "undetermined"
    r = eff.collision_efficiency(df, n_boot=0)
    assert r.alpha == 0.0 and r.n_nodes_no_weight == 1
    assert r.alpha_undetermined_hit == pytest.approx(3 * 0.75 / 4)


# --------------------------------------------------------------------------- intervals
def test_bootstrap_contains_estimate_and_shrinks_with_reps():
    p = lambda x, y: 0.5 * (x * x + y * y < 0.64)  # noqa: E731
    widths = []
    for reps in (4, 64):
        df = syn.synthetic_campaign(grid_n=10, reps=reps, p_hit=p, seed=reps)
        r = eff.collision_efficiency(df, n_boot=400, seed=1)
        assert r.interval == "orientation+discretisation"     # the bootstrap is reported, not primary
        assert r.ci_low <= r.alpha <= r.ci_high
        assert r.bootstrap_low <= r.alpha <= r.bootstrap_high
        assert r.ci_high > r.ci_low
        widths.append(r.ci_high - r.ci_low)
    assert widths[1] < 0.5 * widths[0]                       # the orientation part ~ 1/sqrt(reps)
    a = eff.collision_efficiency(df, n_boot=200, seed=7)
    b = eff.collision_efficiency(df, n_boot=200, seed=7)
    assert (a.bootstrap_low, a.bootstrap_high) == (b.bootstrap_low, b.bootstrap_high)   # seedable


def test_monomer_pair_interval_is_the_discretisation():
    n, r0 = 20, 0.8
    df = syn.synthetic_campaign(grid_n=n, reps=1, hit_radius=r0)
    r = eff.collision_efficiency(df, n_boot=500)
    assert r.interval == "orientation+discretisation" and r.reps_max == 1 and r.sd_orientation == 0
    assert r.bootstrap_low == r.bootstrap_high == r.alpha   # collapses
    assert r.ci_low < r.alpha < r.ci_high
    assert r.ci_low <= r0 ** 3 <= r.ci_high                 # the continuum answer is covered
    assert r.grid_low <= r.ci_low and r.ci_high <= r.grid_high    # inside the worst-case bound
    assert r.n_boundary_cells > 0
    assert any("discretisation sd" in s for s in r.notes)
    # a uniform map has no boundary cells: the bound collapses
    u = eff.collision_efficiency(syn.synthetic_campaign(grid_n=5, reps=1, hit_radius=5.0))
    assert u.n_boundary_cells == 0 and u.grid_low == u.grid_high == u.alpha
    assert u.hit_on_grid_edge


# --------------------------------------------------------------------------- loading + CLI
@pytest.fixture()
def campaign_file(tmp_path):
    df = syn.synthetic_campaign(grid_n=8, reps=4, p_hit=lambda x, y: 0.75 * (x * x + y * y < 0.5),
                                p_undetermined=0.1, i="rod:3", j="doublet")
    return syn.write_campaign(str(tmp_path / "camp.csv"), df)


def test_load_campaign_reads_sidecar_and_checks(tmp_path, campaign_file):
    c = eff.load_campaign(campaign_file)
    assert c.grid_n == 8 and c.meta["grid_n"] == 8 and c.colloids["vdw_cutoff"] == 20e-9
    assert list(c.df.columns) == syn.CAMPAIGN_COLUMNS
    bad = c.df.copy()
    bad.loc[0, "outcome"] = "exploded"
    bad.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(ValueError, match="unknown outcomes"):
        eff.load_campaign(tmp_path / "bad.csv")
    assert eff.expand_paths(str(tmp_path / "*.csv")) == [str(tmp_path / "bad.csv"), campaign_file]


def test_cli_prints_alpha_line(campaign_file, capsys):
    assert eff.main([campaign_file, campaign_file, "--n-boot", "100"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    alpha_lines = [s for s in lines if s.startswith("alpha = ")]
    assert len(alpha_lines) == 2
    assert re.fullmatch(r"alpha = \d\.\d{4}", alpha_lines[0])
    k = lines.index(alpha_lines[0])
    assert lines[k - 1] == campaign_file
    assert lines[k + 1].startswith("  interval = [") and "orientation sd" in lines[k + 1]
    assert lines[k + 2].startswith("  bootstrap over repetitions = [")
    assert "outcomes: aggregated=" in out and "undetermined=" in out
    r = eff.collision_efficiency(eff.load_campaign(campaign_file), n_boot=100)
    assert alpha_lines[0] == f"alpha = {r.alpha:.4f}"


def test_cli_module_subprocess(campaign_file, tmp_path):
    js = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "postproc.efficiency", campaign_file, "--n-boot", "50",
                        "--undetermined", "miss", "--json", str(js)],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert re.search(r"^alpha = \d\.\d{4}$", p.stdout, re.M)
    assert json.load(open(js))[0]["undetermined"] == "miss"


# --------------------------------------------------------------------------- figures
def test_collision_map_figure_and_sidecar(campaign_file, tmp_path):
    c = eff.load_campaign(campaign_file)
    o = figs.collision_map_figure(c, str(tmp_path / "f" / "map.png"), n_boot=50)
    assert os.path.getsize(o.png) > 1000 and o.sidecar == o.png + ".json"
    side = json.load(open(o.sidecar))
    assert side["campaign_params"] == c.meta
    assert side["choices"]["undetermined"] == "exclude"
    assert side["efficiency"]["alpha"] == pytest.approx(eff.collision_efficiency(c, n_boot=0).alpha)


def test_power_law_fit_recovers_exponent():
    rng = np.random.default_rng(3)
    y0 = np.geomspace(0.3, 8.0, 40)
    d = 0.07 * y0 ** -2.7 * np.exp(rng.normal(0, 0.05, y0.size))
    d[y0 < 1.0] *= 3.0 * (1.0 - y0[y0 < 1.0]) + 1.0       # near field: not a power law
    f = figs.fit_power_law(y0, d, y0_min=1.0)
    assert abs(f.exponent + 2.7) < 3 * f.exponent_se + 1e-9
    assert 0 < f.exponent_se < 0.1
    assert f.prefactor == pytest.approx(0.07, rel=0.1)
    assert f.n_points == int((y0 >= 1.0).sum())
    g = figs.fit_power_law(y0, d)                          # default: the far half
    assert g.y0_min >= 1.0 and abs(g.exponent + 2.7) < 0.15
    with pytest.raises(ValueError):
        figs.fit_power_law(y0, d, y0_min=100.0)


def test_monomer_figures_trajectories_and_deflection(tmp_path):
    df = syn.synthetic_campaign(grid_n=10, reps=1, hit_radius=0.6, deflection_exponent=-2.5)
    path = syn.write_campaign(str(tmp_path / "mono.csv"), df)
    tr_paths = syn.write_trajectories(str(tmp_path / "mono.traj"), [1.5, 2.0, 3.0, 5.0], exponent=-2.5)
    c = eff.load_campaign(path)
    assert figs.is_monomer_pair(c)
    trs = figs.load_trajectories(str(tmp_path / "mono.traj"), campaign=c)
    assert len(trs) == 4 and {t.ix for t in trs} == {0} and sorted(t.iy for t in trs) == [0, 1, 2, 3]
    assert all(t.outcome == "missed" for t in trs)
    assert len(figs.load_trajectories(tr_paths[:2])) == 2
    o = figs.trajectories_figure(trs, str(tmp_path / "traj.png"), meta=c.meta)
    assert os.path.exists(o.png) and json.load(open(o.sidecar))["choices"]["radius_m"] == 500e-9
    tab = figs.deflection_table(c, trs)
    # only runs released at x0 = 0 (the paper's Fig 4): the trajectories, not the grid's misses (x0 > 0)
    assert set(tab["source"]) == {"trajectory"} and np.allclose(tab["x0"], 0.0)
    every = figs.deflection_table(c, trs, on_axis_only=False)
    assert set(every["source"]) == {"campaign", "trajectory"} and (~every["on_axis"]).sum() == (df["outcome"] == "missed").sum()
    t_rows = tab[tab["source"] == "trajectory"]
    assert t_rows["y0"].to_numpy() == pytest.approx([1.5, 2.0, 3.0, 5.0])
    assert t_rows["deflection_a"].to_numpy() == pytest.approx(0.05 * np.array([1.5, 2, 3, 5]) ** -2.5, rel=1e-4)
    an = figs.analyse_deflection(every)
    assert an.status == "fitted" and an.fit.exponent == pytest.approx(-2.5, abs=1e-3) and an.n_off_axis > 0
    o = figs.deflection_figure(every, str(tmp_path / "defl.png"), analysis=an, meta=c.meta)
    side = json.load(open(o.sidecar))
    assert side["fit"]["exponent"] == pytest.approx(-2.5, abs=1e-3) and side["campaign_params"] == c.meta


def _variant(tmp_path, name, grid_n=10, upstream=5.0, cutoff=20e-9, retardation="schenkel-kitchener",
             r0=0.7):
    df = syn.synthetic_campaign(grid_n=grid_n, reps=2, hit_radius=r0, upstream=upstream,
                                i="rod:3", j="rod:3")
    meta = syn.default_meta(grid_n, 2, upstream=upstream, vdw_cutoff=cutoff, retardation=retardation)
    return syn.write_campaign(str(tmp_path / name), df, meta)


def test_convergence_and_sensitivity_tables(tmp_path):
    a = _variant(tmp_path, "g20.csv", grid_n=20)
    b = _variant(tmp_path, "g40.csv", grid_n=40)
    c = _variant(tmp_path, "g20u10.csv", grid_n=20, upstream=10.0)
    conv = figs.convergence_table([a, b, c], n_boot=50)
    assert list(conv["grid_n"]) == [20, 20, 40] and list(conv["upstream"]) == [5.0, 10.0, 5.0]
    assert conv["delta_alpha"].iloc[-1] == 0.0
    assert conv["alpha"].iloc[2] == pytest.approx(_disc_alpha(40, 0.7))
    s50 = _variant(tmp_path, "c50.csv", cutoff=50e-9, r0=0.8)
    snone = _variant(tmp_path, "cnone.csv", cutoff=None, r0=0.9)
    s20 = _variant(tmp_path, "c20.csv", cutoff=20e-9, r0=0.7)
    sg = _variant(tmp_path, "g.csv", cutoff=20e-9, retardation="gregory", r0=0.75)
    sens = figs.sensitivity_table([snone, s50, s20, sg], n_boot=50)
    assert list(sens["vdw_cutoff"]) == ["20 nm", "20 nm", "50 nm", "none"]
    assert list(sens["retardation"]) == ["gregory", "schenkel-kitchener", "schenkel-kitchener",
                                         "schenkel-kitchener"]
    assert list(sens["alpha"].iloc[1:]) == pytest.approx([_disc_alpha(10, r) for r in (0.7, 0.8, 0.9)])
    p = figs.write_table(sens, str(tmp_path / "t" / "sens.csv"), {"what": "sensitivity"})
    assert pd.read_csv(p).shape[0] == 4
    assert json.load(open(p + ".json"))["params"] == {"what": "sensitivity"}


def test_figures_cli(tmp_path, capsys):
    df = syn.synthetic_campaign(grid_n=10, reps=1, hit_radius=0.6)
    mono = syn.write_campaign(str(tmp_path / "mono.csv"), df)
    syn.write_trajectories(str(tmp_path / "mono.traj"), [1.5, 2.0, 3.0])
    g = _variant(tmp_path, "agg.csv", cutoff=None)
    out = tmp_path / "out"
    assert figs.main([mono, g, "--out", str(out), "--n-boot", "50"]) == 0
    names = set(os.listdir(out))
    for f in ("mono_map.png", "mono_trajectories.png", "mono_deflection.png", "mono_deflection.csv",
              "agg_map.png", "sensitivity.csv"):
        assert f in names and f + ".json" in names, f
    assert "agg_trajectories.png" not in names and "agg_deflection.png" not in names
    assert "convergence.csv" not in names
    assert not figs.is_monomer_pair(eff.load_campaign(g))


def test_no_yade_import_in_postproc():
    pdir = os.path.join(ROOT, "postproc")
    for name in os.listdir(pdir):
        if name.endswith((".py", ".ipynb")):
            text = open(os.path.join(pdir, name)).read()
            assert not re.search(r"^\s*(import yade|from yade)", text, re.M) and '"import yade' not in text, name


# --------------------------------------------------------------------------- notebook
@pytest.mark.slow
def test_notebook_executes(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    df = syn.synthetic_campaign(grid_n=10, reps=1, hit_radius=0.7)
    path = syn.write_campaign(str(tmp_path / "nbcamp.csv"), df)
    syn.write_trajectories(str(tmp_path / "nbcamp.traj"), [1.5, 2.0, 3.0])
    monkeypatch.setenv("CAMPAIGN_CSV", path)
    monkeypatch.setenv("POSTPROC_OUT", str(tmp_path / "nbout"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("SHEARAGG_ROOT", raising=False)
    nb = nbformat.read(os.path.join(ROOT, "postproc", "collision_efficiency.ipynb"), as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=120,
                                     resources={"metadata": {"path": os.path.join(ROOT, "postproc")}})
    client.execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    expected = eff.collision_efficiency(eff.load_campaign(path), n_boot=1000).alpha
    assert f"alpha = {expected:.4f}" in text
    assert "SYNTHETIC demo" not in text
    out = set(os.listdir(tmp_path / "nbout"))
    assert {"nbcamp_map.png", "nbcamp_trajectories.png", "nbcamp_deflection.png"} <= out
