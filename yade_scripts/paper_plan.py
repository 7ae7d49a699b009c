"""Plan the paper's aggregate campaigns from a library: particle-cluster pairs (sec 4, Figs 5-6) and
cluster-cluster pairs (sec 5, Fig 9), each with the estimator that is cheaper for its width.

    /usr/bin/python3 yade_scripts/paper_plan.py --library data/aggregates --out-dir out/paper/plan --scale quick

(plain python needs PYTHONPATH=<repo>:/usr/lib/x86_64-linux-gnu/yade-double/py.)  --scale sets the
defaults of every other option (quick: 6 x 6 x 2 grids, fewer pairs; full: the paper's 20 x 20 x 4);
the others change single parameters of it.  Selection rules and the estimator rule:
engines/studies/paper_plan.py.  Output folder: plan.csv (+ .json sidecar), grid_pairs.txt (the pair
table of collision_map.py --table), adaptive_pairs.txt (one adaptive_map.py pair per line), maps.txt
(the map CSVs the campaigns write: MAPS_ROOT/campaign/ or MAPS_ROOT/adaptive/<pair_id>.csv) and
setup_pair.txt (the pair of the set-up picture).  --supplement: a second library whose sizes the
first lacks join section 4 (the first library's selection is unchanged).
Deterministic: the same library and options give the same plan.
Exit status: 0 done, 2 bad input (one line on stderr).
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.errors import InputError  # noqa: E402
from engines.cli import add_dataclass_options, dataclass_from_args, input_errors, script_main  # noqa: E402
from engines.outputs import check_writable  # noqa: E402
from engines.studies import paper_plan as pp  # noqa: E402


def _scale(argv) -> str:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--scale", choices=pp.SCALES, default="full")
    return pre.parse_known_args(argv)[0].scale


def build_parser(scale: str = "full") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="paper_plan.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--library", default="data/aggregates", help="aggregate library folder (summary.csv)")
    p.add_argument("--supplement", default=None, metavar="DIR",
                   help="a supplementary library for section-4 sizes the library lacks (e.g. data/aggregates_large)")
    p.add_argument("--out-dir", required=True, help="output folder of the plan")
    p.add_argument("--maps-root", default=None,
                   help="folder whose campaign/ and adaptive/ hold the maps (default: --out-dir's parent)")
    p.add_argument("--jobs", type=int, default=2, help="cores the campaigns will use (for the time estimate)")
    add_dataclass_options(p, pp.PlanParams, group=p.add_argument_group("plan (engines.studies.paper_plan.PlanParams)"),
                          defaults=pp.PlanParams.for_scale(scale).to_dict())
    return p


def _main(argv) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(_scale(argv)).parse_args(argv)
    with input_errors("bad option: "):
        params = dataclass_from_args(pp.PlanParams, args)
    if args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}")
    lib = pp.read_library(args.library)
    sup = pp.read_library(args.supplement) if args.supplement else None
    check_writable(args.out_dir, "--out-dir", folder=True)
    plan, notes = pp.build_plan(lib, params, sup)
    paths = pp.write_plan(args.out_dir, plan, params, args.library, notes, args.maps_root, args.supplement)
    by = plan["estimator"].value_counts().to_dict()
    print(f"plan ({params.scale}): {len(plan)} pairs ({', '.join(f'{k} {v}' for k, v in sorted(by.items()))}), "
          f"{int(plan['encounters'].sum())} encounters, about {plan['est_cpu_s'].sum() / args.jobs / 60:.0f} min "
          f"on {args.jobs} cores -> {paths['plan']}")
    for n in notes:
        print(f"note: {n}")
    return 0


main = script_main(__name__, "paper_plan.py", _main)
