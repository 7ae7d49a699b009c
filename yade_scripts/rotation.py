"""Rotation in shear, the paper's Figs 7-8: two library aggregates, rigid and flexible, Jeffery orbits.

    /usr/bin/python3 yade_scripts/rotation.py --library data/aggregates --out out/rotation --scale quick
    make rotation [ROT_LIB=data/aggregates] [ROT_OUT=out/rotation] [ROT_SCALE=quick|full]

From the library (summary.csv) the 12-sphere aggregate with S.A. nearest 3.3 ('rod-like') and the
6-sphere one with S.A. nearest 1.5 ('round'); --rod FILE / --round FILE override the picks.  Each
runs in simple shear as a rigid clump and as bonded free spheres (JKR + tangential springs) for
the orbits of --scale (engines.studies.rotation.SCALES: full = 3 orbits in both modes, quick = 3
rigid and 1.1 flexible, i.e. two or three half orbits, labelled), started with its longest axis in the shear plane 70 deg from the
flow.  Writes OUT/tables/<label>_<mode>.csv (time series, as shear_single.py), the paper's figures
(Fig 7 the rod-like aggregate, Fig 8 the round one): OUT/fig7a_omega_x_rod-like.png (omega_x/(gamma/2),
rigid and flexible overlaid, Jeffery's equivalent spheroid dashed, a sphere's 1 dotted),
OUT/fig7b_n1_z_rod-like.png (n1_z), OUT/fig7c_rod-like.png (the aggregate as it starts), fig8a-c
likewise; OUT/rotation_summary.json and .csv (per aggregate and mode: the period in strain units and
how it was measured, per complete orbit the range of omega_x/(gamma/2), its mean, the time below 0.5,
the alignment of n1 with the flow, beside Jeffery's theory), each with a JSON sidecar, and
OUT/rotation_runs.csv (one row per run, + sidecar).  python3 -m postproc.rotation OUT redoes the
analysis from the tables (nothing run).
The runs go to --jobs local processes through the campaign runner: its journal
OUT/rotation_runs.csv.journal lets a killed run resume (finished runs whose table is there are
not rerun; a failed run is rerun).  Method: engines/studies/rotation.py.
Exit status: 0 done, 1 a run failed (its message on stderr), 2 bad input (one line on stderr),
130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.cli import add_run_options, config_from_args, input_errors, script_main, yade_argv  # noqa: E402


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


def _main(argv) -> int:
    args = build_parser().parse_args(yade_argv(argv))
    from engines.studies.rotation import RotationSpec, rotation_scale, run_rotation
    from postproc import rotation as analysis

    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    with input_errors("--orbits: "):
        scale = rotation_scale(args.scale, args.orbits)
    with input_errors():
        spec = RotationSpec(args.library, args.out, scale, config_from_args(args), args.jobs, args.rod, args.round)
    return run_rotation(spec, analysis)


main = script_main(__name__, "rotation.py", _main)
