"""Encounter benchmark (make bench-encounter): speed against error of the time-step settings.

Cases: rigid pairs of ballistic aggregates (``ballistic(n, seed)``: monomers stuck one by
one at random points, engines.aggregates.montecarlo.instant_sticking; aggregate i uses
seed 1, aggregate j seed 2): monomer-monomer, doublet-monomer, 5-5, 10-10, 20-20, 50-50,
at the paper's Table 1 parameters (RunConfig defaults).

For each case:

* **the canonical encounter** (x0 = 0.25, y0 = 0.5, orientations
  quat_i = (0.1, 0.2, 0.3, 0.927), quat_j = (-0.3, 0.1, 0.5, 0.806)): steps, SD
  evaluations and wall time of every setting; its wall time is checked against the target;
* **sampled encounters**: ``--points`` start points (x0, y0 uniform in [0, 1]^2, units of
  R_out,i + R_out,j) with uniformly random orientations of both aggregates (seed per case),
  each run with every setting and with the reference; per setting: the fraction of
  outcomes equal to the reference's, the largest relative min-gap error among encounters
  both call missed, the largest error in max(y) - y0 (units of a), median steps,
  evaluations and wall time, the mean CPU time (process time: on a loaded machine the wall time
  grows, the CPU time much less; the map estimate 1600 x mean CPU / 2 jobs uses it).  A flip is listed with the reference's min gap (how close
  to capture the reference passed).

Reference: rk5 at tol 1e-9 a, at most 0.25 strain per step (its own error is shown by the
"reference check" row of the canonical encounter: rk5 at tol 1e-10 a).  The old default,
adaptive Heun at tol 1e-4 a with at most 1 strain per step and gap guard 0.5 (``heun``), is run
beside the new default (``default``), both with the current hydrodynamic model.  ``--far GAP``
adds the default with the body-level far field beyond that gap (``farGAP``:
HydroModel.body_far_gap, engines.hydrodynamics.body_far), off by default; ``--solve-ivp`` the
library baseline (scipy.integrate.solve_ivp RK45 and DOP853, same velocity function, events,
no YADE: bench/ivp_baseline.py).

Usage:  bench_encounter.py --out out/bench/encounter.csv [--points 30] [--cases mono-mono,...]
        [--old-points 30] [--far 20] [--fixed-tol] [--no-old] [--canonical-only] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from engines import __version__  # noqa: E402
from engines.aggregates import builtin_aggregate  # noqa: E402
from engines.blas import openblas_core  # noqa: E402
from engines.aggregates.montecarlo import instant_sticking  # noqa: E402
from engines.config import RunConfig  # noqa: E402
from engines.dynamics import StepControl  # noqa: E402
from engines.encounter import EncounterSetup, StartPlacement  # noqa: E402
from engines.outputs import write_frame, write_sidecar  # noqa: E402

#: (name, n_i, n_j, target wall of the canonical encounter in s, "now" at the last commit)
CASES = (("mono-mono", 1, 1, 0.08, 0.36), ("doublet-mono", 2, 1, 0.3, 2.7), ("5-5", 5, 5, None, 4.7),
         ("10-10", 10, 10, 1.4, 14.2), ("20-20", 20, 20, 4.0, 12.5), ("50-50", 50, 50, 40.0, 102.0))
CANONICAL = StartPlacement(x0=0.25, y0=0.5, quat_i=(0.1, 0.2, 0.3, 0.927), quat_j=(-0.3, 0.1, 0.5, 0.806))
REFERENCE = StepControl(scheme="rk5", tol=1e-9, max_strain_step=0.25)
REFERENCE_CHECK = StepControl(scheme="rk5", tol=1e-10, max_strain_step=0.25)
OLD = StepControl(scheme="heun", tol=1e-4, max_strain_step=1.0, gap_fraction=0.5)   # the old defaults
#: the default with a fixed tolerance (no loosening with the gap, engines.dynamics.rk.loosening; the
#: default before the loosening was measured and made the default)
FIXED = StepControl(max_loosen=1.0)
#: the solve_ivp baseline's tolerances (rtol; atol in units of a on the centres and the quaternions)
IVP_RTOL, IVP_ATOL = 1e-6, 3e-5
#: accuracy targets on the sampled encounters (agreement of outcomes, min-gap and y-deviation errors)
AGREE_MIN, GAP_ERR_MAX, YDEV_ERR_MAX = 0.98, 0.01, 0.01


def ballistic(n: int, a: float, seed: int):
    """A ballistic aggregate of n spheres of radius a (seeded)."""
    rng = np.random.default_rng(seed)
    mono = builtin_aggregate("monomer", a)
    agg = mono
    for _ in range(n - 1):
        agg = instant_sticking(agg, mono, rng)
    return agg


def sampled_starts(n_points: int, seed: int):
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_points):
        x0, y0 = rng.uniform(0.0, 1.0, 2)
        qi, qj = Rotation.random(2, random_state=rng).as_quat()
        out.append(StartPlacement(x0=float(x0), y0=float(max(y0, 0.02)), quat_i=tuple(qi), quat_j=tuple(qj)))
    return out


def run_one(agg_i, agg_j, start, cfg):
    from engines.yade.runs import run_encounter
    c0 = time.process_time()
    r = run_encounter(agg_i, agg_j, EncounterSetup(start), cfg)
    o = r.outcome
    return dict(outcome=o.outcome, steps=o.steps, evaluations=o.evaluations, wall_s=o.wall_s,
                cpu_s=time.process_time() - c0,
                min_gap_m=o.min_gap_m, max_y_dev=o.max_y_dev, strain_end=o.strain_end)


#: per-evaluation speed targets: spheres in the pair -> ms for one velocity evaluation
EVAL_TARGETS_MS = {3: 0.3, 20: 1.5}


def eval_cost_ms(agg_i, agg_j, cfg, repeats: int = 200) -> float:
    """Median CPU time (ms) of one velocity evaluation (RigidStepper.velocities: colloidal forces,
    closest pair, the rigid-body SD solve) at the canonical start, after a warm-up."""
    from engines.aggregates.morphology import outer_radius
    from engines.colloids import UnbondedLaw
    from engines.dynamics import RigidStepper
    a = cfg.radius
    r_sum = outer_radius(agg_i.centres, a) + outer_radius(agg_j.centres, a)
    xi, xj = EncounterSetup(CANONICAL).place(agg_i.centres, agg_j.centres, r_sum, a)
    x = np.vstack([xi, xj])
    body = np.r_[np.zeros(len(xi), int), np.ones(len(xj), int)]
    st = RigidStepper(a, cfg.viscosity, cfg.flow, body, UnbondedLaw(cfg.colloids), cfg.hydro, cfg.control)
    st.velocities(x)
    times = []
    for _ in range(repeats):
        c0 = time.process_time()
        st.velocities(x)
        times.append(time.process_time() - c0)
    return 1e3 * float(np.median(times))


def run_setting(cfg, agg_i, agg_j, start):
    """One encounter with a setting: a RunConfig (the project's engine) or a runner (solve_ivp)."""
    if callable(cfg):
        r = cfg(agg_i, agg_j, start)
        return {k: r[k] for k in ("outcome", "steps", "evaluations", "wall_s", "cpu_s", "min_gap_m", "max_y_dev",
                                  "strain_end")}
    return run_one(agg_i, agg_j, start, cfg)


def summarise(rows, a: float):
    import pandas as pd
    df = pd.DataFrame(rows)
    out = []
    for (case, setting), g in df[df.kind == "sampled"].groupby(["case", "setting"], sort=False):
        agree = (g.outcome == g.outcome_ref)
        both_missed = (g.outcome == "missed") & (g.outcome_ref == "missed")
        gap_err = (np.abs(g.min_gap_m - g.min_gap_ref_m) / g.min_gap_ref_m)[both_missed]
        ydev_err = np.abs(g.max_y_dev - g.max_y_dev_ref)[both_missed | (agree & (g.outcome == "aggregated"))]
        flips = g[~agree]
        out.append(dict(case=case, setting=setting, points=len(g), agree=float(agree.mean()),
                        flips=";".join(f"{r.outcome_ref}->{r.outcome}@gap_ref={r.min_gap_ref_m / a:.3g}a"
                                       for r in flips.itertuples()),
                        max_rel_min_gap_err=float(gap_err.max()) if len(gap_err) else np.nan,
                        max_ydev_err_a=float(ydev_err.max()) if len(ydev_err) else np.nan,
                        median_steps=float(g.steps.median()), median_evaluations=float(g.evaluations.median()),
                        median_wall_s=float(g.wall_s.median()), total_wall_s=float(g.wall_s.sum()),
                        mean_cpu_s=float(g.cpu_s.mean()) if "cpu_s" in g else np.nan))
    return pd.DataFrame(out)


def meta(args, base, n_points, old_points, t_start, done, complete) -> dict:
    return dict(script="bench/bench_encounter.py", version=__version__, config=base.to_dict(),
                canonical=dataclasses.asdict(CANONICAL), points=n_points, old_points=old_points,
                reference=dataclasses.asdict(REFERENCE), reference_check=dataclasses.asdict(REFERENCE_CHECK),
                old=dataclasses.asdict(OLD), seeds=dict(aggregate_i=1, aggregate_j=2, points="100 + case index"),
                far_gap_a=args.far, solve_ivp=dict(run=bool(args.solve_ivp), rtol=IVP_RTOL, atol_a=IVP_ATOL),
                cases_done=list(done), complete=complete,
                date=time.strftime("%Y-%m-%d %H:%M:%S"), wall_s=time.perf_counter() - t_start,
                machine=dict(nproc=os.cpu_count(), python=platform.python_version(), numpy=np.__version__,
                             blas_core=openblas_core(), load_at_end=os.getloadavg()))


def write_outputs(out: str, rows: list, targets: list, a: float, info: dict):
    """Write the rows, the summary and the targets (each with a sidecar of ``info``); returns the summary.

    Called after every case, so a long benchmark that is stopped keeps its finished cases
    (``complete`` and ``cases_done`` in the sidecar say how far it got)."""
    import pandas as pd
    df = pd.DataFrame(rows)
    summary = summarise(rows, a) if len(df) else pd.DataFrame()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    root = os.path.splitext(out)[0]
    write_frame(out, df)
    write_frame(root + "_summary.csv", summary)
    write_frame(root + "_targets.csv", pd.DataFrame(targets))
    for path in (out, root + "_summary.csv", root + "_targets.csv"):
        write_sidecar(path, info)
    return summary


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/bench/encounter.csv")
    p.add_argument("--points", type=int, default=30, help="sampled start points per case (default 30)")
    p.add_argument("--old-points", type=int, default=None,
                   help="sampled points that also run the old heun setting (default: all; the "
                        "canonical encounter always runs it)")
    p.add_argument("--cases", default=",".join(c[0] for c in CASES), help="comma-separated case names")
    p.add_argument("--fixed-tol", action="store_true",
                   help="also run the default without the gap-loosened tolerance (StepControl max_loosen=1, "
                        "label fixed-tol) on every point")
    p.add_argument("--solve-ivp", action="store_true",
                   help=f"also run the library baseline, scipy solve_ivp RK45 and DOP853 at rtol {IVP_RTOL:g}, "
                        f"atol {IVP_ATOL:g} a (bench/ivp_baseline.py), on every point")
    p.add_argument("--far", type=float, default=None, metavar="GAP",
                   help="also run the default with the body-level far field beyond this gap (HydroModel."
                        "body_far_gap, units of a) on every point")
    p.add_argument("--no-old", action="store_true", help="skip the old heun setting on the sampled points")
    p.add_argument("--canonical-only", action="store_true",
                   help="only the canonical encounters (the wall-time targets), no sampled points")
    p.add_argument("--quick", action="store_true", help="smoke test: mono-mono, 2 points, no reference check")
    args = p.parse_args(argv)
    names = ["mono-mono"] if args.quick else [c for c in args.cases.split(",") if c]
    unknown = set(names) - {c[0] for c in CASES}
    if unknown:
        p.error(f"unknown cases {sorted(unknown)}; known: {[c[0] for c in CASES]}")
    n_points = 0 if args.canonical_only else (2 if args.quick else args.points)
    old_points = n_points if args.old_points is None else min(args.old_points, n_points)
    if args.no_old:
        old_points = 0
    base = RunConfig()
    a = base.radius
    settings = [("default", base), ("heun", dataclasses.replace(base, control=OLD))]
    if args.fixed_tol:
        settings.append(("fixed-tol", dataclasses.replace(base, control=FIXED)))
    if args.solve_ivp:
        from ivp_baseline import run_solve_ivp
        for method in ("RK45", "DOP853"):
            settings.append((f"ivp-{method}", functools.partial(run_solve_ivp, cfg=base, method=method,
                                                                rtol=IVP_RTOL, atol_a=IVP_ATOL)))
    if args.far is not None:
        settings.append((f"far{args.far:g}", dataclasses.replace(
            base, hydro=dataclasses.replace(base.hydro, body_far_gap=args.far))))
    rows, targets, done = [], [], []
    t_start = time.perf_counter()
    for k, (name, ni, nj, target, now) in enumerate(CASES):
        if name not in names:
            continue
        ai, aj = ballistic(ni, a, 1), ballistic(nj, a, 2)
        # warm-up (correction tables, first-call costs) outside the timings
        run_one(ai, aj, dataclasses.replace(CANONICAL, upstream=1.5), base)
        ref = run_one(ai, aj, CANONICAL, dataclasses.replace(base, control=REFERENCE))
        canon = [("reference", REFERENCE, ref)]
        if not args.quick:
            canon.append(("reference check", REFERENCE_CHECK,
                          run_one(ai, aj, CANONICAL, dataclasses.replace(base, control=REFERENCE_CHECK))))
        for label, cfg in settings:
            canon.append((label, cfg, run_setting(cfg, ai, aj, CANONICAL)))
        for label, _, r in canon:
            rows.append(dict(case=name, kind="canonical", point=-1, setting=label, **r,
                             outcome_ref=ref["outcome"], min_gap_ref_m=ref["min_gap_m"],
                             max_y_dev_ref=ref["max_y_dev"]))
            print(f"{name:12s} canonical {label:16s} {r['outcome']:12s} steps={r['steps']:6d} "
                  f"evals={r['evaluations']:6d} wall={r['wall_s']:8.3f}s min_gap={r['min_gap_m'] / a:.6g}a "
                  f"ydev={r['max_y_dev']:.5f}a", flush=True)
        wall_default = next(r["wall_s"] for label, _, r in canon if label == "default")
        eval_ms = eval_cost_ms(ai, aj, base)
        eval_target = EVAL_TARGETS_MS.get(ni + nj)
        targets.append(dict(case=name, now_s=now, target_s=target, default_s=wall_default,
                            met=None if target is None else bool(wall_default <= target),
                            n_spheres=ni + nj, eval_ms=eval_ms, eval_target_ms=eval_target,
                            eval_met=None if eval_target is None else bool(eval_ms <= eval_target)))
        for i, start in enumerate(sampled_starts(n_points, 100 + k)):
            ref = run_one(ai, aj, start, dataclasses.replace(base, control=REFERENCE))
            for label, cfg in settings:
                if label == "heun" and i >= old_points:
                    continue
                r = run_setting(cfg, ai, aj, start)
                rows.append(dict(case=name, kind="sampled", point=i, setting=label, **r, outcome_ref=ref["outcome"],
                                 min_gap_ref_m=ref["min_gap_m"], max_y_dev_ref=ref["max_y_dev"],
                                 x0=start.x0, y0=start.y0))
            print(f"{name:12s} point {i:3d} ref={ref['outcome']:12s} "
                  + " ".join(f"{r['setting']}={r['outcome']}" for r in rows[-len(settings):] if r["point"] == i),
                  flush=True)
        done.append(name)
        write_outputs(args.out, rows, targets, a, meta(args, base, n_points, old_points, t_start, done, False))
    summary = write_outputs(args.out, rows, targets, a, meta(args, base, n_points, old_points, t_start, done, True))
    print()
    if len(summary):
        print(summary.drop(columns=["flips"]).to_string(index=False))
    for r in summary.itertuples():
        if r.flips:
            print(f"flips {r.case} {r.setting}: {r.flips}")
    print("\nTargets (canonical encounter, default settings, one BLAS thread):")
    for t in targets:
        verdict = "-" if t["met"] is None else ("MET" if t["met"] else "NOT MET")
        print(f"  {t['case']:12s} now {t['now_s']:7.2f} s  target {t['target_s'] if t['target_s'] else '-':>5}  "
              f"default {t['default_s']:8.3f} s  {verdict}")
    for t in targets:
        ev = "-" if t["eval_met"] is None else ("MET" if t["eval_met"] else "NOT MET")
        print(f"  {t['case']:12s} one evaluation ({t['n_spheres']} spheres, canonical start, median CPU): "
              f"{t['eval_ms']:.3f} ms  target {t['eval_target_ms'] if t['eval_target_ms'] else '-'} ms  {ev}")
    for r in summary.itertuples() if len(summary) else ():
        if np.isfinite(getattr(r, "mean_cpu_s", np.nan)):
            print(f"  {r.case:12s} {r.setting:10s} map estimate (1600 encounters, JOBS=2): "
                  f"{1600 * r.mean_cpu_s / 2 / 60:.1f} min (mean CPU {r.mean_cpu_s:.2f} s over {r.points} points)"
                  + ("  target <= 20 min: " + ("MET" if 1600 * r.mean_cpu_s / 2 <= 1200 else "NOT MET")
                     if r.case == "10-10" else ""))
    for r in (summary[summary.setting == "default"] if len(summary) else summary).itertuples():
        ok = r.agree >= AGREE_MIN and not (r.max_rel_min_gap_err > GAP_ERR_MAX) and not (r.max_ydev_err_a > YDEV_ERR_MAX)
        print(f"  {r.case:12s} sampled: agree {r.agree:.3f} (>= {AGREE_MIN}), min-gap err {r.max_rel_min_gap_err:.2e} "
              f"(<= {GAP_ERR_MAX}), ydev err {r.max_ydev_err_a:.2e} a (<= {YDEV_ERR_MAX}), "
              f"{r.points} points (>= 30: {'yes' if r.points >= 30 else 'no'})  {'MET' if ok else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
