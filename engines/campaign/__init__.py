"""Restartable, deterministic task campaigns on any ``concurrent.futures`` executor (generic).

* ``journal``: task keys, digests, fingerprints, seeds (:func:`task_rng`) and the resume
  record (:class:`Journal`).
* ``executors``: local processes, MPI ranks or this process (:class:`ExecutorPool`).
* ``study``: :class:`Study`, what a campaign is (tasks, job, columns, error row, parameter record,
  sidecar), and :func:`trusted_csv` (a finished CSV its sidecar proves: resume without journal).
* ``runner``: :func:`run_tasks` (the engine: journal or finished-CSV resume, executor, progress,
  atomic CSV) and its options.
* ``run``: :func:`run_campaign` (a study: sidecar lifecycle, backend stamps, resume) and table
  mode :func:`run_campaigns` (many studies on one pool).

Pure (no ``yade``); the domain of a campaign (what a task is, its columns) lives with the
study, e.g. ``engines.studies.collision_map``.
"""
from .executors import EXECUTORS, ExecutorPool, Terminated, available_cores, die_with_parent, terminate_as_interrupt
from .journal import (CampaignError, Journal, fingerprint, journal_path, read_journal, task_digest, task_key,
                      task_rng)
from .runner import CampaignOptions, CampaignResult, Progress, format_duration, run_tasks
from .run import CampaignsResult, campaign_sidecar, kernel_stamps, run_campaign, run_campaigns, write_finished_sidecar
from .study import Study, TrustedCSV, read_sidecar, trusted_csv

__all__ = ["CampaignError", "CampaignOptions", "CampaignResult", "ExecutorPool", "Journal", "Progress",
           "task_rng", "task_key", "task_digest", "fingerprint", "run_campaign", "journal_path", "read_journal",
           "available_cores", "EXECUTORS", "Terminated", "terminate_as_interrupt", "die_with_parent",
           "format_duration", "run_tasks", "campaign_sidecar", "write_finished_sidecar", "Study", "TrustedCSV",
           "trusted_csv", "read_sidecar", "run_campaigns", "CampaignsResult", "kernel_stamps"]
