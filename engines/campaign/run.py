"""A study's campaign: :func:`run_campaign` (the sidecar lifecycle around :func:`run_tasks`) and
table mode, :func:`run_campaigns` (many studies validated first, then run on one worker pool).

Pure module (no ``yade``).  The sidecar (``out_csv + '.json'``) of a study's campaign holds its
static keys (``Study.sidecar``), its parameter record (``Study.record``: what the fingerprint
hashes), then the run's: ``status`` ("running" once the campaign is accepted, then "complete" or
"incomplete"), ``executor``, ``jobs``, ``hydro_backend_resolved`` and ``blas_core`` (a study with a
``backend``), and when it ends ``n_rows``, ``csv_sha256``, ``n_errors``, ``errors``,
``ran_this_session``, ``skipped_from_journal`` and the study's ``summary``.  Readers
(``postproc``) check ``status``, ``n_rows`` and ``csv_sha256``; a later resume without journal
takes such a CSV as finished (:func:`engines.campaign.study.trusted_csv`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from ..errors import CampaignError
from ..outputs import os_reason, write_sidecar
from .executors import ExecutorPool
from .runner import CampaignOptions, CampaignResult, run_tasks
from .study import Study

__all__ = ["kernel_stamps", "campaign_sidecar", "write_finished_sidecar", "run_campaign", "run_campaigns", "CampaignsResult"]


def _write_sidecar(study: Study, side: dict, when: str) -> None:
    """The campaign's sidecar, or a one-line CampaignError (the journal keeps the finished tasks)."""
    try:
        write_sidecar(study.out_csv, side)
    except OSError as exc:
        raise CampaignError(f"the sidecar of {study.out_csv} cannot be written {when} ({os_reason(exc)}); the "
                            f"finished tasks are kept in its journal: make room and run the same command again") from None


def kernel_stamps(backend: Optional[str]) -> dict:
    """What a sidecar records of the kernels that ran (not model choices, outside every fingerprint):
    ``hydro_backend_resolved``, the ``HydroModel.backend`` setting as resolved here ("auto" -> numba
    or numpy; None where no hydrodynamics ran: ``backend`` None), and ``blas_core``, the OpenBLAS
    kernels (engines/blas.py)."""
    from ..blas import openblas_core
    from ..jit import resolve_backend
    return {"hydro_backend_resolved": resolve_backend(backend) if backend is not None else None,
            "blas_core": openblas_core()}


def campaign_sidecar(study: Study, options: CampaignOptions, pool: ExecutorPool) -> dict:
    """The sidecar of ``study`` while it runs: its static keys, its record, ``status`` "running", the
    executor and local jobs, and (a study with a ``backend``) the kernels' backend as resolved here
    (``HydroModel.backend`` "auto" -> numba or numpy) and the BLAS kernels (engines/blas.py): not model
    choices, outside the fingerprint."""
    side = dict(study.sidecar)
    side.update(study.record)
    side.update(status="running", executor=options.executor, jobs=pool.jobs if pool.kind == "local" else None)
    if study.backend is not None:
        side.update(kernel_stamps(study.backend))
    return side


def write_finished_sidecar(study: Study, result: CampaignResult, side: dict, **extra) -> dict:
    """Write the sidecar of a run that ended: ``side`` (:func:`campaign_sidecar`) with ``status``
    "complete" (CSV written) or "incomplete", ``n_rows`` and ``csv_sha256`` (the CSV it describes: a
    reader, and a later resume without journal, check them), the error count and messages, what ran
    now and what was found finished, the study's ``summary(result)``, then ``extra``; returns it."""
    side = dict(side)
    side.update(status="complete" if result.complete else "incomplete", n_rows=len(result.rows),
                csv_sha256=result.csv_sha256, n_errors=result.errors, ran_this_session=result.ran,
                skipped_from_journal=result.skipped,
                errors=[{"key": k, "message": (m or "").splitlines()[0] if m else ""}
                        for k, m in sorted(result.error_messages.items())])
    side.update(study.summary(result))
    side.update(extra)
    _write_sidecar(study, side, "at the end")
    return side


def run_campaign(study: Study, options: CampaignOptions = CampaignOptions(), pool: Optional[ExecutorPool] = None,
                 partial: bool = False,
                 on_row: Optional[Callable[[Any, dict, Optional[str]], None]] = None) -> CampaignResult:
    """Run (or resume) ``study``: its sidecar "running" once the campaign is accepted, every task not
    yet finished (:func:`run_tasks`: journal, or a finished CSV its sidecar proves), the CSV, then
    the finished sidecar (:func:`write_finished_sidecar`).  A CSV that already held every task is
    left as it is, sidecar included (``CampaignResult.from_csv``).

    pool: an :class:`ExecutorPool` to share between campaigns (else one is made from options).
    partial: one stage of a growing design (see :func:`run_tasks`): the sidecar is left "running"
        for the caller to finish (:func:`campaign_sidecar`, :func:`write_finished_sidecar`).
    on_row(task, row, error): called in this process after each task is journalled.
    """
    own = pool is None
    if own:
        pool = ExecutorPool(options.executor, options.jobs)
    ok = False
    try:
        side = campaign_sidecar(study, options, pool)

        def on_start(total, skipped):
            _write_sidecar(study, side, "at the start")
            try:
                study.prepare()
            except OSError as exc:
                raise CampaignError(f"{study.label}: an output folder cannot be made ({os_reason(exc)})") from None

        res = run_tasks(study.tasks, study.job, study.out_csv, study.columns, study.record, study.error_row,
                        options, pool, on_row=on_row, on_start=on_start, redo=study.redo,
                        task_columns=study.task_columns, partial=partial)
        if not res.from_csv and not partial:
            write_finished_sidecar(study, res, side)
        ok = True
        return res
    finally:
        if own:
            pool.close(cancel=not ok)


# --------------------------------------------------------------------------- table mode: many studies, one pool
@dataclass(frozen=True)
class CampaignsResult:
    """What :func:`run_campaigns` did: one CampaignResult per study, in order."""

    results: tuple

    @property
    def n_errors(self) -> int:
        return sum(r.errors for r in self.results)

    @property
    def n_incomplete(self) -> int:
        return sum(not r.complete for r in self.results)

    @property
    def exit_status(self) -> int:
        """0 all ran, 3 some task ended in 'error' (its CSV is written), 1 a campaign is incomplete."""
        return 3 if self.n_errors else (1 if self.n_incomplete else 0)


def run_campaigns(prepare: Callable[[Any], Study], specs: Sequence, options=CampaignOptions(),
                  origins: Optional[Sequence[str]] = None, pool_options: Optional[CampaignOptions] = None,
                  run: Optional[Callable[[Study, CampaignOptions, ExecutorPool], CampaignResult]] = None
                  ) -> CampaignsResult:
    """Table mode: ``prepare(spec)`` every study first (its InputError, prefixed with the spec's
    origin, before any work; two studies writing the same CSV are refused), then run them in order
    on one worker pool.

    options: one CampaignOptions for all, or one per spec; each study's progress lines are labelled
        with its ``label``.
    origins: where each spec came from (e.g. "pairs.txt:3"), for the error messages.
    pool_options: the executor and jobs of the one pool (default: the first study's options).
    run(study, options, pool): how one study runs (default :func:`run_campaign`), e.g. to print a line.
    """
    from ..errors import InputError
    per = [options] * len(specs) if isinstance(options, CampaignOptions) else list(options)
    if len(per) != len(specs):
        raise ValueError(f"{len(per)} options for {len(specs)} studies")
    named = origins is not None
    origins = list(origins) if named else [f"map {k + 1}" for k in range(len(specs))]
    studies, seen = [], {}
    for spec, origin in zip(specs, origins):
        try:
            st = prepare(spec)
        except InputError as exc:
            raise InputError(f"{origin}: {exc}" if named or len(specs) > 1 else str(exc)) from None
        if st.out_csv in seen:
            raise InputError(f"{origin}: pair {st.label!r} writes the same output as {seen[st.out_csv]}")
        seen[st.out_csv] = origin
        studies.append(st)
    if not studies:
        return CampaignsResult(())
    run = run or run_campaign
    pool_options = pool_options or per[0]
    results = []
    with ExecutorPool(pool_options.executor, pool_options.jobs) as pool:
        for st, opts in zip(studies, per):
            results.append(run(st, dataclasses.replace(opts, label=st.label), pool))
    return CampaignsResult(tuple(results))
