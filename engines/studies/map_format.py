"""The file format of a collision map: what a map CSV holds and how its grid is laid out.

One public module that the writers (``engines.studies.collision_map``, ``adaptive_map``) and the
readers (``postproc``) share, so that the format is defined once.  Pure (numpy only, no ``yade``).

* :data:`COLUMNS`: the columns of a grid map's CSV, in order (an adaptive map adds
  :data:`ADAPTIVE_EXTRA_COLUMNS`, a qmc map :data:`QMC_EXTRA_COLUMNS`);
* :data:`OUTCOMES`: the outcomes a row can have (an encounter's, or "error");
* :data:`FORMAT`: the version of this format recorded in every map's sidecar;
* :func:`node_position`: the grid node coordinate ``(i + 0.5) / n`` (cell centres of [0, 1],
  units of R_out,i + R_out,j; paper sec 2.3);
* :func:`aggregate_digest`: the sha256 of an aggregate's geometry a map's sidecar records
  (``agg_i.sha256``, ``agg_j.sha256``), so a reader can check it has the aggregate the map ran with.
"""
from __future__ import annotations

import hashlib

import numpy as np

from ..encounter import OUTCOMES as ENCOUNTER_OUTCOMES

__all__ = ["COLUMNS", "ADAPTIVE_EXTRA_COLUMNS", "ADAPTIVE_COLUMNS", "QMC_EXTRA_COLUMNS", "QMC_COLUMNS", "OUTCOMES", "FORMAT", "node_position",
           "aggregate_digest"]

#: the columns of a collision-map CSV, in order
COLUMNS = ("pair_id", "i", "j", "grid_n", "ix", "iy", "x0", "y0", "upstream", "rep",
           "qi_x", "qi_y", "qi_z", "qi_w", "qj_x", "qj_y", "qj_z", "qj_w",
           "outcome", "steps", "strain", "t_end_s", "wall_s", "min_gap_m", "max_y_dev",
           "r_out_i_m", "r_out_j_m", "end")
#: the columns an adaptive map adds after :data:`COLUMNS`: the design stage, the encounter's number,
#: the stratum it was drawn in
ADAPTIVE_EXTRA_COLUMNS = ("stage", "sample", "stratum")
#: the columns of an adaptive map CSV: the grid map's, then the design's
ADAPTIVE_COLUMNS = COLUMNS + ADAPTIVE_EXTRA_COLUMNS
#: the columns a quasi-random (qmc) map adds after :data:`COLUMNS`: the design stage, the encounter's
#: number, its replicate (scrambling) and its point's index in that replicate's sequence
QMC_EXTRA_COLUMNS = ("stage", "sample", "replicate", "point")
#: the columns of a qmc map CSV: the grid map's, then the design's
QMC_COLUMNS = COLUMNS + QMC_EXTRA_COLUMNS
#: outcomes a row can have: an encounter's, or "error" (the encounter failed to run)
OUTCOMES = ENCOUNTER_OUTCOMES + ("error",)
#: the map format version (sidecar key "format")
FORMAT = 1


def node_position(index, n):
    """Coordinate of grid node ``index`` of ``n`` per side: ``(index + 0.5) / n`` (the cell centres
    of [0, 1], units of R_out,i + R_out,j).  ``index`` may be an int, a numpy array or a pandas Series."""
    return (index + 0.5) / n


def aggregate_digest(agg) -> str:
    """sha256 (hex) of an aggregate's sphere centres (little-endian float64) and radius (repr)."""
    h = hashlib.sha256(np.ascontiguousarray(agg.centres, dtype="<f8").tobytes())
    h.update(repr(float(agg.radius)).encode())
    return h.hexdigest()
