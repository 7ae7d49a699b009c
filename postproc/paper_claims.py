"""The paper's claims beside our numbers, for ``out/paper/report.md`` (postproc/paper.py collects the numbers).

Claims (``postproc.report.Claim``): the deflection exponent (paper y0^-2.7), alpha falling with
the mass ratio (Fig 5), the deflection growing with it (Fig 6), elongated aggregates aligned with
the flow for longer (Figs 7-8), alpha falling with SA_j (Fig 9, per central) and with the
anisotropy of i (rod-like vs round central), and the correlation's signs.  Where the numbers
disagree, the claim carries the reason we can give from the data (the fit window and local slope,
the scale, the library's realisation).
"""
from __future__ import annotations

from typing import List

from .report import Claim, verdict

__all__ = ["PAPER_EXPONENT", "trend_claim", "claims", "alignment_claim"]

PAPER_EXPONENT = -2.7


def trend_claim(key, statement, kind, trend, source, why_disagree) -> Claim:
    if not trend or trend.get("slope") is None:
        return Claim(key, statement, kind=kind, reason=(trend or {}).get("note", "not run"), source=source)
    t = Claim(key, statement, kind=kind, ours=trend["slope"], low=trend["low"], high=trend["high"], source=source)
    note = why_disagree if verdict(t) == "disagree" else (f"{trend['n']} points" + (
        f", chi2/dof {trend['chi2_dof']:.3g}" if trend.get("chi2_dof") is not None else ""))
    return Claim(key, statement, kind=kind, ours=trend["slope"], low=trend["low"], high=trend["high"],
                 reason=note, source=source)


def claims(numbers: dict, scale: str, library_note: str = "") -> List[Claim]:
    """The paper's claims beside our numbers (module doc); ``numbers``: what postproc.paper collected
    (keys fig4b, fig5, fig6, fig9, anisotropy, rotation, correlation; each optional)."""
    n = numbers
    coarse = (f"at {scale} scale (coarse grids, few pairs) the sign may change at full scale; " if scale != "full"
              else "")
    out = []
    f4 = (n.get("fig4b") or {}).get("fit")
    if f4:
        slopes = (n.get("fig4b") or {}).get("local_slope") or []
        far = slopes[-1] if slopes else None
        why = "no local slope"
        if far:
            close = abs(far["slope"] - PAPER_EXPONENT) <= 0.3
            why = (f"one power law does not describe our deflection: the local slope changes with y0 (at y0 = "
                   f"{far['y0']:.3g}: {far['slope']:.2f}), so the exponent depends on the fit window "
                   f"[{f4['y0_min']:.3g}, {f4['y0_max']:.3g}]; " +
                   ("the paper's -2.7 is within 0.3 of our far-field local slope" if close else
                    "our far-field local slope differs from -2.7 as well"))
        half = 1.96 * f4["exponent_se"]
        out.append(Claim("fig4b-exponent", "the monomer's deflection decays as y0^-2.7 (Fig 4b, x0 = 0 runs)",
                         paper_value=PAPER_EXPONENT, ours=f4["exponent"], low=f4["exponent"] - half,
                         high=f4["exponent"] + half, reason=why, source="demo figures/*_deflection.csv.json"))
    else:
        out.append(Claim("fig4b-exponent", "the monomer's deflection decays as y0^-2.7 (Fig 4b)",
                         paper_value=PAPER_EXPONENT, reason="not run (no x0 = 0 runs in the demo)"))
    out.append(trend_claim("fig5-mass-ratio", "alpha_{i,1} falls with the mass ratio (Fig 5): slope in ln q",
                            "negative", n.get("fig5"), "figures/fig5_alpha_vs_mass_ratio.png.json",
                            coarse + "our particle-cluster alphas do not fall with the mass ratio " + library_note))
    out.append(trend_claim("fig6-deflection", "a larger aggregate deflects the monomer more (Fig 6): slope of "
                            "the mean max(y) - y0 in ln q", "positive", n.get("fig6"),
                            "figures/fig6_deflection_vs_mass_ratio.png.json",
                            coarse + "the mean over missed runs mixes start points: with R_out growing the grid "
                                     "(in units of R_i + R_j) moves outwards " + library_note))
    rot = n.get("rotation")
    out.append(alignment_claim(rot))
    out.append(alignment_claim(rot, "flexible"))
    for role, t in sorted((n.get("fig9") or {}).items()):
        out.append(trend_claim(f"fig9-{role}", f"alpha falls with S.A._j (Fig 9), central i {role}: slope in S.A._j",
                                "negative", t, "figures/fig9_alpha_vs_sa_j.png.json",
                                coarse + "S.A._j and the size of j vary together in our selection " + library_note))
    an = n.get("anisotropy")
    if an and an.get("difference") is not None:
        out.append(trend_claim("fig9-anisotropy-i", "an elongated i aggregates less than a compact one with the "
                                "same j (Fig 9): mean alpha(rod-like i) - alpha(round i)", "negative",
                                {"slope": an["difference"], "low": an["low"], "high": an["high"], "n": an["n"]},
                                "figures/fig9_alpha_vs_sa_j.png.json",
                                coarse + "the rod-like central is larger (12 vs 6 spheres): its larger R_out "
                                         "changes the mass ratio too " + library_note))
    corr = (n.get("correlation") or (None, ""))[0]
    if corr is not None:
        for term, what in (("ln_q", "alpha falls with the mass ratio (correlation b1 < 0)"),
                           ("sa_sum", "alpha falls with the anisotropy of either aggregate (correlation b2 < 0)")):
            if term in corr.terms:
                k = 1 + corr.terms.index(term)
                b, s = corr.coef[k], corr.stderr[k]
                out.append(trend_claim(f"corr-{term}", what, "negative",
                                        {"slope": b, "low": b - 1.96 * s, "high": b + 1.96 * s, "n": corr.n_pairs},
                                        "correlation.json", coarse + "see the Fig 5 / Fig 9 rows " + library_note))
    return out


def alignment_claim(rot, mode: str = "rigid") -> Claim:
    """Figs 7-8: rod-like minus round fraction of the orbit within 20 deg of the flow, in one mode (rigid:
    key fig7-8-alignment; flexible: fig7-8-alignment-flexible, the paper's bonded aggregates)."""
    key = "fig7-8-alignment" + ("" if mode == "rigid" else f"-{mode}")
    st = ("an elongated aggregate spends more of its Jeffery orbit aligned with the flow "
          f"(Figs 7-8): fraction within 20 deg, rod-like minus round, {mode} mode")
    if not rot:
        return Claim(key, st, kind="positive", reason="not run (make rotation)")
    frac = {a.get("label"): ((a.get("modes") or {}).get(mode) or {}).get("frac_within_20deg")
            for a in rot.get("aggregates", [])}
    if frac.get("rod-like") is None or frac.get("round") is None:
        return Claim(key, st, kind="positive",
                     reason=f"the rotation summary lacks a rod-like or a round aggregate in {mode} mode")
    d = float(frac["rod-like"]) - float(frac["round"])
    return Claim(key, st, kind="positive", ours=d, low=d, high=d,
                 reason=("deterministic runs (no sampling interval): " + (
                     "" if d > 0 else "our rod-like aggregate is not more aligned than the round one; its S.A. "
                                      "and shape differ from the paper's")),
                 source="rotation/rotation_summary.json")
