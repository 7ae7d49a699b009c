"""Readers of a collision map of any design: which design a map is, and the estimate of a sampling design's map.

* :func:`map_design`: the design of a map from its sidecar ("grid", "adaptive", "qmc"; a sidecar
  without the key, of a map written before it: "grid" when its grid_n > 0, else "adaptive");
  :func:`design_of_file` reads it from a CSV's sidecar, :func:`grid_only` refuses a sampling design's
  map where a grid is needed (one line naming the command that reads it);
* :func:`estimate_from_files`: the estimate of a finished adaptive map (its CSV and the strata in
  its sidecar), recomputed with any undetermined policy;
* :func:`qmc_from_files`: the estimate of a finished quasi-random map (``engines.studies.qmc_map``)
  from its rows, with any undetermined policy;
* :func:`design_estimate`: either, for a map CSV whose sidecar says so, after the checks that it is
  complete and the CSV its sidecar describes (``postproc.campaign_file.sidecar_caveats``).

The grid's reader is ``postproc.efficiency``; the estimators are ``engines.studies.estimator`` and
``engines.studies.qmc``.  Pure numpy/pandas.
"""
from __future__ import annotations

import json
import os
from typing import Optional

import pandas as pd

from engines.errors import InputError
from engines.studies.estimator import EstimatorResult, estimate, strata_from_records
from engines.studies.qmc import QmcResult, qmc_estimate

from .campaign_file import sidecar_caveats

__all__ = ["DESIGNS", "map_design", "design_of_file", "grid_only", "estimate_from_files", "qmc_from_files",
           "design_estimate"]

#: the designs of a collision map (``engines.studies.designs.DESIGNS``)
DESIGNS = ("grid", "adaptive", "qmc")


def map_design(meta: Optional[dict]) -> str:
    """The design of a map whose sidecar is ``meta``: its ``design`` key; a sidecar without it (a map
    written before the key): "grid" when it records grid_n > 0, "adaptive" when it has an estimator
    record; no sidecar: "grid" (the grid reader refuses it with its own message)."""
    meta = meta or {}
    design = meta.get("design")
    if design is None:
        return "adaptive" if ("estimator" in meta and not meta.get("grid_n")) else "grid"
    if design not in DESIGNS:
        raise ValueError(f"unknown design {design!r} in the sidecar (expected one of {DESIGNS})")
    return str(design)


def design_of_file(path: str):
    """(design, sidecar) of the map CSV ``path``: :func:`map_design` of its sidecar; a sidecar that is
    missing or does not read as a JSON object gives ("grid", None) (the grid reader says what is wrong)."""
    try:
        with open(str(path) + ".json", encoding="utf-8") as fh:
            meta = json.load(fh)
    except (OSError, UnicodeDecodeError, ValueError):
        return "grid", None
    if not isinstance(meta, dict):
        return "grid", None
    return map_design(meta), meta


def grid_only(paths, tool: str) -> None:
    """Refuse (InputError, one line) a map of a sampling design given to ``tool``, which needs a grid;
    the line names the command that reads it."""
    for path in paths:
        try:
            design, _ = design_of_file(path)
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None
        if design != "grid":
            raise InputError(f"{path}: {'an' if design[0] in 'aeiou' else 'a'} {design} map (no grid): {tool} needs "
                             "a grid map; "
                             f"'python3 -m postproc.efficiency {path}' reads this one")


def _read_meta(path: str) -> dict:
    side = str(path) + ".json"
    if not os.path.exists(side):
        raise ValueError(f"{path}: no sidecar {side} (a sampling design's map is read with its sidecar)")
    with open(side) as fh:
        return json.load(fh)


def estimate_from_files(path: str, undetermined: Optional[str] = None) -> EstimatorResult:
    """The estimate of an adaptive map CSV (``engines.studies.adaptive_map``) from its rows and its
    sidecar's strata (``path + '.json'``); undetermined: the policy (default: the one it ran with)."""
    meta = _read_meta(path)
    if "strata" not in meta or "estimator" not in meta:
        raise ValueError(f"{path}.json: not a complete adaptive map (no strata/estimator record)")
    df = pd.read_csv(path, dtype={"outcome": str})
    p = meta["estimator"]
    return estimate(strata_from_records(meta["strata"]), df["x0"], df["y0"], df["outcome"],
                    level=float(p["level"]), undetermined=undetermined or p["undetermined"],
                    target_half_width=p.get("target_half_width"), prior=float(p["prior"]))


def qmc_from_files(path: str, undetermined: Optional[str] = None) -> QmcResult:
    """The estimate of a quasi-random map CSV from its rows (their ``replicate`` column) and its
    sidecar's ``qmc`` record; undetermined: the policy (default: the one it ran with)."""
    meta = _read_meta(path)
    if "qmc" not in meta:
        raise ValueError(f"{path}.json: not a qmc map (no qmc record)")
    df = pd.read_csv(path, dtype={"outcome": str})
    p = meta["qmc"]
    return qmc_estimate(df["replicate"], df["outcome"], int(p["replicates"]), level=float(p["level"]),
                        undetermined=undetermined or p["undetermined"], target_half_width=p.get("target_half_width"),
                        n_stages=int(df["stage"].max()) + 1 if len(df) else 0)


def design_estimate(path: str, meta: dict, undetermined: Optional[str] = None, allow_partial: bool = False):
    """(estimate, caveats) of an adaptive or qmc map ``path`` with sidecar ``meta``: refused
    (ValueError naming the file) when it is not complete or not the CSV its sidecar describes, unless
    ``allow_partial`` (then the caveats say why)."""
    design = map_design(meta)
    df = pd.read_csv(path, dtype={"outcome": str})
    caveats = sidecar_caveats(path, df, meta)
    if caveats and not allow_partial:
        raise ValueError(f"{path}: " + "; ".join(caveats) + "; --allow-partial reads it anyway, labelled partial")
    if design == "adaptive":
        return estimate_from_files(path, undetermined), caveats
    if design == "qmc":
        return qmc_from_files(path, undetermined), caveats
    raise ValueError(f"{path}: a grid map (postproc.efficiency reads it)")
