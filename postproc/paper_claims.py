"""The paper's claims beside our numbers, for ``out/paper/report.md`` (postproc/paper.py collects the numbers).

Claims (``postproc.report.Claim``): the deflection exponent (the paper's y0^-2.7 beside the local slope of
its own set-up, a 5 (R_i + R_j) start, and the physical exponent -2 of a start far upstream, which is not
the paper's quantity and so gets no verdict), alpha falling with the mass ratio (Fig 5), the deflection
growing with it (Fig 6), elongated aggregates aligned with the flow for longer (Figs 7-8), alpha falling
with SA_j (Fig 9, per central, and at fixed size of j), the S.A._i x S.A._j interaction (no verdict with
fewer than four centrals), alpha falling with the anisotropy of i (rod-like vs round central), and the
correlation's signs.  Where the numbers disagree, the claim carries the reason we can give from the data
(the fit window and local slope, the scale, the library's realisation); where our quantity is not the
paper's (:class:`postproc.report.Basis`), the report builder gives no verdict.
"""
from __future__ import annotations

from typing import List

from .report import Basis, Claim, verdict

__all__ = ["PAPER_EXPONENT", "PAPER_FIG4B", "trend_claim", "claims", "alignment_claim", "fig4b_claims", "shape_claims"]

PAPER_EXPONENT = -2.7
#: what the paper's -2.7 measures (its Fig 4b: missed monomers released at x0 = 0, 5 (R_i + R_j) upstream;
#: its y0 window is not stated, so it is not compared)
PAPER_FIG4B = Basis(definition="decay exponent of max(y) - y0 against y0 (x0 = 0, missed runs)",
                    setup="start 5 (R_i + R_j) upstream")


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
    (keys fig4b, fig4b_start, fig5, fig6, fig9, anisotropy, shape_size, rotation, correlation; each
    optional)."""
    n = numbers
    coarse = (f"at {scale} scale (coarse grids, few pairs) the sign may change at full scale; " if scale != "full"
              else "")
    out = fig4b_claims(n)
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
    out += shape_claims(n.get("shape_size"), coarse)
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


def fig4b_claims(n: dict) -> List[Claim]:
    """Fig 4b: the paper's -2.7 beside the local slope of the same set-up (a 5 (R_i + R_j) start, far-field
    two-sphere motion, postproc/start_distance.py) over the far end of our x0 = 0 runs, with the demo's own
    runs in the note; and the physical exponent (a start far upstream: -2), which is not the paper's
    quantity (another set-up) and so gets no verdict."""
    st = n.get("fig4b_start")
    demo = n.get("fig4b") or {}
    slopes = demo.get("local_slope") or []
    far = slopes[-1] if slopes else None
    key, statement = "fig4b-exponent", "the monomer's deflection decays as y0^-2.7 (Fig 4b, x0 = 0, 5 R start)"
    if not st:
        return [Claim(key, statement, paper_value=PAPER_EXPONENT, reason="not run (no start-distance study)")]
    five, inf = st["per_start"][f"{min(st['starts_R']):g}"], st["per_start"][f"{max(st['starts_R']):g}"]
    w = st["window"]
    ours = Basis(definition=PAPER_FIG4B.definition, window=f"y0 in [{w[0]:g}, {w[1]:g}] (R_i + R_j)",
                 setup=PAPER_FIG4B.setup)
    note = (f"ours: the slope between y0 = {w[0]:g} and {w[1]:g} (at {five['y0_mid']:.3g}); interval: the range of "
            "the local slope over that window (it varies along y0; no sampling interval); far-field two-sphere "
            "motion from 5 (R_i + R_j) upstream" +
            (f"; our full-SD x0 = 0 runs (same set-up): {far['slope']:.2f} at y0 = {far['y0']:.3g}" if far else "") +
            ". The paper's -2.7 is what a 5 R start gives over its window")
    like = Claim(key, statement, paper_value=PAPER_EXPONENT, ours=five["secant_slope"],
                 low=five["slope_min"], high=five["slope_max"], reason=note,
                 source="figures/fig4b_start_distance.png.json", paper_basis=PAPER_FIG4B, our_basis=ours)
    if verdict(like) == "disagree":
        like = Claim(key, statement, paper_value=PAPER_EXPONENT, ours=five["secant_slope"],
                     low=five["slope_min"], high=five["slope_max"],
                     reason=note.replace(". The paper's -2.7 is what", ". The paper's -2.7 is not what"),
                     source=like.source, paper_basis=PAPER_FIG4B, our_basis=ours)
    phys = Basis(definition=PAPER_FIG4B.definition, window=ours.window,
                 setup=f"start {max(st['starts_R']):g} (R_i + R_j) upstream (the limit of a start far upstream)")
    physical = Claim("fig4b-physical-exponent", "the deflection of a monomer pair decays as y0^-2.7 (as a law of "
                     "the pair, independent of where the run starts)", paper_value=PAPER_EXPONENT,
                     ours=inf["secant_slope"], low=inf["slope_min"], high=inf["slope_max"],
                     verdict="cannot tell",
                     reason=f"the physical exponent is -2 (the far-field asymptote {st['asymptote']}; from "
                            f"{max(st['starts_R']):g} R upstream the local slope is {inf['slope_at_window_end']:.2f} "
                            f"at y0 = {inf['y0_at_window_end']:.3g}); the paper's -2.7 belongs to its 5 R start",
                     source="figures/fig4b_start_distance.png.json", paper_basis=PAPER_FIG4B, our_basis=phys)
    return [like, physical]


def shape_claims(sh, coarse: str = "") -> List[Claim]:
    """Fig 9 with size and shape separated (postproc/shape_size.py): alpha falls with S.A._j at fixed n_j,
    and the S.A._i x S.A._j interaction ("magnified when both are rod-shaped"), which needs at least four
    central aggregates: with fewer our set-up is not the one that can show it (no verdict)."""
    if not sh:
        return []
    part, inter = sh["shape"]["sa_j_partial"], sh["interaction"]
    out = []
    st = "alpha falls with S.A._j at fixed size of j (Fig 9): partial logit slope in S.A._j at fixed ln n_j"
    if part.get("coef") is None:
        out.append(Claim("fig9-shape-at-fixed-size", st, kind="negative", reason=part.get("note", "no fit")))
    else:
        t = {"slope": part["coef"], "low": part["low"], "high": part["high"], "n": part["n"],
             "chi2_dof": sh["shape"].get("chi2_dof")}
        c = trend_claim("fig9-shape-at-fixed-size", st, "negative", t, "shape_size.json",
                        coarse + "at fixed n_j our alpha does not fall with S.A._j")
        extra = (f"; sizes of j with two or more S.A._j: {sh['shape']['distinct_n_j_with_two_sa_j']} (the rest of "
                 "the separation rests on the model's form)")
        out.append(Claim(c.key, c.statement, kind=c.kind, ours=c.ours, low=c.low, high=c.high,
                         reason=c.reason + extra, source=c.source))
    st = ("the reduction of alpha is magnified when both aggregates are rod-shaped (S.A._i x S.A._j interaction "
          "b_ij < 0 in logit alpha = b0 + b_q ln q + b_i S.A._i + b_j S.A._j + b_ij S.A._i S.A._j)")
    paper = Basis(setup="central aggregates spanning S.A._i")
    enough = inter.get("n_centrals", 0) >= 4
    ours = Basis(setup="central aggregates spanning S.A._i" if enough else f"{inter.get('n_centrals', 0)} central "
                 "aggregates")
    stat = ("" if inter.get("coef") is None else
            f"b_ij = {inter['coef']:.3g} [{inter['low']:.3g}, {inter['high']:.3g}], t = {inter['t']:.2f}, "
            f"p = {inter['p']:.2g}; ")
    kw = dict(ours=inter.get("coef"), low=inter.get("low"), high=inter.get("high"), paper_basis=paper,
              our_basis=ours, source="shape_size.json")
    if enough:
        out.append(Claim("interaction-sa-i-sa-j", st, kind="negative", reason=stat + inter["why"], **kw))
    else:
        out.append(Claim("interaction-sa-i-sa-j", st, kind="negative", verdict="cannot tell",
                         reason=stat + "not established: " + inter["why"], **kw))
    return out
