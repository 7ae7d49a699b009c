"""The paper's campaigns (the particle-cluster and cluster-cluster campaigns, the report): the plan chosen from a library
(engines/studies/paper_plan.py, yade_scripts/paper_plan.py), the data and figures of Figs 5, 6, 9
(postproc/paper_figures.py) and the report with its sections present or absent (postproc/paper.py).
The ``make paper`` driver: tests/test_paper_run.py.  Synthetic libraries and maps: no yade, no encounters."""
from __future__ import annotations

import glob
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import bad_inputs as bi
from engines.errors import InputError
from engines.studies import collision_map as cm
from engines.studies import paper_plan as pp
from postproc import alpha_table as at
from postproc import paper as paper
from postproc import paper_figures as pf
import synthetic as syn

from paths import ROOT
PLAN = "yade_scripts/paper_plan.py"
BAD_INPUTS = [
    ("campaign plan without a library", [PLAN, "--library", "{tmp}/nolib", "--out-dir", "{tmp}/plan"],
     "no aggregate library at"),
    ("campaign plan with no aggregates j",
     [PLAN, "--library", "{tmp}", "--out-dir", "{tmp}/plan", "--n-j", "0"], "n_j must be >= 1"),
    ("campaign plan with a negative count of same-size j sizes",
     [PLAN, "--library", "{tmp}", "--out-dir", "{tmp}/plan", "--n-shape-sizes", "-1"], "n_shape_sizes must be >= 0"),
    ("campaign plan with a Fig 3 radius of zero",
     [PLAN, "--library", "{tmp}", "--out-dir", "{tmp}/plan", "--fig3-r-out-i", "0"], "fig3_r_out_i must be > 0"),
    ("paper report into a folder that does not exist", ["-m", "postproc.paper", "--out", "{tmp}/none"],
     "is not a folder"),
    ("paper report with a supplementary library that does not exist",
     ["-m", "postproc.paper", "--out", "{tmp}", "--supplement", "{tmp}/nolib"], "no aggregate library there"),
]


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_input_is_one_line(desc, case, expected, tmp_path):
    bi.check(bi.run_case(case, tmp_path), expected)
    assert os.listdir(tmp_path) == [], f"bad input left files behind: {os.listdir(tmp_path)}"


def _library(folder, sizes=range(2, 23), per=3, seed=5):
    """A summary.csv of `per` aggregates per size with SA spread over [1.2, 3.6] (files: empty placeholders)."""
    rng = np.random.default_rng(seed)
    rows, k = [], 0
    for n in sizes:
        for _ in range(per if n > 2 else 2):
            sa = 2.449 if n == 2 else float(rng.uniform(1.2, 3.6))
            f = f"agg_n{n:03d}_id{k:06d}.csv"
            open(os.path.join(folder, f), "w").close()
            rows.append({"file": f, "n": n, "r_out_m": 5e-7 * n ** 0.45 * 2, "sa": sa, "rg_m": 3e-7 * n ** 0.45, "id": k})
            k += 1
    pd.DataFrame(rows).to_csv(os.path.join(folder, "summary.csv"), index=False)
    return str(folder)


# --------------------------------------------------------------------------- the plan
def test_quick_plan_selection(tmp_path):
    lib = pp.read_library(_library(tmp_path))
    plan, notes = pp.build_plan(lib, pp.PlanParams.for_scale("quick"))
    s4 = plan[plan["section"] == "particle-cluster"]
    # 8 sizes spanning mass ratio 1..20 (1 = the monomer pair), every i against a monomer
    assert sorted(set(s4["n_i"]))[0] == 1 and max(s4["n_i"]) == 20 and s4["n_i"].nunique() == 8
    assert set(s4["j"]) == {"monomer"} and list(s4["mass_ratio"]) == list(s4["n_i"])
    # two aggregates at the two sizes with the widest SA range: the smallest and the largest SA there
    twice = s4["n_i"].value_counts()
    two = sorted(twice[twice == 2].index)
    assert len(two) == 2
    for n in two:
        at_n = lib[lib["n"] == n]
        assert sorted(s4[s4["n_i"] == n]["sa_i"]) == pytest.approx([at_n["sa"].min(), at_n["sa"].max()])
    # section 5: the rod-like 12 (SA nearest 3.3) and the round 6 (SA nearest 1.5), the same j for both
    s5 = plan[plan["section"] == "cluster-cluster"]
    for role, n, sa in (("rod-like", 12, 3.3), ("round", 6, 1.5)):
        rows = s5[s5["role"] == role]
        cand = lib[lib["n"] == n]
        assert set(rows["n_i"]) == {n}
        assert rows["sa_i"].iloc[0] == pytest.approx(cand.loc[(cand["sa"] - sa).abs().idxmin(), "sa"])
        assert len(rows) == 5
    assert list(s5[s5["role"] == "rod-like"]["j"]) == list(s5[s5["role"] == "round"]["j"])
    js = s5[s5["role"] == "round"]
    cand = lib[(lib["n"] >= 2) & (lib["n"] <= 20) & ~lib["path"].isin(set(s5["i"]))]
    assert js["sa_j"].min() == pytest.approx(cand["sa"].min()) and js["sa_j"].max() == pytest.approx(cand["sa"].max())
    assert js["j"].nunique() == 5 and not set(js["j"]) & set(s5["i"])
    # quick: every pair by the grid (the adaptive pilot alone exceeds a 6 x 6 grid), labelled quick
    assert set(plan["estimator"]) == {"grid"} and set(plan["scale"]) == {"quick"}
    assert plan.loc[plan["pair_id"] == "monomer__monomer", "encounters"].item() == 36
    main = plan[plan["section"].isin(["particle-cluster", "cluster-cluster"])]
    assert set(main.loc[main["pair_id"] != "monomer__monomer", "encounters"]) == {72}
    # the added rows on their small grid (4 x 4 x 2): one size of same-size j, the Fig 3 pair, no further centrals
    extra = plan[~plan["section"].isin(["particle-cluster", "cluster-cluster"])]
    assert set(extra["encounters"]) == {32} and set(extra["grid_n"]) == {4}
    assert set(extra["section"]) == {"cluster-cluster-shape", "fig3"}
    assert [t for t in notes if not t.startswith(("Fig 3:", "section 5: j of the same size"))] == []


def test_full_plan_and_determinism(tmp_path):
    folder = _library(tmp_path, sizes=list(range(2, 21)) + [25, 30, 40, 50, 60])
    lib = pp.read_library(folder)
    p = pp.PlanParams.for_scale("full")
    plan, _ = pp.build_plan(lib, p)
    s4 = plan[plan["section"] == "particle-cluster"]
    sizes = sorted(set(s4["n_i"]))
    assert len([n for n in sizes if n <= 20]) >= 8 and [n for n in sizes if n > 20] == [25, 30, 40, 50]
    counts = s4["n_i"].value_counts()
    assert all(counts[n] == 2 for n in sizes if n > 1)             # two aggregates per size (the library has 3)
    assert len(plan[plan["section"] == "cluster-cluster"]) == 16    # 8 j per central
    assert plan[plan["section"] == "cluster-cluster-centrals"]["role"].nunique() == 2   # four centrals in all
    mono = plan[plan["pair_id"] == "monomer__monomer"].iloc[0]      # two monomers: the adaptive design is cheaper
    assert mono["estimator"] == "adaptive" and mono["encounters"] == 112 and mono["encounters_grid"] == 400
    assert set(plan.loc[plan["pair_id"] != "monomer__monomer", "estimator"]) == {"grid"}
    # the same library in another row order gives the same plan
    shuffled = tmp_path / "shuffled"
    shuffled.mkdir()
    s = pd.read_csv(os.path.join(folder, "summary.csv"), float_precision="round_trip").sample(frac=1.0, random_state=3)
    s["file"] = [os.path.join(folder, f) for f in s["file"]]
    s.to_csv(shuffled / "summary.csv", index=False)
    again, _ = pp.build_plan(pp.read_library(str(shuffled)), p)
    assert again.drop(columns=["pair_id", "i", "j"]).equals(plan.drop(columns=["pair_id", "i", "j"]))
    assert [os.path.basename(v) for v in again["i"]] == [os.path.basename(v) for v in plan["i"]]


def test_supplement_fills_missing_sizes_without_changing_the_plan(tmp_path):
    """A supplementary library adds section-4 pairs for sizes the primary lacks only (never a size
    the primary has), log-spaced over them, spread over SA; every other row of the plan is the
    plan without it, row for row."""
    prim = tmp_path / "prim"
    sup = tmp_path / "sup"
    prim.mkdir()
    sup.mkdir()
    lib = pp.read_library(_library(prim, sizes=[s for s in range(2, 27) if s != 20]))
    extra = pp.read_library(_library(sup, sizes=range(2, 51), per=3, seed=9))
    p = pp.PlanParams.for_scale("full")
    base, _ = pp.build_plan(lib, p)
    plan, notes = pp.build_plan(lib, p, extra)
    added = plan[plan["role"] == "supplement"]
    assert plan[plan["role"] != "supplement"].reset_index(drop=True).equals(base)
    assert set(added["section"]) == {"particle-cluster"} and set(added["j"]) == {"monomer"}
    assert all(str(sup) in f for f in added["i"]) and set(added["n_i"]).isdisjoint(set(lib["n"]))
    # the sizes only the supplement has: 20 and 27..50; five of them, log-spaced: 20 ... 50
    assert sorted(set(added["n_i"])) == [20, 27, 32, 40, 50]      # geomspace(20, 50, 5) = 20, 25.1, 31.6, 39.8, 50
    assert added["n_i"].value_counts().eq(2).all()
    for n in (20, 50):
        at_n = extra[extra["n"] == n]
        assert sorted(added[added["n_i"] == n]["sa_i"]) == pytest.approx([at_n["sa"].min(), at_n["sa"].max()])
    assert any("from the supplementary library" in t for t in notes)
    # section 4 rows stay together, before section 5
    sec = list(plan["section"])
    assert sec == sorted(sec, key=lambda t: t != "particle-cluster")
    # quick: 2 sizes x 1 aggregate; none when the supplement adds nothing new
    q, _ = pp.build_plan(lib, pp.PlanParams.for_scale("quick"), extra)
    assert sorted(q[q["role"] == "supplement"]["n_i"]) == [20, 50]
    same, notes2 = pp.build_plan(lib, p, lib)
    assert same.equals(base) and any("no size" in t for t in notes2)
    none, _ = pp.build_plan(lib, pp.PlanParams.for_scale("full", n_supplement=0), extra)
    assert none.equals(base)


def test_plan_script_records_the_supplement(tmp_path):
    prim, sup = tmp_path / "prim", tmp_path / "sup"
    prim.mkdir()
    sup.mkdir()
    _library(prim, sizes=range(2, 21))
    _library(sup, sizes=range(2, 41), seed=3)
    r = subprocess.run([sys.executable, PLAN, "--library", str(prim), "--supplement", str(sup), "--out-dir", str(tmp_path / "plan"),
                        "--scale", "quick"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    side = json.load(open(tmp_path / "plan" / "plan.csv.json"))
    assert side["supplement"] == str(sup) and len(side["supplement_summary_sha256"]) == 64
    plan = pd.read_csv(tmp_path / "plan" / "plan.csv")
    assert sorted(plan[plan["role"] == "supplement"]["n_i"]) == [21, 40]
    grid = (tmp_path / "plan" / "grid_pairs.txt").read_text()
    assert all(os.path.basename(f) in grid for f in plan[plan["role"] == "supplement"]["i"])


def test_estimator_rule():
    c = pp.choose_estimator(1, 1, 20, 4)
    assert (c.estimator, c.encounters_grid, c.encounters_adaptive) == ("adaptive", 400, 112)
    assert "0.28" in c.rule and c.encounters == 112
    assert pp.choose_estimator(1, 1, 6, 2).estimator == "grid"          # pilot 72 > 36
    agg = pp.choose_estimator(12, 1, 20, 4)
    assert (agg.estimator, agg.encounters_grid, agg.encounters_adaptive) == ("grid", 1600, 1600)


def test_write_plan_tables(tmp_path):
    lib_dir = tmp_path / "lib"
    lib_dir.mkdir()
    lib = pp.read_library(_library(lib_dir))
    p = pp.PlanParams.for_scale("full")
    plan, notes = pp.build_plan(lib, p)
    paths = pp.write_plan(str(tmp_path / "paper" / "plan"), plan, p, str(lib_dir), notes)
    rows = cm.read_table(paths["grid"])
    assert len(rows) == (plan["estimator"] == "grid").sum()
    _, i, j, tok = rows[1]
    assert tok[:2] == ["--pair-id", plan[plan["estimator"] == "grid"]["pair_id"].iloc[1]] and "--grid-n" in tok
    assert tok[tok.index("--reps") + 1] == "4"
    ad = cm.read_table(paths["adaptive"])
    assert [(r[1], r[2]) for r in ad] == [("monomer", "monomer")] and "--est-target-half-width" in ad[0][3]
    assert [(r[1], r[2], r[3]) for r in cm.read_table(paths["sphere"])] == [("monomer", "monomer",
                                                                             ["--pair-id", "monomer__monomer"])]
    maps = open(paths["maps"]).read().split()
    root = str(tmp_path / "paper")
    assert maps[0] == os.path.join(root, "adaptive", "monomer__monomer.csv")
    assert maps[1] == os.path.join(root, "campaign", plan["pair_id"].iloc[1] + ".csv") and len(maps) == len(plan)
    side = json.load(open(paths["plan"] + ".json"))
    assert side["params"]["scale"] == "full" and side["n_pairs"] == len(plan) and side["library_summary_sha256"]
    assert pd.read_csv(paths["plan"])["rule"].str.contains("grid").all()
    # section 6's check pairs: the first particle-cluster aggregate pair and the cheapest cluster-cluster
    # pair, each at a third of its grid's encounters
    chk = cm.read_table(paths["check"])
    grid = plan[plan["estimator"] == "grid"]
    first_pc = grid[(grid["section"] == "particle-cluster") & (grid["n_i"] >= 2)].iloc[0]
    cc = grid[grid["section"] == "cluster-cluster"]
    cheap = cc[cc["est_cpu_s"] == cc["est_cpu_s"].min()].iloc[0]
    assert [(r[1], r[2]) for r in chk] == [(first_pc["i"], first_pc["j"]), (cheap["i"], cheap["j"])]
    for r, g in zip(chk, (first_pc, cheap)):
        tok = r[3]
        assert tok[tok.index("--pair-id") + 1] == g["pair_id"]
        assert int(tok[tok.index("--est-max-encounters") + 1]) == g["encounters_grid"] // 3 == 533
        assert "--est-target-half-width" not in tok


def test_bad_libraries(tmp_path, capsys):
    with pytest.raises(InputError, match="no summary.csv"):
        pp.read_library(str(tmp_path))
    pd.DataFrame({"file": ["a.csv"], "n": [2]}).to_csv(tmp_path / "summary.csv", index=False)
    with pytest.raises(InputError, match="missing columns"):
        pp.read_library(str(tmp_path))
    pd.DataFrame({"file": ["a.csv"], "n": [2], "r_out_m": [1e-6], "sa": [2.4], "rg_m": [5e-7], "id": [0]}).to_csv(
        tmp_path / "summary.csv", index=False)
    with pytest.raises(InputError, match="missing, e.g."):
        pp.read_library(str(tmp_path))
    spec = importlib.util.spec_from_file_location("_paper_plan", os.path.join(ROOT, "yade_scripts", "paper_plan.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--library", str(tmp_path), "--out-dir", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("paper_plan.py: error:") and "missing" in err and "\n" not in err
    assert mod.main(["--library", str(tmp_path), "--out-dir", str(tmp_path / "o"), "--n-j", "0"]) == 2
    assert "n_j must be >= 1" in capsys.readouterr().err


# --------------------------------------------------------------------------- figures' data
def test_weighted_trend_recovers_a_line():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    t = pf.weighted_trend(x, 0.5 - 0.1 * x, np.full(4, 0.01))
    assert t["slope"] == pytest.approx(-0.1) and t["low"] < -0.1 < t["high"] and t["intercept"] == pytest.approx(0.5)
    assert pf.weighted_trend([1.0, 1.0, 1.0], [0.1, 0.2, 0.3], [0.1] * 3)["slope"] is None
    assert pf.weighted_trend([1.0, 2.0], [0.1, 0.2], [0.1] * 2)["slope"] is None


def test_collapsed_interval_does_not_dominate_a_trend(tmp_path):
    """A map whose 72 encounters all missed has alpha 0 with a collapsed interval [0, 0]: it weighs as the
    rule of three allows (sigma 3/(1.645 x 72)), not as a certainty that fixes the line through it."""
    assert pf._sigma([0.0], [0.0], 0.95, [72])[0] == pytest.approx(3 / (1.645 * 72))
    d = pd.DataFrame({"pair_id": list("abcd"), "n_i": [1, 2, 5, 20], "mass_ratio": [1.0, 2.0, 5.0, 20.0],
                      "sa_i": [1.0, 2.4, 2.0, 2.2], "alpha": [0.30, 0.29, 0.28, 0.0],
                      "alpha_lo": [0.25, 0.24, 0.23, 0.0], "alpha_hi": [0.35, 0.34, 0.33, 0.0], "level": 0.95,
                      "estimator": "grid", "encounters": [36, 72, 72, 72]})
    t = pf.fig5(d, str(tmp_path / "f5.png")).params["trend"]
    # with sigma floored at 1e-4 instead: chi2/dof 12.8, the line pinned to the alpha = 0 point
    assert t["chi2_dof"] < 10 and t["slope"] < 0


def _table_and_plan():
    rows = []
    for k, (n, sa, a) in enumerate([(1, 1.0, 0.28), (2, 2.45, 0.25), (5, 1.7, 0.2), (5, 3.5, 0.16), (20, 2.2, 0.08)]):
        rows.append({"pair_id": f"p{k}", "n_i": n, "n_j": 1, "mass_ratio": float(n), "sa_i": sa, "sa_j": 1.0,
                     "file_j": "monomer", "alpha": a, "alpha_lo": a - 0.02, "alpha_hi": a + 0.02, "level": 0.95,
                     "estimator": "grid", "encounters": 1600, "section": "particle-cluster", "role": ""})
    for role, n_i, sa_i, base in (("rod-like", 12, 3.3, 0.15), ("round", 6, 1.5, 0.25)):
        for m, sa_j in enumerate([1.4, 2.0, 2.6, 3.2]):
            a = base - 0.03 * (sa_j - 1.4)
            rows.append({"pair_id": f"{role}{m}", "n_i": n_i, "n_j": 5, "mass_ratio": n_i / 5, "sa_i": sa_i,
                         "sa_j": sa_j, "file_j": f"j{m}.csv", "alpha": a, "alpha_lo": a - 0.01, "alpha_hi": a + 0.01,
                         "level": 0.95, "estimator": "grid", "encounters": 1600, "section": "cluster-cluster",
                         "role": role})
    df = pd.DataFrame(rows)
    return df.drop(columns=["section", "role"]), df[["pair_id", "section", "role"]]


def test_adaptive_beside_the_grid(tmp_path):
    """Section 6's table: an adaptive map beside the grid map of the same pair (files in either order)
    and model only; agreement = overlapping intervals; the cost and width ratios."""
    base = {"n_i": 2, "n_j": 1, "level": 0.95, "file_i": "a.csv", "file_j": "monomer", "model_hash": "h"}
    table = pd.DataFrame([
        dict(base, pair_id="g", estimator="grid", alpha=0.20, alpha_lo=0.18, alpha_hi=0.22, encounters=1600),
        dict(base, pair_id="ad", estimator="adaptive-stratified", alpha=0.23, alpha_lo=0.215, alpha_hi=0.245,
             encounters=400),
        dict(base, pair_id="ad2", estimator="adaptive-stratified", file_i="monomer", file_j="a.csv", alpha=0.30,
             alpha_lo=0.25, alpha_hi=0.35, encounters=100),
        dict(base, pair_id="other-model", estimator="adaptive-stratified", model_hash="h2", alpha=0.2,
             alpha_lo=0.1, alpha_hi=0.3, encounters=10),
        dict(base, pair_id="alone", estimator="adaptive-stratified", file_i="b.csv", alpha=0.2, alpha_lo=0.1,
             alpha_hi=0.3, encounters=10)])
    v = paper.adaptive_vs_grid(table, paper.PaperInputs(out=str(tmp_path), work=str(tmp_path)))
    assert list(v["pair_id"]) == ["ad", "ad2"] and set(v["grid map"]) == {"g"}
    ad, ad2 = v.iloc[0], v.iloc[1]
    assert bool(ad["agree"]) and ad["encounters_ratio"] == pytest.approx(0.25)
    assert ad["half_width_ratio"] == pytest.approx(0.75)
    assert not bool(ad2["agree"]) and ad2["half_width_ratio"] == pytest.approx(2.5)


def test_figure_data_and_files(tmp_path):
    table, plan = _table_and_plan()
    pc = pf.particle_cluster_data(table, plan)
    assert list(pc["mass_ratio"]) == [1, 2, 5, 5, 20] and list(pc["sa_i"][2:4]) == [1.7, 3.5]
    cc = pf.cluster_cluster_data(table, plan)
    assert list(cc["role"]) == ["rod-like"] * 4 + ["round"] * 4
    an = pf.anisotropy_effect(cc)
    assert an["n"] == 4 and an["difference"] == pytest.approx(-0.10) and an["high"] < 0
    o5 = pf.fig5(pc, str(tmp_path / "f5.png"), scale="quick")
    assert o5.params["trend"]["slope"] < 0 and o5.params["trend"]["high"] < 0 and o5.params["scale"] == "quick"
    o9 = pf.fig9(cc, str(tmp_path / "f9.png"))
    assert o9.params["trends"]["round"]["slope"] == pytest.approx(-0.03)
    side = json.load(open(str(tmp_path / "f9.png") + ".json"))
    assert len(side["points"]) == 8 and side["anisotropy"]["n"] == 4
    assert os.path.getsize(tmp_path / "f5.png") > 1000


def _map(folder, i, j, pid, hit_radius, n_i, n_j):
    df = syn.synthetic_campaign(grid_n=6, reps=2, hit_radius=hit_radius, i=i, j=j, seed=3)
    df["pair_id"] = pid
    df["max_y_dev"] = np.where(df["outcome"] == "missed", 0.1 * n_i + 0.01 * df["iy"], np.nan)
    meta = syn.default_meta(6, 2)
    meta.update(i=i, j=j, pair_id=pid, radius_m=500e-9, contact_gap_m=2e-9, miss_factor=1.0, max_strain=None,
                max_steps=1000, upstream=5.0, agg_i={"n": n_i}, agg_j={"n": n_j})
    return syn.write_campaign(os.path.join(folder, f"{pid}.csv"), df, meta)


def test_deflection_data(tmp_path):
    paths = [_map(str(tmp_path), "rod:3", "monomer", "r3m", 0.55, 3, 1),
             _map(str(tmp_path), "monomer", "monomer", "mm", 0.65, 1, 1)]
    d = pf.deflection_data(paths)
    assert list(d["pair_id"]) == ["mm", "r3m"] and list(d["mass_ratio"]) == [1.0, 3.0]
    df = pd.read_csv(paths[0])
    miss = df[df["outcome"] == "missed"]["max_y_dev"]
    row = d[d["pair_id"] == "r3m"].iloc[0]
    assert row["mean_dev"] == pytest.approx(miss.mean()) and row["sd_dev"] == pytest.approx(miss.std())
    assert row["n_missed"] == len(miss)
    o = pf.fig6(d, str(tmp_path / "f6.png"))
    assert o.params["trend"]["slope"] is None          # two maps: no trend, said so
    assert "no trend" in o.params["trend"]["note"]


# --------------------------------------------------------------------------- the report
ROTATION = {"aggregates": [
    {"label": "rod-like", "file": "a12.csv", "n": 12, "sa": 3.3,
     "modes": {"rigid": {"jeffery_period_strain": 40.0, "frac_within_20deg": 0.7, "orbits": 3.2},
               "flexible": {"jeffery_period_strain": 41.0, "frac_within_20deg": 0.68, "orbits": 3.1}},
     "figures": ["rod.png"]},
    {"label": "round", "file": "a6.csv", "n": 6, "sa": 1.5,
     "modes": {"rigid": {"jeffery_period_strain": 14.0, "frac_within_20deg": 0.3, "orbits": 4.0}}, "figures": []}],
    "scale": "quick", "wall_s": 12.0}


def _paper_folder(tmp_path, rotation: bool):
    out = tmp_path / "paper"
    work = out / "quick"
    (work / "plan").mkdir(parents=True)
    lib = tmp_path / "lib"
    lib.mkdir()
    _library(lib, sizes=range(2, 8), per=2)
    maps = []
    for i, j, pid, r, ni, nj in (("monomer", "monomer", "mm", 0.65, 1, 1), ("doublet", "monomer", "dm", 0.6, 2, 1),
                                 ("rod:3", "monomer", "r3m", 0.55, 3, 1), ("rod:4", "monomer", "r4m", 0.45, 4, 1),
                                 ("rod:4", "rod:3", "r4r3", 0.4, 4, 3), ("tetrahedron", "rod:3", "t4r3", 0.5, 4, 3)):
        maps.append(_map(str(work), i, j, pid, r, ni, nj))
    at.write_table(str(out / "alpha_table.csv"), at.build_table(maps, n_boot=50))
    plan = pd.DataFrame({"pair_id": ["mm", "dm", "r3m", "r4m", "r4r3", "t4r3"],
                         "section": ["particle-cluster"] * 4 + ["cluster-cluster"] * 2,
                         "role": ["", "", "", "", "rod-like", "round"], "estimator": "grid", "rule": "r",
                         "est_cpu_s": 1.0})
    plan.to_csv(work / "plan" / "plan.csv", index=False)
    if rotation:        # with it the demo (Figs 3-4): its map and the Fig 4b fit as postproc.figures writes them
        (work / "demo" / "figures").mkdir(parents=True)
        _map(str(work / "demo"), "monomer", "monomer", "monomer__monomer", 0.65, 1, 1)
        (work / "demo" / "figures" / "monomer__monomer_map.png").write_bytes(b"png")
        fit = {"exponent": -2.29, "exponent_se": 0.08, "y0_min": 1.0, "y0_max": 6.0}
        (work / "demo" / "figures" / "monomer__monomer_deflection.csv.json").write_text(json.dumps(
            {"columns": [], "params": {"fit": fit, "local_slope": [{"y0": 1.3, "slope": -1.9}, {"y0": 4.9, "slope": -2.8}]}}))
        (work / "rotation").mkdir()
        (work / "rotation" / "rod.png").write_bytes(b"png")
        (work / "rotation" / "rotation_summary.json").write_text(json.dumps(ROTATION))
    return paper.PaperInputs(out=str(out), work=str(work), scale="quick", library=str(lib), started=0.0)


def test_report_with_and_without_rotation(tmp_path):
    inp = _paper_folder(tmp_path, rotation=False)
    text = open(paper.write_report(inp)).read()
    assert "(SCALE=quick" in text.splitlines()[0]
    assert "| 3 rotation (Figs 7-8) | not run |" in text and "| 8 set-up picture (Fig 2) | not run |" in text
    assert "| 4-5 campaigns (Figs 5, 6, 9) | ran |" in text and "| 1 demo (Figs 3-4) | not run |" in text
    for key in ("fig4b-exponent", "fig5-mass-ratio", "fig6-deflection", "fig7-8-omega-range"):
        assert f"**{key}**" in text
    assert "not run (make rotation)" in text
    for f in ("fig5_alpha_vs_mass_ratio.png", "fig6_deflection_vs_mass_ratio.png", "fig9_alpha_vs_sa_j.png",
              "pbe_growth.png"):
        assert f"](figures/{f})" in text and os.path.exists(os.path.join(inp.out, "figures", f))
    assert "### alpha table (quick)" in text and "### Plan and measured cost per pair (quick)" in text
    assert "floor_lo" in text and "floor_hi" in text           # section 6: the floor of any such estimator
    side = json.load(open(os.path.join(inp.out, "report.md.json")))
    assert side["scale"] == "quick" and {s["status"] for s in side["status"]} == {"ran", "not run"}

    inp = _paper_folder(tmp_path / "b", rotation=True)
    text = open(paper.write_report(inp)).read()
    assert "| 3 rotation (Figs 7-8) | ran |" in text and "### Rotation in shear (Figs 7-8) (quick)" in text
    assert "](quick/rotation/rod.png)" in text and "](quick/demo/figures/monomer__monomer_map.png)" in text
    claim = next(ln for ln in text.splitlines() if "**fig4b-exponent**" in ln)
    # Fig 4b like with like: the paper's -2.7 beside a 5 R start's slope over y0 4..6 (the range of the local
    # slope as its interval), our own x0 = 0 runs in the note; the demo's fit over [1, 6] is no verdict
    assert "| -2.7 | -2.78 | [-2.986, -2.567] | **agree** |" in claim and "(same set-up): -2.80 at y0 = 4.9" in claim
    claim = next(ln for ln in text.splitlines() if "**fig4b-physical-exponent**" in ln)
    assert "**cannot tell**" in claim and "unlike quantities, no verdict: setup" in claim and "is -2" in claim
    assert "-2.290 +- 0.080; it is not set beside the paper's -2.7" in text
    assert "](figures/fig4b_start_distance.png)" in text
    # the monomer-monomer alpha once: the best converged in the run table, every estimate under Methods
    assert text.count("| monomer-monomer alpha |") == 1 and "the best converged" in text
    assert "### Methods: the monomer-monomer alpha by each estimate (quick)" in text
    claim = next(ln for ln in text.splitlines() if "**fig7-8-omega-range**" in ln)    # the Figs 7-8 claims:
    assert "no complete orbit of a rod-like and a round aggregate in flexible mode" in claim   # tests/test_rotation_claims.py


def test_correlation_without_the_pairs_it_cannot_take():
    table, _ = _table_and_plan()
    table = table.assign(model_hash="h", alpha=table["alpha"].where(table["pair_id"] != "p4", 0.0))
    corr, note = paper.fit_for_report(table)
    assert corr is not None and corr.n_pairs == len(table) - 1 and "p4" in note and "does not hold" in note


def test_wall_time_sums_resumed_invocations(tmp_path, monkeypatch):
    """A resumed make paper redoes nothing already done: the report's wall time is the sum over the
    invocations recorded on the work folder (killed and failed ones too) plus the running one, and
    says so; a report rebuilt later (no --started) counts only what is recorded, and writes nothing."""
    work = tmp_path / "w"
    monkeypatch.setattr(paper.time, "time", lambda: 1000.0 + 1500.0)
    first = paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(work), started=1000.0))
    assert first.startswith("25.0 min (1500 s), started 1970-01-01 00:16 UTC")
    assert not (work / "invocations.csv").exists()                 # the report reads, make writes
    work.mkdir()
    (work / "invocations.csv").write_text("# the run's first invocation, killed\n1000,2500,143\n")
    monkeypatch.setattr(paper.time, "time", lambda: 5000.0 + 30.0)
    second = paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(work), started=5000.0))
    assert second.startswith("25.5 min (1530 s) summed over 2 invocations") and "this one 30 s so far" in second
    with open(work / "invocations.csv", "a") as fh:                  # make records the second when it ends
        fh.write("5000,5030,0\n")
    monkeypatch.setattr(paper.time, "time", lambda: 9000.0)
    again = paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(work), started=5000.0))
    rebuilt = paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(work)))
    assert again.startswith("25.5 min (1530 s) summed over 2 invocations") and "this one" not in again
    assert rebuilt == again
    assert paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(tmp_path / "none"))) == "–"
    (work / "invocations.csv").write_text("1000;2500\n")
    with pytest.raises(ValueError, match="unreadable invocation line '1000;2500'"):
        paper._wall_time(paper.PaperInputs(out=str(tmp_path), work=str(work)))


def test_cost_floor_is_the_estimator_floor_of_grid_maps(tmp_path):
    from postproc import efficiency as eff
    from postproc import estimator as est
    p_hit = lambda x, y: np.clip(1.5 - 2.0 * np.hypot(x, y), 0.0, 1.0)        # a fuzzy band 0.25 < r < 0.75
    path = str(tmp_path / "fz.csv")
    syn.write_campaign(path, syn.synthetic_campaign(grid_n=10, reps=4, p_hit=p_hit, seed=2))
    f = est.sampling_floor(eff.load_campaign(path))
    assert paper._floor({"estimator": "grid", "source_csv": path}) == (f.n_floor_low, f.n_floor_high)
    assert 0 < f.n_floor_low < f.n_floor_high
    assert all(np.isnan(v) for v in paper._floor({"estimator": "adaptive-stratified", "source_csv": path}))


def test_adaptive_check_maps_beside_the_committed_grid(tmp_path):
    """adaptive_vs_grid reads WORK/adaptive_check/*.csv and the demo map: on the committed full-scale run
    (results/paper_full) each check map finds its grid map of the same pair and model, and agrees."""
    full = os.path.join(ROOT, "results", "paper_full", "full")
    checks = sorted(glob.glob(os.path.join(full, "adaptive_check", "*.csv")))
    if not checks:
        pytest.skip("no committed full-scale run")
    grid = [os.path.join(full, "campaign", os.path.basename(p)) for p in checks]
    table = at.build_table(grid + [os.path.join(full, "adaptive", "monomer__monomer.csv")])
    v = paper.adaptive_vs_grid(table, paper.PaperInputs(out=str(tmp_path), work=full))
    assert sorted(v["pair_id"]) == sorted(["monomer__monomer"] + [os.path.basename(p)[:-4] for p in checks])
    assert set(v[v["pair_id"] == "monomer__monomer"]["grid map"]) == {"demo: monomer__monomer"}
    assert v["agree"].all() and (v["adaptive encounters"] < v["grid encounters"]).all()
    # without the check folder only the table's adaptive map is set beside a grid (the demo's)
    alone = paper.adaptive_vs_grid(table, paper.PaperInputs(out=str(tmp_path), work=str(tmp_path),
                                                            demo_dir=os.path.join(full, "demo")))
    assert list(alone["pair_id"]) == ["monomer__monomer"]


# --------------------------------------------------------------------------- the rows a referee asked for
def test_fig3_pair_is_the_nearest_in_r_out(tmp_path):
    lib = pp.read_library(_library(tmp_path))
    lib.loc[lib["n"] == 6, "r_out_m"] = [1.5e-6, 1.72e-6, 1.9e-6]
    lib.loc[lib["n"] == 5, "r_out_m"] = [1.95e-6 * 1.1, 1.95e-6 * 0.97, 1.0e-6]
    (ri, rj), notes = pp.select_fig3_pair(lib, pp.PlanParams())
    assert (ri["n"], ri["r_out_m"], rj["n"], rj["r_out_m"]) == (6, 1.72e-6, 5, pytest.approx(1.95e-6 * 0.97))
    assert "+1.2%" in notes[0] and "-3.0%" in notes[1]
    assert pp.select_fig3_pair(lib, pp.PlanParams(fig3_n_i=99))[0] is None
    plan, _ = pp.build_plan(lib, pp.PlanParams.for_scale("full"))
    row = plan[plan["section"] == "fig3"].iloc[0]
    assert row["i"] == ri["path"] and row["j"] == rj["path"] and row["encounters"] == 1600


def test_same_size_j_and_further_centrals(tmp_path):
    lib = pp.read_library(_library(tmp_path))
    p = pp.PlanParams.for_scale("full")
    plan, notes = pp.build_plan(lib, p)
    base, _ = pp.build_plan(lib, pp.PlanParams.for_scale("full", fig3=False, n_shape_sizes=0, n_more_centrals=0,
                                                         j_ends=False))
    assert plan.iloc[:len(base)].reset_index(drop=True).equals(base)           # the old plan, then the new rows
    shape = plan[plan["section"] == "cluster-cluster-shape"]
    cen = plan[plan["section"] == "cluster-cluster"].drop_duplicates("i")
    for n, d in shape.groupby("n_j"):
        at_n = lib[(lib["n"] == n) & ~lib["path"].isin(set(cen["i"]))]
        assert set(d["sa_j"]) <= {at_n["sa"].min(), at_n["sa"].max()}         # the extremes of S.A. at one size
        assert set(d["role"]) <= {"rod-like", "round"}
    pairs = shape[shape["role"] == "round"].groupby("n_j").size()
    two = sorted(n for n, k in pairs.items() if k == 2)
    assert 2 < two[0] and two[-1] <= 20 and len(two) == 5                       # doublets have one S.A.
    # the paper's j range 2-20 covered: a doublet and a 20-sphere j where the j had none
    js_all = set(plan[plan["section"].str.startswith("cluster-cluster")]["n_j"])
    assert {2, 20} <= js_all and any("j-range ends" in t for t in notes)
    short = lib[lib["n"] != 20]
    plan2, notes2 = pp.build_plan(short, p)
    assert 19 in set(plan2[plan2["section"] == "cluster-cluster-shape"]["n_j"])
    assert any("no 20-sphere j in the library; the j-range end has 19" in t for t in notes2)
    more = plan[plan["section"] == "cluster-cluster-centrals"]
    assert set(more["role"]) == {"central-3", "central-4"} and len(more) == 16
    sa = sorted(set(more["sa_i"]) | set(cen["sa_i"]))
    assert len(sa) == 4 and set(more["n_i"]) <= set(range(6, 13))
    js = set(plan[plan["section"] == "cluster-cluster"]["j"])
    assert set(more["j"]) == js and not set(more["i"]) & (js | set(cen["i"]))
    assert not plan["pair_id"].duplicated().any()
    assert any("further centrals" in t for t in notes)


def test_report_accepts_the_allow_partial_it_recommends(tmp_path, capsys):
    """A demo map that is not complete is refused by the report builder with the --allow-partial hint, and
    the report builder accepts that flag (the map then labelled partial)."""
    inp = _paper_folder(tmp_path, rotation=True)
    demo = os.path.join(inp.work, "demo", "monomer__monomer.csv")
    df = pd.read_csv(demo)
    df.iloc[: len(df) // 2].to_csv(demo, index=False)                       # half the map: not what its sidecar says
    argv = ["--out", inp.out, "--work", inp.work, "--scale", "quick", "--library", inp.library]
    assert paper.main(argv) == 2
    err = capsys.readouterr().err
    assert "--allow-partial" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert paper.main(argv + ["--allow-partial"]) == 0
