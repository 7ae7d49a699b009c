"""The report's referee sections (postproc/paper_sections.py, postproc/shape_size.py): Fig 9's size and shape
separated on synthetic alpha tables with a known law, the S.A._i x S.A._j interaction (not established with
two centrals whatever its statistic; found with four), the monomer-monomer alpha taken once (the best
converged), and Fig 3 of the paper's pair from the plan's fig3 row."""
from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest

from postproc import paper as paper
from postproc import paper_sections as sections
from postproc import shape_size as ss
from test_paper_campaign import _map, _paper_folder


def _cc(centrals, b_n=-0.3, b_s=-0.25, b_ij=0.0, seed=1, noise=0.0):
    """Cluster-cluster rows with logit alpha = -1 + b_n ln n_j + b_s S.A._j + b_ij (S.A._i - 2) S.A._j (+ noise)."""
    rng = np.random.default_rng(seed)
    rows = []
    for k, (n_i, sa_i) in enumerate(centrals):
        for n_j in (3, 5, 7, 11, 18):
            for sa_j in (1.4, 2.5, 3.8):
                eta = -1 + b_n * np.log(n_j) + b_s * sa_j + b_ij * (sa_i - 2) * sa_j + noise * rng.normal()
                a = 1 / (1 + np.exp(-eta))
                rows.append({"pair_id": f"c{k}_{n_j}_{sa_j}", "file_i": f"c{k}.csv", "role": f"c{k}", "n_i": n_i,
                             "n_j": n_j, "sa_i": sa_i, "sa_j": sa_j, "alpha": a, "alpha_lo": a * 0.95,
                             "alpha_hi": a * 1.05, "level": 0.95, "encounters": 1600})
    return pd.DataFrame(rows)


def test_shape_and_size_are_separated():
    cc = _cc([(12, 3.7), (6, 1.4)])
    fit = ss.shape_size_fit(cc)
    assert fit["sa_j_partial"]["coef"] == pytest.approx(-0.25, abs=1e-9)
    assert fit["ln_n_j"]["coef"] == pytest.approx(-0.3, abs=1e-9)
    lo, hi = fit["sa_j_partial"]["low"], fit["sa_j_partial"]["high"]
    assert lo < -0.25 < hi and fit["distinct_n_j_with_two_sa_j"] == 5
    # confounded: j's S.A. grows as its size falls; the marginal slope takes size for shape, the partial does not
    conf = cc[((cc["n_j"] == 18) & (cc["sa_j"] == 1.4)) | ((cc["n_j"] == 7) & (cc["sa_j"] == 2.5)) |
              ((cc["n_j"] == 3) & (cc["sa_j"] == 3.8)) | ((cc["n_j"] == 5) & (cc["sa_j"] == 2.5))]
    c2 = ss.shape_size_fit(conf)
    assert c2["sa_j_partial"]["coef"] == pytest.approx(-0.25, abs=1e-6)
    assert abs(c2["sa_j_marginal"]["coef"] - (-0.25)) > 0.05
    assert ss.weighted_logit_fit(cc.assign(alpha=0.0), {"x": cc["sa_j"]})["coef"] is None


def test_interaction_needs_four_centrals():
    two = ss.interaction_fit(_cc([(12, 3.7), (6, 1.4)], b_ij=-0.2))
    assert two["n_centrals"] == 2 and not two["established"] and "at least 4 centrals" in two["why"]
    assert two["coef"] == pytest.approx(-0.2, abs=1e-6)            # the statistic is there, the claim is not
    four = ss.interaction_fit(_cc([(12, 3.7), (6, 1.4), (8, 2.2), (9, 3.0)], b_ij=-0.2, noise=0.02))
    assert four["n_centrals"] == 4 and four["established"] and four["t"] < -3
    assert four["low"] < -0.2 < four["high"]
    none = ss.interaction_fit(_cc([(12, 3.7), (6, 1.4), (8, 2.2), (9, 3.0)], b_ij=0.0, noise=0.02))
    assert not none["established"] and none["low"] < 0 < none["high"]


def test_monomer_alpha_once_the_best_converged(tmp_path):
    inp = _paper_folder(tmp_path, rotation=True)
    # a limiting-trajectory estimate beside the grid and the table's: the narrowest interval wins
    d = os.path.join(inp.work, "sphere_alpha")
    os.makedirs(d)
    pd.DataFrame([{"pair_id": "monomer__monomer", "i": "monomer", "j": "monomer", "alpha": 0.61, "alpha_lo": 0.6,
                   "alpha_hi": 0.62, "encounters": 40, "method": "limiting trajectory"}]).to_csv(
        os.path.join(d, "monomer__monomer.csv"), index=False)
    pd.DataFrame([{"rho": 1.0}]).to_csv(os.path.join(d, "monomer__monomer.boundary.csv"), index=False)
    # a wider one beside it (as another helper's CSV in the paper folder) is listed, not used
    pd.DataFrame([{"alpha": 0.3, "low": 0.1, "high": 0.5}]).to_csv(os.path.join(inp.out, "monomer_alpha_x.csv"),
                                                                  index=False)
    text = open(paper.write_report(inp)).read()
    line = next(ln for ln in text.splitlines() if ln.startswith("| monomer-monomer alpha |"))
    assert "0.6100 [0.6000, 0.6200] (limiting trajectory" in line
    rows = text[text.index("### Methods: the monomer-monomer alpha"):].split("\n\n")[1]
    assert rows.count("| yes |") == 1 and rows.count("no (methods only)") == 3 and "monomer_alpha_x" in rows
    table = text[text.index("### alpha table"):].split("\n\n")[1]
    mm = next(ln for ln in table.splitlines() if ln.startswith("| mm |"))
    assert "| 0.61 | 0.6 | 0.62 |" in mm and "limiting trajectory" in mm     # the alpha table and Fig 5 take it
    assert sections.best_monomer([]) is None


def test_fig3_of_the_papers_pair(tmp_path):
    inp = _paper_folder(tmp_path, rotation=False)
    plan_csv = os.path.join(inp.work, "plan", "plan.csv")
    plan = pd.read_csv(plan_csv)
    plan.loc[len(plan)] = {"pair_id": "p65", "section": "fig3", "role": "paper's pair", "estimator": "grid",
                           "rule": "r", "est_cpu_s": 1.0}
    plan.to_csv(plan_csv, index=False)
    text = open(paper.write_report(inp)).read()
    assert "| 2 Fig 3 (the paper's pair) | not run | p65 planned, its map not in the alpha table" in text
    from postproc import alpha_table as at
    maps = sorted(os.path.join(inp.work, f) for f in os.listdir(inp.work) if f.endswith(".csv"))
    maps.append(_map(inp.work, "rod:6", "rod:5", "p65", 0.5, 6, 5))
    at.write_table(os.path.join(inp.out, "alpha_table.csv"), at.build_table(maps, n_boot=50))
    text = open(paper.write_report(inp)).read()
    assert "| 2 Fig 3 (the paper's pair) | ran |" in text and "](figures/fig3_paper_pair_map.png)" in text
    assert "paper 1.7" in text and os.path.exists(os.path.join(inp.out, "figures", "fig3_paper_pair_map.png"))
