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

The same seed and options give an identical library (wall times only in the sidecar), for
any ``jobs`` and across interruptions:

* **Random streams**: the Monte Carlo draws from ``task_rng(seed, 0)``, the realisation of
  event k from ``task_rng(seed, 1, k)`` (engines.aggregates.growth), so each realisation is a
  pure function of (seed, k, the two aggregates).
* **Journal** (DIR/events.journal, the campaign journal of engines.campaign.journal): every
  finished realisation (merged centres, DEM record) is appended, flushed and fsync'ed.  The
  library drives :class:`~engines.campaign.Journal` itself, not ``run_campaign``: its tasks are
  not known in advance (event k+1 is sampled from the state after event k, and a merge discards
  the events realised speculatively after it), so there is no task list to hand to a runner,
  and its outputs are not one row per task; the journal is the resume record of a sequential
  process.  A
  killed run (Ctrl-C, SIGTERM, SIGKILL) loses only the realisations in flight; the same
  command resumes: the Monte Carlo is replayed from the start with the journalled
  realisations (exact floats) and goes on where it stopped.  A journal written with other
  parameters (:func:`library_parameters`, its fingerprint) is refused with the first
  differing parameter named; ``restart`` moves it to events.journal.old.
* **Both cores** (``jobs`` > 1, engines.campaign.ExecutorPool workers): the events after the
  running one are sampled on the assumption that it misses and realised speculatively;
  a merge discards them and rewinds the Monte Carlo stream (growth._run_round): the
  history is the serial one.
* **Progress**: one line per event (or per ``progress_interval_s``): events, merges, largest
  size, sizes still missing, elapsed, ETA (from the fraction of the size range formed).
* **Sidecar lifecycle**: DIR/summary.csv.json says ``status`` "running" once the journal is
  accepted and "complete" with ``n_rows`` and ``csv_sha256`` (of summary.csv) at the end, as a
  campaign's sidecar does; it records the floating-point kernels (``numeric_environment``:
  OpenBLAS's, numpy's AVX-512 paths, their family, engines/blas.py; and ``blas_core``) and, with the DEM
  realisation, the hydrodynamic kernels' backend as resolved (``hydro_backend_resolved``): a
  library regenerates bit for bit only with the same BLAS kernels.
* **Record**: the sidecar's ``parameters`` (:func:`library_parameters`: seed, Monte Carlo,
  fill rule, DEM options, the complete RunConfig, all fields exact) rebuilds the spec
  (:func:`spec_from_record`), so a library is regenerated with what it recorded, whatever the
  defaults are now; engines.studies.library_compare says whether two libraries are identical, the
  same process diverging by round-off, or different.

The command line's run (input checks, signals, the comparison's report): engines.studies.library_run.
"""
from __future__ import annotations

import dataclasses
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import pandas as pd

from .. import __version__
from ..blas import numeric_stamps
from ..aggregates import Aggregate, save_aggregate
from ..aggregates.growth import EVENT_COLUMNS, DemRealisationOptions, GrowthResult, grow_aggregates
from ..aggregates.morphology import morphology
from ..aggregates.montecarlo import MonteCarloParams, instant_sticking
from ..campaign import ExecutorPool, Journal, available_cores, format_duration, kernel_stamps
from ..config import RunConfig, dataclass_from_record, dataclass_record
from ..outputs import file_sha256, plain, write_frame, write_sidecar

__all__ = ["SUMMARY_COLUMNS", "REALISATIONS", "LibrarySpec", "LibraryResult", "LibraryRealise", "library_rows",
           "library_parameters", "spec_from_record", "generate_library", "JOURNAL_NAME",
           "RECORD_FORMAT"]

#: the journal of a library, in its folder
JOURNAL_NAME = "events.journal"
#: version of the parameter record (the sidecar's ``parameters``) and of the random streams
RECORD_FORMAT = 2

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
    config: physics and numerics of the DEM encounters (its radius and shear rate match monte_carlo);
        step scheme "auto" is pinned to what it means for rigid encounters ("rk5"), so the record
        never depends on what "auto" may mean later.
    jobs: realisations in flight (worker processes; 1 = in this process); the library is the same.
    restart: move a journal written with other parameters aside (events.journal.old) and start afresh.
    progress_interval_s: seconds between progress lines (0: one per event).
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
    jobs: int = 1
    restart: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    progress_interval_s: float = field(default=0.0, metadata={"option": "progress-interval"})
    quiet: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    argv: tuple = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not (isinstance(self.jobs, (int, np.integer)) and self.jobs >= 1):
            raise ValueError(f"jobs must be an integer >= 1, got {self.jobs!r}")
        if not (self.progress_interval_s >= 0):
            raise ValueError(f"progress_interval_s must be >= 0, got {self.progress_interval_s!r}")
        if self.config.control.scheme == "auto":      # rigid encounters: auto = rk5 (engines.dynamics.control)
            object.__setattr__(self, "config", dataclasses.replace(
                self.config, control=dataclasses.replace(self.config.control, scheme="rk5")))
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


@dataclass(frozen=True)
class LibraryRealise:
    """The realisation of one event, picklable (sent to the workers): ``(ai, aj, rng) ->
    (merged Aggregate | None, record)``; "dem": one DEM encounter (engines.yade.realise: yade
    is imported in the process that runs it, after engines.yade.prepare_import()), record =
    its EVENT_COLUMNS; "instant": ballistic hit-and-stick, empty record."""

    realisation: str
    config: RunConfig
    dem: DemRealisationOptions

    def __call__(self, ai: Aggregate, aj: Aggregate, rng: np.random.Generator):
        if self.realisation == "instant":
            return instant_sticking(ai, aj, rng), {}
        from ..yade import prepare_import
        prepare_import()
        from ..yade.realise import DemRealiser   # imports yade
        dem = DemRealiser(self.config, self.dem)
        out = dem(ai, aj, rng)
        return out, dem.records[-1]


def library_parameters(spec: LibrarySpec) -> dict:
    """Every parameter that determines the library, exactly (the journal fingerprint and the
    sidecar's ``parameters``; :func:`spec_from_record` rebuilds the spec from it)."""
    return {"format": RECORD_FORMAT, "version": __version__, "seed": int(spec.seed),
            "realisation": spec.realisation, "fill_sizes": bool(spec.fill_sizes), "max_rounds": int(spec.max_rounds),
            "monte_carlo": dataclass_record(spec.monte_carlo),
            "dem": dataclass_record(spec.dem) if spec.realisation == "dem" else None,
            "run_config": dataclass_record(spec.config),
            "random_streams": "Monte Carlo: task_rng(seed, 0); realisation of event k: task_rng(seed, 1, k)"}


#: parameters added after libraries were recorded, with the value the code had before: a record
#: without them was made with these (not with today's defaults)
LEGACY_STOP = {"scan_samples": 4}
#: HydroModel fields likewise: records before the compiled kernels ran the numpy ones
LEGACY_HYDRO = {"backend": "numpy"}


def _legacy_dem(dem: dict) -> dict:
    stop = dem.get("stop")
    if not isinstance(stop, dict):
        return dem
    return dict(dem, stop={**LEGACY_STOP, **stop})


def spec_from_record(record: dict, out: str, **overrides) -> tuple:
    """(LibrarySpec, parameters not in the record) from a library sidecar (``summary.csv.json``) or
    its ``parameters``.  Every parameter comes from the record, none from today's defaults; a field
    added to a dataclass after the record was written takes its default and is named in the
    second item.  ``overrides``: LibrarySpec fields that do not change the library (jobs, quiet,
    restart, progress_interval_s, argv), or ``max_events`` (a prefix of the history: tests)."""
    rec = record.get("parameters", record)
    if not isinstance(rec, dict) or rec.get("format") != RECORD_FORMAT:
        raise ValueError(f"not a library parameter record of format {RECORD_FORMAT} "
                         f"(format {rec.get('format') if isinstance(rec, dict) else None!r})")
    mc_rec = dict(rec["monte_carlo"])
    if "max_events" in overrides:
        mc_rec["max_events"] = overrides.pop("max_events")
    mc, missing = dataclass_from_record(MonteCarloParams, mc_rec, "monte_carlo")
    run_config = dict(rec["run_config"])
    if isinstance(run_config.get("hydro"), dict):
        run_config["hydro"] = {**LEGACY_HYDRO, **run_config["hydro"]}
    cfg, m2 = dataclass_from_record(RunConfig, run_config, "run_config")
    if rec.get("dem") is not None:
        rec = dict(rec, dem=_legacy_dem(rec["dem"]))
    dem, m3 = (dataclass_from_record(DemRealisationOptions, rec["dem"], "dem") if rec.get("dem") is not None
               else (DemRealisationOptions(), []))
    spec = LibrarySpec(out=out, seed=rec["seed"], monte_carlo=mc, realisation=rec["realisation"],
                       fill_sizes=rec["fill_sizes"], max_rounds=rec["max_rounds"], dem=dem, config=cfg, **overrides)
    return spec, missing + m2 + m3


class _Progress:
    """Progress lines of a growth (stderr): the event, events, merges, largest size, sizes still
    missing, elapsed, ETA.  ETA: the part of the size range 2..max_size formed (weighted by size,
    the later sizes cost more) extrapolated at the rate of this invocation; a rough guide."""

    def __init__(self, spec: LibrarySpec):
        self.spec, self.t0, self.last = spec, time.monotonic(), -np.inf
        self.target = sum(range(2, spec.monte_carlo.max_size + 1))
        self.f0 = None
        self.replayed = 0

    def __call__(self, info: dict) -> None:
        if info["replayed"]:
            self.replayed += 1
            return
        done = 1.0 - sum(info["missing"]) / self.target
        if self.f0 is None:
            self.f0 = done
            if self.replayed and not self.spec.quiet:
                print(f"[library] resumed: {self.replayed} events replayed from the journal", file=sys.stderr,
                      flush=True)
        now = time.monotonic()
        if self.spec.quiet or now - self.last < self.spec.progress_interval_s:
            return
        self.last = now
        el = now - self.t0
        eta = el * (1.0 - done) / (done - self.f0) if done > self.f0 else (0.0 if done >= 1 else np.inf)
        rec = info["result"]["record"]
        what = info["outcome"]
        if rec:
            what = (f"{rec['dem_outcome']} at (x0, y0) = ({rec['x0']:.3f}, {rec['y0']:.3f}), {rec['steps']} steps, "
                    f"{rec['wall_s']:.1f} s")
        miss = info["missing"]
        ms = (",".join(map(str, miss)) if len(miss) <= 8 else f"{len(miss)} sizes") if miss else "none"
        print(f"[library] event {info['index'] + 1} (round {info['round']}): {info['size_i']} + {info['size_j']} -> "
              f"{what}; {info['events']} events, {info['merges']} merges, largest {info['largest']}, missing {ms}, "
              f"elapsed {format_duration(el)}, ETA ~{format_duration(eta)}", file=sys.stderr, flush=True)


def _dem_statistics(records: list) -> tuple:
    """(DEM outcome counts, timing dict) of the DEM records of the events."""
    from ..encounter import OUTCOMES
    w = np.array([r["wall_s"] for r in records])
    timing = {"dem_event_wall_s": {"total": float(w.sum()), "mean": float(w.mean()) if w.size else None,
                                   "median": float(np.median(w)) if w.size else None,
                                   "max": float(w.max()) if w.size else None}}
    by: dict = {}
    for r in records:
        by.setdefault(r["size_i"] + r["size_j"], []).append(r["wall_s"])
    timing["dem_mean_wall_s_by_combined_size"] = {str(k): float(np.mean(v)) for k, v in sorted(by.items())}
    counts = dict.fromkeys(OUTCOMES, 0)
    for r in records:
        counts[r["dem_outcome"]] = counts.get(r["dem_outcome"], 0) + 1
    return counts, timing


def _machine() -> dict:
    cpu = None
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), None)
    except OSError:
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def _grow(spec: LibrarySpec, realise, journal: Journal) -> GrowthResult:
    memo = {k: e["row"] for k, e in journal.entries.items() if e.get("status") == "ok"}
    kw = dict(seed=spec.seed, fill_sizes=spec.fill_sizes, max_rounds=spec.max_rounds, jobs=spec.jobs, memo=memo,
              on_result=lambda key, res: journal.append(key, "", res, None), on_event=_Progress(spec))
    jobs = min(spec.jobs, available_cores(), max(1, spec.monte_carlo.n_particles))   # never more workers than cores
    if jobs < spec.jobs:                                  # or tasks (the library is the same for any jobs)
        print(f"[library] --jobs {spec.jobs}: {jobs} workers ({available_cores()} cores)", file=sys.stderr, flush=True)
    kw["jobs"] = jobs
    if jobs == 1:
        return grow_aggregates(spec.monte_carlo, realise, **kw)
    with ExecutorPool("local", jobs) as pool:       # an exception kills the workers
        return grow_aggregates(spec.monte_carlo, realise, executor=pool.get(jobs)[0], **kw)


def generate_library(spec: LibrarySpec, figures: Optional[Callable] = None, realise=None) -> LibraryResult:
    """Grow the library of ``spec`` and write it to ``spec.out`` (see the module docstring).

    figures: optional ``figures(fig_dir, rows, aggregates, radius, meta) -> [paths]`` (e.g.
    ``postproc.library.write_figures``), called with the library before the summary sidecar is
    written (which lists the figures).
    realise: another realisation than :class:`LibraryRealise` (tests: a picklable fake; its repr is
    part of the parameters).
    The DEM realisation runs YADE in the process that realises (this one with jobs = 1, else the
    workers): ``engines.yade.prepare_import()`` first (it sets OMP_NUM_THREADS=1 unless set, and
    ``__main__.__builtins__``).  Raises engines.campaign.CampaignError for a journal of other
    parameters (or locked by a running generation).
    """
    t_start = time.perf_counter()
    os.makedirs(spec.out, exist_ok=True)
    params = library_parameters(spec)
    if realise is not None:
        params["realise"] = repr(realise)
    else:
        realise = LibraryRealise(spec.realisation, spec.config, spec.dem)
    summary_csv = os.path.join(spec.out, "summary.csv")
    journal = Journal(os.path.join(spec.out, JOURNAL_NAME), params, restart=spec.restart)
    try:
        write_sidecar(summary_csv, {"script": "generate_aggregates.py", "version": __version__, "status": "running",
                                    "parameters": params, "journal": JOURNAL_NAME})
        growth = _grow(spec, realise, journal)
    finally:
        journal.close()
    a = spec.config.radius
    lib = library_rows(growth, a, spec.seed, spec.realisation)
    keep = {name for name, _, _ in lib}
    for name in os.listdir(spec.out):           # aggregates of an earlier library in this folder
        if name.startswith("agg_n") and name.endswith(".csv") and name not in keep:
            os.unlink(os.path.join(spec.out, name))
    for name, agg, _ in lib:
        save_aggregate(os.path.join(spec.out, name), agg)
    rows = [r for _, _, r in lib]
    summary = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    write_frame(summary_csv, summary)
    ev = growth.events
    records = [r["record"] for r in growth.results]
    dem = spec.realisation == "dem" and all(records)
    if dem:
        dem_ev = pd.DataFrame(records, columns=list(EVENT_COLUMNS))
        for c in ("size_i", "size_j"):        # the growth's own columns, once
            if not np.array_equal(dem_ev[c].to_numpy(), ev[c].to_numpy()):
                raise AssertionError(f"DEM records and Monte Carlo events disagree on {c}")
        ev = pd.concat([ev, dem_ev.drop(columns=["size_i", "size_j"])], axis=1)
    events_csv = os.path.join(spec.out, "events.csv")
    write_frame(events_csv, ev)

    sizes = sorted({r["n"] for r in rows})
    stats = {"n_events": growth.n_events, "n_merges": growth.n_merges, "n_misses": growth.n_misses,
             "miss_rate": growth.miss_rate, "stop_reason": growth.stop_reason, "rounds": growth.rounds,
             "final_time_s": growth.final_time_s, "n_final_population": len(growth.final_ids),
             "missing_sizes": list(growth.missing_sizes)}
    wall_events = float(sum(r["wall_s"] for r in growth.results))
    timing = {"wall_s": None, "realisation_wall_s_total": wall_events, "jobs": spec.jobs, "machine": _machine()}
    if dem:
        stats["dem_outcomes"], dem_timing = _dem_statistics(records)
        timing.update(dem_timing)
    by_n = summary.groupby("n").size()
    meta = {"script": "generate_aggregates.py", "version": __version__, "seed": spec.seed,
            "realisation": spec.realisation,
            "realisation_note": ("every aggregate realised by DEM encounters (SD + van der Waals)" if spec.realisation
                                 == "dem" else "INSTANT (ballistic hit-and-stick, efficiency 1, no hydrodynamics): "
                                 "not DEM-realised"),
            "argv": list(spec.argv), "parameters": params,
            "monte_carlo": plain(dataclasses.asdict(spec.monte_carlo)), "fill_sizes": spec.fill_sizes,
            "max_rounds": spec.max_rounds,
            "kernel": "eq 10 with outer radii: k_ij = (4/3) gamma (R_out,i + R_out,j)^3 (m^3/s), constant volume",
            "impact_sampling": "density proportional to y over the quadrant x, y > 0 of the disc of radius "
                               "R_out,i + R_out,j" if spec.dem.region == "quadrant" else
                               "density proportional to y over the half disc y > 0",
            "dem": spec.dem.to_dict() if spec.realisation == "dem" else None,
            "config": spec.config.to_dict(), "statistics": stats,
            "library": {"n_files": len(rows), "sizes": sizes,
                        "aggregates_per_size": {str(int(k)): int(v) for k, v in by_n.items()},
                        "selection": "every aggregate formed (merge products, as formed)"},
            "journal": JOURNAL_NAME, "timing": timing, "status": "complete", "n_rows": len(rows),
            "csv_sha256": file_sha256(summary_csv),
            "numeric_environment": numeric_stamps(),
            **kernel_stamps(spec.config.hydro.backend if spec.realisation == "dem" else None)}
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
