"""Test fakes of the campaign machinery (no physics): tasks and a task function with failures.

Imported by tests/test_campaign.py and by its subprocess scripts (PYTHONPATH includes tests/).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Optional

from engines.campaign import task_rng

__all__ = ["FlakySticking", "FAKE_COLUMNS", "FakeTask", "FakeJob", "fake_tasks", "fake_error_row", "disk_encounter", "DISK_RADIUS"]


FAKE_COLUMNS = ("key", "ix", "iy", "rep", "u", "qx", "outcome", "wall_s")


@dataclass(frozen=True)
class FakeTask:
    ix: int
    iy: int
    rep: int

    @property
    def key(self) -> str:
        return f"g{self.ix:04d}.{self.iy:04d}.{self.rep:03d}"


def fake_tasks(n: int, reps: int) -> list:
    return [FakeTask(ix, iy, r) for ix in range(n) for iy in range(n) for r in range(reps)]


@dataclass(frozen=True)
class FakeJob:
    """A task function without physics: a row of numbers from task_rng(seed, ix, iy, rep).

    fail_keys: raise ValueError for these keys.  crash_keys: os._exit(13) (kills the worker).
    count_file: append one line per execution (key) - to count reruns across processes.
    exit_after: os._exit(17) *before* the task once count_file holds this many lines
                (simulates killing the campaign when run with the serial executor).
    sleep_s: pretend work.
    """

    seed: int = 0
    fail_keys: tuple = ()
    crash_keys: tuple = ()
    count_file: Optional[str] = None
    exit_after: Optional[int] = None
    sleep_s: float = 0.0

    def __call__(self, task: FakeTask) -> dict:
        t0 = time.perf_counter()
        if self.count_file is not None:
            if self.exit_after is not None and os.path.exists(self.count_file):
                with open(self.count_file) as fh:
                    if sum(1 for _ in fh) >= self.exit_after:
                        os._exit(17)
            fd = os.open(self.count_file, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, (task.key + "\n").encode())
            finally:
                os.close(fd)
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if task.key in self.crash_keys:
            os._exit(13)
        if task.key in self.fail_keys:
            raise ValueError(f"fake failure of {task.key}")
        rng = task_rng(self.seed, task.ix, task.iy, task.rep)
        return {"key": task.key, "ix": task.ix, "iy": task.iy, "rep": task.rep, "u": float(rng.random()),
                "qx": float(rng.normal()), "outcome": "aggregated" if rng.random() < 0.5 else "missed",
                "wall_s": time.perf_counter() - t0}


def fake_error_row(task: FakeTask, message: str) -> dict:
    return {"key": task.key, "ix": task.ix, "iy": task.iy, "rep": task.rep, "u": None, "qx": None,
            "outcome": "error", "wall_s": None}


#: capture radius of :func:`disk_encounter` (units of R_out,i + R_out,j)
DISK_RADIUS = 0.651


def disk_encounter(job, task) -> dict:
    """A fake encounter of a collision-map job (no yade): aggregated inside x0^2 + y0^2 < DISK_RADIUS^2.

    ``job``: an engines.studies.collision_map.EncounterJob (its base row); usable as its __call__."""
    row = job.base_row(task)
    hit = task.x0 ** 2 + task.y0 ** 2 < DISK_RADIUS ** 2
    row.update(outcome="aggregated" if hit else "missed", steps=1, strain=1.0, t_end_s=0.1, wall_s=0.0,
               min_gap_m=1e-9, max_y_dev=0.0)
    return row


@dataclass(frozen=True)
class FlakySticking:
    """A picklable fake realisation of a Monte Carlo event (no physics): a miss with probability
    ``miss`` (drawn from the event's own stream), else ballistic hit-and-stick; ``sleep_s`` per call
    (so a test can kill a generation between events)."""

    miss: float = 0.7
    sleep_s: float = field(default=0.0, repr=False)      # not part of the results (nor of the record)

    def __call__(self, ai, aj, rng):
        from engines.aggregates.montecarlo import instant_sticking
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if rng.random() < self.miss:
            return None
        return instant_sticking(ai, aj, rng)
