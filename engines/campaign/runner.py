"""Running a campaign's tasks: every task not yet finished, on any executor, then the CSV
(:func:`run_tasks`; a study's campaign with its sidecar: :mod:`engines.campaign.run`).

Pure module (no ``yade``): the YADE work is the task *function* the caller supplies
(``engines.studies.collision_map.EncounterJob`` for the encounter grid).

* A **task function** ``fn(task) -> dict`` (one flat CSV row) must be picklable (a
  module-level function or an instance of a module-level class): it is sent to the workers
  with every task.  It should keep expensive state (``import yade``) in the worker process;
  YADE scenes are rebuilt per task.
* A task that raises is recorded with outcome ``"error"`` and its message (row built by
  ``error_row(task, message)``); the campaign goes on.  A worker process that *dies*
  (segfault, ``os._exit``) breaks a process pool: the pool is recreated and the tasks that
  were in flight are rerun one at a time, so the one that kills its worker is found and
  recorded as an error.
* Resume: see :mod:`engines.campaign.journal`.  When every task is finished the CSV is
  rewritten atomically from the journal, rows sorted by key, floats written with ``repr``
  (exact round trip): the same tasks give the same CSV whatever the completion order or
  worker count.  An interrupted campaign leaves the CSV untouched (the journal holds the
  partial state).  Without a journal, a finished CSV whose sidecar proves it (complete, same
  parameter record, its n_rows and csv_sha256: :func:`engines.campaign.study.trusted_csv`) stands for
  its tasks: all of them there, nothing runs; some, its rows seed a new journal.  A complete sidecar of
  other parameters is refused unless ``restart``.  Any other CSV found beside a journal that starts
  afresh (a new journal, or one moved aside by ``restart``) is moved aside with its sidecar
  (``<out>.old``, ``<out>.old.json``; where those are kept already, ``<out>.old.1``, ``.old.2``, ...:
  a kept file is never overwritten) before any task runs, so an old CSV never sits beside the
  sidecar of a new campaign.  A disk that fills (or a file system that turns read-only) while the
  journal or the CSV is written stops the campaign with a :class:`CampaignError` of one line: the
  journal keeps every task finished before, and the same command resumes once there is room.  :attr:`CampaignResult.csv_sha256` identifies the CSV written, for
  the sidecar (readers check that the CSV is the one the sidecar describes).
"""
from __future__ import annotations

import math
import os
import sys
import time
import traceback
from collections import deque
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from ..outputs import file_sha256, move_aside, os_reason, write_csv_rows
from .executors import EXECUTORS, ExecutorPool
from .journal import CampaignError, Journal, journal_path, task_digest, task_key
from .study import trusted_csv

__all__ = ["CampaignOptions", "CampaignResult", "Progress", "run_tasks", "format_duration"]


@dataclass(frozen=True)
class CampaignOptions:
    """How a campaign runs (not what it computes: none of this enters the fingerprint).

    executor: local processes (fork, one per core), MPI (mpi4py.futures, under mpiexec -n K python -m mpi4py.futures SCRIPT) or serial (in this process).
    jobs: local worker processes (None: all cores); ignored by mpi (K - 1 workers).
    progress_interval_s: seconds between progress lines (stderr).
    quiet: no progress lines.
    retry_errors: rerun tasks journalled as errors (default: they count as finished).
    restart: if the journal was written with other parameters, move it aside and start afresh.
    label: prefix of the progress lines.
    """

    executor: str = field(default="local", metadata={"choices": EXECUTORS})
    jobs: Optional[int] = None
    progress_interval_s: float = field(default=1.0, metadata={"option": "progress-interval"})
    quiet: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    retry_errors: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    restart: bool = field(default=False, metadata={"argparse": {"action": "store_true"}})
    label: str = "campaign"

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {self.executor!r}")
        if self.jobs is not None and int(self.jobs) < 1:
            raise ValueError(f"jobs must be >= 1, got {self.jobs}")
        if not (self.progress_interval_s >= 0):
            raise ValueError(f"progress_interval_s must be >= 0, got {self.progress_interval_s}")



def format_duration(s: float) -> str:
    """A duration in seconds as "1h02m03s", "2m03s" or "3s" ("?" if not finite): progress lines."""
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}h{m:02d}m{sec:02d}s" if h else (f"{m}m{sec:02d}s" if m else f"{sec}s")


class Progress:
    """Throttled progress lines: done/total, rate, ETA (at most one per interval_s)."""

    def __init__(self, total: int, already: int, label: str = "campaign", interval_s: float = 1.0,
                 stream=None, enabled: bool = True):
        self.total, self.already, self.label = int(total), int(already), label
        self.interval_s = float(interval_s)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.t0 = time.monotonic()
        self.last = -math.inf
        self.new = 0
        self.errors = 0
        self.lines = 0
        self._printed = -1

    def line(self) -> str:
        done = self.already + self.new
        el = time.monotonic() - self.t0
        rate = self.new / el if el > 0 else 0.0
        remaining = self.total - done
        eta = remaining / rate if rate > 0 else (0.0 if remaining == 0 else math.inf)
        pct = 100.0 * done / self.total if self.total else 100.0
        return (f"[{self.label}] {done}/{self.total} done ({pct:.1f}%), {self.errors} errors, "
                f"{rate:.3g} tasks/s, elapsed {format_duration(el)}, ETA {format_duration(eta)}")

    def update(self, error: bool = False, force: bool = False) -> None:
        self.new += 0 if force else 1
        self.errors += int(error)
        now = time.monotonic()
        done = self.already + self.new
        if force and done == self._printed:
            return
        if self.enabled and (force or now - self.last >= self.interval_s):
            self.last = now
            self._printed = done
            self.lines += 1
            print(self.line(), file=self.stream, flush=True)


def _call(fn, task):
    """Runs in the worker: never raises for a task error (messages survive any pickling)."""
    t0 = time.perf_counter()
    try:
        row = fn(task)
        if not isinstance(row, dict):
            raise TypeError(f"task function returned {type(row).__name__}, not a dict row")
        return row, None, time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001
        tb = traceback.format_exc(limit=6)
        msg = f"{type(exc).__name__}: {exc}"
        return None, msg + "\n" + tb, time.perf_counter() - t0


@dataclass(frozen=True)
class CampaignResult:
    """What a campaign did: total tasks, skipped (journalled before), ran now, errors (all), complete.

    from_csv: nothing ran and nothing was written: a finished CSV (its sidecar the proof) held every
    task; ``rows`` are then read from it (:class:`engines.campaign.TrustedCSV`)."""

    out_csv: str
    journal: str
    total: int
    skipped: int
    ran: int
    errors: int
    complete: bool
    wall_s: float
    rows: list = field(default_factory=list, repr=False)
    error_messages: dict = field(default_factory=dict, repr=False)
    csv_sha256: Optional[str] = None
    from_csv: bool = False


def _is_error(row: dict) -> bool:
    return row.get("outcome") == "error"


def _row_finished(row: dict, options: CampaignOptions, redo, task) -> bool:
    if _is_error(row):
        return not options.retry_errors
    return redo is None or not redo(task)


def _move_stale_csv(out_csv: str, label: str, why: str = "it was not written by this journal") -> None:
    """Move a CSV (and its sidecar) left by other parameters aside to ``<out>.old`` (+ ``.old.json``),
    or ``<out>.old.1``, ``.old.2``, ... where older ones are kept (never overwritten); one line says
    where each went."""
    try:
        move_aside(os.fspath(out_csv), (".json",), label=label, why=f"{out_csv}: {why}")
    except OSError as exc:
        raise CampaignError(f"{out_csv}: {why}, and it cannot be moved aside ({os_reason(exc)}); "
                            f"move it away by hand or choose another output") from None


def run_tasks(tasks: Sequence, fn: Callable[[Any], dict], out_csv: str, columns: Sequence[str],
              meta: dict, error_row: Callable[[Any, str], dict],
              options: CampaignOptions = CampaignOptions(),
              pool: Optional[ExecutorPool] = None,
              on_row: Optional[Callable[[Any, dict, Optional[str]], None]] = None,
              on_start: Optional[Callable[[int, int], None]] = None,
              redo: Optional[Callable[[Any], bool]] = None,
              task_columns: Optional[Callable[[Any], dict]] = None,
              partial: bool = False) -> CampaignResult:
    """Run every task not yet in the journal of ``out_csv``; write the CSV when all are finished
    (the engine of :func:`run_campaign`, which adds the sidecar; no sidecar is written here).

    tasks: objects with a unique string ``key`` (dataclasses or dicts).
    fn: picklable task function, ``fn(task) -> row dict``.
    meta: every parameter that determines the results (its hash is the journal fingerprint).
    error_row(task, message): the CSV row of a failed task (outcome "error").
    pool: an :class:`ExecutorPool` to share between campaigns (else one is made from options).
    on_row(task, row, error): called in this process after each task is journalled.
    on_start(total, skipped): called once the journal is accepted, before any task runs (not at
        all when a finished CSV already holds every task).
    redo(task): True for a task journalled as finished (status ok) that must run again for an
        output it did not write then (e.g. a trajectory asked for later); its new row replaces
        the journalled one.
    task_columns(task): the columns that identify a task's row in the CSV
        (:meth:`engines.campaign.Study.task_columns`): with it, a CSV without a journal whose
        sidecar proves it finished (:func:`engines.campaign.study.trusted_csv`) is this campaign's
        record: its rows count as finished tasks.  Every task there: nothing runs and nothing is
        written (``CampaignResult.from_csv``).  Some to run: the rows found seed a new journal.
    partial: the tasks are a stage of a growing design (an adaptive map): a finished CSV holding
        rows beyond them (later stages) still counts as holding them.
    """
    t_start = time.monotonic()
    tasks = list(tasks)
    keys = [task_key(t) for t in tasks]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})[:5]
        raise CampaignError(f"duplicate task keys: {dup}")
    digests = {k: task_digest(t) for k, t in zip(keys, tasks)}
    jpath = journal_path(out_csv)
    seed_rows, trusted = {}, None
    if task_columns is not None and not os.path.exists(jpath):
        trusted, why, foreign = trusted_csv(out_csv, meta)
        if foreign and not options.restart:
            raise CampaignError(f"{out_csv} is a finished campaign of other parameters: {why}; use another "
                                f"output, or restart (--restart) to move it to .old")
        if trusted is not None:
            seed_rows = trusted.match(tasks, keys, task_columns)
            done = all(k in seed_rows and _row_finished(seed_rows[k], options, redo, t) for k, t in zip(keys, tasks))
            if done and (partial or len(seed_rows) == len(trusted.rows)):
                if not options.quiet:
                    print(f"[{options.label}] {len(tasks)} tasks, all already done: {out_csv} (its sidecar says "
                          f"complete and its csv_sha256 matches; no journal needed)", file=sys.stderr, flush=True)
                rows = [seed_rows[k] for k in sorted(keys)]
                errs = {k: trusted.errors.get(k) or "error" for k in sorted(keys) if _is_error(seed_rows[k])}
                return CampaignResult(os.fspath(out_csv), jpath, len(tasks), len(tasks), 0, len(errs), True,
                                      time.monotonic() - t_start, rows, errs, trusted.sha256, from_csv=True)
        elif why is not None:     # a warning beside the move of the user's file (shown under quiet too)
            print(f"[{options.label}] {out_csv} is not taken as finished: {why}", file=sys.stderr, flush=True)
    journal = Journal(jpath, meta, restart=options.restart)
    try:
        if journal.fresh and seed_rows:
            for k in sorted(seed_rows):          # the finished CSV's rows: the new journal's first entries
                row = seed_rows[k]
                journal.append(k, digests[k], row, (trusted.errors.get(k) or "error") if _is_error(row) else None)
            if len(seed_rows) < len(trusted.rows):
                extra = (f"{len(trusted.rows) - len(seed_rows)} of its rows are later stages' tasks, which run "
                         f"again (a staged design's CSV is taken whole or not at all)" if partial else
                         f"{len(trusted.rows) - len(seed_rows)} of its rows are not tasks of this campaign")
                _move_stale_csv(out_csv, options.label, f"{extra} (its {len(seed_rows)} others are in the new journal)")
            elif not options.quiet:
                print(f"[{options.label}] {len(seed_rows)} finished tasks taken from {out_csv} (its sidecar says "
                      f"complete) into a new journal", file=sys.stderr, flush=True)
        elif journal.fresh:
            _move_stale_csv(out_csv, options.label)

        def finished(k, t):
            e = journal.entries.get(k)
            if e is None or e.get("digest") != digests[k]:
                return False
            if e.get("status") == "error":
                return not options.retry_errors
            return redo is None or not redo(t)

        pending = [t for k, t in zip(keys, tasks) if not finished(k, t)]
        skipped = len(tasks) - len(pending)
        if on_start is not None:
            on_start(len(tasks), skipped)
        progress = Progress(len(tasks), skipped, options.label, options.progress_interval_s,
                            enabled=not options.quiet)
        if not options.quiet:
            print(f"[{options.label}] {len(tasks)} tasks, {skipped} already in {jpath}, "
                  f"{len(pending)} to run ({options.executor})", file=sys.stderr, flush=True)

        def record(task, row, err):
            k = task_key(task)
            if err is not None:
                row = error_row(task, err.splitlines()[0] if err else "error")
            journal.append(k, digests[k], row, err)
            progress.update(error=err is not None)
            if on_row is not None:
                on_row(task, row, err)

        own_pool = pool is None
        if own_pool:
            pool = ExecutorPool(options.executor, options.jobs)
        interrupted = True
        try:
            if pending:
                _execute(pending, fn, pool, record)
            interrupted = False
        finally:
            if own_pool:
                pool.close(cancel=interrupted)
        if pending:
            progress.update(force=True)
        entries = [journal.entries[k] for k in sorted(keys)
                   if k in journal.entries and journal.entries[k].get("digest") == digests[k]]
        complete = len(entries) == len(tasks)
        rows = [e["row"] for e in entries]
        errs = {e["key"]: e.get("error") for e in entries if e.get("status") == "error"}
        csv_sha = None
        if complete:
            try:
                write_csv_rows(out_csv, columns, rows)
            except OSError as exc:
                raise CampaignError(f"all {len(tasks)} tasks are finished and kept in {jpath}, but {out_csv} cannot "
                                    f"be written ({os_reason(exc)}): make room and run the same command again "
                                    f"(nothing runs again)") from None
            csv_sha = file_sha256(out_csv)
        if not options.quiet:
            print(f"[{options.label}] finished: {len(rows)}/{len(tasks)} tasks, {len(errs)} errors"
                  + (f" -> {out_csv}" if complete else " (incomplete: CSV not written)"),
                  file=sys.stderr, flush=True)
        return CampaignResult(os.fspath(out_csv), jpath, len(tasks), skipped, len(pending), len(errs),
                              complete, time.monotonic() - t_start, rows, errs, csv_sha)
    finally:
        journal.close()


def _inflight_limit(pool: ExecutorPool, n: int) -> int:
    # serial: one at a time, so each result is journalled before the next task starts
    return 1 if pool.kind == "serial" else max(2, 2 * n)


def _execute(pending: list, fn, pool: ExecutorPool, record) -> None:
    """Submit with a bounded number in flight; isolate tasks that kill their worker."""
    queue = deque(pending)
    suspects: deque = deque()
    inflight: dict = {}
    ex, n = pool.get(len(pending))
    limit = _inflight_limit(pool, n)
    while queue or suspects or inflight:
        broken = False
        try:
            if suspects:    # after a broken pool: rerun the tasks that were in flight, one at a time
                if not inflight:
                    t = suspects[0]
                    inflight[ex.submit(_call, fn, t)] = (t, True)
                    suspects.popleft()
            else:
                while queue and len(inflight) < limit:
                    t = queue[0]
                    inflight[ex.submit(_call, fn, t)] = (t, False)
                    queue.popleft()
        except BrokenProcessPool:
            broken = True   # the task that could not be submitted stays queued
        if not broken:
            done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            for f in done:
                t, isolated = inflight.pop(f)
                try:
                    row, err, _wall = f.result()
                except BrokenProcessPool as exc:
                    broken = True
                    if isolated or not pool.can_recover:
                        record(t, None, f"worker process died while running this task ({exc})")
                    else:
                        suspects.append(t)
                    continue
                except Exception as exc:  # noqa: BLE001  (e.g. the result could not be pickled)
                    record(t, None, f"{type(exc).__name__}: {exc}")
                    continue
                record(t, row, err)
        if broken:
            for f, (t, isolated) in list(inflight.items()):
                if f.done() and not f.cancelled() and f.exception() is None:
                    row, err, _wall = f.result()
                    record(t, row, err)
                elif isolated or not pool.can_recover:
                    record(t, None, "worker process died while running this task")
                else:
                    suspects.append(t)
            inflight.clear()
            if not pool.can_recover:
                raise CampaignError("the executor broke and cannot be recreated")
            pool.reset()
            ex, n = pool.get(len(queue) + len(suspects))
            limit = _inflight_limit(pool, n)
