"""Collision efficiency (eq 11) of two monomers by limiting trajectories: no grid, no Monte Carlo.

    /usr/bin/python3 yade_scripts/sphere_alpha.py --out mm_alpha.csv
    /usr/bin/python3 yade_scripts/sphere_alpha.py --colloid-vdw-cutoff none --rel-tol 1e-3 --out nocut.csv
    yade -n -x yade_scripts/sphere_alpha.py ...                 (the same; YADE is not needed)

The capture region of two equal spheres in the start plane z0 = -upstream (R_out,i + R_out,j) is
bounded by limiting trajectories: at each azimuth phi of the start point (x0, y0) = rho (cos phi,
sin phi) the capture radius rho*(phi) is bracketed by bisection, and alpha = int rho*^3 sin(phi) dphi
(eq 11 over the grid's square) by a product rule refined where its error is largest, until the
error bound (bracket half-width + quadrature error estimated by refinement) is at most --rel-tol
alpha (engines/studies/sphere_alpha.py; docs/model_choices.md).  Every encounter is the collision
maps' (same start plane, stop criteria, colloid laws, hydrodynamics and step control: every option
below), run by a YADE-free driver.  Prints `alpha = X +/- ERR`; --out: the boundary points (one row
per azimuth: phi, rho_lo, rho_hi, rho, x0, y0, ...) with a JSON sidecar of every parameter and the
result.  Exit status: 0 done (also when the bound misses --rel-tol at --max-azimuths: the line says
NOT converged and the sidecar has converged = false), 2 bad input (one line on stderr), 130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.cli import (add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         config_from_args, dataclass_from_args, input_errors, script_main, stop_from_args,
                         yade_argv)
from engines.studies.sphere_alpha import SphereAlphaParams  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphere_alpha.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_dataclass_options(p, SphereAlphaParams, only=("rel_tol", "azimuths", "max_azimuths"),
                          group=p.add_argument_group("resolution (engines.studies.sphere_alpha.SphereAlphaParams)"))
    add_stop_options(p)
    g = p.add_argument_group("pair")
    g.add_argument("--i", default="monomer", help="sphere i: monomer, or an aggregate CSV of one sphere")
    g.add_argument("--j", default="monomer", help="sphere j (as --i)")
    g.add_argument("--pair-id", default="monomer__monomer", help="name of the pair in the alpha CSV")
    o = p.add_argument_group("output")
    o.add_argument("--out", default=None, help="boundary CSV (one row per azimuth) + JSON sidecar")
    o.add_argument("--alpha-out", default=None,
                   help="one-row alpha CSV (pair_id, alpha, err, alpha_lo, alpha_hi, ...) + JSON sidecar; a rerun "
                        "with the same parameters and both outputs finished only prints the result")
    o.add_argument("--quiet", action="store_true", help="no progress line per refinement round")
    add_run_options(p)
    return p


def _main(argv) -> int:
    args = build_parser().parse_args(yade_argv(argv))
    from engines.aggregates import resolve_aggregate
    from engines.errors import InputError
    from engines.outputs import check_writable, write_csv_rows, write_sidecar
    from engines.studies import sphere_alpha as sa

    with input_errors():
        cfg = config_from_args(args)
        upstream, stop = stop_from_args(args)
        params = dataclass_from_args(SphereAlphaParams, args, upstream=upstream, stop=stop, config=cfg)
        sizes = [resolve_aggregate(s, cfg.radius).n for s in (args.i, args.j)]
    if sizes != [1, 1]:
        raise InputError(f"the limiting-trajectory alpha needs two single spheres, got {sizes[0]} and {sizes[1]} "
                         "spheres (collision_map.py or adaptive_map.py map any pair)")
    outs = [(f, cols) for f, cols in ((args.out, sa.BOUNDARY_COLUMNS), (args.alpha_out, sa.ALPHA_COLUMNS)) if f]
    for f, name in ((args.out, "--out"), (args.alpha_out, "--alpha-out")):
        check_writable(f, name)
    rec = sa.record(params, args.i, args.j)
    done = [sa.finished(f, rec) for f, _ in outs]
    if outs and all(done):
        print(f"alpha = {done[0]['alpha']:.6f} +/- {done[0]['err']:.2g}  (finished before: {outs[0][0]})")
        return 0
    res = sa.sphere_alpha(params, progress=None if args.quiet else (lambda m: print(m, flush=True)))
    print(f"alpha = {res.alpha:.6f} +/- {res.err:.2g}")
    print(f"  {res.summary()}")
    side = sa.sidecar(params, res, args.pair_id, args.i, args.j)
    rows = {sa.BOUNDARY_COLUMNS: res.boundary, sa.ALPHA_COLUMNS: [sa.alpha_row(params, res, args.pair_id, args.i,
                                                                               args.j)]}
    for f, cols in outs:
        write_csv_rows(f, cols, rows[cols])
        write_sidecar(f, dict(side, columns=list(cols)))
        print(f"CSV: {f} (+ .json sidecar)")
    return 0


main = script_main(__name__, "sphere_alpha.py", _main)
