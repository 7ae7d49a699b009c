"""Encounter benchmark (make bench-encounter): steps, wall time and error of each time-step setting.

Case 1 (the issue's): a monomer-monomer encounter at x0 = 0.25, y0 = 0.5 (units
of R_out,i + R_out,j) at Table 1 parameters, from the paper's start (z0 = -5
(R_i + R_j)) to its outcome.  Case 2: a rigid pair of 10-sphere aggregates
(ballistic aggregates, seeded) at the same start.

Settings: the paper's fixed Euler step dt = 1e-7 s (run for a shortened
number of steps; its full step count and wall time are extrapolated), fixed
Euler at coarser steps (whose errors show the first-order trend), and the
adaptive Heun scheme at several tolerances.  Errors are against a tightly
converged adaptive run (tol 1e-7 a, at most 0.05 strain per step): the end
position of j relative to i (units of R_i + R_j), the minimum gap, the end
strain and the outcome.

Usage:  bench_encounter.py --out out/bench/encounter.csv [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from engines import __version__  # noqa: E402
from engines.aggregates import builtin_aggregate  # noqa: E402
from engines.aggregates.montecarlo import instant_sticking  # noqa: E402
from engines.config import RunConfig  # noqa: E402
from engines.dynamics import StepControl  # noqa: E402
from engines.encounter import EncounterSetup, StartPlacement  # noqa: E402
from engines.outputs import write_sidecar  # noqa: E402


def ballistic(n: int, a: float, seed: int):
    rng = np.random.default_rng(seed)
    mono = builtin_aggregate("monomer", a)
    agg = mono
    for _ in range(n - 1):
        agg = instant_sticking(agg, mono, rng)
    return agg


def run_case(name, agg_i, agg_j, setup, base: RunConfig, settings, fixed_short_steps):
    from engines.yade.runs import run_encounter  # adapter: imports yade
    from yade import O

    rows = []
    ref_cfg = dataclasses.replace(base, control=StepControl(scheme="heun", dt=1e-4, tol=1e-7,
                                                            max_strain_step=0.05))
    ref = run_encounter(agg_i, agg_j, setup, ref_cfg, trajectory=True)
    r_sum = ref.r_out_i + ref.r_out_j
    end_ref = ref.trajectory[["x_m", "y_m", "z_m"]].to_numpy()[-1]

    def record(label, ctl, run, steps=None, wall=None, extrapolated=False):
        o = run.outcome
        end = run.trajectory[["x_m", "y_m", "z_m"]].to_numpy()[-1]
        rows.append(dict(
            case=name, setting=label, scheme=ctl.scheme, dt_s=ctl.dt if ctl.scheme == "euler" else None,
            tol=ctl.tol if ctl.scheme == "heun" else None, max_strain_step=ctl.max_strain_step,
            outcome=o.outcome, outcome_ref=ref.outcome.outcome,
            steps=steps if steps is not None else o.steps, evaluations=o.evaluations,
            wall_s=wall if wall is not None else o.wall_s, extrapolated=extrapolated,
            strain_end=o.strain_end, strain_end_ref=ref.outcome.strain_end,
            err_end_pos=None if extrapolated else float(np.linalg.norm(end - end_ref) / r_sum),
            min_gap_m=o.min_gap_m, min_gap_ref_m=ref.outcome.min_gap_m,
            err_min_gap_m=None if extrapolated else abs(o.min_gap_m - ref.outcome.min_gap_m),
        ))
        print(f"{name:10s} {label:22s} steps={rows[-1]['steps']:>10} wall={rows[-1]['wall_s']:9.3f}s "
              f"err_pos={rows[-1]['err_end_pos']} outcome={o.outcome}", flush=True)

    record("reference", ref_cfg.control, ref)
    for label, ctl in settings:
        cfg = dataclasses.replace(base, control=ctl)
        run = run_encounter(agg_i, agg_j, setup, cfg, trajectory=True)
        record(label, ctl, run)
    # the paper's fixed 1e-7 s: a shortened run, extrapolated to the reference duration
    ctl = StepControl(scheme="euler", dt=1e-7, dt_min=1e-12)
    cfg = dataclasses.replace(base, control=ctl)
    short = dataclasses.replace(setup, stop=dataclasses.replace(
        setup.stop, max_strain=fixed_short_steps * 1e-7 * base.shear_rate))
    t0 = time.perf_counter()
    run = run_encounter(agg_i, agg_j, short, cfg, trajectory=True)
    per_step = (time.perf_counter() - t0) / max(run.outcome.steps, 1)
    n_full = int(round(ref.outcome.t_end_s / 1e-7))
    record("euler dt=1e-7 (extrap.)", ctl, run, steps=n_full, wall=per_step * n_full, extrapolated=True)
    O.reset()
    return rows, r_sum


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="out/bench/encounter.csv")
    p.add_argument("--quick", action="store_true", help="fewer settings (smoke test)")
    args = p.parse_args(argv)
    import pandas as pd

    base = RunConfig()
    a = base.radius
    setup = EncounterSetup(StartPlacement(x0=0.25, y0=0.5))
    heun = [(f"heun tol={t:g}", StepControl(scheme="heun", dt=1e-3, tol=t, max_strain_step=m))
            for t, m in ([(1e-3, 1.0), (1e-4, 1.0)] if args.quick else
                         [(3e-3, 1.0), (1e-3, 1.0), (3e-4, 1.0), (1e-4, 1.0), (1e-5, 1.0), (1e-6, 0.2)])]
    euler = [] if args.quick else [(f"euler dt={d:g}", StepControl(scheme="euler", dt=d, dt_min=1e-12))
                                   for d in (1e-3, 1e-4)]
    rows, _ = run_case("mono-mono", builtin_aggregate("monomer", a), builtin_aggregate("monomer", a), setup,
                       base, heun + euler, 200 if args.quick else 2000)
    if not args.quick:
        ai, aj = ballistic(10, a, 1), ballistic(10, a, 2)
        setup10 = dataclasses.replace(setup, start=dataclasses.replace(
            setup.start, quat_i=(0.1, 0.2, 0.3, 0.927), quat_j=(-0.3, 0.1, 0.5, 0.806)))
        r2, _ = run_case("10-10", ai, aj, setup10, base, heun[1:5], 200)
        rows += r2
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    df = pd.DataFrame(rows)
    df.to_csv(args.out, index=False)
    meta = dict(script="bench/bench_encounter.py", version=__version__, config=base.to_dict(),
                setup=dataclasses.asdict(setup), date=time.strftime("%Y-%m-%d %H:%M:%S"),
                machine=dict(nproc=os.cpu_count(), python=platform.python_version(),
                             numpy=np.__version__, load=os.getloadavg()),
                reference="heun tol=1e-7 a, max 0.05 strain per step",
                errors="err_end_pos: |r_end - r_end_ref| / (R_i + R_j); err_min_gap_m: |min gap - ref| (m)")
    write_sidecar(args.out, meta)
    cols = ["case", "setting", "outcome", "steps", "wall_s", "err_end_pos", "err_min_gap_m", "strain_end"]
    print(df[cols].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
