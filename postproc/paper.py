"""``out/paper/report.md``: the paper's results beside ours, from what ``make paper`` ran.

Reads (every input optional: a section that did not run is reported as "not run", never an error):

* the demo (``DEMO/monomer__monomer.csv``, ``DEMO/figures/``): Figs 3-4, the monomer alpha and the
  Fig 4b fit of x0 = 0 runs (``*_deflection.csv.json``);
* the rotation runs (``rotation_summary.json`` of ``make rotation``): Figs 7-8 (panels a-c), the
  periods and the paper's descriptors per orbit (postproc.rotation.orbit_stats) beside Jeffery's spheroid;
* the set-up picture (PNGs of ``make setup-figure``): Fig 2;
* the campaign plan (``plan/plan.csv``), the alpha table (``alpha_table.csv`` of
  ``postproc.alpha_table``) and the collision-map CSVs: Figs 5, 6, 9 (``postproc.paper_figures``),
  the correlation, the measured cost per pair;
* the library (``summary.csv``): the R_out(n) law of the population balance (``postproc.pbe``: the
  sectional solution's mean sizes against gamma t with alpha = 1 and with alpha from the table, its
  mass balance, gel time and extrapolation, beside the Monte Carlo of the same kernel).

The paper's claims beside these numbers: ``postproc.paper_claims``; the report's prose (captions,
notes): ``postproc.paper_text``; the Markdown and its verdicts: ``postproc.report``.

Command line (``make paper`` runs it last)::

    python3 -m postproc.paper --out out/paper --scale quick --library data/aggregates [--started EPOCH]
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import platform
import re
import sys
import time
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np
import pandas as pd

from engines.cli import run_script
from engines.outputs import write_sidecar

from . import alpha_table as at
from . import efficiency as eff
from . import estimator as est
from . import paper_figures as pf
from . import paper_text as text
from . import paper_sections as sections
from . import pbe
from . import pbe_figure as pfig
from . import pbe_kernel as pk
from .paper_claims import claims
from .report import Figure, Table, build_report

__all__ = ["PaperInputs", "collect", "fit_for_report", "pbe_alpha", "pbe_figure", "write_report", "main"]

PBE_VOLUME_FRACTION = 1e-4     # the paper's suspension (sec 2.2)
PBE_TARGETS = (1.25, 1.5, 2.0)  # mean sizes whose times the population balance compares


@dataclass(frozen=True)
class PaperInputs:
    """Where ``make paper`` put everything (defaults below ``out``); see the module doc."""

    out: str
    work: Optional[str] = None
    scale: str = "quick"
    library: str = "data/aggregates"
    supplement: Optional[str] = None
    demo_dir: Optional[str] = None
    rotation: Optional[str] = None
    setup_dir: Optional[str] = None
    plan: Optional[str] = None
    alpha_table: Optional[str] = None
    started: Optional[float] = None
    pbe_max_size: float = 1e5
    allow_partial: bool = False

    def path(self, name: str, default: str, top: bool = False) -> str:
        """An input's path: as given, else ``default`` below the work folder (``top``: below out)."""
        v = getattr(self, name)
        return v if v else os.path.join(self.out if top or not self.work else self.work, default)


@dataclass
class Collected:
    """What was found: figures, tables, claims' numbers, the status of each section."""

    figures: List[Figure] = field(default_factory=list)
    tables: List[Table] = field(default_factory=list)
    status: List[dict] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)

    def section(self, name: str, ran: bool, what: str) -> None:
        self.status.append({"section": name, "status": "ran" if ran else "not run", "outputs / why": what})


# --------------------------------------------------------------------------- the sections
def _demo(inp: PaperInputs, c: Collected) -> None:
    d = inp.path("demo_dir", "demo")
    csv = os.path.join(d, "monomer__monomer.csv")
    if not os.path.exists(csv):
        c.section("1 demo (Figs 3-4)", False, f"no {csv}")
        return
    r = eff.collision_efficiency(eff.load_campaign(csv, inp.allow_partial))
    c.numbers["mono"] = {"alpha": r.alpha, "low": r.ci_low, "high": r.ci_high, "grid_n": r.grid_n,
                         "interval": r.interval, "encounters": r.n_runs}
    for suffix, cap in text.DEMO_CAPTIONS:
        png = os.path.join(d, "figures", f"monomer__monomer_{suffix}.png")
        if os.path.exists(png):
            c.figures.append(Figure(png, cap))
    side = os.path.join(d, "figures", "monomer__monomer_deflection.csv.json")
    if os.path.exists(side):
        with open(side) as fh:
            d = json.load(fh)
        c.numbers["fig4b"] = d.get("params", d)      # postproc.figures.write_table nests them under params
    c.section("1 demo (Figs 3-4)", True, f"{csv} ({r.grid_n} x {r.grid_n} grid; its alpha: the run table or "
                                         "Methods)")


def _spread_cell(m: dict, q: str) -> str:
    sp = m.get(q)
    if not isinstance(sp, dict) or not sp.get("n") or sp.get("lo") is None:
        return "–"
    lo, hi = f"{sp['lo']:.3g}", f"{sp['hi']:.3g}"
    return lo if lo == hi else f"{lo}–{hi}"


#: the rotation table's per-orbit columns: (header, per-orbit quantity of postproc.rotation.orbit_stats)
_ROTATION_COLUMNS = (("mean omega", "omega_mean"), ("omega min", "omega_min"), ("omega max", "omega_max"),
                     ("time slow (omega < 0.5)", "slow_fraction"), ("max abs n1_z", "n1z_max"),
                     ("abs n1_z while slow", "n1z_slow"), ("within 20 deg", "within_20deg"),
                     ("max abs n1_x (out of plane)", "n1x_max"))


def _rotation_rows(a: dict) -> list:
    rows = []
    for mode, m in sorted((a.get("modes") or {}).items()):
        sp = m.get("omega_mean") if isinstance(m.get("omega_mean"), dict) else {}
        row = {"aggregate": a.get("label"), "n": a.get("n"), "S.A.": a.get("sa"), "mode": mode,
               "period (strain)": m.get("jeffery_period_strain"),
               "orbits analysed": f"{sp.get('n', 0)} {m.get('orbit_unit', 'orbit')}" + ("s" if sp.get("n") != 1 else "")}
        row.update({h: _spread_cell(m, q) for h, q in _ROTATION_COLUMNS})
        rows.append(row)
    m = next(iter((a.get("modes") or {}).values()), {})
    if m.get("jeffery_theory_omega_mean") is not None:
        jeff = {"mean omega": m["jeffery_theory_omega_mean"], "omega min": m["jeffery_theory_omega_min"],
                "omega max": m["jeffery_theory_omega_max"], "time slow (omega < 0.5)": m["jeffery_theory_slow_fraction"],
                "within 20 deg": m.get("jeffery_theory_frac_within_20deg"), "max abs n1_z": 1.0,
                "max abs n1_x (out of plane)": 0.0}
        row = {"aggregate": a.get("label"), "n": a.get("n"), "S.A.": a.get("sa"),
               "mode": f"Jeffery r = {m.get('aspect_ratio', float('nan')):.2f}",
               "period (strain)": m.get("jeffery_theory_period_strain"), "orbits analysed": "theory"}
        row.update({h: "–" for h, _ in _ROTATION_COLUMNS})
        row.update({k: f"{v:.3g}" for k, v in jeff.items() if v is not None})
        rows.append(row)
    return rows


def _rotation(inp: PaperInputs, c: Collected) -> None:
    path = inp.path("rotation", os.path.join("rotation", "rotation_summary.json"))
    if not os.path.exists(path):
        c.section("3 rotation (Figs 7-8)", False, f"no {path} (make rotation)")
        return
    with open(path) as fh:
        rot = json.load(fh)
    rows = []
    for a in rot.get("aggregates", []):
        rows.extend(_rotation_rows(a))
        for f in a.get("figures", []):
            png = f if os.path.isabs(f) else os.path.join(os.path.dirname(path), f)
            hit = re.match(r"fig(\d)([abc])_", os.path.basename(f))
            cap = (text.ROTATION_CAPTION[hit.group(2)].format(no=hit.group(1), label=a.get("label"), n=a.get("n"),
                                                               sa=float(a.get("sa") or float("nan")))
                   if hit else f"Figs 7-8: {a.get('label')} aggregate: {os.path.basename(f)}")
            c.figures.append(Figure(png, cap))
    c.tables.append(Table("Rotation in shear (Figs 7-8)", pd.DataFrame(rows),
                          note=text.ROTATION_TABLE_NOTE.format(path=path, scale=rot.get("scale"))))
    c.numbers["rotation"] = rot
    c.section("3 rotation (Figs 7-8)", True, path)


def _setup(inp: PaperInputs, c: Collected) -> None:
    d = inp.path("setup_dir", "setup")
    pngs = sorted(glob.glob(os.path.join(d, "*.png")))
    for p in pngs:
        c.figures.insert(0, Figure(p, text.SETUP_CAPTION))
    c.section("8 set-up picture (Fig 2)", bool(pngs), ", ".join(pngs) if pngs else f"no PNG in {d} (make setup-figure)")


def fit_for_report(table: pd.DataFrame):
    """The correlation of the whole table, or, when a pair's alpha is 0 or 1 (the logit cannot take
    it), of the pairs with 0 < alpha < 1; returns (Correlation or None, note)."""
    try:
        return at.fit_correlation(table), "fitted on every pair"
    except ValueError as exc:
        first = str(exc)
    inside = table[(table["alpha"] > 0) & (table["alpha"] < 1)]
    out = sorted(set(table["pair_id"]) - set(inside["pair_id"]))
    if not out:
        return None, f"no correlation: {first}"
    try:
        return at.fit_correlation(inside), (f"fitted on the {len(inside)} pairs with 0 < alpha < 1; it does not "
                                            f"hold for the {len(out)} pairs left out (alpha 0 or 1): {', '.join(out)}")
    except ValueError as exc:
        return None, f"no correlation: {first}; on the pairs with 0 < alpha < 1 either: {exc}"


def _campaigns(inp: PaperInputs, c: Collected) -> Optional[pd.DataFrame]:
    plan_path = inp.path("plan", os.path.join("plan", "plan.csv"))
    table_path = inp.path("alpha_table", "alpha_table.csv", top=True)
    plan = pd.read_csv(plan_path) if os.path.exists(plan_path) else None
    if plan is None or not os.path.exists(table_path):
        c.section("4-5 campaigns (Figs 5, 6, 9)", False, f"no {plan_path} or {table_path}")
        return None
    table = sections.monomer_alpha(inp, c, at.read_table(table_path))
    missing = sorted(set(plan["pair_id"]) - set(table["pair_id"]))
    c.section("4-5 campaigns (Figs 5, 6, 9)", True,
              f"{len(table)} pairs in {table_path}" + (f"; planned but absent: {', '.join(missing)}" if missing else ""))
    fig_dir = os.path.join(inp.out, "figures")
    meta = {"alpha_table": table_path, "plan": plan_path}
    pc = pf.particle_cluster_data(table, plan)
    o5 = pf.fig5(pc, os.path.join(fig_dir, "fig5_alpha_vs_mass_ratio.png"), inp.scale, meta)
    defl = pf.deflection_data(table[table["pair_id"].isin(set(pc["pair_id"]))]["source_csv"])
    o6 = pf.fig6(defl, os.path.join(fig_dir, "fig6_deflection_vs_mass_ratio.png"), inp.scale, meta)
    cc = pf.cluster_cluster_data(table, plan)
    o9 = pf.fig9(cc, os.path.join(fig_dir, "fig9_alpha_vs_sa_j.png"), inp.scale, meta)
    sections.shape_size(inp, c, cc)
    sections.fig3_paper_pair(inp, c, table, plan)
    c.figures += [Figure(o5.png, text.FIG5_CAPTION), Figure(o6.png, text.FIG6_CAPTION),
                  Figure(o9.png, text.FIG9_CAPTION)]
    c.numbers.update(fig5=o5.params["trend"], fig6=o6.params["trend"], fig9=o9.params["trends"],
                     anisotropy=o9.params["anisotropy"])
    cols = ["pair_id", "n_i", "n_j", "mass_ratio", "sa_i", "sa_j", "alpha", "alpha_lo", "alpha_hi", "encounters",
            "estimator"]
    c.tables.append(Table("alpha table", table[cols], note=text.ALPHA_TABLE_NOTE.format(table=table_path)))
    cost = _cost(table, plan)
    c.tables.append(Table("Plan and measured cost per pair", cost, note=text.COST_NOTE))
    c.numbers["cost"] = cost
    versus = adaptive_vs_grid(table, inp)
    if len(versus):
        c.tables.append(Table(text.VERSUS_TITLE, versus, note=text.VERSUS_NOTE))
    corr, note = fit_for_report(table)
    c.numbers["correlation"] = (corr, note)
    if corr is not None:
        path = os.path.join(inp.out, "correlation.json")
        corr.write(path)
        write_sidecar(path, {"what": "the correlation of the report (postproc.paper.fit_for_report)", "note": note,
                             "table": table_path})
        rows = [{"term": t, "coefficient": b, "std error": s}
                for t, b, s in zip(("intercept",) + tuple(corr.terms), corr.coef, corr.stderr)]
        lq, sa = corr.ranges["ln_q"], corr.ranges["sa"]
        c.tables.append(Table(text.CORRELATION_TITLE, pd.DataFrame(rows), note=text.CORRELATION_NOTE.format(
            note=note, q_lo=math.exp(lq[0]), q_hi=math.exp(lq[1]), sa_lo=sa[0], sa_hi=sa[1], n_pairs=corr.n_pairs,
            chi2_dof=corr.chi2_dof, rms=corr.rms_residual, notes=" ".join(corr.notes), path=path)))
    else:
        c.tables.append(Table("Correlation", pd.DataFrame([{"correlation": note}])))
    c.numbers["tables"] = (table, plan)
    return table


def adaptive_vs_grid(table: pd.DataFrame, inp: PaperInputs) -> pd.DataFrame:
    """Each adaptive map of the alpha table, and each of WORK/adaptive_check/*.csv (make paper-check),
    beside a grid map of the same pair (same files i, j in either order) and the same model
    (model_hash): a grid row of the table, or the demo's monomer-monomer map; one row per such couple
    (the adaptive estimator's check: agreement within intervals, cost)."""
    grids = table[table["estimator"] == "grid"]
    demo = os.path.join(inp.path("demo_dir", "demo"), "monomer__monomer.csv")
    if os.path.exists(demo) and os.path.exists(demo + ".json"):
        grids = pd.concat([grids, pd.DataFrame([at.table_row(demo, allow_partial=inp.allow_partial)]).assign(
            pair_id="demo: monomer__monomer")],
                          ignore_index=True)
    checks = sorted(glob.glob(os.path.join(inp.work or inp.out, "adaptive_check", "*.csv")))
    adaptive = pd.concat([table[table["estimator"] != "grid"]] + [pd.DataFrame([at.table_row(p)]) for p in checks],
                         ignore_index=True)
    rows = []
    for _, a in adaptive.iterrows():
        same = grids[(grids["model_hash"] == a["model_hash"]) &
                     (((grids["file_i"] == a["file_i"]) & (grids["file_j"] == a["file_j"])) |
                      ((grids["file_i"] == a["file_j"]) & (grids["file_j"] == a["file_i"])))]
        for _, g in same.iterrows():
            hw_a, hw_g = (a["alpha_hi"] - a["alpha_lo"]) / 2, (g["alpha_hi"] - g["alpha_lo"]) / 2
            rows.append({"pair_id": a["pair_id"], "grid map": g["pair_id"],
                         "grid alpha": g["alpha"], "grid interval": f"[{g['alpha_lo']:.4g}, {g['alpha_hi']:.4g}]",
                         "grid encounters": int(g["encounters"]), "adaptive alpha": a["alpha"],
                         "adaptive interval": f"[{a['alpha_lo']:.4g}, {a['alpha_hi']:.4g}]",
                         "adaptive encounters": int(a["encounters"]),
                         "agree": bool(a["alpha_lo"] <= g["alpha_hi"] and g["alpha_lo"] <= a["alpha_hi"]),
                         "encounters_ratio": a["encounters"] / g["encounters"],
                         "half_width_ratio": hw_a / hw_g if hw_g > 0 else math.nan})
    cols = ["pair_id", "grid map", "grid alpha", "grid interval", "grid encounters", "adaptive alpha",
            "adaptive interval", "adaptive encounters", "agree", "encounters_ratio", "half_width_ratio"]
    return pd.DataFrame(rows, columns=cols)


def _floor(row) -> tuple:
    """(low, high) encounters that any start-point-stratified estimator with random orientations
    needs for this grid map's interval width (postproc.estimator.sampling_floor); NaN where it cannot
    be told (an adaptive map, one repetition per node, every node agreeing)."""
    if str(row.get("estimator", "grid")) != "grid":
        return math.nan, math.nan
    try:
        f = est.sampling_floor(eff.load_campaign(row["source_csv"]))
    except ValueError:
        return math.nan, math.nan
    return f.n_floor_low, f.n_floor_high


def _cost(table: pd.DataFrame, plan: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for _, r in table.iterrows():
        df = pd.read_csv(r["source_csv"], usecols=["wall_s"])
        cpu = float(df["wall_s"].sum())
        lo, hi = _floor(r)
        rows.append({"pair_id": r["pair_id"], "encounters": int(len(df)), "cpu_s": cpu,
                     "s_per_encounter": cpu / max(len(df), 1), "floor_lo": lo, "floor_hi": hi})
    cost = pd.DataFrame(rows, columns=["pair_id", "encounters", "cpu_s", "s_per_encounter", "floor_lo", "floor_hi"])
    keep = plan[["pair_id", "section", "estimator", "rule", "est_cpu_s"]]
    return keep.merge(cost, on="pair_id", how="left")


# --------------------------------------------------------------------------- population balance
def pbe_alpha(lib: pd.DataFrame, table: Optional[pd.DataFrame], corr=None):
    """The population balance's alpha model (``pbe.alpha_from_table``: the correlation at the library's mean
    S.A. per size, else the table's particle-cluster pairs) and a line on it; (None, why) without one."""
    if table is None or not len(table):
        return None, "no alpha table: alpha = 1 only"
    try:
        model = pbe.alpha_from_table(table, pk.sa_per_size(lib["n"], lib["sa"]), corr)
    except ValueError as exc:
        return None, f"no alpha model from the table ({exc}): alpha = 1 only"
    return model, model.source


def pbe_figure(inp: PaperInputs, c: Collected, table: Optional[pd.DataFrame]) -> None:
    """Section 7: the sectional population balance with alpha = 1 and with the table's alpha (``postproc.pbe``)."""
    summary = os.path.join(inp.library, "summary.csv")
    if not os.path.exists(summary):
        c.section("7 population balance", False, f"no {summary}")
        return
    lib = pd.read_csv(summary)
    sup = os.path.join(inp.supplement, "summary.csv") if inp.supplement else None
    if sup:       # the sizes the main library lacks from the supplementary one (as the plan takes them)
        extra = pd.read_csv(sup)
        lib = pd.concat([lib, extra[~extra["n"].isin(set(lib["n"]))]], ignore_index=True)
    radius, gamma = 5e-7, 10.0
    if table is not None and len(table):
        with open(str(table["source_csv"].iloc[0]) + ".json") as fh:
            cfg = json.load(fh).get("config") or {}
        radius = float((cfg.get("colloids") or {}).get("radius", radius))
        gamma = float(cfg.get("shear_rate", gamma))
    params = pbe.GrowthParams(radius=radius, shear_rate=gamma, volume_fraction=PBE_VOLUME_FRACTION,
                              max_size=inp.pbe_max_size)
    law = pk.fit_radius_law(lib["n"], lib["r_out_m"], radius)
    alpha, how = pbe_alpha(lib, table, c.numbers.get("correlation", (None, ""))[0])
    alphas = {"alpha = 1": None}
    if alpha is not None:
        alphas[alpha.label] = alpha
    curves = pbe.run_growth(params, law, alphas)
    mc = {lab: pbe.monte_carlo_check(params, law, cv.alpha, np.linspace(0, 0.8, 6)[1:] * cv.sol.t[-1])
          for lab, cv in curves.items()}
    png = os.path.join(inp.out, "figures", "pbe_growth.png")
    side = pfig.growth_figure(png, params, law, curves, monte_carlo=mc,
                              meta={"libraries": [inp.library] + ([inp.supplement] if sup else []),
                                    "scale": inp.scale})
    c.figures.append(Figure(png, f"{pfig.CAPTION} (phi = {PBE_VOLUME_FRACTION:g}; alpha = 1 and {how})"))
    c.numbers["pbe"] = side["time_ratio_to_reference"]
    rows = []
    for lab, cv in curves.items():
        ex = cv.extrapolated
        rows.append({"kernel": lab, "gamma t at the end": side["curves"][lab]["gamma_t_end"],
                     "mass retained": side["mass_retained"][lab], "gel gamma t (this grid)": side["gel_time"][lab]["gamma_t"],
                     **{f"time to mean size {m}": v for m, v in side["time_ratio_to_reference"][lab].items()},
                     "mass beyond the data at the end": max(v.get("mass_fraction_beyond_at_end", 0.0)
                                                           for v in ex.values() if isinstance(v, dict)),
                     "collision rate with alpha outside the data":
                         ex["alpha"].get("collision_rate_fraction_outside_at_end", "none (no alpha data)")})
    gel = {lab: ", ".join(f"{k}: {v:.4g}" for k, v in g["gamma_t_by_max_size"].items()) for lab, g in side["gel_time"].items()}
    c.tables.append(Table("Population balance: mass balance, gel time, time to a mean size relative to alpha = 1",
                          pd.DataFrame(rows),
                          note=f"alpha: {how}. R_out(n) = a {law.prefactor:.3g} n^{law.exponent:.3g} fitted on sizes "
                               f"{law.n_range} (n >= 2; R_out(1) = a exactly). Kernel homogeneity {pk.homogeneity(law):.3g} > 1 "
                               "with beta(1, x) ~ x^" f"{pk.homogeneity(law):.3g}: the untruncated equation gels at once, the "
                               "gel time of a finite grid falls with its largest size (gamma t by largest size: "
                               + "; ".join(f"{k} {v}" for k, v in gel.items()) + "); each run stops where 0.1 % of the "
                               f"mass reached the grid's top ({params.max_size:g} spheres). Figure and curves: `{png}` (+ .json)."))
    c.section("7 population balance", True, f"{png}; alpha: {how}")


# --------------------------------------------------------------------------- the report
def _machine() -> str:
    model = ""
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    except OSError:
        pass
    return f"{os.cpu_count()} cores{', ' + model if model else ''}; {platform.platform()}"


def collect(inp: PaperInputs) -> Collected:
    """Run the report's sections over what exists (module doc)."""
    c = Collected()
    _setup(inp, c)
    _demo(inp, c)
    sections.fig4b_start(inp, c)
    _rotation(inp, c)
    table = _campaigns(inp, c)
    if table is None:
        sections.monomer_alpha(inp, c, None)
    pbe_figure(inp, c, table)
    return c


def _library_note(library: str) -> str:
    side = os.path.join(library, "summary.csv.json")
    try:
        with open(side) as fh:
            real = json.load(fh).get("realisation")
    except (OSError, ValueError):
        return ""
    return "(library realisation 'instant': ballistic hit-and-stick, not the paper's DEM-grown aggregates)" \
        if real == "instant" else ""


def _read_invocations(path: str) -> list:
    """(start, end) epoch s of every finished invocation in a make paper work folder's invocations.csv
    (lines "start,end[,exit status]", written by postproc/paper_run.py when an invocation ends, also a failed or
    killed one; '#' lines are comments); [] if there is none."""
    spans = []
    try:
        fh = open(path)
    except FileNotFoundError:
        return spans
    with fh:
        for line in fh:
            if line.lstrip().startswith("#") or not line.strip():
                continue
            fields = line.strip().split(",")
            try:
                spans.append((float(fields[0]), float(fields[1])))
            except (ValueError, IndexError):
                raise ValueError(f"{path}: unreadable invocation line {line.strip()!r} "
                                 "(expected 'start,end[,status]' in epoch seconds)") from None
    return spans


def _wall_time(inp: PaperInputs) -> str:
    """The wall time of make paper on this work folder: the sum over its invocations (a resumed run
    redoes nothing already done), read from WORK/invocations.csv, plus the invocation still running
    (``started``, if given and not yet recorded there: the report is its last step).  Reads only."""
    log = os.path.join(inp.work or inp.out, "invocations.csv")
    spans = _read_invocations(log)
    now = time.time()
    this = None
    if inp.started is not None and not any(abs(a - inp.started) < 0.5 for a, _ in spans):
        this = now - inp.started
        spans.append((inp.started, now))
    if not spans:
        return "–"
    total = sum(b - a for a, b in spans)
    first = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(min(a for a, _ in spans)))
    if len(spans) == 1:
        return f"{total / 60:.1f} min ({total:.0f} s), started {first}"
    cur = f"; this one {this:.0f} s so far" if this is not None else ""
    return (f"{total / 60:.1f} min ({total:.0f} s) summed over {len(spans)} invocations on this work folder, "
            f"the first started {first}{cur} ({os.path.relpath(log, inp.out)})")


def write_report(inp: PaperInputs) -> str:
    """Collect everything and write OUT/report.md (+ sidecar); returns its path."""
    c = collect(inp)
    cl = claims(c.numbers, inp.scale, _library_note(inp.library))
    lib_text = inp.library + " " + _library_note(inp.library)
    if inp.supplement:
        lib_text = f"{lib_text.strip()}; supplementary (section-4 sizes it lacks): {inp.supplement}"
    run_info = {"scale": inp.scale, "library": lib_text,
                "machine": _machine(), "wall time (every invocation on this work folder)": _wall_time(inp)}
    if "mono_best" in c.numbers:
        m = c.numbers["mono_best"]
        run_info["monomer-monomer alpha"] = (f"{m['alpha']:.4f} [{m['low']:.4f}, {m['high']:.4f}] ({m['method']}: "
                                             "the best converged; the others under Methods)")
    if "cost" in c.numbers:
        cost = c.numbers["cost"]
        run_info["campaign encounters / cpu time"] = (f"{int(cost['encounters'].sum())} / "
                                                      f"{cost['cpu_s'].sum() / 60:.1f} core-min")
    tables = [Table("Status of the sections", pd.DataFrame(c.status))] + c.tables
    path = os.path.join(inp.out, "report.md")
    return build_report(path, text.TITLE, cl, c.figures, tables, scale=inp.scale, intro=text.INTRO,
                        run_info=run_info, meta={"inputs": inp.__dict__, "status": c.status})


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.paper", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="the paper folder (report.md and figures/ go here)")
    p.add_argument("--work", default=None, help="the runs' folder (demo/, plan/, rotation/, setup/; default: --out)")
    p.add_argument("--scale", choices=("quick", "full"), default="quick")
    p.add_argument("--library", default="data/aggregates")
    p.add_argument("--supplement", default=None, help="the supplementary library (make paper PAPER_SUPP): its "
                                                      "sizes the library lacks join the population balance's "
                                                      "R_out(n) fit and mean S.A. per size")
    for name in ("demo_dir", "rotation", "setup_dir", "plan", "alpha_table"):
        p.add_argument("--" + name.replace("_", "-"), default=None, help=f"default: below --work ({name})")
    p.add_argument("--started", type=float, default=None, help="epoch seconds make paper started (wall time)")
    p.add_argument("--allow-partial", action="store_true",
                   help="read a demo or Fig 3 map that is not complete (labelled partial in its caveats)")
    return p


def _main(argv) -> int:
    from engines.errors import InputError
    a = build_parser().parse_args(argv)
    if not os.path.isdir(a.out):
        raise InputError(f"--out {a.out!r} is not a folder")
    if a.supplement and not os.path.exists(os.path.join(a.supplement, "summary.csv")):
        raise InputError(f"--supplement {a.supplement!r}: no aggregate library there (no summary.csv)")
    inp = PaperInputs(out=a.out, work=a.work, scale=a.scale, library=a.library, supplement=a.supplement,
                      demo_dir=a.demo_dir, rotation=a.rotation,
                      setup_dir=a.setup_dir, plan=a.plan, alpha_table=a.alpha_table, started=a.started,
                      allow_partial=a.allow_partial)
    from .campaign_file import CampaignFileError
    try:
        path = write_report(inp)
    except CampaignFileError as exc:        # a map that is not a complete campaign: one line (the hint names the flag)
        raise InputError(str(exc)) from None
    print(f"wrote {path}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line (module doc); bad input: one line, status 2."""
    return run_script("python3 -m postproc.paper", _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
