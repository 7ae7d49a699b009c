"""Adaptive collision map of one pair: the estimator of ``engines.studies.estimator`` driven by the
collision-map encounters (``engines.studies.collision_map``), resumable like a grid map.

Pure at import (no ``yade``; the workers import it through ``EncounterJob``).

* A map is a pair set-up (:func:`engines.studies.collision_map.prepare_setup`: aggregates, start
  placement, stop criteria, configuration, validated exactly as a grid map's) times the adaptive
  design (:class:`AdaptiveDesign`; the sidecar says ``"design": "adaptive"``).  Every row says
  ``grid_n = 0`` (not a grid: ``postproc.efficiency`` reads the design's estimate), ``ix, iy`` = the initial stratum (cell) the start
  point was drawn in, ``rep = 0``; extra columns ``stage``, ``sample`` (the encounter's number),
  ``stratum`` (the stratum it was drawn in).
* Each stage of the design is one :func:`engines.campaign.run_campaign` (``partial``) over *every*
  encounter so far (keys ``a<sample>``): the journal skips those already run, so a killed run
  started again replays the same deterministic design (start points and orientations from the
  seed, decisions from the journalled outcomes) and reruns nothing finished.  A finished map
  (sidecar "complete", its ``n_rows`` and ``csv_sha256`` those of the CSV) replays from its CSV
  alone: nothing runs and nothing is written.
* The sidecar records the map's parameters, the estimator's, its final strata (the design the
  estimate needs: ``postproc.estimator.estimate_from_files`` reads them) and the estimate.

Method: ``docs/paper_results.md``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Optional

from ..campaign import (CampaignError, CampaignOptions, ExecutorPool, campaign_sidecar, run_campaign,
                        write_finished_sidecar)
from ..errors import InputError
from .collision_map import (EncounterJob, EncounterTask, MapSpec, PairSetup, PreparedPair, encounter_grid,
                            prepare_setup)
from .estimator import ESTIMATOR_NAME, EstimatorParams, run_estimator, strata_records
from .map_format import ADAPTIVE_COLUMNS, ADAPTIVE_EXTRA_COLUMNS, COLUMNS

__all__ = ["ADAPTIVE_COLUMNS", "AdaptiveTask", "AdaptiveJob", "AdaptiveDesign", "AdaptiveStage",
           "EncounterRunner", "adaptive_tasks", "prepare_adaptive", "run_adaptive", "run_adaptive_map"]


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
    """The task function: the pair's EncounterJob, plus the design's columns (``extra``: task
    attributes written after :data:`COLUMNS`; the adaptive design's by default)."""

    job: EncounterJob
    extra: tuple = ADAPTIVE_EXTRA_COLUMNS

    @property
    def setup(self) -> PairSetup:
        return self.job.setup

    def _design(self, task, row: dict) -> dict:
        row.update({c: getattr(task, c) for c in self.extra})
        return row

    def __call__(self, task) -> dict:
        return self._design(task, self.job(task))

    def error_row(self, task, message: str) -> dict:
        return self._design(task, self.job.error_row(task, message))


@dataclass(frozen=True)
class AdaptiveDesign:
    """The adaptive stratified design of :mod:`engines.studies.estimator` with ``params``."""

    params: EstimatorParams = EstimatorParams()

    def study(self, setup: PairSetup) -> PreparedPair:
        """The map's description (no tasks yet: the design draws them stage by stage)."""
        # the starts are drawn inside the grid's square: its centre, with the grid's first orientations,
        # is checked as a grid map of one node would be
        setup.check(encounter_grid(1, 1, setup.seed))
        meta = dict(setup.record(), script="adaptive_map", estimator=dict(self.params.to_dict(), name=ESTIMATOR_NAME))
        side = dict(setup.sidecar(), design="adaptive", columns=list(ADAPTIVE_COLUMNS),
                    grid="not a grid (grid_n = 0): start points x0, y0 in units of r_out_i_m + r_out_j_m drawn by "
                         "the estimator's strata (see 'strata'); ix, iy = the initial cell (strata x strata) of each",
                    orientations="quat (x, y, z, w) of i then j: uniform rotations from the estimator's generator "
                                 "numpy SeedSequence(estimator.seed, spawn_key=(2,))")
        return PreparedPair(setup.job(0), [], meta, side, setup.out_csv, 1, setup=setup, columns=ADAPTIVE_COLUMNS)


@dataclass(frozen=True)
class AdaptiveStage(PreparedPair):
    """The study of one stage: every encounter drawn so far (``job``: an :class:`AdaptiveJob`); the
    columns after :data:`COLUMNS` are the tasks' own (the design's)."""

    columns: tuple = ADAPTIVE_COLUMNS

    def task_columns(self, task) -> dict:
        return dict(super().task_columns(task), **{c: getattr(task, c) for c in self.columns[len(COLUMNS):]})

    def summary(self, result) -> dict:
        return {}


def prepare_adaptive(spec: MapSpec, params: EstimatorParams) -> PreparedPair:
    """Validate a pair (InputError before any work, as a grid map) and describe its adaptive map."""
    if not spec.out_csv:
        raise InputError("--out FILE.csv or --out-dir DIR is required")
    return AdaptiveDesign(params).study(prepare_setup(spec))


def adaptive_tasks(batch) -> list:
    """The :class:`AdaptiveTask` of each encounter of an estimator's ``SampleBatch``."""
    return [AdaptiveTask("adaptive", int(cx), int(cy), 0, float(x), float(y),
                         tuple(float(v) for v in qi), tuple(float(v) for v in qj),
                         stage=int(batch.stage), sample=int(s), stratum=str(st))
            for s, x, y, qi, qj, st, cx, cy in zip(batch.sample, batch.x0, batch.y0, batch.quat_i,
                                                   batch.quat_j, batch.stratum, batch.cell_ix, batch.cell_iy)]


class EncounterRunner:
    """``run(batch) -> outcomes`` for a staged design (:func:`engines.studies.estimator.run_estimator`,
    ``engines.studies.qmc.run_qmc``): the batch's encounters (``tasks_of(batch)``, each with a
    ``sample`` number) join every earlier one in one journalled campaign (finished ones are skipped)."""

    def __init__(self, pp: PreparedPair, options: CampaignOptions, pool: ExecutorPool,
                 tasks_of: Callable = adaptive_tasks):
        self.pp, self.options, self.pool, self.tasks_of = pp, options, pool, tasks_of
        self.fn = AdaptiveJob(pp.job, tuple(pp.columns[len(COLUMNS):]))
        self.tasks: list = []
        self.results: list = []

    def stage(self, stage: Optional[int] = None) -> AdaptiveStage:
        """The study of the encounters so far (``stage``: recorded in the running sidecar)."""
        side = self.pp.sidecar if stage is None else dict(self.pp.sidecar, stage=int(stage),
                                                            n_encounters=len(self.tasks))
        return AdaptiveStage(self.fn, list(self.tasks), self.pp.meta, side, self.pp.out_csv, 1, setup=self.pp.setup,
                             columns=self.pp.columns)

    def __call__(self, batch) -> list:
        new = self.tasks_of(batch)
        self.tasks.extend(new)
        res = run_campaign(self.stage(batch.stage), dataclasses.replace(self.options, label=self.pp.job.pair_id),
                           self.pool, partial=True)
        self.results.append(res)
        if not res.complete:
            raise CampaignError(f"{self.pp.job.pair_id}: stage {batch.stage} incomplete "
                                f"({len(res.rows)}/{res.total} encounters); run again to resume")
        outcome = {int(r["sample"]): r["outcome"] for r in res.rows}
        return [outcome[t.sample] for t in new]

    def finish(self, result, **extra) -> None:
        """The finished sidecar (``extra``: the design's keys), unless the map was replayed from its CSV."""
        if self.results and not all(r.from_csv for r in self.results):
            study = self.stage()
            ran = sum(r.ran for r in self.results)
            last = self.results[-1]
            write_finished_sidecar(study, last, campaign_sidecar(study, self.options, self.pool),
                                   n_encounters=result.n_encounters, estimate=result.to_dict(), ran_this_session=ran,
                                   skipped_from_journal=last.total - ran, n_errors=result.counts.get("error", 0),
                                   **extra)


def run_adaptive(pp: PreparedPair, params: EstimatorParams, options: CampaignOptions = CampaignOptions(),
                 pool: Optional[ExecutorPool] = None):
    """Run (or resume) one prepared adaptive map; returns the ``engines.studies.estimator.EstimatorResult``
    and writes the CSV (every encounter) and its sidecar (parameters, strata, estimate).  A finished
    map (its CSV and sidecar) is replayed from its CSV: nothing runs and nothing is written."""
    own = pool is None
    if own:
        pool = ExecutorPool(options.executor, options.jobs)
    try:
        runner = EncounterRunner(pp, options, pool)
        result = run_estimator(runner, params)
        runner.finish(result, strata=strata_records(result))
    finally:
        if own:
            pool.close()
    return result


def run_adaptive_map(spec: MapSpec, params: EstimatorParams = EstimatorParams(),
                     options: CampaignOptions = CampaignOptions()):
    """Validate (InputError before any work) and run one adaptive map."""
    return run_adaptive(prepare_adaptive(spec, params), params, options)
