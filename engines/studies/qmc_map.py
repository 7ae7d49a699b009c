"""Quasi-random collision map of one pair: the randomised quasi-Monte Carlo design of
``engines.studies.qmc`` driven by the collision-map encounters, resumable like every campaign.

Pure at import (no ``yade``; the workers import it through ``EncounterJob``).

* A map is a pair set-up (:func:`engines.studies.collision_map.prepare_setup`, validated exactly as a
  grid map's) times :class:`QmcDesign`.  Every row says ``grid_n = 0`` (not a grid), ``ix`` = its
  replicate, ``iy`` = its point's index in that replicate's Sobol' sequence, ``rep = 0``; extra
  columns (``engines.studies.map_format.QMC_EXTRA_COLUMNS``) ``stage``, ``sample`` (the encounter's
  number: point x replicates + replicate), ``replicate``, ``point``.  A monomer's orientation is the
  identity (it changes nothing); each other aggregate's comes from Shoemake's map.
* Each stage is one :func:`engines.campaign.run_campaign` (``partial``) over every encounter so far
  (keys ``q<replicate>.<point>``), through ``engines.studies.adaptive_map.EncounterRunner``: the
  journal skips those already run, so a killed map started again replays the same deterministic
  design and reruns nothing finished; a finished map (sidecar "complete", its ``n_rows`` and
  ``csv_sha256`` those of the CSV) replays from its CSV alone.
* The sidecar says ``"design": "qmc"`` and records the map's parameters, the design's
  (``qmc``) and the estimate (``postproc.map_designs.qmc_from_files`` recomputes it from the rows).

Method: ``docs/designs.md``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from ..campaign import CampaignOptions, ExecutorPool
from ..errors import InputError
from .adaptive_map import AdaptiveStage, EncounterRunner
from .collision_map import EncounterTask, MapSpec, PairSetup, PreparedPair, encounter_grid, prepare_setup
from .map_format import QMC_COLUMNS
from .qmc import QMC_NAME, QmcParams, QmcResult, run_qmc

__all__ = ["QmcTask", "QmcDesign", "qmc_tasks", "prepare_qmc", "run_qmc_prepared", "run_qmc_map"]


@dataclass(frozen=True)
class QmcTask(EncounterTask):
    """One encounter of the quasi-random design (kind "qmc"): ix = replicate, iy = point."""

    stage: int = 0
    sample: int = 0
    replicate: int = 0
    point: int = 0

    @property
    def key(self) -> str:
        return f"q{self.replicate:03d}.{self.point:07d}"


def qmc_tasks(batch) -> list:
    """The :class:`QmcTask` of each encounter of a ``engines.studies.qmc.QmcBatch``."""
    return [QmcTask("qmc", int(r), int(k), 0, float(x), float(y), tuple(float(v) for v in qi),
                    tuple(float(v) for v in qj), stage=int(batch.stage), sample=int(s), replicate=int(r), point=int(k))
            for s, r, k, x, y, qi, qj in zip(batch.sample, batch.replicate, batch.point, batch.x0, batch.y0,
                                             batch.quat_i, batch.quat_j)]


@dataclass(frozen=True)
class QmcDesign:
    """The randomised quasi-Monte Carlo design of :mod:`engines.studies.qmc` with ``params``."""

    params: QmcParams = QmcParams()

    @staticmethod
    def oriented(setup: PairSetup):
        """Whether i's and j's orientations are sampled (not for a monomer)."""
        return setup.agg_i.n > 1, setup.agg_j.n > 1

    def study(self, setup: PairSetup) -> PreparedPair:
        """The map's description (no tasks yet: the design draws them stage by stage)."""
        setup.check(encounter_grid(1, 1, setup.seed))     # the square's centre, as the adaptive design checks
        oi, oj = self.oriented(setup)
        meta = dict(setup.record(), script="qmc_map", qmc=dict(self.params.to_dict(), name=QMC_NAME))
        side = dict(setup.sidecar(), design="qmc", columns=list(QMC_COLUMNS),
                    grid="not a grid (grid_n = 0): start points x0 = u0, y0 = sqrt(u1) (density ~ y on [0, 1]^2, "
                         "units of r_out_i_m + r_out_j_m) from scrambled Sobol' points; ix = replicate, iy = point",
                    orientations="quat (x, y, z, w) of i then j: Shoemake's map of 3 Sobol' coordinates per aggregate "
                                 f"of more than one sphere (i: {'sampled' if oi else 'identity'}, j: "
                                 f"{'sampled' if oj else 'identity'}); replicate r scrambled by numpy "
                                 "SeedSequence(qmc.seed, spawn_key=(3, r))")
        return AdaptiveStage(setup.job(0), [], meta, side, setup.out_csv, 1, setup=setup, columns=QMC_COLUMNS)


def prepare_qmc(spec: MapSpec, params: QmcParams) -> PreparedPair:
    """Validate a pair (InputError before any work, as a grid map) and describe its qmc map."""
    if not spec.out_csv:
        raise InputError("--out FILE.csv or --out-dir DIR is required")
    return QmcDesign(params).study(prepare_setup(spec))


def run_qmc_prepared(pp: PreparedPair, params: QmcParams, options: CampaignOptions = CampaignOptions(),
                     pool: Optional[ExecutorPool] = None) -> QmcResult:
    """Run (or resume) one prepared qmc map; returns the ``engines.studies.qmc.QmcResult`` and writes
    the CSV (every encounter) and its sidecar (parameters, estimate).  A finished map is replayed
    from its CSV: nothing runs and nothing is written."""
    own = pool is None
    if own:
        pool = ExecutorPool(options.executor, options.jobs)
    try:
        runner = EncounterRunner(pp, options, pool, tasks_of=qmc_tasks)
        result = run_qmc(runner, params, *QmcDesign.oriented(pp.setup))
        runner.finish(result)
    finally:
        if own:
            pool.close()
    return result


def run_qmc_map(spec: MapSpec, params: QmcParams = QmcParams(),
                options: CampaignOptions = CampaignOptions()) -> QmcResult:
    """Validate (InputError before any work) and run one qmc map."""
    return run_qmc_prepared(prepare_qmc(spec, params), params, options)
