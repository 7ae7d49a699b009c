"""Executors of a campaign: worker processes on this machine, MPI ranks, or this process.

Pure module (no ``yade``).  :class:`ExecutorPool` owns the ``concurrent.futures`` executor of
one or several campaigns and can replace a broken process pool:

* ``"local"``: a ProcessPoolExecutor with the 'fork' start method (workers inherit the parent's
  modules and ``sys.path`` and import ``yade`` once, on their first task), one per core by default;
* ``"mpi"``: mpi4py.futures (``mpiexec -n K python -m mpi4py.futures script.py``: rank 0 runs
  the campaign, K - 1 ranks are workers);
* ``"serial"``: each task runs at submit time in this process (debugging, tests, one core).
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Executor, Future
from concurrent.futures.process import ProcessPoolExecutor
from typing import Optional

from .journal import CampaignError

__all__ = ["EXECUTORS", "ExecutorPool", "available_cores"]

EXECUTORS = ("local", "mpi", "serial")



def available_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover
        return max(1, os.cpu_count() or 1)


class _SerialExecutor(Executor):
    """Runs each task at submit time in this process (debugging, tests, a single core)."""

    def submit(self, fn, *args, **kwargs):
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001
            f.set_exception(exc)
        return f


def _mpi_world_size() -> int:
    try:
        from mpi4py import MPI
    except ImportError as exc:
        raise CampaignError(f"executor 'mpi' needs mpi4py (Debian: python3-mpi4py): {exc}") from None
    return MPI.COMM_WORLD.Get_size()


class ExecutorPool:
    """Owns the executor of one or several campaigns; can replace a broken process pool.

    Use as a context manager; ``get(n_tasks)`` returns (executor, n_workers).
    The local pool uses the 'fork' start method: workers inherit the parent's
    modules and ``sys.path`` and import ``yade`` once, on their first task.
    """

    def __init__(self, kind: str = "local", jobs: Optional[int] = None):
        if kind not in EXECUTORS:
            raise CampaignError(f"executor must be one of {EXECUTORS}, got {kind!r}")
        if jobs is not None and int(jobs) < 1:
            raise CampaignError(f"jobs must be >= 1, got {jobs}")
        self.kind = kind
        self.jobs = int(jobs) if jobs is not None else available_cores()
        self._ex: Optional[Executor] = None
        self._n = 0
        if kind == "mpi":
            size = _mpi_world_size()
            if size < 2:
                raise CampaignError(
                    "executor 'mpi' needs a running MPI job with at least 2 ranks, launched as "
                    "`mpiexec -n K /usr/bin/python3 -m mpi4py.futures SCRIPT ...` "
                    "(rank 0 runs the campaign, K - 1 ranks are workers; as root add "
                    "--allow-run-as-root, on few cores --oversubscribe)")
            self._mpi_workers = size - 1

    @property
    def can_recover(self) -> bool:
        return self.kind == "local"

    def get(self, n_tasks: int = 1 << 30):
        if (self._ex is not None and self.kind == "local"
                and self._n < min(self.jobs, int(n_tasks))):
            self.close()            # a later campaign with more tasks than the pool has workers
        if self._ex is None:
            if self.kind == "serial":
                self._ex, self._n = _SerialExecutor(), 1
            elif self.kind == "local":
                n = max(1, min(self.jobs, int(n_tasks)))
                self._ex = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"))
                self._n = n
            else:
                from mpi4py.futures import MPIPoolExecutor
                self._ex, self._n = MPIPoolExecutor(), self._mpi_workers
        return self._ex, self._n

    def reset(self) -> None:
        """Drop the current executor (after a broken pool); the next get() makes a fresh one."""
        if self._ex is not None:
            try:
                self._ex.shutdown(wait=True, cancel_futures=True)
            except Exception:  # noqa: BLE001  (a broken pool may complain)
                pass
            self._ex = None

    def close(self, cancel: bool = False) -> None:
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=cancel)
            self._ex = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(cancel=exc_type is not None)
        return False
