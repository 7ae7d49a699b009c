"""The report builder (postproc/report.py) with dummy figures, tables and claims."""
from __future__ import annotations

import json

import pandas as pd
import pytest

from postproc import report as rp


def _claims():
    return [
        rp.Claim("mono-alpha", "monomer-monomer alpha (sec 3.1)", paper_value=0.28, ours=0.2758, low=0.25, high=0.30),
        rp.Claim("fig4b-exponent", "deflection decays as y0^-2.7 (Fig 4b)", paper_value=-2.7, ours=-0.6, low=-0.7,
                 high=-0.5, reason="the paper's fit is over x0 = 0 runs far from i; ours is over the grid's misses",
                 source="out/paper/fig4b.png"),
        rp.Claim("fig5-trend", "alpha_i1 falls with the mass ratio (Fig 5)", kind="negative", ours=-0.4, low=-0.6,
                 high=-0.2),
        rp.Claim("fig9-trend", "alpha falls with SA_j (Fig 9)", kind="negative", ours=-0.1, low=-0.3, high=0.1),
        rp.Claim("sa-rod", "rod SA = 3.33", paper_value=3.33, ours=3.3, low=1.0, high=9.0, max_width=1.0),
        rp.Claim("not-run", "something we did not compute", paper_value=1.0),
    ]


def test_verdicts_from_the_numbers():
    v = {c.key: rp.verdict(c) for c in _claims()}
    assert v == {"mono-alpha": "agree", "fig4b-exponent": "disagree", "fig5-trend": "agree",
                 "fig9-trend": "cannot tell", "sa-rod": "cannot tell", "not-run": "cannot tell"}
    assert rp.verdict(rp.Claim("up", "x", kind="positive", ours=-1, low=-2, high=-0.5)) == "disagree"


def test_report_has_every_claim_figure_and_table(tmp_path):
    fig = tmp_path / "figs" / "fig3.png"
    fig.parent.mkdir()
    fig.write_bytes(b"\x89PNG dummy")
    csv = tmp_path / "alpha_table.csv"
    pd.DataFrame({"pair_id": ["a__b"], "alpha": [0.123456789]}).to_csv(csv, index=False)
    out = tmp_path / "paper" / "report.md"
    rp.build_report(str(out), "Reproduction", _claims(), [rp.Figure(str(fig), "collision map (Fig 3)")],
                    [rp.Table("alpha table", str(csv)), rp.Table("inline", pd.DataFrame({"x": [1.5]}), note="a note")],
                    scale="full", run_info={"wall time": "3 h", "machine": "2 cores"})
    text = out.read_text()
    for c in _claims():
        assert f"**{c.key}**" in text
    assert "**disagree** | the paper's fit is over x0 = 0 runs" in text
    assert "![Figure 1](../figs/fig3.png)" in text and "collision map (Fig 3)" in text
    assert "| a__b | 0.1235 |" in text and "File: `../alpha_table.csv`" in text and "a note" in text
    assert "| wall time | 3 h |" in text and "SCALE=" not in text
    side = json.loads((tmp_path / "paper" / "report.md.json").read_text())
    assert [c["verdict"] for c in side["claims"]] == ["agree", "disagree", "agree", "cannot tell", "cannot tell",
                                                      "cannot tell"]
    assert side["figures"][0]["exists"] and side["scale"] == "full"


def test_quick_scale_is_labelled_everywhere(tmp_path):
    fig = tmp_path / "f.png"
    fig.write_bytes(b"x")
    text = rp.render("R", _claims()[:1], [rp.Figure(str(fig), "cap")], [rp.Table("t", pd.DataFrame({"x": [1]}))],
                     scale="quick", report_dir=str(tmp_path))
    assert "(SCALE=quick" in text.splitlines()[0]
    assert "**quick run.**" in text and "### t (quick)" in text and "*Figure 1 (quick).*" in text


def test_refusals(tmp_path):
    with pytest.raises(ValueError, match="needs a reason"):
        rp.render("R", [rp.Claim("x", "s", paper_value=1.0, ours=2.0, low=1.5, high=2.5)])
    with pytest.raises(ValueError, match="contradicts the numbers"):
        rp.render("R", [rp.Claim("x", "s", paper_value=1.0, ours=2.0, low=1.5, high=2.5, verdict="agree")])
    with pytest.raises(FileNotFoundError, match="nope.png"):
        rp.render("R", [], [rp.Figure(str(tmp_path / "nope.png"), "c")])
    text = rp.render("R", [], [rp.Figure(str(tmp_path / "nope.png"), "c")], allow_missing=True,
                     report_dir=str(tmp_path))
    assert "**Figure 1 MISSING** (`nope.png`)" in text
    with pytest.raises(ValueError, match="needs the paper's value"):
        rp.Claim("x", "s")
    with pytest.raises(ValueError, match="reversed"):
        rp.Claim("x", "s", paper_value=1, low=2, high=1)
    with pytest.raises(ValueError, match="kind must be"):
        rp.Claim("x", "s", kind="up")
    # a stated 'cannot tell' where the numbers are too coarse, with our judgement, is allowed
    c = rp.Claim("x", "s", paper_value=1.0, low=0.0, high=5.0, max_width=1.0, verdict="cannot tell")
    assert "**cannot tell**" in rp.render("R", [c])


def test_unlike_quantities_get_no_verdict():
    paper = rp.Basis(definition="power-law exponent", window="y0 in [3, 6]", setup="start 5 R upstream")
    ours = rp.Basis(definition="power-law exponent", window="y0 in [1, 6]", setup="start 5 R upstream")
    assert rp.unlike(paper, paper) == [] and rp.unlike(paper, None) == []
    assert rp.unlike(paper, ours) == ["window: the paper's 'y0 in [3, 6]', ours 'y0 in [1, 6]'"]
    assert rp.unlike(paper, rp.Basis(window="y0 in [1, 6]")) == rp.unlike(paper, ours)   # unstated: not compared
    # a disagreement between unlike quantities is refused, even with a reason; so is an agreement
    for ours_v, why in ((-2.28, "the fit window differs"), (-2.7, "")):
        c = rp.Claim("x", "s", paper_value=-2.7, ours=ours_v, low=ours_v - 0.1, high=ours_v + 0.1, reason=why,
                     paper_basis=paper, our_basis=ours)
        with pytest.raises(ValueError, match="unlike quantities .*window"):
            rp.render("R", [c])
    # like with like: the verdict from the numbers
    like = rp.Claim("x", "s", paper_value=-2.7, ours=-2.75, low=-2.9, high=-2.6, paper_basis=paper, our_basis=paper)
    assert "**agree**" in rp.render("R", [like])
    # unlike, stated 'cannot tell' with its reason: allowed, and the report names the difference
    c = rp.Claim("x", "s", paper_value=-2.7, ours=-2.28, low=-2.4, high=-2.1, verdict="cannot tell",
                 reason="our window is wider", paper_basis=paper, our_basis=ours)
    text = rp.render("R", [c])
    assert "**cannot tell**" in text and "unlike quantities, no verdict: window" in text
    with pytest.raises(ValueError, match="unlike quantities"):
        rp.render("R", [rp.Claim("x", "s", paper_value=-2.7, low=-3.0, high=-2.0, verdict="cannot tell",
                                 paper_basis=paper, our_basis=ours)])        # no reason
