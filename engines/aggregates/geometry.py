"""Geometry of rigid aggregates of equal spheres: file format, validation,
builtins, random orientation, placement and merging.

Pure kernel (numpy/scipy, no ``yade``); SI units (m).  A builtin name or a file of any format
(the particle-code formats too) is resolved by ``formats.resolve_aggregate``.  Used by the YADE
scripts to build scenes and by :mod:`engines.aggregates.montecarlo` (paper sec 2.2) to
grow aggregates.

Aggregate file format (``.csv``)
--------------------------------
UTF-8 text (a leading byte-order mark, as spreadsheets write, is accepted), comma separated::

    # free comment lines start with '#'
    # metadata: {"source": "montecarlo", "seed": 3}
    x,y,z,radius
    -5.0e-07,0,0,5.0e-07
    5.0e-07,0,0,5.0e-07

* The first non-comment line is the header; it must contain the columns
  ``x``, ``y``, ``z``, ``radius`` (any order, extra columns are ignored).
  One row per primary sphere; coordinates and radius in **metres**.
* Metadata: an optional comment line ``# metadata: <JSON object>`` (a single
  line, anywhere before the header).  Other ``#`` lines are free comments.
  No sidecar file is used, so an aggregate is always one file.
* Blank lines are ignored.  Files are written atomically (``engines.outputs``).

Validation (:func:`validate_aggregate`, raises :class:`AggregateError`)
-----------------------------------------------------------------------
* finite numbers, radius > 0, all radii equal (relative tolerance 1e-6: the
  project models equal spheres);
* no pair overlapping by more than ``overlap_tol * a``, overlap = 2a - d
  (default 1 %: DEM contacts under JKR adhesion overlap slightly);
* connected: the contact graph (edge when the surface gap d - 2a is below
  ``contact_tol * a``, default 1e-3, i.e. 0.5 nm for a = 500 nm) has a single
  component.
"""
from __future__ import annotations

import csv
import json
import os
import re
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from ..errors import AggregateError
from ..outputs import atomic_write_text

__all__ = [
    "AggregateError",
    "Aggregate",
    "DEFAULT_OVERLAP_TOL",
    "DEFAULT_CONTACT_TOL",
    "RADIUS_REL_TOL",
    "BUILTIN_NAMES",
    "validate_aggregate",
    "load_aggregate",
    "save_aggregate",
    "builtin_aggregate",
    "random_rotation",
    "random_quaternion",
    "place_aggregate",
    "randomly_oriented",
    "merge_aggregates",
]

DEFAULT_OVERLAP_TOL = 0.01
DEFAULT_CONTACT_TOL = 1e-3
RADIUS_REL_TOL = 1e-6
BUILTIN_NAMES = ("monomer", "doublet", "tetrahedron", "rod:N")
_REQUIRED = ("x", "y", "z", "radius")


@dataclass(frozen=True)
class Aggregate:
    """A rigid aggregate of N equal spheres.

    ``centres`` (N, 3) in m (read-only copy), ``radius`` a in m, ``metadata``
    a JSON-serialisable dict (copied).  Construction does *not* validate
    overlaps/connectivity; call :func:`validate_aggregate` (load, builtins and
    merges do).
    """

    centres: np.ndarray
    radius: float
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        P = np.array(self.centres, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1:
            raise AggregateError(f"centres must be an (N, 3) array with N >= 1, got shape {P.shape}")
        if not np.all(np.isfinite(P)):
            raise AggregateError("centres contain NaN or inf")
        a = float(self.radius)
        if not np.isfinite(a) or a <= 0:
            raise AggregateError(f"radius must be finite and > 0 (m), got {self.radius!r}")
        P.setflags(write=False)
        object.__setattr__(self, "centres", P)
        object.__setattr__(self, "radius", a)
        object.__setattr__(self, "metadata", dict(self.metadata or {}))

    @property
    def n(self) -> int:
        """Number of primary spheres."""
        return int(self.centres.shape[0])

    @property
    def centre_of_mass(self) -> np.ndarray:
        """Centre of mass (m): mean of the centres (equal spheres)."""
        return self.centres.mean(axis=0)

    def centred(self) -> "Aggregate":
        """Copy with centres relative to the centre of mass."""
        return Aggregate(self.centres - self.centre_of_mass, self.radius, self.metadata)


def _components(P: np.ndarray, a: float, contact_tol: float):
    n = len(P)
    if n == 1:
        return 1, np.zeros(1, dtype=int)
    pairs = cKDTree(P).query_pairs((2.0 + contact_tol) * a, output_type="ndarray")
    if len(pairs) == 0:
        return n, np.arange(n)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)


def _fmt_component(idx: np.ndarray, limit: int = 12) -> str:
    idx = [int(i) for i in idx]
    s = ", ".join(str(i) for i in idx[:limit])
    return "[" + s + (", ..." if len(idx) > limit else "") + "]"


def validate_aggregate(centres, radius, overlap_tol: float = DEFAULT_OVERLAP_TOL,
                       contact_tol: float = DEFAULT_CONTACT_TOL) -> tuple[np.ndarray, float]:
    """Check an aggregate; return ``(centres (N,3) float array, a)`` or raise :class:`AggregateError`.

    ``radius`` may be a scalar or one radius per sphere (must all be equal
    within relative 1e-6).  Sphere indices in messages are 0-based row numbers.
    """
    if not (np.isfinite(overlap_tol) and overlap_tol >= 0):
        raise ValueError(f"overlap_tol must be >= 0, got {overlap_tol!r}")
    if not (np.isfinite(contact_tol) and contact_tol > 0):
        raise ValueError(f"contact_tol must be > 0, got {contact_tol!r}")
    try:
        P = np.array(centres, dtype=float)
    except (TypeError, ValueError) as exc:
        raise AggregateError(f"centres are not numeric: {exc}") from None
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1:
        raise AggregateError(f"centres must be an (N, 3) array with N >= 1, got shape {P.shape}")
    bad = np.where(~np.all(np.isfinite(P), axis=1))[0]
    if bad.size:
        raise AggregateError(f"centres contain NaN or inf (sphere(s) {_fmt_component(bad)})")
    R = np.atleast_1d(np.array(radius, dtype=float))
    if R.size == 1:
        R = np.full(len(P), R[0])
    if R.shape != (len(P),):
        raise AggregateError(f"got {R.size} radii for {len(P)} spheres")
    bad = np.where(~np.isfinite(R))[0]
    if bad.size:
        raise AggregateError(f"radius is NaN or inf (sphere(s) {_fmt_component(bad)})")
    bad = np.where(R <= 0)[0]
    if bad.size:
        raise AggregateError(f"radius must be > 0, got {R[bad[0]]!r} (sphere(s) {_fmt_component(bad)})")
    a = float(R[0])
    dev = np.abs(R - a) > RADIUS_REL_TOL * a
    if np.any(dev):
        k = int(np.argmax(dev))
        raise AggregateError(
            f"unequal radii: sphere 0 has {a!r} m but sphere {k} has {R[k]!r} m "
            f"(the project models equal primary spheres)")
    n = len(P)
    if n > 1:
        tree = cKDTree(P)
        pairs = tree.query_pairs(2.0 * a * (1.0 - overlap_tol / 2.0), output_type="ndarray")
        if len(pairs):
            d = np.linalg.norm(P[pairs[:, 0]] - P[pairs[:, 1]], axis=1)
            ov = 2.0 * a - d
            k = int(np.argmax(ov))
            if ov[k] > overlap_tol * a:
                i, j = sorted(int(v) for v in pairs[k])
                raise AggregateError(
                    f"spheres {i} and {j} overlap by {ov[k]:.6g} m = {ov[k] / a:.4g} a "
                    f"(centre distance {d[k]:.6g} m; allowed {overlap_tol:g} a)")
    ncomp, labels = _components(P, a, contact_tol)
    if ncomp > 1:
        comps = "; ".join(_fmt_component(np.where(labels == c)[0]) for c in range(min(ncomp, 6)))
        more = " ..." if ncomp > 6 else ""
        raise AggregateError(
            f"aggregate is disconnected: {ncomp} components (contact = gap < {contact_tol:g} a): "
            f"{comps}{more}")
    return P, a


_META_RE = re.compile(r"^#\s*metadata\s*:\s*(.*)$")


def load_aggregate(path, overlap_tol: float = DEFAULT_OVERLAP_TOL,
                   contact_tol: float = DEFAULT_CONTACT_TOL) -> Aggregate:
    """Read and validate an aggregate CSV (format in the module docstring).

    Centres are returned as stored (not recentred).  Raises
    :class:`AggregateError` on any problem (message names file and line).
    """
    path = os.fspath(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:     # -sig: a spreadsheet's byte-order mark
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise AggregateError(f"cannot read aggregate file {path!r}: {exc}") from None
    metadata: dict = {}
    header = None
    rows = []
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _META_RE.match(line)
            if m and header is None:
                try:
                    meta = json.loads(m.group(1))
                except json.JSONDecodeError as exc:
                    raise AggregateError(f"{path}:{lineno}: metadata is not valid JSON: {exc}") from None
                if not isinstance(meta, dict):
                    raise AggregateError(f"{path}:{lineno}: metadata must be a JSON object")
                metadata.update(meta)
            continue
        fields = [f.strip() for f in next(csv.reader([line]))]
        if header is None:
            header = [f.lower() for f in fields]
            missing = [c for c in _REQUIRED if c not in header]
            if missing:
                raise AggregateError(
                    f"{path}:{lineno}: header {fields} lacks column(s) {missing} "
                    f"(need x, y, z, radius in metres)")
            cols = [header.index(c) for c in _REQUIRED]
            continue
        if len(fields) != len(header):
            raise AggregateError(f"{path}:{lineno}: expected {len(header)} fields, got {len(fields)}")
        try:
            rows.append([float(fields[c]) for c in cols])
        except ValueError:
            raise AggregateError(f"{path}:{lineno}: non-numeric value in {fields}") from None
    if header is None:
        raise AggregateError(f"{path}: no header line (need columns x, y, z, radius)")
    if not rows:
        raise AggregateError(f"{path}: no spheres (empty table)")
    data = np.array(rows)
    try:
        P, a = validate_aggregate(data[:, :3], data[:, 3], overlap_tol, contact_tol)
    except AggregateError as exc:
        raise AggregateError(f"{path}: {exc}") from None
    return Aggregate(P, a, metadata)


def save_aggregate(path, centres, radius: float | None = None,
                   metadata: Mapping | None = None, validate: bool = True) -> None:
    """Write an aggregate CSV (format in the module docstring).

    ``centres`` may be an (N, 3) array (then ``radius`` is required) or an
    :class:`Aggregate` (its radius/metadata are used unless overridden).
    Values are written with 17 significant digits (exact float round trip).
    Metadata must be JSON-serialisable; it is written as one
    ``# metadata: {...}`` line.
    """
    if isinstance(centres, Aggregate):
        agg = centres
        radius = agg.radius if radius is None else radius
        metadata = agg.metadata if metadata is None else metadata
        centres = agg.centres
    if radius is None:
        raise ValueError("radius is required")
    if validate:
        P, a = validate_aggregate(centres, radius)
    else:
        P, a = np.asarray(centres, dtype=float), float(radius)
    meta = dict(metadata or {})
    try:
        meta_line = json.dumps(meta, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise AggregateError(f"metadata is not JSON-serialisable: {exc}") from None
    if "\n" in meta_line:  # pragma: no cover - json.dumps never emits raw newlines
        raise AggregateError("metadata must serialise to one line")
    lines = ["# aggregate of equal spheres; columns in metres\n"]
    if meta:
        lines.append(f"# metadata: {meta_line}\n")
    lines.append("x,y,z,radius\n")
    lines.extend(f"{p[0]:.17g},{p[1]:.17g},{p[2]:.17g},{a:.17g}\n" for p in P)
    atomic_write_text(path, "".join(lines))


def builtin_aggregate(name: str, radius: float) -> Aggregate:
    """A named builtin aggregate of touching spheres, centred on its centre of mass.

    Names: ``monomer``; ``doublet`` (pair along x); ``rod:N`` (straight
    chain of N >= 1 touching spheres along x, spacing 2a); ``tetrahedron``
    (4 spheres at the vertices of a regular tetrahedron of edge 2a).
    """
    a = float(radius)
    if not np.isfinite(a) or a <= 0:
        raise AggregateError(f"radius must be finite and > 0 (m), got {radius!r}")
    key = name.strip().lower()
    if key == "monomer":
        P = np.zeros((1, 3))
    elif key == "doublet":
        P = np.array([[-a, 0.0, 0.0], [a, 0.0, 0.0]])
    elif key.startswith("rod:"):
        try:
            n = int(key[4:])
        except ValueError:
            raise AggregateError(f"bad builtin {name!r}: rod:N needs an integer N") from None
        if n < 1:
            raise AggregateError(f"bad builtin {name!r}: rod:N needs N >= 1")
        P = np.zeros((n, 3))
        P[:, 0] = 2.0 * a * (np.arange(n) - 0.5 * (n - 1))
    elif key == "tetrahedron":
        v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
        P = v * (a / np.sqrt(2.0))   # edge |v_i - v_j| = 2 sqrt 2 -> 2a
    else:
        raise AggregateError(f"unknown builtin aggregate {name!r}; builtins: {', '.join(BUILTIN_NAMES)}")
    P = P - P.mean(axis=0)
    validate_aggregate(P, a)
    return Aggregate(P, a, {"builtin": key})


def random_rotation(rng: np.random.Generator) -> Rotation:
    """Uniform (Haar) random rotation drawn from the numpy Generator ``rng``."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
    return Rotation.random(random_state=rng)


def random_quaternion(rng: np.random.Generator) -> tuple:
    """A uniform random orientation as a quaternion (x, y, z, w) of Python floats (one draw of ``rng``)."""
    return tuple(float(v) for v in random_rotation(rng).as_quat())


def place_aggregate(centres, rotation: Rotation | None = None, position=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Centres (N, 3) m of an aggregate moved rigidly: recentred on its centre
    of mass, rotated by ``rotation`` (about the centre of mass), translated so
    the centre of mass is at ``position`` (m).  Accepts an array or an :class:`Aggregate`.
    """
    P = centres.centres if isinstance(centres, Aggregate) else np.asarray(centres, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise AggregateError(f"centres must be (N, 3), got shape {P.shape}")
    pos = np.asarray(position, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError("position must be a finite 3-vector")
    r = P - P.mean(axis=0)
    if rotation is not None:
        r = rotation.apply(r)
        r = np.atleast_2d(r)
    return r + pos


def randomly_oriented(agg: Aggregate, rng: np.random.Generator, position=(0.0, 0.0, 0.0)) -> Aggregate:
    """A copy of ``agg`` with a uniform random orientation, centre of mass at ``position``."""
    return Aggregate(place_aggregate(agg, random_rotation(rng), position), agg.radius, agg.metadata)


def merge_aggregates(first: Aggregate, second: Aggregate,
                     overlap_tol: float = DEFAULT_OVERLAP_TOL,
                     contact_tol: float = DEFAULT_CONTACT_TOL,
                     metadata: Mapping | None = None) -> Aggregate:
    """Merge two aggregates given in a common frame into one rigid aggregate.

    Concatenates the centres (first's spheres first), recentres on the joint
    centre of mass and validates (equal radii, no overlap beyond
    ``overlap_tol * a``, connected within ``contact_tol * a``: so the two must
    touch).  Raises :class:`AggregateError` otherwise.
    """
    if abs(first.radius - second.radius) > RADIUS_REL_TOL * first.radius:
        raise AggregateError(f"cannot merge aggregates of radii {first.radius!r} and {second.radius!r} m")
    P = np.vstack([first.centres, second.centres])
    P, a = validate_aggregate(P, first.radius, overlap_tol, contact_tol)
    return Aggregate(P - P.mean(axis=0), a, dict(metadata or {}))
