"""One encounter of two rigid aggregates in the paper's shear flow (section 2.3).

    yade -n -x yade_scripts/encounter.py --i monomer --j rod:3 --x0 0.25 --y0 0.5 --out run.csv
    /usr/bin/python3 yade_scripts/encounter.py ...        (with PYTHONPATH including YADE's py dir)

Aggregate i sits with its centre of mass at the origin, j starts at
(x0, y0, -upstream) (R_out,i + R_out,j).  Orientations: --quat-i/--quat-j
(x,y,z,w) or random from --seed.  The run stops at contact (gap below
--contact-gap), when j has passed i by --miss-factor (R_out,i + R_out,j) or
drifted back upstream by --recede-factor beyond its start ('missed'), or
at --max-strain / --max-steps ('undetermined'; a strain limit that ends it before
j can reach i is refused, a step limit that does is warned about).  Outputs: --out CSV (one row:
outcome, steps, t_end_s, strain_end, min_gap_m, max_y_dev, wall_s) with a JSON
sidecar of every parameter; --trajectory CSV (t_s, x_m, y_m, z_m, min_gap_m:
j's centre of mass relative to i's); --vtk DIR [--vtk-every N]: VTK frames for ParaView
(YADE's VTKRecorder: DIR/frame-spheres.<iter>.vtu, time index DIR/frame.pvd); --dump FILE
(.dump LAMMPS text dump, .xyz extended XYZ) [--dump-every-strain X]: every sphere's centre, radius and
aggregate at a fixed strain interval, for OVITO and ASE (docs/interop.md).  Aggregates: a builtin or a
file (our CSV, a LAMMPS data file, a LAMMPS/LIGGGHTS dump, extended XYZ; FORMAT,options:PATH).  Every input and output path is checked before the
run (a start in contact or overlap, a solve too large for the memory, an output that
cannot be written are refused); outputs are written atomically.
An output that cannot be written at the end (the disk filled) goes to a named rescue file
(one line says where).  Exit status: 0 done, 2 bad input or an output kept in a rescue file
(one line on stderr), 130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.yade.dump import add_dump_options, dump_from_args  # noqa: E402
from engines.cli import (add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         add_vtk_options, config_from_args, dataclass_from_args, input_errors, script_main,
                         stop_from_args, vtk_from_args, yade_argv)
from engines.encounter import StartPlacement  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="encounter.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("pair and start")
    g.add_argument("--i", default="monomer", help="aggregate i: monomer, doublet, rod:N, tetrahedron, or a file: CSV, LAMMPS data, "
                   "LAMMPS/LIGGGHTS dump, extended XYZ ([FORMAT][,frame=N,units=U,radius=R]:PATH; docs/interop.md)")
    g.add_argument("--j", default="monomer", help="aggregate j (as --i)")
    add_dataclass_options(p, StartPlacement, only=("x0", "y0", "quat_i", "quat_j"), group=g,
                          defaults={"quat_i": None, "quat_j": None})      # None: a random orientation
    g.add_argument("--seed", type=int, default=0, help="seed of the random orientations (--quat-i/-j not given)")
    add_stop_options(p)
    o = p.add_argument_group("output")
    o.add_argument("--out", default=None, help="outcome CSV (one row) + JSON sidecar")
    o.add_argument("--trajectory", default=None, help="trajectory CSV of j relative to i")
    add_run_options(p)
    add_vtk_options(p)
    add_dump_options(p)
    return p


def _main(argv) -> int:
    args = build_parser().parse_args(yade_argv(argv))
    import numpy as np

    from engines.aggregates import random_quaternion, resolve_aggregate
    from engines.encounter import EncounterSetup, approach_strain, short_step_limit, unreachable_stop
    from engines.outputs import check_writable, save_each
    from engines.yade.runs import run_encounter

    with input_errors():
        cfg = config_from_args(args)
        agg_i = resolve_aggregate(args.i, cfg.radius)
        agg_j = resolve_aggregate(args.j, cfg.radius)
        rng = np.random.default_rng(args.seed)
        quats = {k: getattr(args, "__" + k) or random_quaternion(rng) for k in ("quat_i", "quat_j")}   # i first
        upstream, stop = stop_from_args(args)
        start = dataclass_from_args(StartPlacement, args, **quats)
        setup = EncounterSetup(start, stop)
    if unreachable_stop(setup):
        raise InputError(unreachable_stop(setup))
    if short_step_limit(setup, cfg.control.max_strain_step):
        print(f"encounter.py: warning: {short_step_limit(setup, cfg.control.max_strain_step)}", file=sys.stderr)
    if args.out and args.trajectory and os.path.abspath(args.out) == os.path.abspath(args.trajectory):
        raise InputError(f"--out and --trajectory name the same file {args.out!r}")
    check_writable(args.out, "--out", need_bytes=8192)
    rows = min(approach_strain(start), 1e7) / cfg.control.max_strain_step     # at least, at ~100 B a row
    check_writable(args.trajectory, "--trajectory", need_bytes=8192 + int(100 * rows))
    vtk = vtk_from_args(args)
    meta = {"script": "encounter.py", "i": args.i, "j": args.j, "seed": args.seed,
            "setup": dict(start.__dict__, **stop.__dict__), "config": cfg.to_dict()}
    if vtk:
        from engines.yade.vtk import VtkOptions
        vtk = VtkOptions(*vtk, meta=meta)
    dump = dump_from_args(args, meta)
    run = run_encounter(agg_i, agg_j, setup, cfg, trajectory=args.trajectory is not None, vtk=vtk, dump=dump)
    print(" ".join(f"{k}={v}" for k, v in run.outcome.as_row().items()))
    if vtk:
        print(f"VTK: {os.path.join(vtk.folder, vtk.prefix)}.pvd")
    if dump:
        print(f"dump: {dump.file}")
    save_each([(lambda p: run.save(meta, out=p), args.out, "the outcome"),
               (lambda p: run.save(meta, trajectory=p), args.trajectory, "the trajectory")])
    return 0


main = script_main(__name__, "encounter.py", _main)
