"""Rotation in shear, the paper's Figs 7-8: two library aggregates, rigid and flexible, Jeffery orbits.

    /usr/bin/python3 yade_scripts/rotation.py --library data/aggregates --out out/rotation --scale quick
    make rotation [ROT_LIB=data/aggregates] [ROT_OUT=out/rotation] [ROT_SCALE=quick|full]

From the library (summary.csv) the 12-sphere aggregate with S.A. nearest 3.3 ('rod-like') and the
6-sphere one with S.A. nearest 1.5 ('round'); --rod FILE / --round FILE override the picks.  Each
runs in simple shear as a rigid clump and as bonded free spheres (JKR + tangential springs) for
the orbits of --scale (engines.studies.rotation.SCALES: full = 3 orbits in both modes, quick = 3
rigid and 0.6 flexible, i.e. one half orbit, labelled), started with its longest axis in the shear plane 70 deg from the
flow.  Writes OUT/tables/<label>_<mode>.csv (time series, as shear_single.py), OUT/fig7_omega_x_<label>.png
and OUT/fig8_n1_z_<label>.png (rigid and flexible overlaid, Jeffery's equivalent spheroid
dashed), OUT/rotation_summary.json and .csv (per aggregate and mode: the period in strain units
and how it was measured, the fraction of the orbit within 20 deg of the flow, the orbits, beside
Jeffery's theory), each with a JSON sidecar.  A table whose sidecar records the same run is
reused (a killed run resumes); the runs go to --jobs local processes.
Exit status: 0 done, 2 bad input (one line on stderr), 130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402
import time  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.cli import (add_run_options, config_from_args, input_errors, run_script,  # noqa: E402
                         yade_argv)


def build_parser() -> argparse.ArgumentParser:
    from engines.studies.rotation import SCALES
    p = argparse.ArgumentParser(prog="rotation.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--library", default="data/aggregates", help="aggregate library folder (its summary.csv)")
    p.add_argument("--rod", default=None, help="the rod-like aggregate's CSV (default: the library's pick)")
    p.add_argument("--round", default=None, help="the round aggregate's CSV (default: the library's pick)")
    p.add_argument("--out", default="out/rotation", help="output folder")
    p.add_argument("--scale", choices=tuple(SCALES), default="quick", help="orbits per mode (see above)")
    p.add_argument("--orbits", default=None, metavar="RIGID,FLEXIBLE",
                   help="override the scale's orbits per mode (the summary's scale is then 'custom')")
    p.add_argument("--jobs", type=int, default=2, help="local worker processes (1: run here)")
    add_run_options(p)
    return p


def _aggregates(args, radius):
    from engines.aggregates import load_aggregate
    from engines.aggregates.morphology import morphology
    from engines.studies.rotation import TARGETS, pick_aggregate, read_library

    given = {"rod-like": args.rod, "round": args.round}
    summary = None if all(given.values()) else read_library(args.library)
    aggs = []
    for t in TARGETS:
        if given[t.label]:
            a = {"label": t.label, "file": given[t.label]}
        else:
            a = pick_aggregate(summary, args.library, t)
        agg = load_aggregate(a["file"])
        if abs(agg.radius - radius) > 1e-6 * radius:
            raise InputError(f"{a['file']!r}: primary radius {agg.radius:g} m differs from the run's {radius:g} m")
        m = morphology(agg.centres, agg.radius)
        aggs.append(dict(a, n=agg.n, sa=m.shape_anisotropy, morphology=m))
    return aggs


def _run(tasks, jobs: int) -> None:
    from engines.campaign import ExecutorPool
    from engines.studies.rotation import done, run_rotation_task

    todo = [t for t in tasks if not done(t)]
    for t in tasks:
        if t not in todo:
            print(f"[rotation] {t.key}: reusing {t.out}", file=sys.stderr, flush=True)
    todo.sort(key=lambda t: -t.strain * (30.0 if t.mode == "flexible" else 1.0))   # longest first
    with ExecutorPool("local" if jobs > 1 else "serial", jobs) as pool:
        ex, _ = pool.get(len(todo))
        futures = [(t, ex.submit(run_rotation_task, t)) for t in todo]
        for t, f in futures:
            r = f.result()
            print(f"[rotation] {t.key}: strain {t.strain:g}, {r['steps']} steps, {r['wall_s']:.1f} s -> {t.out}",
                  file=sys.stderr, flush=True)


def _main(argv) -> int:
    t0 = time.perf_counter()
    args = build_parser().parse_args(yade_argv(argv))
    import dataclasses

    import numpy as np
    import pandas as pd

    from engines.outputs import check_writable
    from engines.studies.rotation import SCALES, equivalent_aspect_ratio, rotation_tasks
    from postproc import rotation as post

    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    scale = SCALES[args.scale]
    if args.orbits is not None:
        with input_errors("--orbits: "):
            parts = [float(v) for v in args.orbits.split(",")]
            if len(parts) != 2:
                raise ValueError(f"give two numbers RIGID,FLEXIBLE, got {args.orbits!r}")
            scale = dataclasses.replace(scale, name="custom", rigid_orbits=parts[0], flexible_orbits=parts[1])
    with input_errors():
        cfg = config_from_args(args)
        aggs = _aggregates(args, cfg.radius)
    check_writable(args.out, "--out", folder=True)
    tasks = rotation_tasks(aggs, cfg, scale, args.out)
    _run(tasks, args.jobs)

    meta = {"script": "rotation.py", "scale": scale, "library": args.library, "config": cfg.to_dict()}
    records = []
    for a in aggs:
        r = equivalent_aspect_ratio(a["morphology"].semi_axes)
        mine = [t for t in tasks if t.label == a["label"]]
        tables = {t.mode: pd.read_csv(t.out) for t in mine}
        modes = {}
        for t in mine:
            res = post.analyse_run(tables[t.mode], cfg.shear_rate, r)
            side = pd.read_json(t.out + ".json", typ="series")
            modes[t.mode] = dict(res, steps=int(side["steps"]), wall_s=float(side["wall_s"]),
                                 table=os.path.relpath(t.out, args.out))
        info = {"label": a["label"], "file": a["file"], "n": a["n"], "sa": a["sa"], "aspect_ratio": r}
        pngs = post.rotation_figures(info, tables, cfg.shear_rate, args.out, meta,
                                     theta0=float(np.radians(scale.tilt_deg)), note=scale.note())
        records.append(dict(info, modes=modes, figures=[os.path.relpath(p, args.out) for p in pngs],
                            jeffery={"aspect_ratio": r, "period_strain": post.jeffery_period(r),
                                     "frac_within_20deg": post.jeffery_fraction(r)}))
        for mode, v in modes.items():
            print(f"{a['label']} ({a['n']} spheres, S.A. {a['sa']:.2f}) {mode}: period {v['jeffery_period_strain']:.3g} "
                  f"strain ({v['period_method']}), within 20 deg {v['frac_within_20deg']:.3f}, "
                  f"{v['orbits']:.2f} orbits; Jeffery r = {r:.2f}: {v['jeffery_theory_period_strain']:.3g}, "
                  f"{v['jeffery_theory_frac_within_20deg']:.3f}")
    path = post.write_summary(args.out, records, scale.name, time.perf_counter() - t0, meta)
    print(f"summary: {path}")
    return 0


def main(argv=None) -> int:
    return run_script("rotation.py", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
