"""The journal of a campaign: stable task keys, digests, fingerprints, seeds, resume record.

Pure module (no ``yade``).

* A **task** is a small frozen dataclass (or dict) with a stable string ``key``; keys sort in
  the order the CSV is written.  Its *digest* (a hash of all its fields) is journalled too, so
  a journal entry is reused only for exactly the same task.
* ``<out>.journal`` (JSON lines) lies next to the output CSV.  Line 1 is a header with a
  *fingerprint* (sha256 of the caller's ``meta``: every physical and numerical parameter);
  each further line is one finished task ``{"key", "digest", "status": "ok"|"error", "error",
  "row"}``, written by the parent process only, flushed and fsync'ed.  On start the journal
  is read, finished keys (same digest) are skipped; a torn last line (a kill during the write)
  is dropped and truncated away.  A journal whose fingerprint differs from the current
  parameters is refused (:class:`CampaignError`) unless ``restart=True`` (then it is moved to
  ``<out>.journal.old``, or ``.journal.old.1``, ``.old.2``, ... where older ones are kept: never
  overwritten).  A journal that cannot be opened or written (read-only, a full disk) is a
  :class:`CampaignError` of one line; a line the full disk cut short is removed again, so the
  journal stays intact for the resume.  The journal is locked (``flock``) while a campaign runs, so two
  campaigns cannot write it.  A forked child (a local worker) closes its copy of the journal's
  descriptor at fork, so only the campaign process holds the lock.  A lock whose holder is gone
  but that inherited descriptors still hold (orphans of a killed campaign, e.g. of an older
  version) is taken over, with a message: those processes (found in ``/proc``, same user) are
  killed first.
* Determinism of random inputs: :func:`task_rng` derives a generator from ``(seed, *ids)``
  through ``numpy.random.SeedSequence`` (spawn key = ids), never from execution order.
"""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import os
import signal
import sys
import time
import weakref
from typing import Optional

import numpy as np

from ..errors import CampaignError
from ..outputs import json_default, move_aside, os_reason

__all__ = ["CampaignError", "task_key", "task_digest", "fingerprint", "task_rng", "journal_path",
           "read_journal", "Journal", "JOURNAL_FORMAT", "first_difference"]

JOURNAL_FORMAT = 1
_JOURNAL_MAGIC = "shearagg-campaign-journal"


def task_key(task) -> str:
    """The stable string key of a task (attribute or dict item ``key``)."""
    key = task.get("key") if isinstance(task, dict) else getattr(task, "key", None)
    if not isinstance(key, str) or not key:
        raise CampaignError(f"task {task!r} has no string key")
    return key


def _task_fields(task) -> dict:
    if isinstance(task, dict):
        return dict(task)
    if dataclasses.is_dataclass(task):
        return dataclasses.asdict(task)
    raise CampaignError(f"task {task!r} is neither a dataclass nor a dict")


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=json_default)


def task_digest(task) -> str:
    """sha256 (16 hex digits) of all fields of a task: identifies it beyond its key."""
    return hashlib.sha256(_canonical(_task_fields(task)).encode()).hexdigest()[:16]


def fingerprint(meta: dict) -> str:
    """sha256 of a parameter dict (canonical JSON)."""
    return hashlib.sha256(_canonical(meta).encode()).hexdigest()


def task_rng(seed: int, *ids: int) -> np.random.Generator:
    """Generator determined by (seed, *ids) only: ``SeedSequence(seed, spawn_key=ids)``."""
    if int(seed) < 0 or any(int(i) < 0 for i in ids):
        raise ValueError(f"seed and ids must be non-negative integers, got {seed}, {ids}")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=tuple(int(i) for i in ids)))



def journal_path(out_csv: str) -> str:
    return os.fspath(out_csv) + ".journal"


def read_journal(path: str) -> tuple[Optional[dict], list[dict], int]:
    """(header or None, entries, byte length of the intact part) of a journal file.

    A torn last line (no newline, or not JSON) is not part of the intact length.
    Unparseable lines in the middle are skipped with a warning on stderr.
    """
    with open(path, "rb") as fh:
        data = fh.read()
    header, entries = None, []
    pos, good_end = 0, 0
    lineno = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        if nl < 0:      # torn last line: a kill during the write
            break
        raw = data[pos:nl]
        pos = nl + 1
        lineno += 1
        try:
            obj = json.loads(raw.decode("utf-8")) if raw.strip() else None
        except (UnicodeDecodeError, json.JSONDecodeError):
            if pos >= len(data):       # unparseable last line: treat as torn
                break
            print(f"[campaign] warning: {path}:{lineno}: skipping an unreadable journal line",
                  file=sys.stderr)
            good_end = pos
            continue
        good_end = pos
        if obj is None:
            continue
        if lineno == 1 and isinstance(obj, dict) and obj.get("journal") == _JOURNAL_MAGIC:
            header = obj
        elif isinstance(obj, dict) and "key" in obj:
            entries.append(obj)
    return header, entries, good_end


def _pid_alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"     # a zombie is gone
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def _flock_holders(st: os.stat_result) -> tuple[Optional[int], list]:
    """(pid that took the flock on the file ``st``, pids of this user's processes whose descriptors
    hold it) from /proc/*/fdinfo; (None, []) where /proc cannot tell."""
    owner, holders = None, []
    try:
        pids = [int(d) for d in os.listdir("/proc") if d.isdigit()]
    except OSError:
        return None, []
    for pid in pids:
        if pid == os.getpid():
            continue
        fd_dir = f"/proc/{pid}/fd"
        try:
            fds = os.listdir(fd_dir)
        except OSError:
            continue            # another user's process, or gone
        for fd in fds:
            try:
                s = os.stat(os.path.join(fd_dir, fd))
                if (s.st_dev, s.st_ino) != (st.st_dev, st.st_ino):
                    continue
                with open(f"/proc/{pid}/fdinfo/{fd}") as fh:
                    locks = [ln.split() for ln in fh if ln.startswith("lock:") and "FLOCK" in ln]
            except OSError:
                continue
            if locks:
                owner = int(locks[0][5])
                holders.append(pid)
    return owner, sorted(set(holders))


def _take_over_stale_lock(fh, path: str) -> Optional[str]:
    """Take the lock on ``fh`` if its holder is gone (killing the orphans that still hold it);
    returns None when taken, else why not (for the error message)."""
    owner, holders = _flock_holders(os.fstat(fh.fileno()))
    if owner is None:
        return "another campaign is writing it (its holder is not visible here: another machine?)"
    if _pid_alive(owner):
        return f"another campaign (pid {owner}) is writing it"
    print(f"[campaign] {path}: the campaign that locked it (pid {owner}) is gone; ending the orphan "
          f"processes that still hold the lock (pids {holders}) and taking it over", file=sys.stderr, flush=True)
    for pid in holders:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    t_end = time.monotonic() + 10.0
    while True:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            return None
        except OSError:
            if time.monotonic() > t_end:
                return f"the orphans of pid {owner} (pids {holders}) still hold it"
            time.sleep(0.05)


def first_difference(old, new, path: str = "") -> Optional[str]:
    """The first parameter (dotted path) whose value differs between two parameter records, as
    ``"path: old -> new"``; None if they are equal (canonical JSON: tuples as lists)."""
    old, new = json.loads(_canonical(old)), json.loads(_canonical(new))

    def walk(a, b, where):
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                sub = f"{where}.{k}" if where else str(k)
                if k not in a:
                    return f"{sub}: (not recorded) -> {b[k]!r}"
                if k not in b:
                    return f"{sub}: {a[k]!r} -> (absent now)"
                d = walk(a[k], b[k], sub)
                if d is not None:
                    return d
            return None
        if a != b:
            return f"{where or '(record)'}: {a!r} -> {b!r}"
        return None

    return walk(old, new, path)


_OPEN_JOURNALS: "weakref.WeakSet[Journal]" = weakref.WeakSet()


def _drop_journals_in_child() -> None:
    """At fork, in the child: close the copies of the open journals' descriptors without unlocking
    (the lock belongs to the parent), so a worker never holds a journal lock."""
    for j in list(_OPEN_JOURNALS):
        fh, j._fh = j._fh, None
        if fh is not None:
            try:
                fh.close()
            except OSError:
                pass


os.register_at_fork(after_in_child=_drop_journals_in_child)


class Journal:
    """Append-only record of finished tasks (one JSON line each, flushed and fsync'ed).

    ``fresh``: the journal was started afresh (new, or moved aside by ``restart``)."""

    def __init__(self, path: str, meta: dict, restart: bool = False):
        self.path = os.fspath(path)
        self.meta = meta
        self.fp = fingerprint(meta)
        self.fresh = False
        d = os.path.dirname(os.path.abspath(self.path))
        try:
            os.makedirs(d, exist_ok=True)
            self._fh = open(self.path, "a+b", buffering=0)    # unbuffered: a failed write leaves no buffer behind
        except OSError as exc:
            raise CampaignError(f"the journal {self.path} cannot be opened for writing ({os_reason(exc)}): "
                                f"make it writable, or choose another output") from None
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            why = _take_over_stale_lock(self._fh, self.path)
            if why is not None:
                self._fh.close()
                raise CampaignError(f"{self.path} is locked: {why}") from None
        _OPEN_JOURNALS.add(self)
        try:
            self.entries = self._load(restart)
        except BaseException:
            self.close()
            raise

    def _load(self, restart: bool) -> dict:
        header, entries, good_end = read_journal(self.path)
        size = os.fstat(self._fh.fileno()).st_size
        if size and header is None and good_end == 0:
            entries = []          # only a torn header: start afresh
        elif size and header is None:
            raise CampaignError(f"{self.path} is not a campaign journal (no header line); "
                                f"move it away or choose another output")
        if header is not None and header.get("fingerprint") != self.fp:
            if not restart:
                diff = first_difference(header.get("meta"), self.meta) if "meta" in header else None
                raise CampaignError(
                    f"{self.path} was written with different parameters ("
                    + (f"{diff}; " if diff else "") + "fingerprint "
                    f"{str(header.get('fingerprint'))[:12]}..., now {self.fp[:12]}...); "
                    f"use another output, or restart (--restart) to move it to .journal.old")
            self._fh.close()
            move_aside(self.path, (), label="campaign", why="restart: the journal of other parameters")
            self._fh = open(self.path, "a+b", buffering=0)
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            header, entries, good_end, size = None, [], 0, 0
        if size != good_end:
            self._fh.truncate(good_end)      # drop a torn last line
            os.fsync(self._fh.fileno())
        if header is None:
            self.fresh = True
            self._fh.truncate(0)
            self._write({"journal": _JOURNAL_MAGIC, "format": JOURNAL_FORMAT, "fingerprint": self.fp,
                         "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "meta": self.meta})
        done = {}
        for e in entries:
            done[e["key"]] = e        # last entry of a key wins
        return done

    def _write(self, obj: dict) -> None:
        data = (json.dumps(obj, sort_keys=True, default=json_default, allow_nan=True) + "\n").encode("utf-8")
        end = self._fh.seek(0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                view = view[self._fh.write(view):]
            os.fsync(self._fh.fileno())
        except OSError as exc:
            try:
                os.ftruncate(self._fh.fileno(), end)      # no torn line left behind
            except OSError:
                pass
            raise CampaignError(f"the journal {self.path} cannot be written ({os_reason(exc)}); every task "
                                f"finished before is kept in it: make room and run the same command again "
                                f"to resume") from None

    def append(self, key: str, digest: str, row: dict, error: Optional[str]) -> dict:
        e = {"key": key, "digest": digest, "status": "ok" if error is None else "error",
             "error": error, "row": row}
        self._write(e)
        self.entries[key] = e
        return e

    def close(self) -> None:
        _OPEN_JOURNALS.discard(self)
        if self._fh is not None and not self._fh.closed:
            try:
                fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
            finally:
                self._fh.close()
