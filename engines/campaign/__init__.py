"""Restartable, deterministic task campaigns on any ``concurrent.futures`` executor (generic).

* ``journal``: task keys, digests, fingerprints, seeds (:func:`task_rng`) and the resume
  record (:class:`Journal`).
* ``executors``: local processes, MPI ranks or this process (:class:`ExecutorPool`).
* ``runner``: :func:`run_campaign` (journal resume, progress, atomic CSV) and its options.

Pure (no ``yade``); the domain of a campaign (what a task is, its columns) lives with the
study, e.g. ``engines.studies.collision_map``.
"""
from .executors import EXECUTORS, ExecutorPool, Terminated, available_cores, die_with_parent, terminate_as_interrupt
from .journal import (CampaignError, Journal, fingerprint, journal_path, read_journal, task_digest, task_key,
                      task_rng)
from .runner import CampaignOptions, CampaignResult, Progress, format_duration, run_campaign

__all__ = ["CampaignError", "CampaignOptions", "CampaignResult", "ExecutorPool", "Journal", "Progress",
           "task_rng", "task_key", "task_digest", "fingerprint", "run_campaign", "journal_path", "read_journal",
           "available_cores", "EXECUTORS", "Terminated", "terminate_as_interrupt", "die_with_parent",
           "format_duration"]
