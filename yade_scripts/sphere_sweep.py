"""The monomer-monomer alpha over flow conditions, by limiting trajectories: alpha against C_A.

    /usr/bin/python3 yade_scripts/sphere_sweep.py --out out/sphere_sweep/alpha_vs_ca.csv
    /usr/bin/python3 yade_scripts/sphere_sweep.py --shear-rates 1,10,100 --cutoffs 2e-8,none \\
        --retardations schenkel-kitchener,none --out sweep.csv --jobs 2

One limiting-trajectory alpha (sphere_alpha.py's method, its options below) per shear rate x vdW cutoff x
retardation model; each row gives the condition, its dimensionless groups (the attraction number
C_A = A_H/(36 pi mu gamma a^3), the flow number 1/(6 C_A), cutoff/a, lambda/a: docs/dimensionless.md), alpha
+/- its bound and edge_nodes (azimuths whose capture reaches the start square's edge: alpha there is eq 11 over
the square).  The lists override --shear-rate, --colloid-vdw-cutoff and --colloid-retardation.  A campaign:
journalled (OUT.journal), resumable with the same command, JSON sidecar; a figure with `make sphere-sweep`.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys._getframe().f_code.co_filename))))

import argparse  # noqa: E402

from engines.campaign import CampaignError, CampaignOptions, terminate_as_interrupt  # noqa: E402
from engines.cli import (add_dataclass_options, add_run_options, add_stop_options, config_from_args,  # noqa: E402
                         dataclass_from_args, input_errors, script_main, stop_from_args, yade_argv)
from engines.errors import InputError  # noqa: E402
from engines.studies.sphere_alpha import SphereAlphaParams  # noqa: E402
from engines.studies.sphere_sweep import DEFAULT_SHEAR_RATES  # noqa: E402


def _floats(text: str, name: str, none_ok: bool = False) -> list:
    out = []
    for part in text.split(","):
        part = part.strip()
        if none_ok and part.lower() in ("none", "off"):
            out.append(None)
            continue
        try:
            out.append(float(part))
        except ValueError:
            raise InputError(f"--{name}: {part!r} is not a number{' or none' if none_ok else ''}") from None
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sphere_sweep.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    s = p.add_argument_group("the sweep")
    s.add_argument("--shear-rates", default=",".join(f"{g:g}" for g in DEFAULT_SHEAR_RATES),
                   help="shear rates, 1/s, comma-separated (default: 0.1 ... 1000, half decades)")
    s.add_argument("--cutoffs", default="2e-8,none", help="vdW cutoffs, m, or none, comma-separated")
    s.add_argument("--retardations", default="schenkel-kitchener,gregory,none", help="retardation models")
    s.add_argument("--out", default="out/sphere_sweep/alpha_vs_ca.csv", help="the sweep CSV (+ .json, .journal)")
    add_dataclass_options(p, SphereAlphaParams, only=("rel_tol", "azimuths", "max_azimuths"),
                          group=p.add_argument_group("resolution (engines.studies.sphere_alpha.SphereAlphaParams)"))
    add_stop_options(p)
    x = p.add_argument_group("execution (engines.campaign.CampaignOptions)")
    add_dataclass_options(p, CampaignOptions, skip=("label",), group=x)
    add_run_options(p)
    return p


def _main(argv) -> int:
    from engines.campaign import run_campaign
    from engines.outputs import check_writable
    from engines.studies.sphere_sweep import SphereSweepStudy, sweep_tasks

    args = build_parser().parse_args(yade_argv(argv))
    with input_errors("bad option: "):
        cfg = config_from_args(args)
        upstream, stop = stop_from_args(args)
        base = dataclass_from_args(SphereAlphaParams, args, upstream=upstream, stop=stop, config=cfg)
        tasks = sweep_tasks(_floats(args.shear_rates, "shear-rates"), _floats(args.cutoffs, "cutoffs", True),
                            [r.strip() for r in args.retardations.split(",")])
        for t in tasks:                                        # every condition validated before any work
            cfg.colloids.replace(vdw_cutoff=t.vdw_cutoff, retardation=t.retardation)
        options = dataclass_from_args(CampaignOptions, args)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    check_writable(args.out, "--out")
    study = SphereSweepStudy(tasks, args.out, base)
    try:
        with terminate_as_interrupt():
            res = run_campaign(study, options)
    except CampaignError as exc:
        raise InputError(str(exc)) from None
    for r in res.rows:
        print(f"{r['key']}: C_A = {r['attraction']:.3g}, alpha = {r.get('alpha', float('nan')):.5f} +/- "
              f"{r.get('err', float('nan')):.2g}{'' if r.get('outcome') == 'ok' else '  ' + str(r.get('error'))}")
    print(f"CSV: {args.out} (+ .json sidecar)")
    return 0


main = script_main(__name__, "sphere_sweep.py", _main)
