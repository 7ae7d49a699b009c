#!/usr/bin/env python3
"""Coverage of the grid map's interval (``postproc.efficiency.collision_efficiency``) of the continuous alpha.

What the interval claims (postproc/efficiency.py): alpha -+ z sd, sd^2 = orientation sampling (unbiased binomial
variance per node) + discretisation (the nodes against the continuous alpha of eq 11, neighbour-pair step model);
95 % coverage of the continuous alpha.  This benchmark measures that claim (speed is not what it measures).

Synthetic maps with known alpha (tests/synthetic.py; 20 x 20 grid as collision_map.py writes it), one map per seed:
  disk:    orientation-free (i = j = monomer, 1 repetition per node), radius r uniform in [0.45, 0.85] per seed
           (the boundary falls anywhere between the nodes; alpha = r^3); the grid is deterministic for a fixed r,
           so the seed moves the disk, not the orientations;
  eps0.3, eps0.6: orientation-dependent capture radius 0.6 (1 + eps (n_z^2 - 1/3)) (i = doublet, j = rod:3),
           4 repetitions per node, the orientations drawn afresh per seed.
For each: coverage of the exact alpha by the interval, mean half-width, the true sd of the grid alpha over the
seeds, the mean sd the interval claims; the same for the old interval (bootstrap over repetitions when a node
has more than one, else the boundary-cell bound).  Target: coverage >= 0.93 (MET / NOT MET).

Real pair (``--replicates DIR``): replicate maps of one pair with fresh orientation seeds (``--run`` makes them
first: collision_map.py --seed 1..K --jobs 1 under nice, resumable; default the doublet agg_n002_id000208 x
monomer on a 10 x 10 x 4 grid; ``--split K`` cuts each map's 4 repetitions into K independent maps of 4/K).
The replicates share the nodes, so they measure the orientation part: coverage of the pooled node alpha (all replicates as one map: its own sd is sd/sqrt(K)).  The discretisation part is
checked against ``--reference`` (finer grid maps of the same pair, pooled: e.g. the committed 20 x 20 x 4 maps of
agg_n002_id000208 and agg_n002_id000159, two doublets, which are the same body up to orientation): the
coverage of its alpha (itself uncertain by its own sd, printed: a conservative check) and the difference of
the pooled alpha from it against the claimed discretisation sd.

Output: a printed table, ``--out`` CSV + JSON sidecar.  Run: make bench-grid-coverage (synthetic: ~40 core-s on this machine).
"""
from __future__ import annotations

import argparse
import glob
import os
import subprocess
import sys
import time

import numpy as np
import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, "tests")]

from engines.outputs import write_sidecar  # noqa: E402
from postproc import efficiency as eff  # noqa: E402
import synthetic as syn  # noqa: E402

TARGET = 0.93
PAIR = ("data/aggregates/agg_n002_id000208.csv", "monomer")


def _old_interval(r):
    lo, hi = (r.bootstrap_low, r.bootstrap_high) if r.reps_max > 1 else (r.grid_low, r.grid_high)
    return min(lo, r.alpha_undetermined_miss), max(hi, r.alpha_undetermined_hit)


def synthetic_rows(seeds: int, n_boot: int):
    rows = []
    radii = np.random.default_rng(12345).uniform(0.45, 0.85, seeds)
    maps = {"disk": lambda s: (syn.disk_map(radii[s]), 1, "monomer", "monomer"),
            "eps0.3": lambda s: (syn.oriented_map(0.6, 0.3), 4, "doublet", "rod:3"),
            "eps0.6": lambda s: (syn.oriented_map(0.6, 0.6), 4, "doublet", "rod:3")}
    for name, make in maps.items():
        t0 = time.process_time()
        err, sd, hw, cov, cov_old, hw_old = [], [], [], [], [], []
        for s in range(seeds):
            (p_hit, alpha), reps, i, j = make(s)
            df = syn.synthetic_campaign(grid_n=20, reps=reps, p_hit=p_hit, i=i, j=j, seed=s)
            r = eff.collision_efficiency(df, n_boot=n_boot, seed=s)
            lo, hi = _old_interval(r)
            err.append(r.alpha - alpha)
            sd.append(r.sd)
            hw.append((r.ci_high - r.ci_low) / 2)
            cov.append(r.ci_low <= alpha <= r.ci_high)
            cov_old.append(lo <= alpha <= hi)
            hw_old.append((hi - lo) / 2)
        rows.append({"map": name, "seeds": seeds, "reps": reps, "true_sd": float(np.std(err)),
                     "mean_error": float(np.mean(err)), "claimed_sd": float(np.mean(sd)),
                     "coverage": float(np.mean(cov)), "half_width": float(np.mean(hw)),
                     "coverage_old": float(np.mean(cov_old)), "half_width_old": float(np.mean(hw_old)),
                     "cpu_s": time.process_time() - t0})
    return rows


def run_replicates(out_dir: str, k: int, grid_n: int, reps: int) -> float:
    """The replicate maps (seeds 1..k), resumable: a finished map is skipped, a killed one resumes."""
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.time()
    for s in range(1, k + 1):
        f = os.path.join(out_dir, f"rep_seed{s}.csv")
        if os.path.exists(f + ".json") and '"status": "complete"' in open(f + ".json").read():
            continue
        subprocess.run(["nice", "-n", "10", sys.executable, os.path.join(ROOT, "yade_scripts", "collision_map.py"),
                        "--i", PAIR[0], "--j", PAIR[1], "--grid-n", str(grid_n), "--reps", str(reps),
                        "--seed", str(s), "--jobs", "1", "--out", f], check=True, cwd=ROOT)
    return time.time() - t0


def _complete(f: str) -> bool:
    return os.path.exists(f + ".json") and '"status": "complete"' in open(f + ".json").read()


def replicate_rows(out_dir: str, reference, split: int = 1):
    """The replicate study; ``split`` K > 1 cuts each map's R repetitions into K maps of R/K (the orientations of
    every (node, repetition) are independent draws, so each part is a replicate map of its own)."""
    files = sorted((f for f in glob.glob(os.path.join(out_dir, "rep_seed*.csv")) if _complete(f)),
                   key=lambda f: int(os.path.basename(f)[8:-4]))
    camps = [eff.load_campaign(f) for f in files]
    parts, names = [], []
    for f, c in zip(files, camps):
        reps = int(c.df["rep"].max()) + 1
        if reps % split:
            raise ValueError(f"{f}: {reps} repetitions do not split into {split}")
        for k in range(split):
            sub = c.df[c.df["rep"] // (reps // split) == k]
            parts.append(sub.assign(rep=sub["rep"] % (reps // split)))
            names.append(f"{os.path.basename(f)}" + (f"[part {k + 1}/{split}]" if split > 1 else ""))
    res = [eff.collision_efficiency(d, n_boot=500, seed=k) for k, d in enumerate(parts)]
    pooled_df = pd.concat([c.df.assign(rep=c.df["rep"] + 1000 * k) for k, c in enumerate(camps)])
    pooled = eff.collision_efficiency(pooled_df, n_boot=0)
    ref = None
    if reference:                 # one finer map, or several of the same pair pooled as one
        refs = [eff.load_campaign(f).df for f in reference]
        ref = eff.collision_efficiency(pd.concat([d.assign(rep=d["rep"] + 1000 * k) for k, d in enumerate(refs)]),
                                       n_boot=0)
    wall = sum(float(c.df["wall_s"].sum()) for c in camps)
    row = {"map": f"real {os.path.basename(PAIR[0])} x {PAIR[1]}", "replicates": len(res), "maps": len(camps),
           "split": split,
           "grid_n": res[0].grid_n, "reps": res[0].reps_max, "encounters": sum(r.n_runs for r in res),
           "encounter_wall_s": wall, "pooled_alpha": pooled.alpha, "pooled_sd": pooled.sd,
           "alpha_sd_over_replicates": float(np.std([r.alpha for r in res], ddof=1)),
           "claimed_sd_orientation": float(np.mean([r.sd_orientation for r in res])),
           "claimed_sd_discretisation": float(np.mean([r.sd_discretisation for r in res])),
           "coverage_pooled": float(np.mean([r.ci_low <= pooled.alpha <= r.ci_high for r in res])),
           "coverage_pooled_old": float(np.mean([_old_interval(r)[0] <= pooled.alpha <= _old_interval(r)[1]
                                                 for r in res]))}
    if ref is not None:
        row.update(reference=" ".join(reference), reference_alpha=ref.alpha, reference_sd=ref.sd,
                   coverage_reference=float(np.mean([r.ci_low <= ref.alpha <= r.ci_high for r in res])),
                   pooled_minus_reference=pooled.alpha - ref.alpha,
                   z_pooled_vs_reference=(pooled.alpha - ref.alpha) / float(np.hypot(pooled.sd, ref.sd)))
    return row, [(name, r.alpha, r.ci_low, r.ci_high) for name, r in zip(names, res)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=200, help="synthetic maps per kind (0: skip; default 200)")
    p.add_argument("--n-boot", type=int, default=1000, help="bootstrap resamples of the old interval (1000)")
    p.add_argument("--replicates", default=None, help="folder of the real pair's replicate maps")
    p.add_argument("--run", type=int, default=0, help="make K replicate maps first (seeds 1..K)")
    p.add_argument("--grid-n", type=int, default=10)
    p.add_argument("--reps", type=int, default=4)
    p.add_argument("--reference", nargs="+", default=None,
                   help="a finer grid map of the same pair (several: pooled, e.g. two maps of identical doublets)")
    p.add_argument("--split", type=int, default=1, help="cut each replicate map's repetitions into K maps (1)")
    p.add_argument("--out", default=None, help="CSV (+ .json sidecar)")
    a = p.parse_args(argv)
    rows = synthetic_rows(a.seeds, a.n_boot) if a.seeds > 0 else []
    for r in rows:
        print(f"{r['map']:7s} seeds {r['seeds']}: coverage {r['coverage']:.3f} "
              f"({'MET' if r['coverage'] >= TARGET else 'NOT MET'} >= {TARGET}), half-width {r['half_width']:.4f}; "
              f"true sd {r['true_sd']:.4f}, claimed {r['claimed_sd']:.4f}; old interval: coverage "
              f"{r['coverage_old']:.3f}, half-width {r['half_width_old']:.4f}")
    if a.replicates:
        wall = run_replicates(a.replicates, a.run, a.grid_n, a.reps) if a.run else 0.0
        row, per = replicate_rows(a.replicates, a.reference, a.split)
        row["run_wall_s"] = wall
        for name, al, lo, hi in per:
            print(f"  {name}: alpha = {al:.4f} [{lo:.4f}, {hi:.4f}]")
        print(", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in row.items()))
        ok = row["replicates"] >= 20 and row["coverage_pooled"] >= TARGET
        print(f"real pair, orientation part: coverage of the pooled alpha {row['coverage_pooled']:.3f} over "
              f"{row['replicates']} replicates: {'MET' if ok else 'NOT MET'}")
        rows.append(row)
    if a.out and rows:
        pd.DataFrame(rows).to_csv(a.out, index=False)
        write_sidecar(a.out, {"script": "bench/bench_grid_coverage.py", "target_coverage": TARGET,
                              "seeds": a.seeds, "n_boot_old": a.n_boot, "replicates": a.replicates,
                              "reference": a.reference, "pair": list(PAIR), "shared_machine": True})
    return 0


if __name__ == "__main__":
    sys.exit(main())
