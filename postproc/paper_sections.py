"""Sections of ``out/paper/report.md`` a referee asks for beside the paper's (postproc/paper.py calls them):

* :func:`fig4b_start`: Fig 4b's start-distance study (postproc/start_distance.py) with the demo's x0 = 0 runs
  on it (figures/fig4b_start_distance.png) and the numbers of the Fig 4b claims;
* :func:`monomer_alpha`: the monomer-monomer alpha once per report: of every estimate present (the demo's
  grid map, the alpha table's monomer pair, the limiting-trajectory value of make paper's sphere step
  (WORK/sphere_alpha/<pair_id>.csv, two monomers) and any ``monomer_alpha*.csv`` in the paper or work folder) the best converged, i.e. the smallest half-width (:func:`half_width`), stands in the run table, the
  alpha table and Fig 5; the others are listed in a methods table;
* :func:`fig3_paper_pair`: Fig 3 of the paper's own pair (the plan's ``fig3`` row: a 6-sphere aggregate
  with R_out nearest 1.7 um and a 5-sphere one nearest 1.95 um), shaded by the fraction of aggregated
  repetitions, the Smoluchowski circle drawn (postproc.figures.collision_map_figure);
* :func:`shape_size`: Fig 9's size and shape separated and the S.A._i x S.A._j interaction test
  (postproc/shape_size.py) -> OUT/shape_size.json and a table.
Pure pandas/matplotlib; no ``yade``.
"""
from __future__ import annotations

import glob
import math
import os
from typing import List, Optional

import pandas as pd

from engines.outputs import atomic_write_text, json_default, write_sidecar

from . import efficiency as eff
from . import shape_size as ss
from . import start_distance as sd
from .figures import collision_map_figure
from .report import Figure, Table

__all__ = ["FIG4B_WINDOW", "MONOMER_ALPHA_GLOB", "fig4b_start", "monomer_candidates", "best_monomer",
           "half_width", "monomer_alpha", "fig3_paper_pair", "shape_size"]

#: the window of the Fig 4b comparison: the far end of the demo's x0 = 0 runs (y0 4 and 6, R_i + R_j)
FIG4B_WINDOW = (4.0, 6.0)
#: further monomer-monomer estimates make paper may write (columns alpha and alpha_lo/alpha_hi, low/high or
#: ci_low/ci_high; optional method, encounters)
MONOMER_ALPHA_GLOB = "monomer_alpha*.csv"
#: where make paper's limiting-trajectory step writes its one-row alpha CSVs (WORK/sphere_alpha/<pair_id>.csv)
SPHERE_ALPHA_DIR = "sphere_alpha"
FIG4B_START_CAPTION = ("Fig 4b start-distance study: the monomer's deflection (far-field two-sphere motion) from "
                       "5, 20 and 100 (R_i + R_j) upstream, the asymptote (5/3) a^3/y0^2 and our full-SD x0 = 0 runs "
                       "(5 R start, points); below, each local slope beside the paper's -2.7 and the asymptote's -2")
FIG3_CAPTION = ("Fig 3: collision map of the paper's pair ({n_i} spheres, R_out {r_i:.3g} um, paper 1.7; {n_j} spheres, "
                "R_out {r_j:.3g} um, paper 1.95): cells shaded by the fraction of aggregated repetitions, the "
                "Smoluchowski circle drawn")


def fig4b_start(inp, c) -> None:
    """The start-distance study and its figure (module doc); the demo's x0 = 0 runs on it when present."""
    demo_csv = os.path.join(inp.path("demo_dir", "demo"), "figures", "monomer__monomer_deflection.csv")
    demo = pd.read_csv(demo_csv) if os.path.exists(demo_csv) else None
    st = sd.start_distance_study(window=FIG4B_WINDOW)
    o = sd.start_distance_figure(os.path.join(inp.out, "figures", "fig4b_start_distance.png"), st, demo,
                                 meta={"scale": inp.scale, "demo_runs": demo_csv if demo is not None else None})
    c.figures.append(Figure(o.png, FIG4B_START_CAPTION))
    c.numbers["fig4b_start"] = {k: st[k] for k in ("window", "starts_R", "per_start", "asymptote")}
    rows = [{"start (R_i + R_j)": v["start_R"], "slope between the window's ends": v["secant_slope"],
             "local slope, min over window": v["slope_min"],
             "max": v["slope_max"], "at the window's end": v["slope_at_window_end"]} for v in st["per_start"].values()]
    fit = (c.numbers.get("fig4b") or {}).get("fit")
    note = (f"Window y0 in [{FIG4B_WINDOW[0]:g}, {FIG4B_WINDOW[1]:g}] (R_i + R_j). Far-field two-sphere relative "
            "motion (postproc/start_distance.py). ")
    if fit:
        note += (f"The demo's own power-law fit over y0 in [{fit['y0_min']:.3g}, {fit['y0_max']:.3g}] (near field "
                 f"included, a window the paper does not state): {fit['exponent']:.3f} +- {fit['exponent_se']:.3f}; "
                 "it is not set beside the paper's -2.7 (unlike windows).")
    c.tables.append(Table("Fig 4b: the local slope against the start distance", pd.DataFrame(rows), note=note))


def _interval(df: pd.DataFrame):
    for lo, hi in (("alpha_lo", "alpha_hi"), ("low", "high"), ("ci_low", "ci_high")):
        if {lo, hi} <= set(df.columns):
            return df[lo], df[hi]
    return None


def monomer_candidates(inp, c, table: Optional[pd.DataFrame]) -> List[dict]:
    """Every monomer-monomer estimate present (module doc): method, alpha, low, high, encounters, source."""
    out = []
    m = c.numbers.get("mono")
    if m:
        out.append({"method": f"grid {m['grid_n']} x {m['grid_n']} (demo map)", "alpha": m["alpha"], "low": m["low"],
                    "high": m["high"], "encounters": m.get("encounters"), "sampled": True,
                    "source": os.path.join(inp.path("demo_dir", "demo"), "monomer__monomer.csv")})
    if table is not None:
        for _, r in table[(table["n_i"] == 1) & (table["n_j"] == 1)].iterrows():
            out.append({"method": f"{r['estimator']} (alpha table)", "alpha": float(r["alpha"]),
                        "low": float(r["alpha_lo"]), "high": float(r["alpha_hi"]), "encounters": int(r["encounters"]),
                        "source": str(r["source_csv"]), "sampled": True})
    dirs = sorted({inp.out, inp.work or inp.out})
    files = sum((glob.glob(os.path.join(d, MONOMER_ALPHA_GLOB)) for d in dirs), [])
    files += [f for f in glob.glob(os.path.join(inp.work or inp.out, SPHERE_ALPHA_DIR, "*.csv"))
              if not f.endswith(".boundary.csv")]
    for p in sorted(set(files)):
        df = pd.read_csv(p)
        if {"i", "j"} <= set(df.columns):
            df = df[(df["i"].astype(str) == "monomer") & (df["j"].astype(str) == "monomer")]
        iv = _interval(df)
        if "alpha" not in df.columns or iv is None or not len(df):
            continue
        meth = str(df["method"].iloc[0]) if "method" in df.columns else os.path.splitext(os.path.basename(p))[0]
        enc = int(df["encounters"].iloc[0]) if "encounters" in df.columns else None
        out.append({"method": meth, "alpha": float(df["alpha"].iloc[0]), "low": float(iv[0].iloc[0]),
                    "high": float(iv[1].iloc[0]), "encounters": enc, "source": p, "sampled": False})
    return out


def half_width(x: dict) -> float:
    """An estimate's half-width for the choice: its interval's; for a sampled one (grid, adaptive) at least
    1.96 times the rule-of-three sigma 3/(1.645 N) of its N encounters (a grid whose repetitions all agreed
    has a collapsed interval, not a certain alpha: postproc/paper_figures.py uses the same floor); a
    deterministic bracket (limiting trajectories) is its own bound."""
    hw = (float(x["high"]) - float(x["low"])) / 2
    n = x.get("encounters")
    return max(hw, 1.96 * 3.0 / (1.645 * float(n))) if (n and x.get("sampled", True)) else hw


def best_monomer(cands: List[dict]) -> Optional[dict]:
    """The best converged estimate: the smallest :func:`half_width` (the first on ties); None if there is none."""
    ok = [x for x in cands if all(math.isfinite(float(x[k])) for k in ("alpha", "low", "high"))]
    return min(ok, key=half_width) if ok else None


def monomer_alpha(inp, c, table: Optional[pd.DataFrame]) -> Optional[pd.DataFrame]:
    """Choose the monomer-monomer alpha (module doc); returns the table with its monomer row set to it."""
    cands = monomer_candidates(inp, c, table)
    best = best_monomer(cands)
    if best is None:
        return table
    c.numbers["mono_best"] = best
    rows = [dict(x, used="yes" if x is best else "no (methods only)", half_width=half_width(x)) for x in cands]
    c.tables.append(Table("Methods: the monomer-monomer alpha by each estimate", pd.DataFrame(rows),
                          note="The report uses one value per pair, the best converged (the smallest half-width, at "
                               "least the rule-of-three bound of its encounters): "
                               f"{best['method']}; the others are listed here only."))
    if table is None:
        return None
    mono = (table["n_i"] == 1) & (table["n_j"] == 1)
    if mono.any() and str(best["source"]) not in set(table.loc[mono, "source_csv"].astype(str)):
        table = table.copy()
        table.loc[mono, ["alpha", "alpha_lo", "alpha_hi"]] = [best["alpha"], best["low"], best["high"]]
        table.loc[mono, "estimator"] = best["method"]
        if best.get("encounters"):
            table.loc[mono, "encounters"] = int(best["encounters"])
    return table


def fig3_paper_pair(inp, c, table: Optional[pd.DataFrame], plan: Optional[pd.DataFrame]) -> None:
    """Fig 3 of the paper's pair (module doc) from the plan's fig3 row and its map in the alpha table."""
    name = "2 Fig 3 (the paper's pair)"
    rows = plan[plan["section"] == "fig3"] if plan is not None and "section" in plan.columns else pd.DataFrame()
    if not len(rows):
        c.section(name, False, "no fig3 row in the plan (a plan made before the paper's pair was planned: make "
                               "paper plans and runs it)")
        return
    pid = str(rows["pair_id"].iloc[0])
    hit = table[table["pair_id"] == pid] if table is not None else pd.DataFrame()
    if not len(hit):
        c.section(name, False, f"{pid} planned, its map not in the alpha table (make paper runs it)")
        return
    r = hit.iloc[0]
    png = os.path.join(inp.out, "figures", "fig3_paper_pair_map.png")
    collision_map_figure(eff.load_campaign(str(r["source_csv"]), inp.allow_partial), png)
    c.figures.append(Figure(png, FIG3_CAPTION.format(n_i=int(r["n_i"]), r_i=r["r_out_i_m"] * 1e6, n_j=int(r["n_j"]),
                                                     r_j=r["r_out_j_m"] * 1e6)))
    c.section(name, True, f"{png}: {pid}, R_out {r['r_out_i_m'] * 1e6:.3g} / {r['r_out_j_m'] * 1e6:.3g} um "
                          "(paper 1.7 / 1.95)")


def shape_size(inp, c, cc: pd.DataFrame) -> None:
    """Fig 9's size/shape regression and the interaction test (module doc) of the cluster-cluster rows."""
    if not len(cc):
        return
    sh = {"shape": ss.shape_size_fit(cc), "interaction": ss.interaction_fit(cc)}
    c.numbers["shape_size"] = sh
    path = os.path.join(inp.out, "shape_size.json")
    import json
    atomic_write_text(path, json.dumps(sh, indent=2, default=json_default))
    write_sidecar(path, {"what": "Fig 9's size and shape separated, the S.A._i x S.A._j interaction "
                                 "(postproc/shape_size.py)", "pairs": list(cc["pair_id"]), "scale": inp.scale})
    it = sh["interaction"]
    note = (f"{sh['shape']['model']}; {it['model']} ({it['n_centrals']} central aggregates: "
            f"{'established' if it['established'] else 'not established'}: {it['why']}). n_j along S.A._j: "
            f"{sh['shape']['n_j_along_sa_j']}. File: `{path}`.")
    c.tables.append(Table("Fig 9: size and shape separated, and the S.A._i x S.A._j interaction",
                          ss.shape_size_table(sh["shape"], it), note=note))
