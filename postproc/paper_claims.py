"""The paper's claims beside our numbers, for ``out/paper/report.md`` (postproc/paper.py collects the numbers).

Claims (``postproc.report.Claim``): the deflection exponent (the paper's y0^-2.7 beside the local slope of
its own set-up, a 5 (R_i + R_j) start, and the physical exponent -2 of a start far upstream, which is not
the paper's quantity and so gets no verdict), alpha falling with the mass ratio (Fig 5), the deflection
growing with it (Fig 6), Figs 7-8 in the paper's own descriptors per orbit (the range of omega_x/(gamma/2), the
time it stays slow, n1 aligned with the flow in the slow phase, its mean against gamma/2; the paper's mode,
flexible, first), alpha falling
with SA_j (Fig 9, per central, and at fixed size of j), the S.A._i x S.A._j interaction (no verdict with
fewer than four centrals), alpha falling with the anisotropy of i (rod-like vs round central), and the
correlation's signs.  Where the numbers disagree, the claim carries the reason we can give from the data
(the fit window and local slope, the scale, the library's realisation); where our quantity is not the
paper's (:class:`postproc.report.Basis`), the report builder gives no verdict.
"""
from __future__ import annotations

from typing import List

from .report import Basis, Claim, verdict

__all__ = ["PAPER_EXPONENT", "PAPER_FIG4B", "PAPER_MODE", "trend_claim", "claims", "rotation_claims",
           "difference_claim", "aligned_when_slow_claim", "mean_omega_claim", "fig4b_claims", "shape_claims"]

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
    out.extend(rotation_claims(n.get("rotation")))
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


#: the paper's mode: its aggregates are spheres held by bonds and springs, free to deform (our flexible mode)
PAPER_MODE = "flexible"
ROTATION_SOURCE = "rotation/rotation_summary.json"
#: the set-up of the paper's Figs 7-8 (and of ours in each mode): like with like in the flexible mode only
ROTATION_SETUP = {"flexible": "a rod-like 12-sphere and a round 6-sphere aggregate of bonded spheres in simple shear",
                  "rigid": "a rod-like 12-sphere and a round 6-sphere aggregate as rigid clumps in simple shear"}


def _orbit_spread(rot, label: str, mode: str, quantity: str):
    """The per-orbit spread {mean, lo, hi, n} of ``quantity`` for one aggregate and mode, its orbit unit
    and the aggregate's record (None, None, None when the summary lacks them)."""
    for a in (rot or {}).get("aggregates", []):
        if a.get("label") == label:
            m = (a.get("modes") or {}).get(mode) or {}
            sp = m.get(quantity)
            if isinstance(sp, dict) and sp.get("n"):
                return sp, m.get("orbit_unit", "orbit"), a
            return None, None, a
    return None, None, None


def _mode_words(mode: str) -> str:
    return f"{mode} mode" + (" (the paper's: bonded spheres)" if mode == PAPER_MODE else " (a rigid clump)")


def _orbit_claim(key, st, ours, low, high, n: int, unit: str, reason: str, mode: str, definition: str,
                 **kw) -> Claim:
    """A Figs 7-8 claim from per-orbit values: the interval their range, or, from fewer than two complete
    orbits (half orbits), none: one orbit shows no orbit-to-orbit spread, and a point interval would
    pass a deterministic run's single orbit for the quantity (the verdict is then 'cannot tell').
    Its bases (postproc.report.Basis): the paper's quantity ``definition`` over complete orbits, the
    paper's set-up (bonded spheres) beside the mode's: the rigid mode is another set-up, so its claims
    state 'cannot tell' (shown beside the paper's mode, no verdict)."""
    paper = Basis(definition, "complete orbits", ROTATION_SETUP[PAPER_MODE])
    ours_b = Basis(definition, "complete orbits", ROTATION_SETUP.get(mode, mode))
    if mode != PAPER_MODE:
        kw["verdict"] = "cannot tell"
        reason = "another set-up than the paper's bonded spheres (our flexible mode), no verdict; " + reason
    if n < 2:
        return Claim(key, st, ours=ours, reason=f"only {n} complete {unit}: no orbit-to-orbit spread, so no interval "
                                                f"(the quick scale runs two or more half orbits per mode, the full scale three orbits); {reason}",
                     source=ROTATION_SOURCE, paper_basis=paper, our_basis=ours_b, **kw)
    return Claim(key, st, ours=ours, low=low, high=high, reason=reason, source=ROTATION_SOURCE, paper_basis=paper,
                 our_basis=ours_b, **kw)


def _key(base: str, mode: str) -> str:
    return base if mode == PAPER_MODE else f"{base}-{mode}"


def _fmt(sp: dict, unit: str) -> str:
    return f"{sp['lo']:.3g}-{sp['hi']:.3g} over {sp['n']} {unit}{'s' if sp['n'] != 1 else ''}"


def difference_claim(rot, mode: str, quantity: str, base: str, statement: str) -> Claim:
    """Rod-like minus round of a per-orbit descriptor (postproc.rotation.orbit_stats), one mode: ours the
    difference of the orbit means, the interval from the orbit-to-orbit ranges [lo_rod - hi_round,
    hi_rod - lo_round] (deterministic runs: what varies is the orbit, never a point interval)."""
    key, st = _key(base, mode), f"{statement}, rod-like minus round, {_mode_words(mode)}"
    if not rot:
        return Claim(key, st, kind="positive", reason="not run (make rotation)")
    rod, unit, _ = _orbit_spread(rot, "rod-like", mode, quantity)
    rnd, unit_r, _ = _orbit_spread(rot, "round", mode, quantity)
    if rod is None or rnd is None:
        return Claim(key, st, kind="positive", reason=f"the rotation summary has no complete orbit of a rod-like "
                                                      f"and a round aggregate in {mode} mode (make rotation)",
                     source=ROTATION_SOURCE)
    d = rod["mean"] - rnd["mean"]
    return _orbit_claim(key, st, d, rod["lo"] - rnd["hi"], rod["hi"] - rnd["lo"], min(rod["n"], rnd["n"]), unit,
                        f"per complete {unit}: rod-like {_fmt(rod, unit)}, round {_fmt(rnd, unit_r)}; the interval "
                        f"spans the orbit-to-orbit ranges (deterministic runs)", mode, statement.split(": ")[-1]
                        + ", rod-like minus round", kind="positive")


def aligned_when_slow_claim(rot, mode: str) -> Claim:
    """Fig 7b: the rod-like aggregate's slow phase is its maximum alignment with the flow: mean |n1_z| while
    omega_x / (gamma/2) < 0.5 minus its mean over the orbit, per orbit (interval: the orbits' range)."""
    key = _key("fig7-aligned-when-slow", mode)
    st = ("the rod's slow phase is its maximum alignment with the flow (Fig 7b): mean |n1_z| while "
          f"omega_x/(gamma/2) < 0.5 minus its mean over the orbit, rod-like, {_mode_words(mode)}")
    if not rot:
        return Claim(key, st, kind="positive", reason="not run (make rotation)")
    sp, unit, _ = _orbit_spread(rot, "rod-like", mode, "aligned_when_slow")
    if sp is None:
        return Claim(key, st, kind="positive", reason=f"no complete orbit of the rod-like aggregate with a slow "
                                                      f"phase in {mode} mode", source=ROTATION_SOURCE)
    slow, _, _ = _orbit_spread(rot, "rod-like", mode, "n1z_slow")
    whole, _, _ = _orbit_spread(rot, "rod-like", mode, "n1z_mean")
    return _orbit_claim(key, st, sp["mean"], sp["lo"], sp["hi"], sp["n"], unit,
                        f"per complete {unit}: |n1_z| while slow {_fmt(slow, unit)}, over the whole {unit} "
                        f"{whole['lo']:.3g}-{whole['hi']:.3g}; the interval is the orbits' range (deterministic run)",
                        mode, "mean |n1_z| while omega_x/(gamma/2) < 0.5 minus its orbit mean, rod-like",
                        kind="positive")


def mean_omega_claim(rot, mode: str) -> Claim:
    """'omega_x fluctuates around gamma/2' (Figs 7a, 8a) for the rod-like aggregate: the mean of
    omega_x / (gamma/2) per orbit against the paper's 1 (interval: the orbits' range).  Jeffery's
    spheroid of the same aspect ratio r turns at 2r/(r^2 + 1) on average (Jeffery 1922): below 1 for
    any r != 1, so the statement holds for round aggregates only."""
    key = _key("fig7-8-mean-omega", mode)
    st = ("omega_x fluctuates around gamma/2 (Figs 7a, 8a): mean omega_x/(gamma/2) per orbit, rod-like, "
          f"{_mode_words(mode)}")
    if not rot:
        return Claim(key, st, paper_value=1.0, reason="not run (make rotation)")
    sp, unit, a = _orbit_spread(rot, "rod-like", mode, "omega_mean")
    if sp is None:
        return Claim(key, st, paper_value=1.0, reason=f"no complete orbit of the rod-like aggregate in {mode} mode",
                     source=ROTATION_SOURCE)
    m = (a.get("modes") or {}).get(mode) or {}
    jeff, r = m.get("jeffery_theory_omega_mean"), a.get("aspect_ratio")
    rnd, _, _ = _orbit_spread(rot, "round", mode, "omega_mean")
    why = (f"per complete {unit}: {_fmt(sp, unit)}"
           + (f"; the round aggregate {rnd['lo']:.3g}-{rnd['hi']:.3g}" if rnd else "")
           + (f"; Jeffery's spheroid of the same aspect ratio (r = {r:.2f}) gives 2r/(r^2+1) = {jeff:.3g} "
              "(Jeffery 1922)" if jeff is not None and r is not None else "")
           + ": an elongated aggregate turns slower than gamma/2 on average; the statement holds for round "
             "aggregates, not for elongated ones")
    return _orbit_claim(key, st, sp["mean"], sp["lo"], sp["hi"], sp["n"], unit, why, mode,
                        "mean omega_x/(gamma/2) per orbit, rod-like", paper_value=1.0)


def rotation_claims(rot) -> List[Claim]:
    """The claims of Figs 7-8 in like quantities: what the paper compares (the range of omega_x/(gamma/2),
    the time it stays slow, the alignment of n1 with the flow in the slow phase, its mean), per orbit,
    in the paper's mode (flexible) first, then rigid."""
    out = []
    for mode in (PAPER_MODE, "rigid"):
        out.append(difference_claim(rot, mode, "omega_range", "fig7-8-omega-range",
                                    "the rod's omega_x fluctuates with a much larger amplitude than the round "
                                    "one's (Figs 7a, 8a): range max - min of omega_x/(gamma/2) per orbit"))
        out.append(difference_claim(rot, mode, "slow_fraction", "fig7-8-slow-time",
                                    "the rod's rotation stays slow for a long time (Fig 7a): time fraction "
                                    "with omega_x/(gamma/2) < 0.5 per orbit"))
        out.append(aligned_when_slow_claim(rot, mode))
        out.append(mean_omega_claim(rot, mode))
    return out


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
