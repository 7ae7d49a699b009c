"""Running an aggregate library from the command line (``yade_scripts/generate_aggregates.py``,
``make aggregates``, ``make aggregates-check``): the inputs checked before any work, the record of a
library as the spec of its regeneration, the exit status of an interrupted run, the comparison.

Pure at import (no ``yade``).  The library itself: engines.studies.aggregate_library.

* :func:`spec_from_record_file`: ``--from-record SIDECAR`` -> the LibrarySpec it records;
* :func:`run_library`: checks (DEM start plane and memory, output folder), generates, and with
  ``--compare`` reports; returns the exit status (0 done, 1 differs, 130 interrupted, 128 + the
  signal when terminated);
* :func:`report_comparison`: "OUT vs OTHER: identical", "...: same process, round-off divergence ..."
  or "...: differs: ..." (``--compare``, ``--compare-only``); :func:`kernel_note`: a record made
  with other floating-point kernels than this process runs.
"""
from __future__ import annotations

import json
import os
import sys
from typing import Callable, Optional

from ..campaign import CampaignError, Terminated
from ..errors import InputError
from ..outputs import check_writable
from .aggregate_library import JOURNAL_NAME, LibrarySpec, generate_library, spec_from_record
from .library_compare import classify_libraries

__all__ = ["spec_from_record_file", "kernel_note", "report_comparison", "run_library"]


def spec_from_record_file(path: str, **overrides) -> LibrarySpec:
    """:func:`spec_from_record` of the sidecar file ``path`` (``--from-record``); InputError for a file
    that cannot be read or is no record; a warning on stderr names the parameters not in it."""
    try:
        with open(path) as fh:
            record = json.load(fh)
    except (OSError, ValueError) as exc:
        raise InputError(f"--from-record {path}: cannot read it ({exc})") from None
    try:
        spec, missing = spec_from_record(record, **overrides)
    except (ValueError, TypeError) as exc:
        raise InputError(f"--from-record {path}: {exc}") from None
    if missing:
        print(f"generate_aggregates.py: warning: not in the record (today's defaults used): {', '.join(missing)}",
              file=sys.stderr)
    note = kernel_note(record)
    if note:
        print(f"generate_aggregates.py: note: {note}", file=sys.stderr)
    return spec


def kernel_note(record: dict) -> Optional[str]:
    """Why a regeneration from ``record`` will match it only to round-off: the floating-point kernels it
    records (``numeric_environment``, engines/blas.py) are not the ones this process runs (None: they
    are, or the record names none)."""
    from ..blas import numeric_stamps
    env = record.get("numeric_environment") if isinstance(record, dict) else None
    if not isinstance(env, dict):
        return None
    now = numeric_stamps()
    rec_avx = env.get("numpy_avx512")
    same_blas = env.get("blas_core") == now["blas_core"]
    same_numpy = rec_avx is None or bool(rec_avx) == bool(now["numpy_avx512"])
    if same_blas and same_numpy:
        return None
    return (f"the library was made with OpenBLAS {env.get('blas_core')} kernels"
            f"{' and numpy AVX-512' if rec_avx else ''}; this process runs OpenBLAS {now['blas_core']}"
            f"{' and numpy AVX-512' if now['numpy_avx512'] else ''}: the regeneration can repeat its events, outcomes "
            f"and sizes but not its numbers bit for bit (docs/reproducibility.md)")


def report_comparison(out: str, other: Optional[str]) -> int:
    """Compare the libraries ``out`` and ``other`` (engines.studies.library_compare), print
    "OUT vs OTHER: identical", "...: same process, round-off divergence ..." or "...: differs: ..."
    (stdout); 0 for the first two (the second labelled), 1 differs."""
    if other is None:
        raise InputError("--compare-only needs --compare DIR (the library to compare with)")
    for d in (out, other):
        if not os.path.isfile(os.path.join(d, "summary.csv.json")):
            raise InputError(f"{d}: no library there (summary.csv.json missing)")
    result = classify_libraries(out, other)
    print(f"{out} vs {other}: {result.text()}")
    return result.exit_status


def _check_dem(spec: LibrarySpec) -> None:
    """InputError for a DEM library whose start plane cannot separate every shape, or whose largest
    encounter needs more memory than this machine has."""
    from ..encounter import any_shape_upstream
    from ..resources import require_memory

    cfg, upstream, stop = spec.config, spec.dem.upstream, spec.dem.stop
    need = any_shape_upstream(cfg.radius, stop.contact_gap)
    if upstream < need:     # the aggregates' shapes are not known before they grow
        raise InputError(f"--upstream {upstream:g} cannot separate aggregates of every shape at the start "
                         f"of their encounters; a library needs --upstream >= {need:g}")
    largest = 2 * spec.monte_carlo.max_size - 2      # both partners below max_size
    require_memory(largest, cfg.hydro.level, f"the largest DEM encounter (--max-size {spec.monte_carlo.max_size})",
                   cfg.hydro.lubrication_cutoff)


def run_library(spec: LibrarySpec, figures: Optional[Callable] = None, compare: Optional[str] = None) -> int:
    """``generate_aggregates.py``'s run: checks the inputs (InputError: ``compare`` is no library, the
    DEM start plane or memory, an output folder that cannot be written, a journal of other
    parameters), generates the library (:func:`generate_library`), then with ``compare`` reports
    the comparison (:func:`report_comparison`).  Returns the exit status: 0 done (or identical, or round-off
    divergence only), 1 differs, 130
    interrupted, 128 + the signal for a :class:`~engines.campaign.Terminated` (the caller's
    ``terminate_as_interrupt()`` turns SIGTERM/SIGHUP into one); the message on stderr says how
    to resume."""
    if compare is not None and not os.path.isfile(os.path.join(compare, "summary.csv.json")):
        raise InputError(f"--compare {compare}: no library there (summary.csv.json missing)")
    if spec.realisation == "dem":
        _check_dem(spec)
    check_writable(spec.out, "--out", folder=True)
    resume = f"finished events are in {spec.out}/{JOURNAL_NAME}: run the same command again to resume"
    try:
        generate_library(spec, figures=figures)
    except CampaignError as exc:
        raise InputError(str(exc)) from None
    except Terminated as exc:
        print(f"generate_aggregates.py: terminated ({exc}); {resume}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"generate_aggregates.py: interrupted; {resume}", file=sys.stderr)
        return 130
    return 0 if compare is None else report_comparison(spec.out, compare)
