"""alpha benchmark (make bench-alpha): the grid, the adaptive and the quasi-random (qmc) designs against each other.

Synthetic maps (no physics, seconds): outcomes an indicator of the start point and j's orientation with known alpha
(tests/test_estimator.py's maps: the orientation-free disk r = 0.651, alpha = r^3, and the orientation-dependent
capture radius 0.6 (1 + eps (n_z^2 - 1/3)), eps = 0.3 and 0.6).  Over ``--seeds`` seeds: the grid (20 x 20 x 4,
``postproc.efficiency``; the disk 20 x 20 x 1), the adaptive design and the qmc design at equal budgets (1/3, 1/2,
1 x the grid's 1600), and the qmc design at the grid's mean half-width as its target: mean alpha, mean half-width,
coverage of the true alpha, encounters; the qmc variance rate fitted against N (var ~ N^-b; plain Monte Carlo: b = 1).

Real pairs (``--real-budget N`` encounters per sampling design and pair, 0: none; ``--pairs``): a doublet and a
monomer (``small``), a 21-sphere aggregate and a monomer (``i21``), a 6- and a 3-sphere aggregate (``cc``), from
data/aggregates.  The grid's alpha and interval come from the committed full-scale maps (results/paper_full, 1600
encounters each, no cost); the adaptive and qmc designs run here (serial, in this process: CPU = process time)
with ``--real-budget`` encounters each.  For qmc the variance rate is fitted from the run's own prefixes (the
replicates' spread at 1/8, 1/4, 1/2, 1 of its points).

Targets (of the quasi-random design): on each real pair the grid's half-width with <= 1/3 of its encounters and an
interval that covers a reference of 4 x the grid's encounters (not run here: the grid's alpha stands in, stated);
coverage >= 93 % on the synthetic maps over >= 200 seeds for every design.  Each is printed MET / NOT MET
(NOT RUN where this run did not measure it).

Usage: bench_alpha.py --out out/bench/alpha.csv [--seeds 200] [--real-budget 128] [--pairs small,i21,cc] [--no-synthetic]
(default: the synthetic maps, ~3 CPU-min, and the small pair at 128 encounters per design, ~1 CPU-min)
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from engines import __version__  # noqa: E402
from engines.outputs import write_frame, write_sidecar  # noqa: E402
from engines.studies import estimator as est  # noqa: E402
from engines.studies import qmc  # noqa: E402

GRID = 1600
FRACTIONS = (1 / 3, 1 / 2, 1.0)
PAIRS = {"small": ("data/aggregates/agg_n002_id000208.csv", "monomer"),
         "i21": ("data/aggregates/agg_n021_id000247.csv", "monomer"),
         "cc": ("data/aggregates/agg_n006_id000238.csv", "data/aggregates/agg_n003_id000277.csv")}
COVERAGE = 0.93


# --------------------------------------------------------------------------- synthetic maps
def _hit(x, y, quat_j, r0, eps):
    if eps == 0:
        return x * x + y * y < r0 * r0
    nz = Rotation.from_quat(quat_j).apply([1.0, 0.0, 0.0])[:, 2]
    return np.hypot(x, y) < r0 * (1 + eps * (nz ** 2 - 1 / 3))


def synthetic_maps():
    """(name, r0, eps, exact alpha, oriented)."""
    ew2, ew3 = 1 / 5 - 1 / 9, 1 / 7 - 1 / 5 + 1 / 9 - 1 / 27
    out = [("disk r=0.651", 0.651, 0.0, 0.651 ** 3, False)]
    for eps in (0.3, 0.6):
        out.append((f"oriented eps={eps}", 0.6, eps, 0.6 ** 3 * (1 + 3 * eps ** 2 * ew2 + eps ** 3 * ew3), True))
    return out


def _run(r0, eps):
    def run(b):
        return np.where(_hit(np.asarray(b.x0), np.asarray(b.y0), np.asarray(b.quat_j), r0, eps), "aggregated",
                        "missed")
    return run


def grid_once(r0, eps, seed, n=20):
    """The grid (n x n x reps: 1 for the orientation-free disk, 4 otherwise) through postproc.efficiency."""
    from postproc.efficiency import collision_efficiency
    reps = 1 if eps == 0 else 4
    ix, iy, rep = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), np.arange(reps), indexing="ij"))
    x, y = (ix + 0.5) / n, (iy + 0.5) / n
    q = Rotation.random(len(ix), random_state=np.random.default_rng(seed)).as_quat()
    hit = _hit(x, y, q, r0, eps)
    df = pd.DataFrame({"grid_n": n, "ix": ix, "iy": iy, "rep": rep, "x0": x, "y0": y,
                       "outcome": np.where(hit, "aggregated", "missed")})
    r = collision_efficiency(df, n_boot=1000, seed=seed)
    return r.alpha, r.ci_low, r.ci_high, len(df)


def _row(kind, name, design, budget, alphas, lo, hi, n, truth, cpu):
    alphas, lo, hi, n = (np.asarray(v, float) for v in (alphas, lo, hi, n))
    return {"kind": kind, "map": name, "design": design, "budget": budget, "seeds": len(alphas),
            "encounters_mean": float(n.mean()), "alpha_mean": float(alphas.mean()), "alpha_true": truth,
            "rmse": float(np.sqrt(np.mean((alphas - truth) ** 2))), "half_width_mean": float(np.mean((hi - lo) / 2)),
            "coverage": float(np.mean((lo <= truth) & (truth <= hi))), "cpu_s": cpu}


def synthetic(seeds: int) -> list:
    rows = []
    for name, r0, eps, truth, oriented in synthetic_maps():
        run = _run(r0, eps)
        t0 = time.process_time()
        g = np.array([grid_once(r0, eps, s) for s in range(seeds)])
        grid_n = GRID // 4 if eps == 0 else GRID
        rows.append(_row("synthetic", name, "grid", grid_n, g[:, 0], g[:, 1], g[:, 2], g[:, 3], truth,
                         time.process_time() - t0))
        grid_hw = rows[-1]["half_width_mean"]
        for frac in FRACTIONS:
            budget = int(round(frac * grid_n))
            for design in ("adaptive", "qmc"):
                t0, res = time.process_time(), []
                for s in range(seeds):
                    if design == "adaptive":
                        kw = dict(max_encounters=budget, seed=s)
                        p = est.EstimatorParams(**kw) if oriented else est.EstimatorParams.orientation_free(**kw)
                        if budget < p.strata ** 2 * p.pilot:
                            p = est.EstimatorParams.orientation_free(**kw) if not oriented else \
                                est.EstimatorParams(strata=6, **kw)
                        r = est.run_estimator(run, p)
                    else:
                        r = qmc.run_qmc(run, qmc.QmcParams(max_encounters=budget, seed=s), False, oriented)
                    res.append((r.alpha, r.ci_low, r.ci_high, r.n_encounters))
                res = np.array(res)
                rows.append(_row("synthetic", name, design, budget, *res.T, truth, time.process_time() - t0))
        t0, res = time.process_time(), []
        for s in range(seeds):
            r = qmc.run_qmc(run, qmc.QmcParams(target_half_width=grid_hw, max_encounters=4 * grid_n, seed=s),
                            False, oriented)
            res.append((r.alpha, r.ci_low, r.ci_high, r.n_encounters))
        res = np.array(res)
        rows.append(_row("synthetic", name, "qmc@grid-width", 4 * grid_n, *res.T, truth, time.process_time() - t0))
        rows[-1]["variance_rate"] = variance_rate(run, oriented, min(seeds, 64))
    return rows


def variance_rate(run, oriented, seeds) -> float:
    """b of var(alpha^) ~ N^-b for the qmc design (8 replicates), fitted over N = 128 .. 2048."""
    ns = np.array([128, 256, 512, 1024, 2048])
    var = [np.var([qmc.run_qmc(run, qmc.QmcParams(max_encounters=int(n), seed=s), False, oriented).alpha
                   for s in range(seeds)]) for n in ns]
    return float(-np.polyfit(np.log(ns), np.log(var), 1)[0])


# --------------------------------------------------------------------------- real pairs
def committed_grid(pair_id: str):
    """(alpha, lo, hi, encounters, encounter seconds) of the committed full-scale grid map, or None."""
    from postproc.efficiency import collision_efficiency, load_campaign
    path = os.path.join(ROOT, "results", "paper_full", "full", "campaign", pair_id + ".csv")
    if not os.path.exists(path):
        return None
    c = load_campaign(path, allow_partial=True)
    r = collision_efficiency(c, n_boot=2000)
    return r.alpha, r.ci_low, r.ci_high, r.n_runs, float(c.df["wall_s"].sum())


def prefix_rate(csv: str, replicates: int) -> float:
    """b of var ~ N^-b from one qmc map's prefixes (points < n of every replicate), NaN if too few points."""
    df = pd.read_csv(csv)
    n_max = int(df["point"].max()) + 1
    ns = [n for n in (n_max // 8, n_max // 4, n_max // 2, n_max) if n >= 4]
    if len(ns) < 3:
        return math.nan
    var = []
    for n in ns:
        d = df[df["point"] < n]
        r = qmc.qmc_estimate(d["replicate"], d["outcome"], replicates)
        var.append(max(r.sd, 1e-12) ** 2)
    return float(-np.polyfit(np.log(np.array(ns) * replicates), np.log(var), 1)[0])


def real(pairs, budget: int, out_dir: str) -> list:
    from engines.campaign import CampaignOptions
    from engines.studies import adaptive_map, qmc_map
    from engines.studies.collision_map import MapSpec, default_pair_id
    rows = []
    for key in PAIRS:
        i, j = (s if s == "monomer" else os.path.join(ROOT, s) for s in PAIRS[key])
        pid = default_pair_id(i, j)
        g = committed_grid(pid)
        if g is not None:
            rows.append({"kind": "real", "map": key, "pair_id": pid, "design": "grid (committed)", "budget": g[3],
                         "encounters_mean": g[3], "alpha_mean": g[0], "ci_low": g[1], "ci_high": g[2],
                         "half_width_mean": (g[2] - g[1]) / 2, "encounter_s": g[4], "cpu_s": math.nan})
        if budget <= 0 or key not in pairs:
            continue
        opts = CampaignOptions(executor="serial", quiet=True)
        spec = MapSpec(i=i, j=j, pair_id=pid)
        for design in ("qmc", "adaptive"):
            out = os.path.join(out_dir, design, pid + ".csv")
            os.makedirs(os.path.dirname(out), exist_ok=True)
            t0 = time.process_time()
            if design == "qmc":
                p = qmc.QmcParams(replicates=8, first_points=max(1, 2 ** int(math.log2(max(1, budget // 64)))),
                                  max_encounters=budget)
                r = qmc_map.run_qmc_map(MapSpec(**{**spec.__dict__, "out": out}), p, opts)
            else:
                p = est.EstimatorParams(max_encounters=budget, strata=min(10, int(math.sqrt(budget / 2))))
                r = adaptive_map.run_adaptive_map(MapSpec(**{**spec.__dict__, "out": out}), p, opts)
            cpu = time.process_time() - t0
            wall = float(pd.read_csv(out)["wall_s"].sum())
            row = {"kind": "real", "map": key, "pair_id": pid, "design": design, "budget": budget,
                   "encounters_mean": r.n_encounters, "alpha_mean": r.alpha, "ci_low": r.ci_low, "ci_high": r.ci_high,
                   "half_width_mean": r.half_width, "encounter_s": wall, "cpu_s": cpu}
            if design == "qmc":
                row["variance_rate"] = prefix_rate(out, p.replicates)
            if g is not None:
                row["covers_grid_alpha"] = bool(r.ci_low <= g[0] <= r.ci_high)
            rows.append(row)
            print(f"  {key} {design}: alpha = {r.alpha:.4f} [{r.ci_low:.4f}, {r.ci_high:.4f}] "
                  f"({r.n_encounters} encounters, CPU {cpu:.0f} s)", flush=True)
    return rows


# --------------------------------------------------------------------------- verdicts
def verdicts(rows, pairs, budget) -> list:
    out = []
    syn = [r for r in rows if r["kind"] == "synthetic"]
    for design in ("grid", "adaptive", "qmc"):
        rs = [r for r in syn if r["design"] == design]
        if rs:
            worst = min(rs, key=lambda r: r["coverage"])
            ok = worst["coverage"] >= COVERAGE and worst["seeds"] >= 200
            out.append(f"{'MET' if ok else 'NOT MET'}: {design} coverage >= 93 % over >= 200 seeds on the synthetic "
                       f"maps (worst {100 * worst['coverage']:.1f} % on {worst['map']}, budget {worst['budget']}, "
                       f"{worst['seeds']} seeds)")
    for r in (r for r in syn if r["design"] == "qmc@grid-width"):
        g = next(x for x in syn if x["map"] == r["map"] and x["design"] == "grid")
        ok = r["encounters_mean"] <= g["encounters_mean"] / 3
        out.append(f"{'MET' if ok else 'NOT MET'}: {r['map']}: qmc reaches the grid's half-width "
                   f"{g['half_width_mean']:.4f} with {r['encounters_mean']:.0f} encounters (mean), <= 1/3 of the grid's "
                   f"{g['encounters_mean']:.0f}; coverage there {100 * r['coverage']:.1f} %; variance rate N^-"
                   f"{r['variance_rate']:.2f}")
    for key in PAIRS:
        rq = [r for r in rows if r["kind"] == "real" and r["map"] == key and r["design"] == "qmc"]
        rg = [r for r in rows if r["kind"] == "real" and r["map"] == key and r["design"].startswith("grid")]
        if not rq or not rg:
            out.append(f"NOT RUN: {key}: qmc on the real pair (--real-budget {budget})")
            continue
        q, g = rq[0], rg[0]
        ok = q["half_width_mean"] <= g["half_width_mean"] and q["encounters_mean"] <= GRID / 3
        out.append(f"{'MET' if ok else 'NOT MET'}: {key}: qmc half-width {q['half_width_mean']:.4f} with "
                   f"{q['encounters_mean']} encounters against the grid's {g['half_width_mean']:.4f} with "
                   f"{g['encounters_mean']} (target: the grid's width with <= {GRID // 3}); variance rate N^-"
                   f"{q.get('variance_rate', math.nan):.2f}; covers the grid's alpha {g['alpha_mean']:.4f}: "
                   f"{q.get('covers_grid_alpha')}")
        out.append(f"NOT RUN: {key}: the reference of 4 x the grid's encounters ({4 * GRID}); "
                   "the grid's alpha stands in above")
    out.append("NOT RUN: coverage over >= 20 real replicate maps (each costs a grid map's CPU)")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_alpha.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output CSV (+ .json sidecar)")
    ap.add_argument("--seeds", type=int, default=200, help="seeds per synthetic design and budget (default 200)")
    ap.add_argument("--real-budget", type=int, default=128,
                    help="encounters per sampling design on each real pair (default 128; 0: the committed grids only)")
    ap.add_argument("--no-synthetic", action="store_true", help="skip the synthetic maps (only the real pairs)")
    ap.add_argument("--pairs", default="small", help="real pairs, comma-separated among small, i21, cc (default small: "
                                                     "the cheapest; the committed grids of the others cost nothing)")
    a = ap.parse_args(argv)
    pairs = [p for p in a.pairs.split(",") if p]
    bad = [p for p in pairs if p not in PAIRS]
    if bad or a.seeds < 2 or a.real_budget < 0 or (0 < a.real_budget < 16):
        print(f"bench_alpha.py: error: pairs must be among {sorted(PAIRS)}, --seeds >= 2, --real-budget 0 or >= 16 "
              f"(got {a.pairs!r}, {a.seeds}, {a.real_budget})", file=sys.stderr)
        return 2
    t0, c0 = time.time(), time.process_time()
    rows = []
    if not a.no_synthetic:
        print(f"synthetic maps, {a.seeds} seeds per design and budget ...", flush=True)
        rows = synthetic(a.seeds)
    print(f"real pairs {pairs} (committed grids; sampling designs: {a.real_budget} encounters each) ...", flush=True)
    rows += real(pairs, a.real_budget, os.path.splitext(a.out)[0] + "_maps")
    df = pd.DataFrame(rows)
    cols = ["kind", "map", "design", "budget", "encounters_mean", "alpha_mean", "alpha_true", "half_width_mean",
            "coverage", "rmse", "ci_low", "ci_high", "variance_rate", "covers_grid_alpha", "encounter_s", "cpu_s"]
    df = df[[c for c in cols if c in df.columns]]
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    v = verdicts(rows, pairs, a.real_budget)
    print("\n".join(v))
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    write_frame(a.out, df)
    write_sidecar(a.out, {"bench": "alpha", "version": __version__, "seeds": a.seeds, "real_budget": a.real_budget,
                          "pairs": {k: PAIRS[k] for k in pairs}, "verdicts": v, "host": platform.node(),
                          "wall_s": time.time() - t0, "cpu_s": time.process_time() - c0,
                          "columns": list(df.columns)})
    print(f"wrote {a.out} (wall {time.time() - t0:.0f} s, CPU {time.process_time() - c0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
