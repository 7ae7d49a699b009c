"""Collision map of one aggregate pair (the paper's section 2.3 grid), or of every pair in a table.

    /usr/bin/python3 yade_scripts/collision_map.py --i monomer --j rod:3 --out map.csv [--jobs K]
    yade -n -x yade_scripts/collision_map.py --i agg6.csv --j agg5.csv --out map.csv
    mpiexec -n K /usr/bin/python3 -m mpi4py.futures yade_scripts/collision_map.py --executor mpi ...
    /usr/bin/python3 yade_scripts/collision_map.py --table pairs.txt --out-dir out/campaign

(plain python needs PYTHONPATH=<repo>:/usr/lib/x86_64-linux-gnu/yade-double/py and
OMP_NUM_THREADS=1; as root mpiexec needs --allow-run-as-root, on few cores --oversubscribe.)
Grid, orientations, columns, resume and the table format: engines/studies/collision_map.py.
--design adaptive|qmc samples start points (and orientations) instead of the grid, to a target
half-width (--est-target-half-width) or a budget (--est-max-encounters): docs/designs.md.
Table mode: row options override the command line's; each pair goes to OUT-DIR/<pair_id>.csv (a pair id is
a name, not a path; --out is refused there); all rows are validated first; one worker pool serves all pairs.
Exit status: 0 all encounters ran, 3 some ended in outcome 'error' (the CSV is still written),
1 incomplete, 2 bad input, 130 interrupted (Ctrl-C), 143 / 129 terminated (SIGTERM / SIGHUP).
Killed in any way (SIGKILL included), the campaign leaves no worker behind: run it again to resume.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread per process
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.campaign import CampaignError, CampaignOptions, Terminated, terminate_as_interrupt  # noqa: E402
from engines.errors import InputError  # noqa: E402
from engines.cli import (add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         config_from_args, dataclass_from_args, stop_from_args, yade_argv)
from engines.studies import collision_map as cm, designs  # noqa: E402


def build_parser(argv=()) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="collision_map.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("pair and grid (engines.studies.collision_map.MapSpec)")
    add_dataclass_options(p, cm.MapSpec, only=("i", "j", "pair_id", "grid_n", "reps", "extra_y0", "seed"), group=g)
    designs.add_design_options(p, argv)
    add_stop_options(p)
    o = p.add_argument_group("output")
    add_dataclass_options(p, cm.MapSpec, only=("out", "trajectories", "out_dir"), group=o)
    o.add_argument("--table", default=None, help="table of pairs (header line, then 'i j [options]' per line)")
    x = p.add_argument_group("execution (engines.campaign.CampaignOptions)")
    add_dataclass_options(p, CampaignOptions, skip=("label",), group=x)
    add_run_options(p)
    return p


def spec_from_args(args, out=None):
    """(MapSpec, CampaignOptions) of parsed options; InputError for a bad run option."""
    try:
        upstream, stop = stop_from_args(args)
        config = config_from_args(args)
        options = dataclass_from_args(CampaignOptions, args)
    except (ValueError, TypeError) as exc:
        raise InputError(f"bad run option: {exc}") from None
    overrides = {"out": out} if out else {}
    return dataclass_from_args(cm.MapSpec, args, upstream=upstream, stop=stop, config=config, **overrides), options


def table_specs(parser, argv, args):
    """One (MapSpec, CampaignOptions) per table row (row options after the command line's), and origins."""
    if getattr(args, "__out"):
        raise InputError("--out names one map's CSV: with --table each pair goes to OUT-DIR/<pair_id>.csv")
    rows, origins, seen = [], [], {}
    for lineno, i, j, tok in cm.read_table(args.table):
        origin = f"{args.table}:{lineno}"
        designs.check_table_row(tok, origin)
        try:
            a = parser.parse_args(list(argv) + ["--i", i, "--j", j] + list(tok))
        except SystemExit:
            raise InputError(f"{origin}: bad options {tok}") from None
        out_dir = getattr(a, "__out_dir")
        if not out_dir:
            raise InputError("--table needs --out-dir")
        if getattr(a, "__out"):
            raise InputError(f"{origin}: --out is not a row option (each pair goes to OUT-DIR/<pair_id>.csv)")
        pid = cm.check_pair_id(getattr(a, "__pair_id") or cm.default_pair_id(i, j), origin)
        if pid in seen:
            raise InputError(f"{origin}: pair id {pid!r} repeats line {seen[pid]}")
        seen[pid] = lineno
        if getattr(a, "__trajectories"):
            setattr(a, "__trajectories", os.path.join(getattr(a, "__trajectories"), pid))
        try:
            rows.append(spec_from_args(a, out=os.path.join(out_dir, pid + ".csv")))
        except InputError as exc:
            raise InputError(f"{origin}: {exc}") from None
        origins.append(origin)
    return rows, origins


def main(argv=None) -> int:
    argv = yade_argv(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        with terminate_as_interrupt():
            top = spec_from_args(args)
            rows, origins = table_specs(parser, argv, args) if args.table else ([top], None)
            design, params = designs.design_from_args(args)
            res = designs.run_design_maps(design, params, [spec for spec, _ in rows], [opts for _, opts in rows],
                                          origins, pool_options=top[1])
    except (InputError, CampaignError) as exc:
        print(f"collision_map.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        how = f"terminated ({exc})" if isinstance(exc, Terminated) else "interrupted"
        print(f"collision_map.py: {how}; finished encounters are in the .journal file: "
              "run the same command again to resume", file=sys.stderr)
        return 128 + exc.signum if isinstance(exc, Terminated) else 130
    if res.n_errors:
        print(f"collision_map.py: {res.n_errors} encounter(s) ended in outcome 'error' "
              f"(messages in the .journal and .json files; --retry-errors reruns them)", file=sys.stderr)
    return res.exit_status


if __name__ == "__main__":
    sys.exit(main())
