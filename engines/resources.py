"""What a run needs of the machine, checked before it starts (pure module, no ``yade``).

The hydrodynamic solve of every step is dense (``engines.hydrodynamics``): its memory grows
as N^2 with the number of spheres N, so an aggregate of 10^4 spheres needs ~180 GiB.  Without
a check it is accepted and then fails inside the first step.  :func:`solve_memory` estimates
the peak of one solve, :func:`available_memory` what the machine (or the job's cgroup on a
shared cluster) has left, and :func:`require_memory` refuses the run in one line with both
numbers (``engines.cli.InputError``), before any work.

The estimate follows the working arrays of ``hydrodynamics.resistance.ft_system`` and
``hydrodynamics.solve.mobility_solve`` (sizes from ``hydrodynamics.levels``: k = 3, 6, 11
unknowns per sphere at the levels F, FT, FTS), 8-byte floats:

* level FTS: 2 (11 N)^2: the far-field grand mobility M_inf and its [S; FT]-permuted copy,
  alive together while the copy is made (later stages, the Cholesky factor plus the 6N x 6N
  R_FU and its rigid-body projection, stay below this);
* levels F and FT (the dense reference path): (2 + 6/k) (k N)^2: the grand resistance R, its
  copy sorted by body and the product R J with the rigid-body map J (k N x 6 N);
* the lubricated pairs: 20 kB per pair (their 22 x 22 blocks and temporaries, measured at most
  15.6 kB per pair), for at most N min(N - 1, z) / 2 pairs, z = 0.7405 (3 + c)^3 the most
  centres a densest packing puts within the pair-correction range 2 + c of a centre (c the
  ``HydroModel.lubrication_cutoff``, default 7 a: z = 740);
* 256 MiB for everything else (interpreter, numpy, scipy, YADE, the two-sphere tables).

A campaign's own bookkeeping grows with its number of tasks: :func:`campaign_footprint` (memory
of the task list and the journal read back, disk of the journal and the CSV, per task, measured
on a monomer-monomer map of 10^4 tasks: 3.3 kB of memory a task for the list and its digests, 0.6
kB of journal line, 0.3 kB of CSV row; the constants round these up) and
:func:`require_campaign_memory` refuse a grid that could not even be listed (``--grid-n
10000``: 10^8 encounters, ~10^12 bytes) before minutes of silent work.

tests/test_resources.py checks the estimate against the measured peak (tracemalloc) of a real
solve: the dense part alone is below the peak, the total above it.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Optional, Tuple

from .errors import MemoryLimitError

__all__ = ["MemoryEstimate", "solve_memory", "available_memory", "require_memory", "MemoryLimitError",
           "campaign_footprint", "require_campaign_memory", "TASK_MEMORY", "TASK_DISK"]

#: bytes of memory per campaign task: the task, its key and digest, its journal entry read back (its row)
TASK_MEMORY = 8_000
#: bytes of disk per campaign task: its journal line and its CSV row (a collision map's; trajectories apart)
TASK_DISK = 1_500

_UNKNOWNS = {"F": 3, "FT": 6, "FTS": 11}     # hydrodynamics.levels.LEVELS[...].unknowns (tested equal)
PAIR_BYTES = 20_000
DEFAULT_CUTOFF = 7.0        # hydrodynamics.HydroModel().lubrication_cutoff (tested equal)
BASE_BYTES = 256 << 20
GIB = float(1 << 30)


@dataclass(frozen=True)
class MemoryEstimate:
    """Peak memory (bytes) of one hydrodynamic solve of ``n`` spheres at ``level``."""

    n: int
    level: str
    dense: int      # the N^2 working arrays
    pairs: int      # lubricated pair blocks
    base: int       # the process itself

    @property
    def total(self) -> int:
        return self.dense + self.pairs + self.base

    @property
    def unknowns(self) -> int:
        return _UNKNOWNS[self.level] * self.n


def solve_memory(n: int, level: str = "FTS", cutoff: float = DEFAULT_CUTOFF) -> MemoryEstimate:
    """Estimated peak memory of one dense hydrodynamic solve of ``n`` spheres (module docstring);
    ``cutoff``: the pair-correction range (units of a)."""
    if level not in _UNKNOWNS:
        raise ValueError(f"level must be one of {tuple(_UNKNOWNS)}, got {level!r}")
    n = int(n)
    k = _UNKNOWNS[level]
    m = (k * n) ** 2 * 8
    dense = 2 * m if level == "FTS" else int(round((2 + 6 / k) * m))
    z = int(0.7405 * (3.0 + cutoff) ** 3)
    pairs = n * min(n - 1, z) // 2
    return MemoryEstimate(n, level, dense, PAIR_BYTES * pairs, BASE_BYTES)


def _read_int(path: str) -> Optional[int]:
    try:
        with open(path) as fh:
            text = fh.read().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _meminfo_available() -> Optional[int]:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_dirs() -> list:
    """This process's cgroup v2 folder and its ancestors (limits of each apply), or the v1 memory folder."""
    dirs = []
    try:
        with open("/proc/self/cgroup") as fh:
            for line in fh:
                if line.startswith("0::"):
                    rel = line[3:].strip().strip("/")
                    parts = rel.split("/") if rel else []
                    for k in range(len(parts), -1, -1):
                        dirs.append(os.path.join("/sys/fs/cgroup", *parts[:k]))
    except OSError:
        pass
    return dirs


def _cgroup_available() -> Optional[int]:
    """Headroom of this process's memory cgroups (v2 memory.max, v1 memory.limit_in_bytes), if limited."""
    heads = []
    for d in _cgroup_dirs():
        lim = _read_int(os.path.join(d, "memory.max"))          # "max" (no limit) reads as None
        if lim is not None:
            heads.append(max(lim - (_read_int(os.path.join(d, "memory.current")) or 0), 0))
    lim = _read_int("/sys/fs/cgroup/memory/memory.limit_in_bytes")
    if lim is not None and lim < (1 << 60):                    # v1 reports "no limit" as a huge number
        heads.append(max(lim - (_read_int("/sys/fs/cgroup/memory/memory.usage_in_bytes") or 0), 0))
    return min(heads) if heads else None


def available_memory() -> Tuple[int, str]:
    """(bytes, where from): the memory a new allocation can get now, the smallest of MemAvailable
    (/proc/meminfo; else os.sysconf's available pages) and the cgroup's headroom."""
    found = []
    mem = _meminfo_available()
    if mem is not None:
        found.append((mem, "MemAvailable in /proc/meminfo"))
    else:
        try:
            found.append((os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "available physical pages"))
        except (ValueError, OSError, AttributeError):
            pass
    cg = _cgroup_available()
    if cg is not None:
        found.append((cg, "the memory cgroup's limit less its usage"))
    if not found:
        return (1 << 62), "unknown"
    return min(found)


def require_memory(n: int, level: str, what: str = "a run", cutoff: float = DEFAULT_CUTOFF) -> MemoryEstimate:
    """Refuse (:class:`MemoryLimitError`, one line) a run whose solve of ``n`` spheres at ``level``
    (pair corrections up to the gap ``cutoff``, units of a) needs more than the available memory;
    returns the estimate otherwise."""
    est = solve_memory(n, level, cutoff)
    avail, source = available_memory()
    if est.total > avail:
        raise MemoryLimitError(
            f"{what} of {n} spheres needs about {est.total / GIB:.3g} GiB for its dense hydrodynamic solve "
            f"(level {level}: {est.unknowns} unknowns), more than the {avail / GIB:.3g} GiB available "
            f"({source}); use fewer spheres or a machine with more memory")
    return est


def campaign_footprint(n_tasks: int) -> Tuple[int, int]:
    """(memory, disk) in bytes a campaign of ``n_tasks`` tasks needs for its own records (the task
    list, the journal, the CSV): :data:`TASK_MEMORY` and :data:`TASK_DISK` per task, plus 1 MB."""
    n = int(n_tasks)
    return n * TASK_MEMORY + (1 << 20), n * TASK_DISK + (1 << 20)


def require_campaign_memory(n_tasks: int, what: str = "a campaign") -> int:
    """Refuse (:class:`MemoryLimitError`, one line) a campaign whose task list and journal alone
    (:func:`campaign_footprint`) need more memory than is available; returns the estimate."""
    mem, _ = campaign_footprint(n_tasks)
    avail, source = available_memory()
    if mem > avail:
        raise MemoryLimitError(
            f"{what} has {n_tasks} tasks: its task list and journal alone need about {mem / GIB:.3g} GiB of "
            f"memory, more than the {avail / GIB:.3g} GiB available ({source}); use a smaller grid "
            f"(--grid-n, --reps) or split it into several maps")
    return mem
