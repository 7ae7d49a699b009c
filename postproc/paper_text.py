"""The prose of ``out/paper/report.md``: figure captions, table notes and the introduction
(postproc/paper.py fills in the numbers and paths; ``{name}`` fields are ``str.format`` fields)."""
from __future__ import annotations

__all__ = ["TITLE", "INTRO", "DEMO_CAPTIONS", "ROTATION_CAPTION", "SETUP_CAPTION", "FIG5_CAPTION", "FIG6_CAPTION",
           "FIG9_CAPTION", "ALPHA_TABLE_NOTE", "COST_NOTE", "VERSUS_TITLE", "VERSUS_NOTE", "CORRELATION_TITLE",
           "CORRELATION_NOTE"]

TITLE = "The paper's results beside ours"
INTRO = ("Frungieri & Vanni's aggregate results reproduced with this code: each claim of the paper beside our "
         "number and its 95 % interval (verdicts from the numbers: postproc/report.py). Methods: "
         "docs/paper_results.md.")

#: the demo's figures (postproc.figures: DEMO/figures/monomer__monomer_<suffix>.png) and their captions
DEMO_CAPTIONS = (("map", "The demo's monomer-monomer collision map (omega per node, Smoluchowski circle; the "
                         "paper's Fig 3 pair: its own figure)"),
                 ("trajectories", "Fig 4a: trajectories of the monomer j relative to i released at x0 = 0 for several "
                                  "y0 (missed runs), y/a against z/a"),
                 ("deflection", "Fig 4b: deflection max(y) - y0 of x0 = 0 runs vs y0, fit window and local slope"))
#: the rotation figures' captions by panel (Fig 7: the rod-like aggregate, Fig 8: the round one;
#: postproc.rotation_figures names them fig<no><panel>_...png)
ROTATION_CAPTION = {
    "a": ("Fig {no}a: {label} aggregate ({n} spheres, S.A. {sa:.2f}): omega_x/(gamma/2) against the strain, rigid and "
          "flexible (the paper's mode) overlaid; dotted: a sphere's omega_x = gamma/2; dash-dotted: the slow threshold "
          "0.5; dashed: Jeffery's spheroid of the same aspect ratio from the same start"),
    "b": ("Fig {no}b: {label} aggregate ({n} spheres, S.A. {sa:.2f}): n1_z, the flow component of the longest "
          "principal axis, against the strain, rigid and flexible; shaded: within 20 deg of the flow; dashed: "
          "Jeffery's spheroid"),
    "c": ("Fig {no}c: the {label} aggregate ({n} spheres, S.A. {sa:.2f}) as its runs start: n1 (dashed) in the shear "
          "plane at the start angle to the flow z; x vorticity, y gradient, lengths in units of a"),
}
ROTATION_TABLE_NOTE = ("Per complete orbit (n1_z zero crossings one orbit apart; half orbits when a run holds no "
                       "complete orbit): lo-hi is the range over the orbits, not a sampling interval (deterministic "
                       "runs). omega = omega_x/(gamma/2); slow: omega < 0.5; the Jeffery rows: the spheroid of the "
                       "same aspect ratio in the shear plane (Jeffery 1922), mean 2r/(r^2+1). The paper's aggregates "
                       "are bonded spheres: the flexible mode. From {path} (scale {scale}).")
__all__ += ["ROTATION_TABLE_NOTE"]
SETUP_CAPTION = "Fig 2: the encounter set-up of a pair (start plane, grid, aggregates)"
FIG5_CAPTION = ("Fig 5: alpha_{i,1} of aggregates vs a monomer against the mass ratio, 95 % intervals, colour "
                "S.A._i (morphology scatter), weighted trend in ln(mass ratio)")
FIG6_CAPTION = ("Fig 6: mean ± SD of the monomer's max(y) - y0 (units of a) over missed encounters against the "
                "mass ratio")
FIG9_CAPTION = ("Fig 9: alpha against S.A._j for each central aggregate (rod-like, round), 95 % intervals, n_j beside "
                "each point (size and shape separated: the table of that name)")

ALPHA_TABLE_NOTE = "Every column (files, R_out, brackets, model hash): `{table}` (+ .json)."
COST_NOTE = ("estimator: the plan's rule per pair (engines/studies/paper_plan.py); cpu_s: the sum of the encounters' "
             "wall times (one core each). floor_lo..floor_hi (grid maps): the encounters ANY estimator that "
             "stratifies the start point and draws the orientations at random needs for the grid's interval width, "
             "even with perfect allocation (postproc.estimator.sampling_floor: the orientation variance at each "
             "node; two estimates that bracket it on synthetic maps). Above encounters / 3 the budget of 'a third "
             "of the grid' is out of reach for such an estimator.")
VERSUS_TITLE = "Section 6: the adaptive estimator beside the grid, same pair and model"
VERSUS_NOTE = ("agree: the two 95 % intervals overlap; encounters_ratio: adaptive / grid; half_width_ratio: adaptive "
               "/ grid (<= 1: the grid's width reached). Rows of aggregate pairs come from make paper-check (a "
               "third of the grid's encounters): there the width is not reached, as the floor columns above say it "
               "cannot be by an estimator that draws orientations at random; so aggregate pairs take the grid (the "
               "plan's rule; docs/paper_results.md).")
CORRELATION_TITLE = "Correlation logit alpha = b0 + b1 ln q + b2 (s_i + s_j) + b3 s_i s_j"
CORRELATION_NOTE = ("{note}. Fitted on mass ratio {q_lo:.3g}..{q_hi:.3g}, S.A. {sa_lo:.3g}..{sa_hi:.3g} "
                    "({n_pairs} pairs, chi2/dof {chi2_dof:.3g}, rms residual {rms:.3g}); it does not hold outside "
                    "that box. {notes} File: `{path}`.")
