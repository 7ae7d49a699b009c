"""A collision-map CSV (one row per encounter, written by ``yade_scripts/collision_map.py``) and its
JSON sidecar ``FILE.csv.json``, read and checked for post-processing (postproc.efficiency's eq 11,
postproc.figures, the alpha table).

What is read (:func:`load_campaign`, refused with :class:`CampaignFileError`, one line naming
the file, otherwise):

* a CSV with rows, its sidecar ``FILE.csv.json`` saying ``status: complete`` and matching it
  (the CSV's checksum and row count where the sidecar records them, grid_n, pair, upstream);
* a complete grid: every node with the same number of repetitions, no duplicated
  (ix, iy, rep) row.

``allow_partial`` (``--allow-partial``) reads a campaign that is not complete or does not match
its sidecar, and an incomplete grid, on purpose; ``allow_duplicates`` (``--allow-duplicates``)
reads duplicated rows as extra repetitions.  Either is stated in every result (``caveats``)
and on its first output line.

:func:`cli_campaigns` gives the post-processing command lines one way to name their files (paths,
globs) and one error line for a file that cannot be read.
No ``yade`` import: pure numpy/pandas.
"""
from __future__ import annotations

import argparse
import glob as _glob
import json
import os
from dataclasses import dataclass, field
from typing import Iterable, List, Optional, Sequence, Union

import numpy as np
import pandas as pd

from engines.errors import InputError
from engines.outputs import file_sha256
from engines.studies.map_format import OUTCOMES

__all__ = ["REQUIRED_COLUMNS", "Campaign", "CampaignFileError", "expand_paths", "sidecar_caveats", "grid_caveats",
           "load_campaign", "grid_n_of", "campaign_frame", "cli_campaigns"]

#: Columns a campaign CSV must have (the rest of the documented columns are optional here).
REQUIRED_COLUMNS = ("grid_n", "ix", "iy", "outcome")

_INT_COLUMNS = ("grid_n", "ix", "iy", "rep")
_FLOAT_COLUMNS = ("x0", "y0", "upstream", "steps", "strain", "t_end_s", "wall_s", "min_gap_m", "max_y_dev",
                  "r_out_i_m", "r_out_j_m", "qi_x", "qi_y", "qi_z", "qi_w", "qj_x", "qj_y", "qj_z", "qj_w")


@dataclass
class Campaign:
    """One campaign CSV and its sidecar.

    df: one row per encounter (columns as written by ``collision_map.py``; ``strain_end``
        is renamed ``strain``); positions in units of R_out,i + R_out,j, ``max_y_dev`` in
        units of the primary radius a, ``*_m`` in m, ``*_s`` in s.
    meta: the JSON sidecar (``{}`` if absent).
    path: the CSV's path.
    extra: rows outside the grid (``ix < 0``: the deflection runs of
        ``collision_map.py --extra-y0``, x0 = 0, y0 beyond the grid); they never
        enter eq 11 but feed the deflection law (Fig 4b).
    caveats: what was accepted on purpose (``allow_partial``, ``allow_duplicates``); empty for a
        complete campaign that matches its sidecar.
    """

    df: pd.DataFrame
    meta: dict
    path: str
    extra: pd.DataFrame = None
    caveats: List[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.extra is None:
            self.extra = self.df.iloc[0:0].copy()

    @property
    def grid_n(self) -> int:
        return grid_n_of(self.df)

    @property
    def config(self) -> dict:
        return dict(self.meta.get("config") or {})

    @property
    def colloids(self) -> dict:
        return dict(self.config.get("colloids") or {})


def expand_paths(paths: Union[str, os.PathLike, Iterable]) -> List[str]:
    """Expand a path, a glob, an ``os.pathsep``-separated string or a list of those into files
    (sorted within each glob, order of the arguments kept)."""
    if isinstance(paths, (str, os.PathLike)):
        items = str(paths).split(os.pathsep)
    else:
        items = [str(p) for p in paths]
    out: List[str] = []
    for it in items:
        it = it.strip()
        if not it:
            continue
        if any(c in it for c in "*?["):
            out.extend(sorted(_glob.glob(it)))
        else:
            out.append(it)
    return out


class CampaignFileError(ValueError):
    """A file that is not a readable, complete campaign (the message names the file, one line)."""


_PARTIAL_HINT = "--allow-partial (allow_partial) reads it anyway, labelled partial"


def _read_sidecar(path: str) -> Optional[dict]:
    side = str(path) + ".json"
    if not os.path.exists(side):
        return None
    try:
        with open(side, encoding="utf-8") as fh:
            meta = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CampaignFileError(f"{side}: unreadable sidecar: {exc}") from None
    if not isinstance(meta, dict):
        raise CampaignFileError(f"{side}: the sidecar is not a JSON object")
    return meta


def _read_rows(path: str) -> pd.DataFrame:
    if os.path.isdir(path):
        raise CampaignFileError(f"{path}: is a directory, not a campaign CSV")
    if not os.path.exists(path):
        raise CampaignFileError(f"{path}: no such file")
    if os.path.getsize(path) == 0:
        raise CampaignFileError(f"{path}: empty file, not a campaign CSV")
    try:
        df = pd.read_csv(path, dtype={"pair_id": str, "i": str, "j": str, "outcome": str})
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CampaignFileError(f"{path}: not a readable CSV ({msg})") from None
    if "strain" not in df.columns and "strain_end" in df.columns:
        df = df.rename(columns={"strain_end": "strain"})
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise CampaignFileError(f"{path}: missing columns {missing} (is it a collision-map CSV?)")
    if len(df) == 0:
        raise CampaignFileError(f"{path}: no rows (a header only): the campaign wrote nothing yet")
    df["outcome"] = df["outcome"].astype(str).str.strip().str.lower()
    bad = sorted(set(df["outcome"]) - set(OUTCOMES))
    if bad:
        raise CampaignFileError(f"{path}: unknown outcomes {bad} (expected {OUTCOMES})")
    for c in _INT_COLUMNS:
        if c in df.columns:
            v = pd.to_numeric(df[c], errors="coerce")
            if v.isna().any() or (v != np.round(v)).any():
                raise CampaignFileError(f"{path}: column {c!r} has empty or non-integer cells")
            df[c] = v.astype(int)
    for c in _FLOAT_COLUMNS:
        if c in df.columns:
            df[c] = pd.to_numeric(df[c], errors="coerce")
    return df


def sidecar_caveats(path: str, df: pd.DataFrame, meta: Optional[dict]) -> List[str]:
    """Why the CSV ``path`` (all its rows ``df``) is not a complete campaign matching its sidecar
    ``meta`` (empty: it is).  Checked where the sidecar records them: status, the CSV's sha256,
    the row count, grid_n, pair_id, i, j and upstream."""
    if meta is None:
        return [f"no sidecar {path}.json: cannot tell whether the campaign is complete"]
    out = []
    status = meta.get("status")
    if status != "complete":
        out.append(f"its sidecar says status {status!r}, not 'complete' (an unfinished or restarted campaign)")
    sha = meta.get("csv_sha256")
    if sha and sha != file_sha256(path):
        out.append("the CSV is not the one its sidecar describes (checksum differs)")
    n_rows = meta.get("n_rows", meta.get("n_tasks"))
    if n_rows is not None and int(n_rows) != len(df):
        out.append(f"{len(df)} rows, its sidecar records {int(n_rows)}")
    for k in ("grid_n", "pair_id", "i", "j", "upstream"):
        if k in meta and k in df.columns and meta[k] is not None:
            vals = pd.unique(df.loc[df["ix"] >= 0, k] if k == "grid_n" else df[k])
            same = (np.allclose(vals.astype(float), float(meta[k]), rtol=1e-12, atol=0)
                    if isinstance(meta[k], (int, float)) else all(str(v) == str(meta[k]) for v in vals))
            if not same:
                out.append(f"column {k} = {sorted(map(str, vals))[:3]} differs from its sidecar's {meta[k]!r}")
    return out


def grid_caveats(df: pd.DataFrame, allow_partial: bool = False, allow_duplicates: bool = False,
                 reps: Optional[int] = None, where: str = "campaign") -> List[str]:
    """Check the grid rows (ix >= 0) of a campaign: duplicated (ix, iy, rep) rows and an incomplete
    grid (a node without runs, or nodes with different numbers of repetitions; ``reps``: the
    number expected, e.g. the sidecar's) are errors (:class:`CampaignFileError`, prefixed by
    ``where``) unless allowed; returns what was allowed (for the labels)."""
    df = df[df["ix"] >= 0]
    n = grid_n_of(df)
    out = []
    if "rep" in df.columns:
        dup = df.duplicated(["ix", "iy", "rep"], keep=False)
        if dup.any():
            first = df.loc[dup, ["ix", "iy", "rep"]].iloc[0].tolist()
            what = (f"{int(dup.sum())} rows share their (ix, iy, rep) with another, e.g. {tuple(first)} "
                    f"(concatenated or repeated campaigns?)")
            if not allow_duplicates:
                raise CampaignFileError(f"{where}: {what}; --allow-duplicates (allow_duplicates) reads them "
                                        f"as extra repetitions")
            out.append(what + ": read as extra repetitions (allow_duplicates)")
    per_node = df.groupby(["ix", "iy"]).size()
    expect = int(reps) if reps else int(per_node.max())
    problems = []
    if len(per_node) < n * n:
        problems.append(f"{len(per_node)} of {n * n} grid nodes have runs")
    if (per_node != expect).any() and not (allow_duplicates and (per_node >= expect).all()):
        problems.append(f"repetitions per node range {int(per_node.min())}..{int(per_node.max())}, "
                        f"expected {expect}")
    if problems:
        what = "incomplete grid: " + ", ".join(problems)
        if not allow_partial:
            raise CampaignFileError(f"{where}: {what}; {_PARTIAL_HINT}")
        out.append(what + " (allow_partial)")
    return out


def load_campaign(path: Union[str, os.PathLike], allow_partial: bool = False,
                  allow_duplicates: bool = False) -> Campaign:
    """Read one campaign CSV + its sidecar ``path + '.json'`` and check it (module docstring);
    :class:`CampaignFileError` (one line naming the file) for anything that is not a readable,
    complete campaign matching its sidecar, unless allowed."""
    path = str(path)
    df = _read_rows(path)
    meta = _read_sidecar(path)
    caveats = sidecar_caveats(path, df, meta)
    if caveats and not allow_partial:
        raise CampaignFileError(f"{path}: " + "; ".join(caveats) + f"; {_PARTIAL_HINT}")
    caveats = [c + " (allow_partial)" for c in caveats]
    if "rep" not in df.columns:
        df["rep"] = df.groupby(["ix", "iy"]).cumcount()
    off_grid = df["ix"] < 0
    extra = df[off_grid].reset_index(drop=True)
    df = df[~off_grid].reset_index(drop=True)
    if len(df) == 0:
        raise CampaignFileError(f"{path}: no grid rows (only ix = -1 extra runs)")
    try:
        caveats += grid_caveats(df, allow_partial, allow_duplicates, (meta or {}).get("reps"), where=path)
    except CampaignFileError:
        raise
    except ValueError as exc:       # grid_n_of
        raise CampaignFileError(f"{path}: {exc}") from None
    return Campaign(df=df, meta=meta or {}, path=path, extra=extra, caveats=caveats)


def grid_n_of(df: pd.DataFrame) -> int:
    """The one grid_n of a campaign's rows (ValueError: several, < 1, or node indices outside the grid)."""
    ns = pd.unique(df["grid_n"])
    if len(ns) != 1:
        raise ValueError(f"one grid per campaign expected, got grid_n = {sorted(ns)}")
    n = int(ns[0])
    if n < 1:
        raise ValueError(f"grid_n must be >= 1, got {n}")
    if ((df["ix"] < 0) | (df["ix"] >= n) | (df["iy"] < 0) | (df["iy"] >= n)).any():
        raise ValueError(f"node indices outside 0..{n - 1}")
    return n


def campaign_frame(data) -> pd.DataFrame:
    """The rows of a Campaign, or the DataFrame given."""
    return data.df if isinstance(data, Campaign) else data


def cli_campaigns(parser: argparse.ArgumentParser, argv: Optional[Sequence[str]]):
    """(args, files, campaigns) of a post-processing command line whose parser has the ``files``
    (paths or globs, expanded here), ``--allow-partial`` and ``--allow-duplicates`` arguments;
    :class:`InputError` (one line; ``engines.cli.run_script`` prints it, status 2) when no file matches
    or one cannot be read."""
    args = parser.parse_args(argv)
    files = expand_paths(args.files)
    if not files:
        raise InputError(f"no campaign files match {' '.join(args.files)!r}")
    try:
        camps = [load_campaign(f, args.allow_partial, args.allow_duplicates) for f in files]
    except CampaignFileError as exc:
        raise InputError(str(exc)) from None
    return args, files, camps
