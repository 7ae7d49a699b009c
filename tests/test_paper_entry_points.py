"""Entry points of the paper's helper modules: yade_scripts/adaptive_map.py (the adaptive estimator
through the collision-map encounters) and ``python3 -m postproc.alpha_table`` (the alpha table and
its correlation), on tiny inputs (a fake encounter: no yade; synthetic maps)."""
from __future__ import annotations

import importlib.util
import json
import os

import pandas as pd
import pytest

from engines.studies.collision_map import EncounterJob
from fakes import DISK_RADIUS, disk_encounter
from postproc import alpha_table as at
from engines.studies import estimator as est
import synthetic as syn

from paths import ROOT


def _script(name):
    spec = importlib.util.spec_from_file_location("_script_" + name, os.path.join(ROOT, "yade_scripts", name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_adaptive_map_script(tmp_path, monkeypatch, capsys):
    am = _script("adaptive_map")
    monkeypatch.setattr(EncounterJob, "__call__", disk_encounter)
    out = tmp_path / "m__m.csv"
    argv = ["--i", "monomer", "--j", "monomer", "--out", str(out), "--executor", "serial", "--quiet",
            "--est-max-encounters", "100", "--est-seed", "3"]
    assert am.main(argv) == 0
    side = json.load(open(str(out) + ".json"))
    # two monomers: the orientation-free design (6 x 6 strata, cuts), the --est-* options on top of it
    want = est.EstimatorParams.orientation_free(max_encounters=100, seed=3)
    assert side["status"] == "complete" and side["estimator"]["strata"] == 6 and side["estimator"]["max_depth"] == 2
    assert side["hydro_backend_resolved"] in ("numba", "numpy")
    assert side["estimate"]["n_encounters"] == 100 == len(pd.read_csv(out))
    direct = est.run_estimator(lambda b: ["aggregated" if x * x + y * y < DISK_RADIUS ** 2 else "missed"
                                          for x, y in zip(b.x0, b.y0)], want)
    assert side["estimate"]["alpha"] == direct.alpha
    assert f"alpha = {direct.alpha:.4f}" in capsys.readouterr().out
    # the aggregates' design elsewhere, or when asked for
    assert am._design_params(["--i", "rod:3"]) == est.EstimatorParams()
    assert am._design_params(["--design", "aggregates"]) == est.EstimatorParams()
    # bad input: one line, status 2, nothing run
    assert am.main(argv[:4] + ["--est-pilot", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("adaptive_map.py: error:") and "pilot must be >= 2" in err and "\n" not in err


def _map(tmp_path, i, j, name, hit_radius):
    df = syn.synthetic_campaign(grid_n=8, reps=2, hit_radius=hit_radius, i=i, j=j, seed=3)
    meta = syn.default_meta(8, 2)
    meta.update(i=i, j=j, pair_id=str(df["pair_id"].iloc[0]), radius_m=500e-9, contact_gap_m=2e-9, miss_factor=1.0,
                max_strain=None, max_steps=1000, upstream=5.0)
    return syn.write_campaign(str(tmp_path / f"{name}.csv"), df, meta)


def test_alpha_table_command_line(tmp_path, capsys):
    maps = [_map(tmp_path, i, j, n, r) for i, j, n, r in
            (("monomer", "monomer", "mm", 0.65), ("rod:3", "monomer", "r3m", 0.55), ("doublet", "monomer", "dm", 0.6),
             ("rod:4", "monomer", "r4m", 0.45), ("rod:3", "doublet", "r3d", 0.5), ("rod:4", "rod:3", "r4r3", 0.4))]
    out = tmp_path / "t" / "alpha_table.csv"
    assert at.main(maps + ["--out", str(out), "--n-boot", "50"]) == 0
    tab = at.read_table(str(out))
    assert len(tab) == 6 and list(tab["source_csv"]) == maps
    assert tab["alpha"].tolist() == pytest.approx(at.build_table(maps, n_boot=50)["alpha"].tolist(), rel=1e-15)
    corr = json.load(open(str(out.with_suffix("")) + ".correlation.json"))
    assert corr["n_pairs"] == 6 and corr["terms"] and len(corr["residuals"]) == 6
    side = json.load(open(str(out) + ".json"))
    assert side["correlation"]["file"].endswith("alpha_table.correlation.json")
    text = capsys.readouterr().out
    assert "6 pairs" in text and "correlation" in text
    # one pair: the table, and a plain statement that no correlation could be fitted
    one = tmp_path / "one.csv"
    assert at.main(maps[:1] + ["--out", str(one), "--n-boot", "20"]) == 0
    assert not os.path.exists(str(one.with_suffix("")) + ".correlation.json")
    assert "no correlation" in json.load(open(str(one) + ".json"))["correlation"]["note"]
    assert "no correlation" in capsys.readouterr().out
    # bad input: one line, status 2
    assert at.main([str(tmp_path / "missing.csv"), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("python3 -m postproc.alpha_table: error:") and "\n" not in err
