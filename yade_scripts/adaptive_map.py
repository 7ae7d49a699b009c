"""Adaptive collision map of one aggregate pair: the same alpha (eq 11) as the grid of
collision_map.py, from encounters spent where the outcome is uncertain (flux-weighted strata of
the start point, pilot, retirement of far-outside strata, refinement near the capture boundary).

    /usr/bin/python3 yade_scripts/adaptive_map.py --i monomer --j rod:3 --out adaptive.csv [--jobs K]
    /usr/bin/python3 yade_scripts/adaptive_map.py --i agg6.csv --j monomer --out-dir out/adaptive --est-max-encounters 400

(plain python needs PYTHONPATH=<repo>:/usr/lib/x86_64-linux-gnu/yade-double/py and
OMP_NUM_THREADS=1; it also runs under yade -n -x and mpiexec ... -m mpi4py.futures --executor mpi.)
--design auto (default) takes EstimatorParams.orientation_free() (6 x 6 strata, cuts) for two
monomers, whose outcome depends on the start point only, and the aggregates' design (10 x 10,
no cuts) otherwise; the --est-* options change single parameters of it.
Method, columns and resume: docs/paper_results.md, engines/studies/adaptive_map.py.  Output:
OUT (or OUT-DIR/<pair_id>.csv) with one row per encounter, its .json sidecar (parameters, strata,
the estimate) and .journal (a killed run started again replays the design and reruns nothing).
Exit status: 0 done, 2 bad input (one line on stderr), 130 interrupted (Ctrl-C, SIGTERM, SIGHUP).
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # before numpy and yade: small dense systems,
os.environ.setdefault("OMP_NUM_THREADS", "1")        # one BLAS/OpenMP thread per process
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402
import dataclasses  # noqa: E402

from engines.campaign import CampaignError, CampaignOptions, terminate_as_interrupt  # noqa: E402
from engines.errors import InputError  # noqa: E402
from engines.cli import (add_dataclass_options, add_run_options, add_stop_options,  # noqa: E402
                         config_from_args, dataclass_from_args, input_errors, script_main, stop_from_args,
                         yade_argv)
from engines.studies import collision_map as cm  # noqa: E402
from engines.studies.adaptive_map import run_adaptive_map  # noqa: E402
from engines.studies.estimator import EstimatorParams  # noqa: E402

DESIGNS = ("auto", "aggregates", "orientation-free")


def _design_params(argv) -> EstimatorParams:
    """The design's EstimatorParams (the defaults of the --est-* options), from --design, --i, --j."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--design", choices=DESIGNS, default="auto")
    pre.add_argument("--i", default=cm.MapSpec.i)
    pre.add_argument("--j", default=cm.MapSpec.j)
    a, _ = pre.parse_known_args(argv)
    free = a.design == "orientation-free" or (a.design == "auto" and
                                              {a.i.strip().lower(), a.j.strip().lower()} == {"monomer"})
    return EstimatorParams.orientation_free() if free else EstimatorParams()


def build_parser(design: EstimatorParams = EstimatorParams()) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="adaptive_map.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("pair (engines.studies.collision_map.MapSpec)")
    add_dataclass_options(p, cm.MapSpec, only=("i", "j", "pair_id"), group=g)
    e = p.add_argument_group("estimator (engines.studies.estimator.EstimatorParams; defaults: the design's)")
    e.add_argument("--design", choices=DESIGNS, default="auto",
                   help="auto: orientation-free for two monomers, aggregates otherwise (default: auto)")
    add_dataclass_options(p, EstimatorParams, prefix="est", group=e, defaults=dataclasses.asdict(design))
    add_stop_options(p)
    o = p.add_argument_group("output")
    add_dataclass_options(p, cm.MapSpec, only=("out", "out_dir"), group=o)
    x = p.add_argument_group("execution (engines.campaign.CampaignOptions)")
    add_dataclass_options(p, CampaignOptions, skip=("label",), group=x)
    add_run_options(p)
    return p


def _main(argv) -> int:
    argv = yade_argv(argv)
    args = build_parser(_design_params(argv)).parse_args(argv)
    with input_errors("bad option: "):
        upstream, stop = stop_from_args(args)
        spec = dataclass_from_args(cm.MapSpec, args, upstream=upstream, stop=stop, config=config_from_args(args))
        params = dataclass_from_args(EstimatorParams, args, prefix="est")
        options = dataclass_from_args(CampaignOptions, args)
    try:
        with terminate_as_interrupt():          # SIGTERM/SIGHUP as Ctrl-C: the journal closed, the workers killed
            r = run_adaptive_map(spec, params, options)
    except CampaignError as exc:
        raise InputError(str(exc)) from None
    print(f"{spec.out_csv}: alpha = {r.alpha:.4f} [{r.ci_low:.4f}, {r.ci_high:.4f}] ({r.n_encounters} encounters)")
    return 0


main = script_main(__name__, "adaptive_map.py", _main)
