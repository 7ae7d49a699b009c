"""Executors of a campaign: worker processes on this machine, MPI ranks, or this process.

Pure module (no ``yade``).  :class:`ExecutorPool` owns the ``concurrent.futures`` executor of
one or several campaigns and can replace a broken process pool:

* ``"local"``: a ProcessPoolExecutor with the 'fork' start method (workers inherit the parent's
  modules and ``sys.path`` and import ``yade`` once, on their first task), one per core by default.
  The workers die with their parent (:func:`die_with_parent`: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``
  plus a parent-pid watchdog), so a campaign killed by any signal, SIGKILL included, leaves no
  orphan; an interrupted campaign (Ctrl-C, SIGTERM under :func:`terminate_as_interrupt`) kills
  its workers instead of waiting for their encounters;
* ``"mpi"``: mpi4py.futures (``mpiexec -n K python -m mpi4py.futures script.py``: rank 0 runs
  the campaign, K - 1 ranks are workers);
* ``"serial"``: each task runs at submit time in this process (debugging, tests, one core).

MPI: the worker ranks are not children of rank 0 but of ``mpiexec``; when rank 0 dies
(SIGKILL included) Open MPI's ``mpiexec`` ends the whole job, and a SIGTERM/SIGINT sent to
``mpiexec`` (what a batch system does) is forwarded to every rank (tests/test_kill.py).
"""
from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import Executor, Future
from concurrent.futures.process import ProcessPoolExecutor
from typing import Optional

from .journal import CampaignError

__all__ = ["EXECUTORS", "ExecutorPool", "available_cores", "die_with_parent", "terminate_as_interrupt",
           "Terminated"]

EXECUTORS = ("local", "mpi", "serial")
_PR_SET_PDEATHSIG = 1          # linux/prctl.h


def die_with_parent(parent_pid: int, poll_s: float = 1.0) -> None:
    """Make this (worker) process die when ``parent_pid`` does: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``
    on Linux, and on every system a daemon thread that exits the process once its parent changes
    (the fallback, and the cover for the race of a parent that died before the prctl)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):     # pragma: no cover  (not Linux)
        pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _local_worker_init(parent_pid: int) -> None:
    """Initializer of the local workers: default SIGTERM/SIGHUP (the parent may have turned them into
    exceptions, see :func:`terminate_as_interrupt`), and die with the parent."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    die_with_parent(parent_pid)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP received under :func:`terminate_as_interrupt` (``signum``: which)."""

    def __init__(self, signum: int):
        super().__init__(f"signal {signal.Signals(signum).name}")
        self.signum = signum


@contextlib.contextmanager
def terminate_as_interrupt():
    """Within the block SIGTERM and SIGHUP raise :class:`Terminated` (a KeyboardInterrupt) in the
    main thread, so a campaign stopped by a batch system or a closed terminal ends like Ctrl-C:
    journal closed, workers killed.  The previous handlers are restored on exit.  For scripts
    (a library call never installs signal handlers behind its caller's back).  Outside the main
    thread it does nothing."""
    def handler(signum, frame):
        raise Terminated(signum)

    if threading.current_thread() is not threading.main_thread():   # signals go to the main thread only
        yield
        return
    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)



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


def _shutdown(ex: Executor, cancel_futures: bool = False, poll_s: float = 0.2) -> None:
    """``ex.shutdown(wait=True, cancel_futures=...)`` that cannot hang on cancelled futures.

    CPython before 3.12 (Debian 12 has 3.11.2) has gh-94440: a ProcessPoolExecutor shut down while
    only *cancelled* futures remain in its pending work items waits forever (its manager thread drops
    them only on its next wake-up, and none comes).  The Monte Carlo growth cancels the speculative
    realisations a merge invalidated, so its pool hit this (tests/test_library_journal.py hung 3 runs in
    6 here).  Here the manager thread is woken again every ``poll_s`` until it has finished; it still
    waits for every running task, exactly as shutdown(wait=True).  Other executors: plain shutdown.
    """
    if not isinstance(ex, ProcessPoolExecutor):
        ex.shutdown(wait=True, cancel_futures=cancel_futures)
        return
    ex.shutdown(wait=False, cancel_futures=cancel_futures)
    manager = getattr(ex, "_executor_manager_thread", None)
    while manager is not None and manager.is_alive():
        manager.join(poll_s)
        if manager.is_alive():
            wakeup, lock = getattr(ex, "_executor_manager_thread_wakeup", None), getattr(ex, "_shutdown_lock", None)
            if wakeup is not None and lock is not None:
                with lock, contextlib.suppress(OSError, ValueError):
                    wakeup.wakeup()        # a no-op once the manager has closed it
    ex.shutdown(wait=True)                 # the manager is done: joins what is left and clears references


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
                self._ex = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"),
                                               initializer=_local_worker_init, initargs=(os.getpid(),))
                self._n = n
            else:
                from mpi4py.futures import MPIPoolExecutor
                self._ex, self._n = MPIPoolExecutor(), self._mpi_workers
        return self._ex, self._n

    def reset(self) -> None:
        """Drop the current executor (after a broken pool); the next get() makes a fresh one."""
        if self._ex is not None:
            try:
                _shutdown(self._ex, cancel_futures=True)
            except Exception:  # noqa: BLE001  (a broken pool may complain)
                pass
            self._ex = None

    def close(self, cancel: bool = False) -> None:
        """Shut the executor down; ``cancel`` (an interrupted campaign): drop the queued tasks and
        kill the local workers rather than wait for the tasks they are running."""
        if self._ex is not None:
            if cancel:
                for proc in list((getattr(self._ex, "_processes", None) or {}).values()):
                    with contextlib.suppress(OSError, ValueError):
                        proc.kill()
            _shutdown(self._ex, cancel_futures=cancel)
            self._ex = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(cancel=exc_type is not None)
        return False
