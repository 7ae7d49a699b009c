"""Generate a library of aggregates by a shear-aggregation process (the paper's section 2.2).

    /usr/bin/python3 yade_scripts/generate_aggregates.py --out out/aggregates --seed 0 --max-size 20
    yade -n -x yade_scripts/generate_aggregates.py --out lib --realisation instant --max-size 100 --n-particles 1000
(plain python needs PYTHONPATH=<repo>:/usr/lib/x86_64-linux-gnu/yade-double/py and OMP_NUM_THREADS=1.)

--n-particles N0 monomers at --volume-fraction (paper: 1e-4) aggregate at the rates of eq 10
with outer radii; each sampled encounter is realised by --realisation dem (one DEM encounter:
SD hydrodynamics + van der Waals, flux-weighted impact point, merged with the DEM contact
geometry) or instant (ballistic hit-and-stick).  With --fill-sizes the process continues until
every size 2..--max-size has formed.  Output folder: agg_n<N>_id<id>.csv (every aggregate
formed), summary.csv (+ .json: every parameter, statistics, timings), events.csv, figures/
(sa_vs_n, rg_vs_n, aggregates; + .json).  Method and formats: engines/studies/aggregate_library.py.
The same --seed and options give an identical library (wall times only in the sidecar), for
any --jobs (the events after a running one are realised speculatively on the other workers; a
merge discards them) and across interruptions: every realisation is journalled in
DIR/events.journal, and the same command resumes a killed run (Ctrl-C, SIGTERM, SIGKILL:
only the realisations in flight are lost); other parameters are refused with the first
differing one named (--restart moves the old journal aside).
--from-record DIR/summary.csv.json takes every parameter of the library from that sidecar
(none from today's defaults: make aggregates); --compare DIR then says "identical" or
"differs: ..." (exit 1); --compare-only compares --out with --compare without generating
(make aggregates-check).
Inputs and the output folder are checked before the run; every file is written atomically.
Exit status: 0 done (a warning names sizes that could not be formed), 1 differs (--compare),
2 bad input (one line on stderr), 130 interrupted, 143 / 129 terminated (SIGTERM / SIGHUP).
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.aggregates.growth import DemRealisationOptions  # noqa: E402
from engines.aggregates.montecarlo import MonteCarloParams  # noqa: E402
from engines.errors import InputError  # noqa: E402
from engines.cli import (add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         config_from_args, dataclass_from_args, input_errors, script_main, stop_from_args, str2bool,
                         yade_argv)
from engines.studies.aggregate_library import LibrarySpec  # noqa: E402

_MC_OPTIONS = ("n_particles", "volume_fraction", "max_size", "max_consecutive_misses")   # radius, rate: run options


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="generate_aggregates.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("aggregation process")
    add_dataclass_options(p, LibrarySpec, only=("out", "seed", "realisation", "fill_sizes", "max_rounds"), group=g)
    g.add_argument("--from-record", metavar="SIDECAR", default=None,
                   help="every library parameter from this summary.csv.json (the other library options are "
                        "refused; only --out, --jobs, --restart, progress and output options apply)")
    g.add_argument("--compare", metavar="DIR", default=None,
                   help="after generating, compare with the library in DIR: prints identical / differs: ...")
    g.add_argument("--compare-only", action="store_true",
                   help="do not generate: compare the library in --out with --compare's")
    add_dataclass_options(p, MonteCarloParams, only=_MC_OPTIONS, group=g, defaults={"n_particles": 200})
    d = p.add_argument_group("DEM encounter (--realisation dem)")
    add_stop_options(p, group=d)
    add_dataclass_options(p, DemRealisationOptions, only=("region",), group=d)
    o = p.add_argument_group("output")
    o.add_argument("--figures", type=str2bool, default=True, help="write DIR/figures (true/false)")
    o.add_argument("--n-draw", type=int, default=4, help="aggregates drawn in figures/aggregates.png")
    add_dataclass_options(p, LibrarySpec, only=("jobs", "restart", "progress_interval_s", "quiet"), group=o)
    add_run_options(p)
    return p


#: options that run a library without changing it (allowed with --from-record)
_RUN = ("out", "jobs", "restart", "quiet", "progress_interval_s")
_RUN_ONLY = _RUN + ("from_record", "compare", "compare_only", "figures", "n_draw")


def _spec(parser, argv, args) -> LibrarySpec:
    """The LibrarySpec of the options, or of --from-record (refusing options that would change it)."""
    from engines.studies.library_run import spec_from_record_file
    if args.from_record is None:
        with input_errors():
            cfg = config_from_args(args)
            upstream, stop = stop_from_args(args)
            return dataclass_from_args(
                LibrarySpec, args, config=cfg, argv=tuple(argv),
                monte_carlo=dataclass_from_args(MonteCarloParams, args, radius=cfg.radius, shear_rate=cfg.shear_rate),
                dem=dataclass_from_args(DemRealisationOptions, args, upstream=upstream, stop=stop))
    changed = sorted(k for k, v in vars(args).items() if k.split("__")[-1] not in _RUN_ONLY
                     and not k.startswith("__fields__") and v != parser.get_default(k))
    if changed:
        raise InputError(f"--from-record takes every library parameter from the record; do not also set "
                         f"--{'-'.join(p for p in changed[0].split('__') if p).replace('_', '-')}")
    return spec_from_record_file(args.from_record, argv=tuple(argv), **{k: getattr(args, "__" + k) for k in _RUN})


def _main(argv) -> int:
    from engines.campaign import terminate_as_interrupt
    from engines.studies.library_run import report_comparison, run_library

    parser, argv = build_parser(), yade_argv(argv)
    args = parser.parse_args(argv)
    if args.compare_only:                   # make aggregates-check
        return report_comparison(getattr(args, "__out"), args.compare)
    spec = _spec(parser, argv, args)
    if args.n_draw < 0:
        raise InputError(f"--n-draw must be >= 0, got {args.n_draw}")

    def figures(fig_dir, rows, aggs, radius, meta):
        from postproc.library import write_figures   # matplotlib only when figures are wanted
        return write_figures(fig_dir, rows, aggs, radius, meta, args.n_draw)
    with terminate_as_interrupt():
        return run_library(spec, figures=figures if args.figures else None, compare=args.compare)


main = script_main(__name__, "generate_aggregates.py", _main)
