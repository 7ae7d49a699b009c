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
  missing or read-only folder).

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

from .errors import InputError

__all__ = ["json_default", "plain", "write_sidecar", "write_csv_rows", "write_frame", "atomic_write_text",
           "sidecar_path", "check_writable", "csv_cell", "file_sha256"]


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


def check_writable(path: Optional[str], what: str = "output", folder: bool = False) -> None:
    """Refuse, before any work, an output ``path`` that the atomic writers could not write.

    ``path`` (None: nothing to check) is a file (with its sidecar beside it), or with
    ``folder=True`` a folder the run writes into.  Missing folders are fine where they can be
    created (the writers create them; nothing is created here): the nearest existing folder
    above must accept a new file, which is tried for real (a temporary file, removed at
    once), so permissions, read-only file systems and full quotas are all caught.
    InputError (``engines.cli``) names the path and the reason.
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
            raise InputError(f"{what} {path!r} is a folder, not a file")
        probe = os.path.dirname(path)
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise InputError(f"{what} {path!r} cannot be written: {probe!r} is not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".write-test.", dir=probe)
    except OSError as exc:
        raise InputError(f"{what} {path!r} cannot be written: no new file can be made in {probe!r} "
                         f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)


def file_sha256(path: str) -> str:
    """SHA-256 of a file's bytes (hex): what a finished campaign's sidecar records as csv_sha256."""
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
