"""Files a user keeps: CSV tables and their JSON sidecars, written atomically.

One definition of how the project writes what it produces (pure module, no
``yade``):

* :func:`json_default`: numpy arrays and scalars as plain JSON values (the
  same conversion is used for campaign fingerprints, so a parameter record
  hashes the same wherever it is written);
* :func:`plain`: a flat dict with numpy scalars unwrapped and NaN/inf as None
  (JSON has no NaN);
* :func:`write_sidecar`: ``FILE + '.json'`` beside an output, atomically;
* :func:`write_csv_rows`: rows of dicts as CSV, floats as ``repr`` (exact round
  trip), atomically;
* :func:`write_frame`: a pandas DataFrame as CSV with 17 significant digits,
  atomically;
* :func:`check_writable`: refuse (``engines.cli.InputError``) an output that could not be
  written, before any work (a run never simulates for hours and then loses its result to a
  missing or read-only folder, a folder named as a file, or a disk without room for it:
  ``need_bytes`` against the free space, and a probe block written for real, so a full quota
  is caught too);
* :func:`move_aside`: a kept file moved out of the way under a numbered name (``.old``,
  ``.old.1``, ``.old.2``, ...) that never overwrites an older one;
* :func:`save_or_rescue`: a finished result whose output cannot be written (the disk filled
  during the run) goes to a named rescue file (:class:`OutputError` says where).

Atomic = written to a temporary file in the same folder, fsync'ed, then
``os.replace``'d: a reader never sees half a file, and a killed writer leaves
the previous file (or none) in place.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import tempfile
from typing import Iterable, Optional, Sequence

import numpy as np

from .errors import InputError, OutputError

__all__ = ["json_default", "plain", "write_sidecar", "write_csv_rows", "write_frame", "atomic_write_text",
           "sidecar_path", "check_writable", "csv_cell", "file_sha256", "free_bytes", "move_aside",
           "save_or_rescue", "save_each", "OutputError", "format_bytes", "os_reason"]


def json_default(o):
    """``json.dump(default=...)``: arrays as lists, numpy scalars as Python values, tuples as lists,
    dataclass instances as dicts, anything else as ``str(o)``."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, tuple):
        return list(o)
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return dataclasses.asdict(o)
    return str(o)


def plain(d: dict) -> dict:
    """A copy of a flat dict with numpy scalars unwrapped and non-finite floats as None."""
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def sidecar_path(path: str) -> str:
    """The JSON sidecar of an output file: ``path + '.json'``."""
    return os.fspath(path) + ".json"


def atomic_write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically (tmp file in the same folder + fsync + os.replace)."""
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    tmp = os.path.join(d, f".{os.path.basename(path)}.tmp.{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_sidecar(path: str, payload: dict) -> str:
    """Write the parameters and model choices of output ``path`` to ``path + '.json'``; returns its name."""
    side = sidecar_path(path)
    atomic_write_text(side, json.dumps(payload, indent=2, sort_keys=True, default=json_default))
    return side


def csv_cell(v) -> str:
    """One CSV cell as :func:`write_csv_rows` writes it: None empty, floats as repr, ints and bools as str."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return str(v)


def write_csv_rows(path: str, columns: Sequence[str], rows: Iterable[dict]) -> None:
    """Write rows (dicts; missing cells empty, floats as repr) to the CSV ``path`` atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(columns))
    for r in rows:
        w.writerow([csv_cell(r.get(c)) for c in columns])
    atomic_write_text(path, buf.getvalue())


def write_frame(path: str, frame) -> None:
    """Write a pandas DataFrame to the CSV ``path`` (no index, 17 significant digits) atomically."""
    atomic_write_text(path, frame.to_csv(index=False, float_format="%.17g"))


def format_bytes(n: float) -> str:
    """A size for a message: "812 B", "3.4 MB", "1.2 GB" (decimal units)."""
    for unit, k in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{int(n)} B"


def os_reason(exc: OSError) -> str:
    """The reason of an OSError in a few words ("No space left on device", "Read-only file system")."""
    return exc.strerror or str(exc)


def _existing_parent(path: str) -> str:
    probe = path
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    return probe


def free_bytes(path: str) -> Optional[int]:
    """Bytes a non-privileged writer can still put on the file system of ``path`` (or of its nearest
    existing folder); None where the system cannot tell."""
    try:
        st = os.statvfs(_existing_parent(os.path.abspath(os.fspath(path))))
    except (OSError, AttributeError):
        return None
    return int(st.f_bavail) * int(st.f_frsize)


#: bytes the probe of :func:`check_writable` writes (and removes): a full disk or quota refuses them
PROBE_BYTES = 4096


def check_writable(path: Optional[str], what: str = "output", folder: bool = False, need_bytes: int = 0) -> None:
    """Refuse, before any work, an output ``path`` that the atomic writers could not write.

    ``path`` (None: nothing to check) is a file (with its sidecar beside it), or with
    ``folder=True`` a folder the run writes into.  Missing folders are fine where they can be
    created (the writers create them; nothing is created here): the nearest existing folder
    above must accept a new file of :data:`PROBE_BYTES` bytes, which is written for real (and
    removed at once), so permissions, read-only file systems, full disks and full quotas are all
    caught.  ``need_bytes``: what the run is expected to write there; refused when the file
    system has less free space.  A file path that names a folder is refused (a folder is never an
    output file).  InputError (``engines.cli``) names the path and the reason.
    """
    if path is None:
        return
    path = os.path.abspath(os.fspath(path))
    if folder:
        if os.path.exists(path) and not os.path.isdir(path):
            raise InputError(f"{what} {path!r} is not a folder")
        probe = path
    else:
        if os.path.isdir(path):
            raise InputError(f"{what} {path!r} is a folder, not a file: name the output file (e.g. "
                             f"{os.path.join(path, 'out.csv')!r})")
        probe = os.path.dirname(path)
    probe = _existing_parent(probe)
    if not os.path.isdir(probe):
        raise InputError(f"{what} {path!r} cannot be written: {probe!r} is not a folder")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=".write-test.", dir=probe)
        with os.fdopen(fd, "wb") as fh:
            fh.write(b"\0" * PROBE_BYTES)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise InputError(f"{what} {path!r} cannot be written: no new file can be made in {probe!r} "
                         f"({os_reason(exc)})") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    free = free_bytes(probe)
    if need_bytes > 0 and free is not None and free < need_bytes:
        raise InputError(f"{what} {path!r}: the run is expected to write about {format_bytes(need_bytes)} there, "
                         f"but its file system has {format_bytes(free)} free; free space or choose another place")


def _free_name(path: str, companions: Sequence[str]) -> str:
    """``path.old``, else ``path.old.1``, ``path.old.2``, ...: the first name that neither exists
    nor has any of ``companions`` (suffixes, e.g. ``.json``) beside it."""
    k = 0
    while True:
        cand = path + (".old" if k == 0 else f".old.{k}")
        if not any(os.path.lexists(cand + c) for c in ("",) + tuple(companions)):
            return cand
        k += 1


def _rename_noreplace(src: str, dst: str) -> None:
    """Rename ``src`` to ``dst``, never replacing an existing ``dst`` (FileExistsError then)."""
    try:
        os.link(src, dst)          # fails if dst exists: no race with another writer
    except FileExistsError:
        raise
    except OSError:                # a file system without hard links: check, then rename
        if os.path.lexists(dst):
            raise FileExistsError(dst) from None
        os.rename(src, dst)
        return
    os.unlink(src)


def move_aside(path: str, companions: Sequence[str] = (".json",), label: Optional[str] = None,
               why: str = "") -> Optional[str]:
    """Move a kept file ``path`` (and its ``companions``: ``path + suffix`` where present) out of the
    way to the first free numbered name ``path.old``, ``path.old.1``, ``path.old.2``, ...
    (companions beside it: ``path.old.1.json``); an older kept file is never overwritten.  Returns
    the new name (None: there was no file).  With ``label``, one line on stderr says where each
    file went (``why`` first)."""
    import sys
    path = os.fspath(path)
    if not os.path.lexists(path):
        return None
    while True:
        dst = _free_name(path, companions)
        try:
            _rename_noreplace(path, dst)
            break
        except FileExistsError:
            continue               # taken meanwhile: the next number
    moved = []
    for c in companions:
        if os.path.lexists(path + c):
            _rename_noreplace(path + c, dst + c)
            moved.append(f"{path + c} to {dst + c}")
    if label is not None:
        also = f" ({'; '.join(moved)})" if moved else ""
        print(f"[{label}] {why + ': ' if why else ''}moved it to {dst}{also}", file=sys.stderr, flush=True)
    return dst


def _rescue_dirs(target: str) -> list:
    """Where a result that cannot be written to ``target`` is rescued, in order: $SHEARAGG_RESCUE_DIR,
    the current folder, $HOME, the temporary folder (each once)."""
    out = []
    for d in (os.environ.get("SHEARAGG_RESCUE_DIR"), os.getcwd(), os.path.expanduser("~"), tempfile.gettempdir()):
        if d and os.path.isdir(d) and os.path.abspath(d) not in out:
            out.append(os.path.abspath(d))
    return out


def save_or_rescue(save, target: str, what: str = "the result") -> str:
    """``save(target)`` (a function writing an output and its sidecar); when it fails with an OSError
    (a disk that filled during the run, a folder replaced by a file, a file system gone read-only),
    ``save(rescue)`` for a named rescue file ``<name>.rescue-<time>-<pid><ext>`` in the first of
    :func:`_rescue_dirs` that takes it, then :class:`OutputError` (one line: why, and where the
    result is).  Returns ``target`` when written there."""
    import time
    try:
        save(target)
        return target
    except OSError as exc:
        reason = os_reason(exc)
    stem, ext = os.path.splitext(os.path.basename(target))
    tried = []
    for d in _rescue_dirs(target):
        rescue = os.path.join(d, f"{stem}.rescue-{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}{ext}")
        try:
            save(rescue)
        except OSError as exc:
            tried.append(f"{d} ({os_reason(exc)})")
            continue
        raise OutputError(f"{what} could not be written to {target} ({reason}); it is saved in {rescue} "
                          f"(+ .json where it has a sidecar): move it into place once there is room")
    raise OutputError(f"{what} could not be written to {target} ({reason}), nor to a rescue file in "
                      f"{', '.join(tried) or 'any folder'}: it is lost")


def save_each(items) -> None:
    """:func:`save_or_rescue` for each ``(save, target, what)`` of ``items`` (target None: skipped), all
    of them tried; then one :class:`OutputError` naming every one that went to a rescue file."""
    problems = []
    for save, target, what in items:
        if target:
            try:
                save_or_rescue(save, target, what)
            except OutputError as exc:
                problems.append(str(exc))
    if problems:
        raise OutputError("; ".join(problems))


def file_sha256(path: str) -> str:
    """SHA-256 of a file's bytes (hex): what a finished campaign's sidecar records as csv_sha256."""
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
