"""Collision map of one aggregate pair (the paper's section 2.3 grid), or of every pair in a table.

    /usr/bin/python3 yade_scripts/collision_map.py --i monomer --j rod:3 --out map.csv [--jobs K]
    yade -n -x yade_scripts/collision_map.py --i agg6.csv --j agg5.csv --out map.csv
    mpiexec -n K /usr/bin/python3 -m mpi4py.futures yade_scripts/collision_map.py --executor mpi ...
    /usr/bin/python3 yade_scripts/collision_map.py --table pairs.txt --out-dir out/campaign

(plain python needs PYTHONPATH=<repo>:/usr/lib/x86_64-linux-gnu/yade-double/py and
OMP_NUM_THREADS=1; as root mpiexec needs --allow-run-as-root, on few cores --oversubscribe.)
Grid, orientations, columns, resume and the table format: engines/studies/collision_map.py.
Table mode: row options override the command line's; each pair goes to OUT-DIR/<pair_id>.csv;
all rows are validated before any work starts; one worker pool serves all pairs.
Exit status: 0 all encounters ran, 3 some ended in outcome 'error' (the CSV is still written),
1 incomplete, 2 bad input, 130 interrupted.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread per process
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.campaign import EXECUTORS, CampaignError, CampaignOptions  # noqa: E402
from engines.cli import (InputError, add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         config_from_args, dataclass_from_args, stop_from_args, yade_argv)
from engines.studies import collision_map as cm  # noqa: E402

_SPEC_OPTIONS = ("i", "j", "pair_id", "grid_n", "reps", "extra_y0", "seed")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="collision_map.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("pair and grid (engines.studies.collision_map.MapSpec)")
    add_dataclass_options(p, cm.MapSpec, only=_SPEC_OPTIONS, group=g)
    add_stop_options(p)
    o = p.add_argument_group("output")
    o.add_argument("--out", default=None, help="output CSV (+ .json sidecar, + .journal resume record)")
    o.add_argument("--trajectories", nargs="?", const="", default=None, metavar="DIR",
                   help="write one trajectory CSV per encounter into DIR (default DIR: OUT.traj)")
    o.add_argument("--table", default=None, help="table of pairs (header line, then 'i j [options]' per line)")
    o.add_argument("--out-dir", default=None,
                   help="output folder: OUT-DIR/<pair_id>.csv (table mode: one CSV per pair); --out wins")
    x = p.add_argument_group("execution")
    x.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local processes (fork), MPI (under mpiexec -m mpi4py.futures) or serial")
    x.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    x.add_argument("--retry-errors", action="store_true", help="rerun encounters journalled as errors")
    x.add_argument("--restart", action="store_true",
                   help="if the journal was written with other parameters, move it aside and start afresh")
    x.add_argument("--progress-interval", type=float, default=1.0, help="seconds between progress lines")
    x.add_argument("--quiet", action="store_true", help="no progress lines")
    add_run_options(p)
    return p


def spec_from_args(args, out=None) -> cm.MapSpec:
    try:
        upstream, stop = stop_from_args(args)
        config = config_from_args(args)
    except (ValueError, TypeError) as exc:
        raise InputError(f"bad run option: {exc}") from None
    return dataclass_from_args(cm.MapSpec, args, upstream=upstream, stop=stop, config=config, out=out or args.out,
                               out_dir=args.out_dir, trajectories=args.trajectories)


def table_specs(parser, argv, args):
    """One MapSpec per table row (row options after the command line's) and where each came from."""
    if not args.out_dir:
        raise InputError("--table needs --out-dir")
    specs, origins = [], []
    for lineno, i, j, tok in cm.read_table(args.table):
        origin = f"{args.table}:{lineno}"
        try:
            a = parser.parse_args(list(argv) + ["--i", i, "--j", j] + list(tok))
        except SystemExit:
            raise InputError(f"{origin}: bad options {tok}") from None
        pid = getattr(a, "__pair_id") or cm.default_pair_id(i, j)
        if a.trajectories:
            a.trajectories = os.path.join(a.trajectories, pid)
        try:
            specs.append(spec_from_args(a, out=os.path.join(args.out_dir, pid + ".csv")))
        except InputError as exc:
            raise InputError(f"{origin}: {exc}") from None
        origins.append(origin)
    return specs, origins


def main(argv=None) -> int:
    parser = build_parser()
    argv = yade_argv(argv)
    args = parser.parse_args(argv)
    try:
        specs, origins = table_specs(parser, argv, args) if args.table else ([spec_from_args(args)], None)
        options = CampaignOptions(executor=args.executor, jobs=args.jobs, progress_interval_s=args.progress_interval,
                                  quiet=args.quiet, retry_errors=args.retry_errors, restart=args.restart)
        res = cm.run_maps(specs, options, origins)
    except (InputError, CampaignError) as exc:
        print(f"collision_map.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("collision_map.py: interrupted; finished encounters are in the .journal file: "
              "run the same command again to resume", file=sys.stderr)
        return 130
    if res.n_errors:
        print(f"collision_map.py: {res.n_errors} encounter(s) ended in outcome 'error' "
              f"(messages in the .journal and .json files; --retry-errors reruns them)", file=sys.stderr)
    return res.exit_status


if __name__ == "__main__":
    sys.exit(main())
