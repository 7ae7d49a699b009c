"""Convert an aggregate between this project's CSV and the particle-code formats.

    /usr/bin/python3 yade_scripts/convert_aggregate.py data/aggregates/agg_n010_id000170.csv agg.data
    /usr/bin/python3 yade_scripts/convert_aggregate.py "dump,frame=last:post/dump.liggghts" agg.csv
    /usr/bin/python3 yade_scripts/convert_aggregate.py rod:5 rod5.xyz --radius 5e-7

IN: a builtin (monomer, doublet, rod:N, tetrahedron; size from --radius) or a file in any format
(the format from its content or extension, or FORMAT[,frame=N,units=U,radius=R]:PATH:
docs/interop.md).  OUT: the format from its extension: .data (or .lmp, .lammps) a LAMMPS data file
(atom_style sphere, units si: id type diameter density x y z), .dump (.lammpstrj) a LAMMPS text
dump (id type mol x y z radius), .xyz (.extxyz) extended XYZ (species pos radius body), .csv ours;
or FORMAT:PATH.  The input is validated as every aggregate (equal radii, no overlap, connected,
a radius ~1e-7..1e-5 m); centres are written as read (--centre: about the centre of mass) with 17
significant digits, so a file read back gives the same numbers.  OUT gets a JSON sidecar (the
input, the aggregate, the options); data and extended-XYZ files also carry the parameters in
their header/comment line.
Exit status: 0 done, 2 bad input (one line on stderr), 130 interrupted.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.cli import input_errors, script_main, yade_argv  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="convert_aggregate.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="builtin name or aggregate file ([FORMAT][,options]:PATH)")
    p.add_argument("output", metavar="OUT", help="file to write (format from the extension, or FORMAT:PATH)")
    p.add_argument("--radius", type=float, default=None,
                   help="primary radius a, m: the size of a builtin (default: the run's 5e-07), or the radius "
                        "a file must have")
    p.add_argument("--density", type=float, default=None,
                   help="particle density written to a LAMMPS data file, kg/m^3 (default: the run's 1000)")
    p.add_argument("--centre", action="store_true", help="write the centres about the centre of mass")
    return p


def _main(argv) -> int:
    args = build_parser().parse_args(yade_argv(argv))
    from engines.aggregates import resolve_aggregate, save_any
    from engines.aggregates.formats import format_of_output, is_builtin
    from engines.config import RunConfig
    from engines.outputs import check_writable, write_sidecar

    defaults = RunConfig()
    density = defaults.density if args.density is None else args.density
    if not (density > 0 and density < float("inf")):
        raise InputError(f"--density must be finite and > 0 (kg/m^3), got {args.density}")
    builtin_radius = defaults.radius if args.radius is None else args.radius
    with input_errors():
        path, fmt = format_of_output(args.output, "OUT")
        check_writable(path, "OUT")
        agg = resolve_aggregate(args.input, builtin_radius if is_builtin(args.input) else args.radius)
    if os.path.exists(path) and os.path.exists(args.input) and os.path.samefile(path, args.input):
        raise InputError(f"IN and OUT are the same file {path!r}")
    if args.centre:
        agg = agg.centred()
    meta = {"script": "convert_aggregate.py", "converted_from": args.input}
    save_any(args.output, agg, density=density, meta=meta)
    write_sidecar(path, dict(meta, format=fmt, n=agg.n, radius_m=agg.radius, density_kg_m3=density,
                             centred=args.centre, units="si (m, kg/m^3)", input_metadata=agg.metadata))
    print(f"{args.input} -> {path} ({fmt}): {agg.n} spheres of radius {agg.radius:.6g} m")
    return 0


main = script_main(__name__, "convert_aggregate.py", _main)
