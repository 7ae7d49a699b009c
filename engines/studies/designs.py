"""The designs of a collision map (grid, adaptive, qmc) as the map script offers them.

``yade_scripts/collision_map.py --design grid|adaptive|qmc``: the grid of section 2.3
(``engines.studies.collision_map.GridDesign``), the adaptive stratified estimator
(``engines.studies.adaptive_map``) and the randomised quasi-Monte Carlo design
(``engines.studies.qmc_map``).  The ``--est-*`` options set the estimator parameters of the two
sampling designs (their target half-width and budget ``--est-max-encounters`` shared); each
design's defaults are its own: the adaptive design's are ``EstimatorParams.orientation_free()``
for two monomers (as ``adaptive_map.py --design auto``), the qmc design's ``QmcParams()``.
Every design writes its map's CSV, sidecar (``"design"``) and journal, and resumes alike.
Comparison of the designs: ``docs/designs.md``.
"""
from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from ..campaign import CampaignOptions, CampaignsResult, run_campaigns
from ..cli import add_dataclass_options, dataclass_from_args
from ..errors import InputError
from .collision_map import MapSpec, run_maps as run_grid_maps
from .estimator import EstimatorParams
from .qmc import QmcParams

__all__ = ["DESIGNS", "adaptive_defaults", "add_design_options", "design_from_args", "check_table_row",
           "DesignRun", "run_design_maps"]

DESIGNS = ("grid", "adaptive", "qmc")
#: the fields of QmcParams that the qmc design takes from the shared --est-* options
_SHARED = ("target_half_width", "max_encounters", "level", "undetermined", "seed")


def adaptive_defaults(i: str, j: str) -> EstimatorParams:
    """The adaptive design's default parameters for the pair (i, j): orientation-free for two monomers."""
    free = {str(i).strip().lower(), str(j).strip().lower()} == {"monomer"}
    return EstimatorParams.orientation_free() if free else EstimatorParams()


def add_design_options(p: argparse.ArgumentParser, argv: Sequence[str]) -> None:
    """``--design`` and the ``--est-*`` options (defaults: the design's, read from ``argv``)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--design", choices=DESIGNS, default="grid")
    pre.add_argument("--i", default=MapSpec.i)
    pre.add_argument("--j", default=MapSpec.j)
    a, _ = pre.parse_known_args(list(argv))
    g = p.add_argument_group("design (engines.studies.designs; --est-*: EstimatorParams, QmcParams; "
                             "defaults: the chosen design's)")
    g.add_argument("--design", choices=DESIGNS, default="grid",
                   help="grid: the section-2.3 grid (--grid-n, --reps); adaptive: the adaptive stratified "
                        "estimator; qmc: scrambled Sobol' points in start point and orientations (default: grid)")
    base = dataclasses.asdict(adaptive_defaults(a.i, a.j))
    if a.design == "qmc":
        base.update({k: getattr(QmcParams(), k) for k in _SHARED})
    add_dataclass_options(p, EstimatorParams, prefix="est", group=g, defaults=base)
    add_dataclass_options(p, QmcParams, prefix="est", only=("replicates", "first_points"), group=g)


def design_from_args(args: argparse.Namespace):
    """(design name, its parameters: None for the grid, EstimatorParams, QmcParams); InputError if bad."""
    try:
        if args.design == "grid":
            return "grid", None
        if args.design == "adaptive":
            return "adaptive", dataclass_from_args(EstimatorParams, args, prefix="est")
        return "qmc", dataclass_from_args(QmcParams, args, prefix="est",
                                          **{k: getattr(args, "est__" + k) for k in _SHARED})
    except (TypeError, ValueError) as exc:
        raise InputError(f"bad design option: {exc}") from None


def check_table_row(tokens: Sequence[str], origin: str) -> None:
    """A table row may not choose its own design: the command line's applies to every pair."""
    bad = [t for t in tokens if t.startswith(("--design", "--est-"))]
    if bad:
        raise InputError(f"{origin}: {bad[0]} in a table row: the design options of the command line apply "
                         "to every pair")


@dataclass(frozen=True)
class DesignRun:
    """What one sampling-design map did (for :class:`engines.campaign.CampaignsResult`)."""

    errors: int
    complete: bool
    estimate: Any


def run_design_maps(design: str, params, specs: Sequence[MapSpec], options=CampaignOptions(),
                    origins: Optional[Sequence[str]] = None,
                    pool_options: Optional[CampaignOptions] = None) -> CampaignsResult:
    """Validate every map first (InputError before any work), then run them with ``design`` on one pool;
    a sampling design prints ``PAIR: alpha = X [lo, hi] (N encounters) -> OUT`` per map."""
    if design == "grid":
        return run_grid_maps(specs, options, origins, pool_options)
    for spec in specs:
        grid = [o for o, v in (("--grid-n", spec.grid_n != MapSpec.grid_n), ("--reps", spec.reps is not None),
                               ("--extra-y0", bool(spec.extra_y0)), ("--trajectories", spec.trajectories is not None))
                if v]
        if grid:
            raise InputError(f"{grid[0]} belongs to --design grid (the {design} design draws its own start points)")
    if design == "adaptive":
        from .adaptive_map import prepare_adaptive as prepare, run_adaptive as run
    else:
        from .qmc_map import prepare_qmc as prepare, run_qmc_prepared as run

    def one(pp, opts, pool):
        r = run(pp, params, opts, pool)
        print(f"{pp.label}: alpha = {r.alpha:.4f} [{r.ci_low:.4f}, {r.ci_high:.4f}] ({r.n_encounters} encounters,"
              f" design {design}) -> {pp.out_csv}", flush=True)
        return DesignRun(errors=int(r.counts.get("error", 0)), complete=True, estimate=r)
    return run_campaigns(lambda spec: prepare(spec, params), specs, options, origins, pool_options, run=one)
