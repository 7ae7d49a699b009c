"""What a campaign is (:class:`Study`), and when its CSV and sidecar prove it finished.

Pure module (no ``yade``).

A **study** is the small explicit interface :func:`engines.campaign.run_campaign` runs: its tasks,
its job (the picklable task function), its columns, its error row, the parameter record its
fingerprint hashes (build it with ``engines.config.dataclass_record`` and plain values), and the
static part of its sidecar.  Subclass :class:`Study` and set or override:

* ``label``: the name in progress lines; ``out_csv``: the CSV (sidecar ``out_csv + '.json'``,
  journal ``out_csv + '.journal'``); ``columns``: the CSV's columns, in order;
* ``tasks``: frozen dataclasses (or dicts) with a unique string ``key`` (the CSV's row order);
* ``job``: ``job(task) -> row dict``, picklable (a module-level class instance), run in the workers;
* ``error_row(task, message)``: the row of a task that raised (outcome "error");
* ``record``: every parameter that determines the rows (its sha256 is the fingerprint; its keys
  are written into the sidecar too, which is how a finished CSV is recognised without a journal);
* ``sidecar``: the sidecar's other static keys (descriptions of columns, grids, ...);
* optional: ``backend`` (the ``HydroModel.backend`` setting of a study that runs hydrodynamics:
  the sidecar then records ``hydro_backend_resolved`` and ``blas_core``), ``summary(result)``
  (keys the finished sidecar adds, e.g. outcome counts), ``task_columns(task)`` (the columns by
  which a row of the CSV is recognised as this task's: without it a finished CSV is never taken
  as proof and a campaign without its journal reruns), ``redo(task)`` (a finished task that must
  run again, e.g. for an output it did not write then), ``prepare()`` (called once the campaign
  is accepted, before any task runs: e.g. create an output folder).

**A finished campaign is its CSV and sidecar** (:func:`trusted_csv`): a sidecar with ``status``
"complete", ``n_rows`` and ``csv_sha256`` matching the CSV, and the study's ``record`` (same
fingerprint), makes the CSV's rows as good as a journal's: a campaign started again without a
journal finds its tasks there (matched by ``task_columns``) and reruns nothing.  A sidecar that
does not prove it is not trusted, with a line saying why: a complete sidecar of *other parameters*
(another fingerprint) is another campaign's finished result, refused (:class:`CampaignError`) as a
journal of other parameters is, unless ``restart`` (then moved aside); any other CSV (another sha256
than its sidecar's, another row count, not complete, no sidecar) is moved aside to ``<out>.old``
(with its sidecar) and the campaign runs afresh.  Nothing is deleted.
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from ..outputs import csv_cell, file_sha256, sidecar_path
from .journal import fingerprint

__all__ = ["Study", "TrustedCSV", "trusted_csv", "read_sidecar"]


class Study:
    """Base of every campaign's study (see the module docstring for each member).

    The members a study must give are only annotated here (a frozen dataclass subclass may make
    them fields); ``backend`` defaults to None and the methods to "nothing extra"."""

    label: str
    out_csv: str
    columns: Sequence[str]
    tasks: Sequence
    job: Callable[[Any], dict]
    record: dict
    sidecar: dict
    backend: Optional[str] = None

    def error_row(self, task, message: str) -> dict:
        raise NotImplementedError

    def summary(self, result) -> dict:
        """Keys the sidecar of a finished run adds (default: none)."""
        return {}

    def task_columns(self, task) -> Optional[dict]:
        """The columns (name -> value, as written) that identify ``task``'s row in the CSV; None:
        the CSV is never taken as proof (default)."""
        return None

    def redo(self, task) -> bool:
        """True for a finished task that must run again (default: never)."""
        return False

    def prepare(self) -> None:
        """Called once the campaign is accepted, before any task runs (default: nothing)."""


def read_sidecar(out_csv: str) -> Optional[dict]:
    """The sidecar of ``out_csv`` as a dict, or None (missing or unreadable)."""
    try:
        with open(sidecar_path(out_csv), encoding="utf-8") as fh:
            side = json.load(fh)
    except (OSError, ValueError):
        return None
    return side if isinstance(side, dict) else None


@dataclass(frozen=True)
class TrustedCSV:
    """The rows of a finished campaign's CSV (cells as values: None, int, float or str, each of which
    writes back as the same cell), its sha256 and the error messages its sidecar records (key -> message)."""

    path: str
    rows: list
    sha256: str
    errors: dict = field(default_factory=dict)

    def match(self, tasks: Sequence, keys: Sequence[str], task_columns: Callable[[Any], dict]) -> dict:
        """key -> row for every task whose ``task_columns`` (formatted as the CSV writer does) equal a
        row's cells; a row serves one task only."""
        by_cells: dict = {}
        cols = None
        out = {}
        for t, k in zip(tasks, keys):
            want = task_columns(t)
            if want is None:
                return {}
            if cols is None or tuple(want) != cols:
                cols = tuple(want)
                by_cells = {}
                for r in self.rows:
                    by_cells.setdefault(tuple(csv_cell(r.get(c)) for c in cols), []).append(r)
            cand = by_cells.get(tuple(csv_cell(want[c]) for c in cols))     # cells as the writer formats them
            if cand:
                out[k] = cand.pop(0)
        return out


def _value(cell: str):
    """A CSV cell as the value that was written: None (empty), int, float, else the string; only
    where writing it back gives the same cell (so a CSV rewritten from such rows is byte-identical)."""
    if cell == "":
        return None
    for kind in (int, float):
        try:
            v = kind(cell)
        except ValueError:
            continue
        return v if csv_cell(v) == cell else cell
    return cell


def trusted_csv(out_csv: str, record: dict) -> tuple:
    """Whether the sidecar of ``out_csv`` proves the CSV a finished campaign of the parameters
    ``record``: ``(TrustedCSV, None, False)`` if it does; else ``(None, why not, foreign)``, foreign
    True where the sidecar says complete but records other parameters or lacks one of ``record``'s
    keys (another campaign's finished result: :func:`engines.campaign.run_tasks` refuses to touch it unless restart); ``(None, None,
    False)``: there is no CSV."""
    out_csv = os.fspath(out_csv)
    if not os.path.exists(out_csv):
        return None, None, False
    side = read_sidecar(out_csv)
    if side is None:
        return None, "it has no readable sidecar", False
    if side.get("status") != "complete":
        return None, f"its sidecar says status {side.get('status')!r}, not 'complete'", False
    missing = sorted(k for k in record if k not in side)
    if missing:
        return None, f"its sidecar lacks the parameter {missing[0]!r} (another campaign's)", True
    if fingerprint({k: side[k] for k in record}) != fingerprint(record):
        from .journal import first_difference
        diff = first_difference({k: side[k] for k in record}, record)
        return None, f"its sidecar records other parameters ({diff})", True
    if side.get("n_rows") is None or not side.get("csv_sha256"):
        return None, "its sidecar records no n_rows and csv_sha256", False
    sha = file_sha256(out_csv)
    if sha != side["csv_sha256"]:
        return None, (f"its sha256 {sha[:12]}... is not the sidecar's csv_sha256 "
                      f"{str(side['csv_sha256'])[:12]}... (changed since it was written)"), False
    with open(out_csv, newline="", encoding="utf-8") as fh:
        rows = [{k: _value(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    if len(rows) != int(side["n_rows"]):
        return None, f"it has {len(rows)} rows, its sidecar records n_rows = {side['n_rows']}", False
    errors = {e.get("key"): e.get("message") for e in side.get("errors") or [] if isinstance(e, dict)}
    return TrustedCSV(out_csv, rows, sha, errors), None, False
