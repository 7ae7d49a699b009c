"""An output folder claimed by one campaign: a stamp file with its output and fingerprint.

Pure module (no ``yade``).  A campaign that writes many files into a folder (a collision map's
trajectories, ``ix*_iy*_rep*.csv``) claims it with ``FOLDER/campaign.json``: the campaign's
output CSV (absolute path) and its fingerprint (:func:`engines.campaign.fingerprint` of its
parameter record).  Two campaigns never share such a folder, and a resume never takes another
campaign's files for its own:

* :func:`check_claim` (before any work): the folder is free (missing or empty), or claimed by
  this campaign (same output, same fingerprint), or claimed by this output with other
  parameters while ``restart`` (its files are moved aside when the campaign starts), or holds
  unclaimed files that this output's own journal (same fingerprint) wrote before stamps existed.
  Anything else is an :class:`InputError` of one line naming the other campaign.
* :func:`claim` (when the campaign starts): creates the folder and its stamp; the stamp is made
  with an exclusive link, so of two campaigns started at once on one free folder only one gets
  it (the other: :class:`CampaignError`).  A folder of this output's earlier parameters
  (restart) is moved aside to ``FOLDER.old`` (``.old.1``, ... : never overwriting) first.
"""
from __future__ import annotations

import json
import os
from typing import Optional

from ..errors import CampaignError, InputError
from ..outputs import move_aside
from .journal import journal_path, read_journal

__all__ = ["STAMP_NAME", "read_claim", "check_claim", "claim"]

#: the stamp file of a claimed folder
STAMP_NAME = "campaign.json"


def read_claim(folder: str) -> Optional[dict]:
    """The stamp of ``folder`` ({"out_csv", "fingerprint"}), None if it has none; a stamp that
    cannot be read is {} (claimed by an unknown campaign)."""
    path = os.path.join(folder, STAMP_NAME)
    if not os.path.lexists(path):
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            got = json.load(fh)
        return got if isinstance(got, dict) else {}
    except (OSError, ValueError):
        return {}


def _journal_fingerprint(out_csv: str) -> Optional[str]:
    try:
        header, _, _ = read_journal(journal_path(out_csv))
    except OSError:
        return None
    return None if header is None else header.get("fingerprint")


def _state(folder: str, out_csv: str, fp: str) -> str:
    """"free", "ours", "ours-old" (this output, other parameters), "legacy" (unclaimed files of this
    output's journal), or the one-line reason it belongs to another campaign."""
    if not os.path.isdir(folder) or not os.listdir(folder):
        return "free"
    stamp = read_claim(folder)
    out_csv = os.path.abspath(out_csv)
    if stamp is None:
        if _journal_fingerprint(out_csv) == fp:
            return "legacy"
        return (f"holds files that no campaign claims (no {STAMP_NAME}: another program's, or an older "
                f"version's of another campaign); move them away or choose another folder")
    if stamp.get("out_csv") != out_csv:
        return (f"holds the files of another campaign ({stamp.get('out_csv') or 'unknown'}); give each "
                f"campaign its own folder")
    return "ours" if stamp.get("fingerprint") == fp else "ours-old"


def check_claim(folder: str, out_csv: str, fp: str, restart: bool, what: str = "folder") -> None:
    """Refuse (:class:`InputError`) a ``folder`` another campaign (or other parameters of this one,
    without ``restart``) has written; see the module docstring."""
    st = _state(folder, out_csv, fp)
    if st == "ours-old" and not restart:
        raise InputError(f"{what} {folder!r} holds this output's files of other parameters; use another "
                         f"folder, or restart (--restart) to move them aside")
    if st not in ("free", "ours", "ours-old", "legacy"):
        raise InputError(f"{what} {folder!r} {st}")


def claim(folder: str, out_csv: str, fp: str, restart: bool, label: str = "campaign") -> None:
    """Create ``folder`` with the stamp of this campaign (see the module docstring)."""
    st = _state(folder, out_csv, fp)
    if st == "ours-old" and restart:
        move_aside(folder, (), label=label, why="restart: the files of other parameters")
    elif st not in ("free", "ours", "legacy", "ours-old"):
        raise CampaignError(f"{folder} {st}")
    os.makedirs(folder, exist_ok=True)
    if st == "ours":
        return
    tmp = os.path.join(folder, f".{STAMP_NAME}.{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump({"out_csv": os.path.abspath(out_csv), "fingerprint": fp}, fh, indent=1)
    try:
        os.link(tmp, os.path.join(folder, STAMP_NAME))        # exclusive: one campaign gets it
    except FileExistsError:
        if _state(folder, out_csv, fp) != "ours":
            raise CampaignError(f"{folder} was claimed by another campaign meanwhile "
                                f"({(read_claim(folder) or {}).get('out_csv')})") from None
    finally:
        os.unlink(tmp)
