"""One aggregate in the paper's shear flow u = gamma y e_z (the paper's Figs 7-8), or in another flow.

    yade -n -x yade_scripts/shear_single.py --agg rod:12 --strain 40 --out rod12.csv
    yade -n -x yade_scripts/shear_single.py --agg doublet --mode flexible --strain 10 --out d.csv

The aggregate is a builtin (monomer, doublet, rod:N, tetrahedron) or an
aggregate file (our CSV, a LAMMPS data file, a LAMMPS/LIGGGHTS dump, extended XYZ: docs/interop.md).  --mode rigid (a YADE clump) or flexible (free spheres
held by JKR bonds and Becker-Briesen springs).  --flow picks the background
flow (default the paper's simple shear), --shear-rate its rate.  CSV columns:
t_s, omega_x, omega_y, omega_z (rad/s: the aggregate's angular velocity), n1_x,
n1_y, n1_z (unit vector along the longest principal semi-axis, eqs 12-14; NaN
for a monomer, which has none); flexible mode adds bond_min_m, bond_max_m,
n_bonds.  A JSON sidecar records every parameter and the aggregate's morphology.
--vtk DIR [--vtk-every N]: VTK frames for ParaView (YADE's VTKRecorder: DIR/frame-spheres.<iter>.vtu,
time index DIR/frame.pvd); --vtk DIR --vtk-every-strain S instead: a frame at every strain k S up to
--strain, from the steps' dense output (DIR/frame-strain.<k>.vtu, same layout: an animation that does
not jump with the adaptive step).  --dump FILE (.dump LAMMPS text dump, .xyz extended XYZ)
[--dump-every-strain X]: every sphere's centre, radius and aggregate at a fixed strain interval (OVITO, ASE).
Inputs and the output path (its free space too) are checked before the run; the output is written
atomically, or, where it cannot be at the end (the disk filled), to a named rescue file (one line
says where).  Exit status: 0 done, 2 bad input or the output in a rescue file, 130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.yade.dump import add_dump_options, dump_from_args  # noqa: E402
from engines.cli import (add_run_options, add_vtk_options, config_from_args, input_errors,  # noqa: E402
                         parse_quat, script_main, vtk_from_args, yade_argv)
from engines.dynamics import MODES  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="shear_single.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agg", default="rod:12", help="monomer, doublet, rod:N, tetrahedron, or an aggregate file "
                   "(CSV, LAMMPS data, LAMMPS/LIGGGHTS dump, extended XYZ; [FORMAT][,options]:PATH)")
    p.add_argument("--strain", type=float, default=20.0, help="total strain gamma t to simulate")
    p.add_argument("--quat", default="0,-0.7071067811865476,0,0.7071067811865476",
                   help="initial orientation x,y,z,w applied about the centre of mass (default turns the "
                        "builtins' x axis onto the flow direction z, so rods tumble in the shear plane)")
    p.add_argument("--mode", choices=tuple(MODES), default="rigid", help="rigid clump or bonded free spheres")
    p.add_argument("--out", default=None, help="time-series CSV (+ JSON sidecar)")
    add_run_options(p, flow=True)
    add_vtk_options(p)
    p.add_argument("--vtk-every-strain", type=float, default=None, metavar="S",
                   help="with --vtk: a frame every S of strain (gamma t) instead of every N steps")
    add_dump_options(p)
    return p


def _main(argv) -> int:
    args = build_parser().parse_args(yade_argv(argv))
    from engines.aggregates import resolve_aggregate
    from engines.outputs import check_writable, save_or_rescue
    from engines.yade.runs import run_shear_single

    if not (args.strain > 0 and args.strain < float("inf")):
        raise InputError(f"--strain must be finite and > 0, got {args.strain}")
    quat = parse_quat(args.quat, "--quat")
    with input_errors():
        cfg = config_from_args(args)
        agg = resolve_aggregate(args.agg, cfg.radius)
    check_writable(args.out, "--out", need_bytes=8192 + int(200 * args.strain / cfg.control.max_strain_step))
    vtk = vtk_from_args(args)
    every_strain = args.vtk_every_strain
    if every_strain is not None:
        if vtk is None:
            raise InputError("--vtk-every-strain needs --vtk DIR")
        if not (0 < every_strain < float("inf")):
            raise InputError(f"--vtk-every-strain must be finite and > 0, got {every_strain}")
        if args.vtk_every != 1:
            raise InputError("give --vtk-every (steps) or --vtk-every-strain (strain), not both")
    meta = {"script": "shear_single.py", "agg": args.agg, "mode": args.mode, "strain": args.strain,
            "config": cfg.to_dict(), "vtk_every_strain": every_strain}
    if vtk:
        from engines.yade.vtk import VtkOptions
        vtk = VtkOptions(*vtk, meta=meta, interval_s=None if every_strain is None else every_strain / cfg.shear_rate)
    dump = dump_from_args(args, meta)
    run = run_shear_single(agg, cfg, args.strain, mode=args.mode, orientation=quat, vtk=vtk, dump=dump)
    print(f"{args.agg} ({args.mode}): {run.summary()}")
    if vtk:
        print(f"VTK: {os.path.join(vtk.folder, vtk.prefix)}.pvd")
    if dump:
        print(f"dump: {dump.file}")
    if args.out:
        save_or_rescue(lambda p: run.save(p, meta), args.out, "the time series")
    return 0


main = script_main(__name__, "shear_single.py", _main)
