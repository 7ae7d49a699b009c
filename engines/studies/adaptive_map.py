"""Adaptive collision map of one pair: the estimator of ``engines.studies.estimator`` driven by the
collision-map encounters (``engines.studies.collision_map``), resumable like a grid map.

Pure at import (no ``yade``; the workers import it through ``EncounterJob``).

* A pair is validated and described exactly as a grid map (:class:`MapSpec`,
  :func:`prepare_pair`); ``grid_n`` is ignored and every row says ``grid_n = 0`` (not a grid:
  ``postproc.efficiency`` refuses the file), ``ix, iy`` = the initial stratum (cell) the start
  point was drawn in, ``rep = 0``; extra columns ``stage``, ``sample`` (the encounter's number),
  ``stratum`` (the stratum it was drawn in).
* Each stage of the design is one :func:`engines.campaign.run_campaign` over *every* encounter
  so far (keys ``a<sample>``): the journal skips those already run, so a killed run started
  again replays the same deterministic design (start points and orientations from the seed,
  decisions from the journalled outcomes) and reruns nothing finished.
* The sidecar records the map's parameters, the estimator's, its final strata (the design the
  estimate needs: ``postproc.estimator.estimate_from_files`` reads them) and the estimate.

Method: ``docs/paper_results.md``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

from .estimator import ESTIMATOR_NAME, EstimatorParams, run_estimator, strata_records

from ..campaign import CampaignError, CampaignOptions, ExecutorPool, run_campaign
from ..blas import openblas_core
from ..jit import resolve_backend
from ..outputs import write_sidecar
from .collision_map import COLUMNS, EncounterJob, EncounterTask, MapSpec, PreparedPair, prepare_pair

__all__ = ["ADAPTIVE_COLUMNS", "AdaptiveTask", "AdaptiveJob", "EncounterRunner", "prepare_adaptive",
           "run_adaptive", "run_adaptive_map"]

#: the columns of an adaptive map CSV: the grid map's, then the design's
ADAPTIVE_COLUMNS = COLUMNS + ("stage", "sample", "stratum")


@dataclass(frozen=True)
class AdaptiveTask(EncounterTask):
    """One encounter of the adaptive design (kind "adaptive"): ix, iy = its initial cell."""

    stage: int = 0
    sample: int = 0
    stratum: str = ""

    @property
    def key(self) -> str:
        return f"a{self.sample:06d}"


@dataclass(frozen=True)
class AdaptiveJob:
    """The task function: the pair's EncounterJob, plus the design's columns."""

    job: EncounterJob

    def _design(self, task: AdaptiveTask, row: dict) -> dict:
        row.update(stage=task.stage, sample=task.sample, stratum=task.stratum)
        return row

    def __call__(self, task: AdaptiveTask) -> dict:
        return self._design(task, self.job(task))

    def error_row(self, task: AdaptiveTask, message: str) -> dict:
        return self._design(task, self.job.error_row(task, message))


def prepare_adaptive(spec: MapSpec, params: EstimatorParams) -> PreparedPair:
    """Validate a pair (InputError before any work, as a grid map) and describe its adaptive map."""
    pp = prepare_pair(dataclasses.replace(spec, grid_n=1, reps=1, extra_y0=()))
    job = dataclasses.replace(pp.job, grid_n=0)
    est = dict(params.to_dict(), name=ESTIMATOR_NAME)
    meta = {k: v for k, v in pp.meta.items() if k != "grid_n"}
    meta.update(script="adaptive_map", estimator=est)
    side = {k: v for k, v in pp.sidecar.items() if k not in ("grid_n", "reps", "extra_y0", "n_tasks", "extra_rows")}
    side.update(meta, columns=list(ADAPTIVE_COLUMNS), hydro_backend_resolved=resolve_backend(pp.job.cfg.hydro.backend),
                blas_core=openblas_core(),
                grid="not a grid (grid_n = 0): start points x0, y0 in units of r_out_i_m + r_out_j_m drawn by the "
                     "estimator's strata (see 'strata'); ix, iy = the initial cell (strata x strata) of each",
                orientations="quat (x, y, z, w) of i then j: uniform rotations from the estimator's generator "
                             "numpy SeedSequence(estimator.seed, spawn_key=(2,))")
    return PreparedPair(job, [], meta, side, pp.out_csv, 1)


class EncounterRunner:
    """``run(batch) -> outcomes`` for :func:`engines.studies.estimator.run_estimator`: the batch's
    encounters join every earlier one in one journalled campaign (finished ones are skipped)."""

    def __init__(self, pp: PreparedPair, options: CampaignOptions, pool: ExecutorPool):
        self.pp, self.options, self.pool = pp, options, pool
        self.fn = AdaptiveJob(pp.job)
        self.tasks: list = []
        self.results: list = []

    def __call__(self, batch) -> list:
        new = [AdaptiveTask("adaptive", int(cx), int(cy), 0, float(x), float(y),
                            tuple(float(v) for v in qi), tuple(float(v) for v in qj),
                            stage=int(batch.stage), sample=int(s), stratum=str(st))
               for s, x, y, qi, qj, st, cx, cy in zip(batch.sample, batch.x0, batch.y0, batch.quat_i,
                                                      batch.quat_j, batch.stratum, batch.cell_ix, batch.cell_iy)]
        self.tasks.extend(new)
        side = dict(self.pp.sidecar, status="running", stage=int(batch.stage), n_encounters=len(self.tasks))
        res = run_campaign(self.tasks, self.fn, self.pp.out_csv, ADAPTIVE_COLUMNS, self.pp.meta, self.fn.error_row,
                           self.options, self.pool, on_start=lambda total, skipped: write_sidecar(self.pp.out_csv, side))
        self.results.append(res)
        if not res.complete:
            raise CampaignError(f"{self.pp.job.pair_id}: stage {batch.stage} incomplete "
                                f"({len(res.rows)}/{res.total} encounters); run again to resume")
        outcome = {int(r["sample"]): r["outcome"] for r in res.rows}
        return [outcome[t.sample] for t in new]


def run_adaptive(pp: PreparedPair, params: EstimatorParams, options: CampaignOptions = CampaignOptions(),
                 pool: Optional[ExecutorPool] = None):
    """Run (or resume) one prepared adaptive map; returns the ``engines.studies.estimator.EstimatorResult``
    and writes the CSV (every encounter) and its sidecar (parameters, strata, estimate)."""
    own = pool is None
    if own:
        pool = ExecutorPool(options.executor, options.jobs)
    try:
        runner = EncounterRunner(pp, options, pool)
        result = run_estimator(runner, params)
    finally:
        if own:
            pool.close()
    side = dict(pp.sidecar, status="complete", n_encounters=result.n_encounters, strata=strata_records(result),
                estimate=result.to_dict(),
                ran_this_session=sum(r.ran for r in runner.results),
                n_errors=result.counts.get("error", 0))
    write_sidecar(pp.out_csv, side)
    return result


def run_adaptive_map(spec: MapSpec, params: EstimatorParams = EstimatorParams(),
                     options: CampaignOptions = CampaignOptions()):
    """Validate (InputError before any work) and run one adaptive map."""
    return run_adaptive(prepare_adaptive(spec, params), params, options)
