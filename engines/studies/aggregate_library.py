"""A library of aggregates grown by Monte Carlo shear aggregation (the paper's section 2.2).

Process: ``n_particles`` N0 monomers of radius a at solid volume fraction
``volume_fraction`` (paper: 1e-4) in a fixed volume V = N0 / n0
(constant-volume Monte Carlo, engines.aggregates.montecarlo); pairs meet at the
rates of eq 10 with outer radii, k_ij = (4/3) gamma (R_out,i + R_out,j)^3.
Each sampled encounter is realised by

* ``realisation="dem"``: one DEM encounter (SD hydrodynamics + van der Waals,
  engines.yade.realise): random orientations, impact point flux-weighted
  (density ~ y) over the quadrant x, y > 0 of the Smoluchowski disc, j starting
  at z0 = -5 (R_out,i + R_out,j); merged with the DEM contact geometry; misses
  and undetermined runs are misses;
* ``realisation="instant"``: ballistic hit-and-stick (efficiency 1, no
  physics: quick libraries).

A round stops when the largest aggregate reaches ``max_size`` primaries; with
``fill_sizes`` aggregates of >= max_size go to a sink and the process continues
among the rest until every size 2..max_size has been formed
(engines.aggregates.growth.grow_aggregates; products record their round).

Library (:func:`generate_library`): EVERY aggregate formed during the process
(each merge product, with the geometry it had when formed; products later
merged into larger ones are kept as snapshots), one CSV per aggregate in the
aggregate format (engines.aggregates.geometry), named agg_n<N>_id<id>.csv,
metadata: n, r_out_m, sa, rg_m, id, formed_at_s, parents, parent_sizes, round,
in_final_population, history (every merge that built it: new_id, i, j,
time_s), seed, realisation.  DIR/summary.csv: :data:`SUMMARY_COLUMNS` (rows
sorted by n, id); DIR/summary.csv.json: every parameter, seed, version, event
statistics (events, merges, misses, miss rate, DEM outcomes), timings.
DIR/events.csv: one row per sampled encounter (DEM columns too with the DEM
realisation).  Figures (optional, a callback: ``postproc.library``).

The same seed and options give an identical library (wall times only in the sidecar).
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import pandas as pd

from .. import __version__
from ..aggregates import Aggregate, save_aggregate
from ..aggregates.growth import DemRealisationOptions, GrowthResult, grow_aggregates
from ..aggregates.morphology import morphology
from ..aggregates.montecarlo import MonteCarloParams, instant_sticking
from ..config import RunConfig
from ..outputs import plain, write_frame, write_sidecar

__all__ = ["SUMMARY_COLUMNS", "REALISATIONS", "LibrarySpec", "LibraryResult", "library_rows", "generate_library"]

#: columns of DIR/summary.csv, one row per aggregate
SUMMARY_COLUMNS = ("file", "n", "r_out_m", "sa", "rg_m", "id", "formed_at_s", "parent_i", "parent_j",
                   "round", "in_final_population")
REALISATIONS = ("dem", "instant")


@dataclass(frozen=True)
class LibrarySpec:
    """Everything that defines one library.

    out: output folder of the library.
    seed: seed of the Monte Carlo and the realisations (>= 0).
    monte_carlo: MonteCarloParams (N0, a, gamma, phi, max_size, stop rules).
    realisation: dem: a DEM encounter per event; instant: ballistic hit-and-stick.
    fill_sizes: sink aggregates of >= max_size and continue until sizes 2..max_size are formed.
    max_rounds: most Monte Carlo rounds with fill_sizes.
    dem: DemRealisationOptions (start plane, stop criteria, impact region) for "dem".
    config: physics and numerics of the DEM encounters (its radius and shear rate match monte_carlo).
    quiet: no progress lines.
    argv: the command line, recorded in the sidecar.
    """

    out: str = field(metadata={"argparse": {"required": True}})
    seed: int = 0
    monte_carlo: MonteCarloParams = field(default_factory=MonteCarloParams)
    realisation: str = field(default="dem", metadata={"choices": REALISATIONS})
    fill_sizes: bool = True
    max_rounds: int = 1000
    dem: DemRealisationOptions = field(default_factory=DemRealisationOptions)
    config: RunConfig = field(default_factory=RunConfig)
    quiet: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    argv: tuple = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.realisation not in REALISATIONS:
            raise ValueError(f"realisation must be one of {REALISATIONS}, got {self.realisation!r}")
        self.config.require_simple_shear("an aggregate library (the kernel of eq 10 and its encounters)")
        mc = self.monte_carlo
        if not (mc.radius == self.config.radius and mc.shear_rate == self.config.shear_rate):
            raise ValueError(f"monte_carlo radius/shear rate ({mc.radius}, {mc.shear_rate}) differ from the "
                             f"run's ({self.config.radius}, {self.config.shear_rate})")


@dataclass(frozen=True)
class LibraryResult:
    """What :func:`generate_library` wrote: summary rows (DataFrame), the growth history, the
    sidecar record, the figure files and the wall time (s)."""

    summary: pd.DataFrame
    growth: GrowthResult
    meta: dict
    figures: tuple
    wall_s: float


def library_rows(growth: GrowthResult, radius: float, seed: int, realisation: str):
    """(file name, Aggregate with metadata, summary row) for every formed aggregate, sorted by (n, id)."""
    final = set(growth.final_ids)
    out = []
    for f in sorted(growth.formed, key=lambda f: (f.aggregate.n, f.id)):
        m = morphology(f.aggregate.centres, radius)
        name = f"agg_n{f.aggregate.n:03d}_id{f.id:06d}.csv"
        meta = {"source": "generate_aggregates.py", "seed": seed, "realisation": realisation,
                "n": f.aggregate.n, "r_out_m": m.outer_radius, "sa": m.shape_anisotropy,
                "rg_m": m.radius_of_gyration, "id": f.id, "formed_at_s": f.time_s,
                "parents": list(f.parents), "parent_sizes": list(f.parent_sizes), "round": f.round,
                "in_final_population": f.id in final, "history": growth.ancestry(f.id)}
        row = {"file": name, "n": f.aggregate.n, "r_out_m": m.outer_radius, "sa": m.shape_anisotropy,
               "rg_m": m.radius_of_gyration, "id": f.id, "formed_at_s": f.time_s,
               "parent_i": f.parents[0], "parent_j": f.parents[1], "round": f.round,
               "in_final_population": int(f.id in final)}
        out.append((name, Aggregate(f.aggregate.centres, radius, meta), row))
    return out


def _realiser(spec: LibrarySpec):
    """(realise callback with progress lines, DEM realiser or None)."""
    dem = None
    if spec.realisation == "dem":
        from ..yade import prepare_import
        prepare_import()
        from ..yade.realise import DemRealiser   # imports yade
        dem = DemRealiser(spec.config, spec.dem)
        base = dem
    else:
        base = instant_sticking
    count = {"events": 0}

    def realise(ai, aj, rng):
        out = base(ai, aj, rng)
        count["events"] += 1
        if dem is not None and not spec.quiet:
            r = dem.records[-1]
            print(f"event {count['events']}: {ai.n} + {aj.n} at (x0, y0) = ({r['x0']:.3f}, {r['y0']:.3f}) -> "
                  f"{r['dem_outcome']} ({r['steps']} steps, {r['wall_s']:.2f} s)", flush=True)
        return out

    return realise, dem


def _dem_statistics(dem) -> tuple:
    """(DEM outcome counts, timing dict) of a DEM realiser's records."""
    w = np.array([r["wall_s"] for r in dem.records])
    timing = {"dem_event_wall_s": {"total": float(w.sum()), "mean": float(w.mean()) if w.size else None,
                                   "median": float(np.median(w)) if w.size else None,
                                   "max": float(w.max()) if w.size else None}}
    by: dict = {}
    for r in dem.records:
        by.setdefault(r["size_i"] + r["size_j"], []).append(r["wall_s"])
    timing["dem_mean_wall_s_by_combined_size"] = {str(k): float(np.mean(v)) for k, v in sorted(by.items())}
    return dem.counts(), timing


def generate_library(spec: LibrarySpec, figures: Optional[Callable] = None) -> LibraryResult:
    """Grow the library of ``spec`` and write it to ``spec.out`` (see the module docstring).

    figures: optional ``figures(fig_dir, rows, aggregates, radius, meta) -> [paths]`` (e.g.
    ``postproc.library.write_figures``), called with the library before the summary sidecar is
    written (which lists the figures).
    The DEM realisation runs YADE in this process: ``engines.yade.prepare_import()`` first (it sets
    OMP_NUM_THREADS=1 unless set, and ``__main__.__builtins__``), then a YADE scene per event.
    """
    t_start = time.perf_counter()
    os.makedirs(spec.out, exist_ok=True)
    realise, dem = _realiser(spec)
    growth = grow_aggregates(spec.monte_carlo, realise, seed=spec.seed, fill_sizes=spec.fill_sizes,
                             max_rounds=spec.max_rounds)
    a = spec.config.radius
    lib = library_rows(growth, a, spec.seed, spec.realisation)
    for name, agg, _ in lib:
        save_aggregate(os.path.join(spec.out, name), agg)
    rows = [r for _, _, r in lib]
    summary_csv = os.path.join(spec.out, "summary.csv")
    summary = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    write_frame(summary_csv, summary)
    ev = growth.events
    if dem is not None:
        ev = pd.concat([ev, dem.table], axis=1)
    events_csv = os.path.join(spec.out, "events.csv")
    write_frame(events_csv, ev)

    sizes = sorted({r["n"] for r in rows})
    stats = {"n_events": growth.n_events, "n_merges": growth.n_merges, "n_misses": growth.n_misses,
             "miss_rate": growth.miss_rate, "stop_reason": growth.stop_reason, "rounds": growth.rounds,
             "final_time_s": growth.final_time_s, "n_final_population": len(growth.final_ids),
             "missing_sizes": list(growth.missing_sizes)}
    timing = {"wall_s": None}
    if dem is not None:
        stats["dem_outcomes"], dem_timing = _dem_statistics(dem)
        timing.update(dem_timing)
    meta = {"script": "generate_aggregates.py", "version": __version__, "seed": spec.seed,
            "realisation": spec.realisation, "argv": list(spec.argv),
            "monte_carlo": plain(dataclasses.asdict(spec.monte_carlo)), "fill_sizes": spec.fill_sizes,
            "max_rounds": spec.max_rounds,
            "kernel": "eq 10 with outer radii: k_ij = (4/3) gamma (R_out,i + R_out,j)^3 (m^3/s), constant volume",
            "impact_sampling": "density proportional to y over the quadrant x, y > 0 of the disc of radius "
                               "R_out,i + R_out,j" if spec.dem.region == "quadrant" else
                               "density proportional to y over the half disc y > 0",
            "dem": spec.dem.to_dict() if dem is not None else None,
            "config": spec.config.to_dict(), "statistics": stats,
            "library": {"n_files": len(rows), "sizes": sizes,
                        "selection": "every aggregate formed (merge products, as formed)"},
            "timing": timing}
    figs = []
    if figures is not None and rows:
        figs = figures(os.path.join(spec.out, "figures"), rows, [agg for _, agg, _ in lib], a,
                       {"script": "generate_aggregates.py", "version": __version__, "seed": spec.seed,
                        "realisation": spec.realisation, "library": os.path.abspath(spec.out)})
    meta["figures"] = [os.path.relpath(f, spec.out) for f in figs]
    wall = time.perf_counter() - t_start
    timing["wall_s"] = wall
    write_sidecar(summary_csv, meta)
    write_sidecar(events_csv, {k: meta[k] for k in ("script", "version", "seed", "realisation", "statistics")})
    print(f"library: {len(rows)} aggregates, sizes {sizes[0] if sizes else '-'}..{sizes[-1] if sizes else '-'}; "
          f"{growth.n_events} encounters, {growth.n_merges} merges, {growth.n_misses} misses "
          f"(miss rate {growth.miss_rate:.3f}); stop: {growth.stop_reason}; {wall:.1f} s -> {spec.out}")
    if growth.missing_sizes:
        print(f"warning: sizes never formed: {list(growth.missing_sizes)} (raise --n-particles)", file=sys.stderr)
    return LibraryResult(summary, growth, meta, tuple(figs), wall)
