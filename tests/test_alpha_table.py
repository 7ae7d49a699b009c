"""alpha_table.csv (postproc/alpha_table.py): rows from synthetic collision maps, the format and
sidecar, model hashes, and the fitted correlation on synthetic tables with a known law."""
from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest
from scipy.special import expit

from postproc import alpha_table as at
import synthetic as syn


def _map(tmp_path, i, j, name, vdw_cutoff=20e-9, hit_radius=0.6):
    df = syn.synthetic_campaign(grid_n=8, reps=2, hit_radius=hit_radius, i=i, j=j, seed=3)
    meta = syn.default_meta(8, 2, vdw_cutoff=vdw_cutoff)
    meta.update(i=i, j=j, pair_id=str(df["pair_id"].iloc[0]), radius_m=500e-9, contact_gap_m=2e-9, miss_factor=1.0, max_strain=None,
                max_steps=1000, upstream=5.0)
    return syn.write_campaign(str(tmp_path / f"{name}.csv"), df, meta)


def test_row_from_a_grid_map(tmp_path):
    p = _map(tmp_path, "rod:3", "monomer", "rod3__m")
    row = at.table_row(p, n_boot=200)
    assert list(row) == list(at.TABLE_COLUMNS)
    assert (row["n_i"], row["n_j"], row["mass_ratio"]) == (3, 1, 3.0)
    assert row["sa_j"] == pytest.approx(1.0) and row["sa_i"] > 1.5          # a rod is anisotropic (eq 15)
    assert row["r_out_i_m"] == pytest.approx(1.5e-6) and row["r_out_j_m"] == pytest.approx(5e-7)
    assert row["estimator"] == "grid" and row["encounters"] == 128
    assert row["alpha_bracket_lo"] <= row["alpha_lo"] <= row["alpha"] <= row["alpha_hi"] <= row["alpha_bracket_hi"]
    assert row["vdw_cutoff_m"] == 20e-9 and row["retardation"] == "schenkel-kitchener"


def test_model_hash_sees_the_vdw_cutoff_not_the_version(tmp_path):
    a = json.load(open(_map(tmp_path, "monomer", "monomer", "a") + ".json"))
    b = json.load(open(_map(tmp_path, "monomer", "monomer", "b", vdw_cutoff=None) + ".json"))
    assert at.model_hash(a) != at.model_hash(b)
    c = dict(a, config=dict(a["config"], version="9.9"))
    assert at.model_hash(c) == at.model_hash(a)
    d = dict(a, config=dict(a["config"], colloids=dict(a["config"]["colloids"], retardation="gregory")))
    assert at.model_hash(d) != at.model_hash(a)


def test_table_written_read_and_documented(tmp_path):
    paths = [_map(tmp_path, "rod:3", "monomer", "r3"), _map(tmp_path, "doublet", "monomer", "d")]
    t = at.build_table(paths, n_boot=100)
    out = str(tmp_path / "alpha_table.csv")
    at.write_table(out, t, {"scale": "test"})
    back = at.read_table(out)
    assert list(back.columns) == list(at.TABLE_COLUMNS) and len(back) == 2
    assert back["alpha"].to_numpy() == pytest.approx(t["alpha"].to_numpy(), rel=1e-15)
    side = json.load(open(out + ".json"))
    assert set(side["columns"]) == set(at.TABLE_COLUMNS) and side["n_pairs"] == 2 and side["scale"] == "test"
    assert len(side["model_hashes"]) == 1 and "warning" not in side


def test_an_aggregate_that_changed_is_refused(tmp_path):
    p = _map(tmp_path, "rod:3", "monomer", "r3")
    side = json.load(open(p + ".json"))
    side["agg_i"] = {"n": 3, "sha256": "0" * 64}
    json.dump(side, open(p + ".json", "w"))
    with pytest.raises(ValueError, match="sha256 mismatch"):
        at.table_row(p)


# --------------------------------------------------------------------------- the correlation
def synthetic_table(coef=(-0.9, -0.45, -0.6, -0.3), n=40, noise=0.01, seed=0, model_hash="h"):
    rng = np.random.default_rng(seed)
    ni = rng.integers(1, 21, n)
    nj = rng.integers(1, 21, n)
    sai = np.where(ni == 1, 1.0, 1.0 + 2.5 * rng.random(n))
    saj = np.where(nj == 1, 1.0, 1.0 + 2.5 * rng.random(n))
    q = np.maximum(ni, nj) / np.minimum(ni, nj)
    eta = coef[0] + coef[1] * np.log(q) + coef[2] * (sai + saj - 2) + coef[3] * (sai - 1) * (saj - 1)
    alpha = expit(eta) + noise * rng.normal(size=n)
    return pd.DataFrame({"pair_id": [f"p{k}" for k in range(n)], "n_i": ni, "n_j": nj, "mass_ratio": ni / nj,
                         "sa_i": sai, "sa_j": saj, "alpha": alpha, "alpha_lo": alpha - 1.96 * noise,
                         "alpha_hi": alpha + 1.96 * noise, "level": 0.95, "model_hash": model_hash})


def test_fit_recovers_a_known_law():
    true = (-0.9, -0.45, -0.6, -0.3)
    c = at.fit_correlation(synthetic_table(true))
    assert c.terms == at.TERMS and c.n_pairs == 40
    for b, se, t in zip(c.coef, c.stderr, true):
        assert abs(b - t) < 4 * se
    assert 0.5 < c.chi2_dof < 1.8
    assert c.rms_residual < 0.02
    assert len(c.residuals) == 40 and not any("does not hold" in n for n in c.notes)
    # symmetric in i and j
    assert c.predict(4.0, 2.0, 1.5) == pytest.approx(c.predict(0.25, 1.5, 2.0))


def test_prediction_outside_the_fitted_range_refused_or_warned():
    c = at.fit_correlation(synthetic_table())
    with pytest.raises(at.OutsideFitRange, match="outside the fitted range"):
        c.predict(500.0, 1.2, 1.0)
    with pytest.raises(at.OutsideFitRange):
        c.predict(2.0, 6.0, 1.0)
    with pytest.warns(UserWarning, match="outside the fitted range"):
        v = c.predict(500.0, 1.2, 1.0, outside="warn")
    assert 0 < v < 1
    assert np.isnan(c.predict(np.array([2.0, 500.0]), 1.2, 1.0, outside="nan")).tolist() == [False, True]


def test_fit_says_where_it_does_not_hold_and_refuses_bad_tables(tmp_path):
    t = synthetic_table()
    t.loc[3, "alpha"] = 0.9                    # an outlier far beyond its interval
    c = at.fit_correlation(t)
    assert any("does not hold" in n and "p3" in n for n in c.notes)
    with pytest.raises(ValueError, match="mixes 2 model parameter sets"):
        at.fit_correlation(pd.concat([synthetic_table(), synthetic_table(model_hash="other")]))
    with pytest.raises(ValueError, match=r"alpha must lie in \(0, 1\)"):
        at.fit_correlation(t.assign(alpha=0.0))
    with pytest.raises(ValueError, match="need at least"):
        at.fit_correlation(synthetic_table(n=3))
    # a table without cluster-cluster pairs: the product term is dropped, with a note
    pc = synthetic_table()
    pc["sa_j"] = 1.0
    c2 = at.fit_correlation(pc)
    assert "sa_prod" not in c2.terms and any("dropped" in n for n in c2.notes)
    path = c2.write(str(tmp_path / "corr.json"))
    assert json.load(open(path))["terms"] == list(c2.terms)


# --------------------------------------------------------------------------- what a population balance user reads
def _maps_for_fit(tmp_path):
    return [_map(tmp_path, i, "monomer", n, hit_radius=r) for i, n, r in
            (("rod:3", "r3", 0.6), ("doublet", "d", 0.65), ("rod:4", "r4", 0.5), ("tetrahedron", "t", 0.55),
             ("rod:5", "r5", 0.45))]


def _undetermined_map(tmp_path, name="und"):
    p = _map(tmp_path, "rod:6", "monomer", name)
    df = pd.read_csv(p)
    df["outcome"] = "undetermined"
    return syn.write_campaign(p, df, json.load(open(p + ".json")))


def _edit_sidecar(path, **kw):
    side = json.load(open(path + ".json"))
    for k, v in kw.items():
        if k == "config":
            side["config"] = {**side["config"], **v}
        else:
            side[k] = v
    json.dump(side, open(path + ".json", "w"))
    return path


def make_files(d):
    """The files BAD_INPUTS name, in folder d."""
    from pathlib import Path
    d = Path(d)
    a = _map(d, "rod:3", "monomer", "a")
    syn.write_campaign(os.path.join(d, "a_again.csv"), pd.read_csv(a), json.load(open(a + ".json")))
    _edit_sidecar(_map(d, "doublet", "monomer", "v2"), config={"version": "0.2.0"})
    _edit_sidecar(_map(d, "rod:4", "monomer", "v3"), config={"version": "0.3.0"})
    _edit_sidecar(_map(d, "rod:4", "monomer", "fast"), config={"shear_rate": 20.0})
    _edit_sidecar(_map(d, "rod:5", "monomer", "running"), status="running")


BAD_INPUTS_PROGRAM = []        # each case names its program (-m postproc.alpha_table, -m postproc.notebook)
BAD_INPUTS_FILES = make_files
BAD_INPUTS = [
    ("alpha table: the same pair twice (same model hash)", ["-m", "postproc.alpha_table", "a.csv", "a_again.csv"],
     "the same pair with the same model hash appears 2 times"),
    ("alpha table: maps of two code versions", ["-m", "postproc.alpha_table", "v2.csv", "v3.csv"],
     "the maps come from code versions 0.2.0 (1 maps), 0.3.0 (1 maps): --allow-mixed-versions"),
    ("alpha table: maps of different conditions", ["-m", "postproc.alpha_table", "a.csv", "fast.csv"],
     "the maps ran at different conditions (shear_rate_1_s"),
    ("alpha table: a partial campaign", ["-m", "postproc.alpha_table", "running.csv"],
     "status 'running', not 'complete'"),
    ("notebook: a partial campaign (refused before the notebook starts)",
     ["-m", "postproc.notebook", "running.csv", "--out", "{tmp}/nb"], "status 'running', not 'complete'"),
]


def test_same_pair_twice_is_refused_unless_asked(tmp_path):
    make_files(tmp_path)
    a, again = str(tmp_path / "a.csv"), str(tmp_path / "a_again.csv")
    for paths in ([a, a], [a, again]):
        with pytest.raises(ValueError, match="appears 2 times"):
            at.build_table(paths, n_boot=0)
    t = at.build_table([a, again], n_boot=0, allow_duplicate_pairs=True)
    assert len(t) == 2
    # the same aggregates in the other order are the same pair (alpha_ij = alpha_ji); another pair is not
    sw = _map(tmp_path, "monomer", "rod:3", "swapped")
    with pytest.raises(ValueError, match="appears 2 times"):
        at.build_table([a, sw], n_boot=0)
    assert len(at.build_table([a, str(tmp_path / "v3.csv")], n_boot=0, allow_mixed_versions=True)) == 2


def test_all_undetermined_map_carries_its_bracket_and_the_rest_is_fitted(tmp_path, capsys):
    maps = _maps_for_fit(tmp_path) + [_undetermined_map(tmp_path)]
    row = at.table_row(maps[-1], n_boot=0)
    assert np.isnan(row["alpha"]) and "alpha not determined" in row["notes"]
    assert row["alpha_bracket_lo"] == 0.0 and row["alpha_bracket_hi"] > 0.2
    out = tmp_path / "t.csv"
    assert at.main(maps + ["--out", str(out), "--n-boot", "0"]) == 0
    text = capsys.readouterr().out
    assert "left out of the fit: rod:6__monomer" in text
    corr = json.load(open(str(out.with_suffix("")) + ".correlation.json"))
    assert corr["n_pairs"] == 5 and corr["excluded"][0]["pair_id"] == "rod:6__monomer"
    back = at.read_table(str(out))
    assert np.isnan(back["alpha"].iloc[-1]) and back["notes"].iloc[0] == ""


def test_alpha_table_accepts_the_allow_partial_it_recommends(tmp_path, capsys):
    make_files(tmp_path)
    running = str(tmp_path / "running.csv")
    assert at.main([running, "--out", str(tmp_path / "t.csv")]) == 2
    assert "--allow-partial" in capsys.readouterr().err
    assert at.main([running, "--out", str(tmp_path / "t.csv"), "--allow-partial", "--n-boot", "0"]) == 0
    assert at.read_table(str(tmp_path / "t.csv"))["notes"].iloc[0].startswith("PARTIAL: ")


def test_notebook_accepts_the_allow_partial_it_recommends(tmp_path):
    from engines.errors import InputError
    from postproc import notebook
    make_files(tmp_path)
    running = str(tmp_path / "running.csv")
    with pytest.raises(InputError, match="--allow-partial"):
        notebook.check_campaigns([running])
    assert notebook.check_campaigns([running], allow_partial=True) == [running]
    assert "--allow-partial" in notebook.build_parser().format_help()


def test_sidecar_states_the_kernel_conditions_and_versions(tmp_path):
    make_files(tmp_path)
    out = str(tmp_path / "t.csv")
    t = at.build_table([str(tmp_path / f) for f in ("v2.csv", "v3.csv")], n_boot=0, allow_mixed_versions=True)
    assert list(t["code_version"]) == ["0.2.0", "0.3.0"]
    at.write_table(out, t)
    side = json.load(open(out + ".json"))
    assert side["kernel"]["formula"] == "beta_ij = alpha_ij (4/3) gamma (R_out,i + R_out,j)^3"
    c = side["conditions"]
    assert (c["shear_rate_1_s"], c["hamaker_J"], c["radius_m"], c["vdw_cutoff_m"]) == (10.0, 0.97e-20, 500e-9, 20e-9)
    assert c["retardation"] == "schenkel-kitchener" and c["retardation_wavelength_m"] == 100e-9
    assert c["double_layer"].startswith("none") and c["start_distance_R"] == 5.0 and c["contact_gap_m"] == 2e-9
    assert side["code_versions"] == {"0.2.0": ["doublet__monomer"], "0.3.0": ["rod:4__monomer"]}
    assert "share the model hash" in side["versions_comparable"]
    one = at.build_table([str(tmp_path / "a.csv")], n_boot=0)
    at.write_table(out, one)
    assert "versions_comparable" not in json.load(open(out + ".json"))


def test_mass_ratio_is_one_definition(tmp_path):
    # m_i / m_j in the table; the correlation sees |ln mass_ratio|, so either order predicts the same
    p = _map(tmp_path, "doublet", "rod:3", "d_r3")
    assert at.table_row(p, n_boot=0)["mass_ratio"] == pytest.approx(2 / 3)
    t = synthetic_table()
    c = at.fit_correlation(t)
    assert c.predict(2 / 3, 1.5, 2.0) == pytest.approx(c.predict(3 / 2, 2.0, 1.5))


def _cases():
    import bad_inputs as bi
    return [(d, c, e) for s, d, c, e in bi.collect() if s == "tests/test_alpha_table.py"]


@pytest.mark.parametrize("desc, case, expected", _cases(), ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_is_one_line(desc, case, expected, tmp_path):
    import bad_inputs as bi
    bi.check(bi.run_case(case, tmp_path), expected)
