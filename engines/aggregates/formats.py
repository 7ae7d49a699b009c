"""Aggregates in the particle-code formats: LAMMPS data, LAMMPS/LIGGGHTS text dump, extended XYZ.

Pure kernel (numpy; ASE for reading extended XYZ); SI units (m) out.  The same validation as the
project's own CSV (``geometry.validate_aggregate``: equal radii, overlaps, connectivity) after a
units check (:func:`check_length_units`).  docs/interop.md is the user's page.

Selecting a file (``--i/--j``, :func:`load_any`)::

    data.lammps                    the format from the content (else the extension)
    lammps-dump:run.liggghts       the format named
    dump,frame=-1:run.dump         options: frame=N (0-based, negative from the end, or last),
    data,units=micro:agg.data      units=STYLE (si, cgs, micro, nano, metal, real; or m, cm, mm,
    xyz,radius=5e-7:agg.xyz        um, nm, A), radius=R (m, for a file without a radius column)

Formats (names; extensions):

* ``lammps-data`` (``data``; ``.data``, ``.lmp``, ``.lammps``): a LAMMPS data file.  ``atom_style sphere``
  (LIGGGHTS ``granular``): ``id type diameter density x y z [ix iy iz]``; the style from the ``Atoms # style``
  comment, else from the number of columns; ``atomic``, ``charge``, ``bond``, ``molecular``, ``full`` need
  ``radius=``.  Units from the title line (LAMMPS ``write_data`` writes ``units = si``), else SI.  Read and
  written by hand: ASE 3.22's ``lammps-data`` reader and writer know the styles atomic, charge, full, bond,
  angle and molecular, not sphere, so they cannot carry a diameter.
* ``lammps-dump`` (``dump``, ``liggghts``; ``.dump``, ``.lammpstrj``, ``.liggghts``): a text dump,
  ``ITEM: ATOMS`` with ``x y z`` (or ``xu``, or box-scaled ``xs``/``xsu``) and ``radius`` or ``diameter``
  in any order (LIGGGHTS' ``id type type x y z ... radius`` too); ``ITEM: UNITS`` when present.  A file of
  several frames needs ``frame=``.  Read and written by hand: ASE's reader drops the radius column.
* ``extxyz`` (``xyz``; ``.xyz``, ``.extxyz``): extended XYZ, a per-atom ``radius`` (or ``radii``,
  ``diameter``) column, ``units=`` in the comment line (default m; ASE writes Angstrom: state
  ``units=A``).  Read with ASE; written by hand (17 significant digits: ASE's writer keeps 8
  decimals, which is nothing in metres).
* ``csv``: the project's own (``geometry``).

Writers (:func:`save_any`, and the frame texts the run dumps use, ``engines.yade.dump``): 17 significant
digits, so a file read back gives the same floats; units SI stated in each file.
"""
from __future__ import annotations

import json
import math
import os
import re
from typing import Mapping

import numpy as np

from ..errors import AggregateError
from ..outputs import atomic_write_text
from .geometry import BUILTIN_NAMES, DEFAULT_CONTACT_TOL, DEFAULT_OVERLAP_TOL, RADIUS_REL_TOL, Aggregate, \
    builtin_aggregate, load_aggregate, save_aggregate, validate_aggregate

__all__ = ["resolve_aggregate", "is_builtin", "FORMATS", "UNITS", "RADIUS_RANGE_M", "parse_spec", "detect_format", "check_length_units",
           "load_any", "save_any", "format_of_output", "lammps_data_text", "dump_frame_text", "extxyz_frame_text"]

#: format name -> its aliases and extensions
FORMATS = {
    "csv": ((), (".csv",)),
    "lammps-data": (("data",), (".data", ".lmp", ".lammps")),
    "lammps-dump": (("dump", "liggghts"), (".dump", ".lammpstrj", ".liggghts")),
    "extxyz": (("xyz",), (".xyz", ".extxyz")),
}
#: length unit of a LAMMPS unit style or a plain length name, in m
UNITS = {"si": 1.0, "m": 1.0, "cgs": 1e-2, "cm": 1e-2, "mm": 1e-3, "micro": 1e-6, "um": 1e-6,
         "nano": 1e-9, "nm": 1e-9, "metal": 1e-10, "real": 1e-10, "a": 1e-10, "angstrom": 1e-10}
#: the radii (m) of the colloids this project models; outside, a file is taken to be in another unit
RADIUS_RANGE_M = (1e-7, 1e-5)
_NAMES = {alias: name for name, (aliases, _) in FORMATS.items() for alias in (name,) + aliases}
_KEYS = ("frame", "units", "radius")
_GUESS = (("cm", "cgs", 1e-2), ("mm", "mm", 1e-3), ("um", "micro", 1e-6), ("nm", "nano", 1e-9),
          ("Angstrom", "metal", 1e-10))


def parse_spec(spec: str) -> tuple:
    """``[FORMAT][,key=value...]:PATH`` or a plain path -> (path, format or None, options dict).

    A string that names an existing file is a path as it stands, and so is one whose prefix is no format
    or option and whose PATH does not exist (the caller reports a missing file).  Options: frame, units,
    radius.
    """
    s = os.fspath(spec)
    head, sep, rest = s.partition(":")
    if not sep or os.path.exists(s) or not head or "/" in head or os.sep in head:
        return s, None, {}
    fmt, opts = None, {}
    for tok in (t.strip() for t in head.split(",")):
        key, eq, value = tok.partition("=")
        if eq:
            if key.lower() not in _KEYS and not os.path.exists(rest):
                return s, None, {}
            if key.lower() not in _KEYS:
                raise AggregateError(f"{s!r}: unknown option {key!r} (options: {', '.join(_KEYS)})")
            opts[key.lower()] = value.strip()
        elif tok.lower() in _NAMES:
            fmt = _NAMES[tok.lower()]
        elif not os.path.exists(rest):          # 'nosuch:agg': a missing file (or a misspelt builtin)
            return s, None, {}
        else:
            raise AggregateError(f"{s!r}: unknown format {tok!r} (formats: {', '.join(FORMATS)}; "
                                 f"or the aliases {', '.join(a for a in _NAMES if a not in FORMATS)})")
    return rest, fmt, opts


def _by_extension(path: str):
    ext = os.path.splitext(path)[1].lower()
    return next((name for name, (_, exts) in FORMATS.items() if ext in exts), None)


def detect_format(path: str, lines: list) -> str:
    """The format of a file from its first lines (a dump's ``ITEM:``, extended XYZ's count and
    ``Properties=``, a data file's ``N atoms``), else from its extension, else csv."""
    body = [ln.strip() for ln in lines[:60]]
    if any(ln.startswith("ITEM:") for ln in body[:3]):
        return "lammps-dump"
    if len(body) > 1 and re.fullmatch(r"\d+", body[0]) and ("=" in body[1] or _by_extension(path) == "extxyz"):
        return "extxyz"
    if any(re.fullmatch(r"\d+\s+atoms(\s*#.*)?", ln) for ln in body[1:]):
        return "lammps-data"
    return _by_extension(path) or "csv"


def _unit(value, where: str) -> float:
    key = str(value).strip().lower().replace("µ", "u").replace("å", "a")
    if key not in UNITS:
        raise AggregateError(f"{where}: unknown units {value!r} (known: {', '.join(UNITS)})")
    return UNITS[key]


def check_length_units(radius_m: float, where: str, read_as: str = "m") -> None:
    """Refuse a radius outside ~1e-7..1e-5 m, naming the unit the file's lengths most likely are in.

    A LAMMPS or ASE file carries its lengths in its own units; a radius of 500 read as metres is 500 nm
    (or 500 um) given without its unit, not a 500 m sphere.
    """
    lo, hi = RADIUS_RANGE_M
    if lo <= radius_m <= hi:
        return
    raw = radius_m / UNITS.get(read_as.lower(), 1.0)
    fits = sorted((abs(math.log10(raw * f / 1e-6)), name, key) for name, key, f in _GUESS if lo <= raw * f <= hi)
    hint = (f": the lengths look like {fits[0][1]} given as {read_as}; state the unit, e.g. "
            f"'units={fits[0][2]}:FILE'" if fits else "")
    raise AggregateError(f"{where}: radius {radius_m:.6g} m (lengths read as {read_as}) is outside "
                         f"{lo:g}..{hi:g} m{hint}")


def _floats(fields, where: str) -> list:
    try:
        return [float(f) for f in fields]
    except ValueError:
        raise AggregateError(f"{where}: non-numeric value in {' '.join(fields)!r}") from None


def _pick(frames: list, opts: dict, where: str):
    if "frame" not in opts:
        if len(frames) > 1:
            raise AggregateError(f"{where}: {len(frames)} frames; choose one with frame=N or frame=last "
                                 f"(e.g. 'dump,frame=last:FILE')")
        return frames[0], 0
    text = opts["frame"].lower()
    try:
        k = -1 if text == "last" else int(text)
    except ValueError:
        raise AggregateError(f"{where}: frame must be an integer or last, got {opts['frame']!r}") from None
    if not -len(frames) <= k < len(frames):
        raise AggregateError(f"{where}: frame {k} does not exist ({len(frames)} frame(s))")
    return frames[k], k % len(frames)


# -- LAMMPS data --------------------------------------------------------------------------------
#: atom_style -> (number of columns, index of x, index of diameter or None)
_STYLES = {"sphere": (7, 4, 2), "granular": (7, 4, 2), "atomic": (5, 2, None), "charge": (6, 3, None),
           "bond": (6, 3, None), "angle": (6, 3, None), "molecular": (6, 3, None), "full": (7, 4, None)}
_SECTIONS = ("Atoms", "Velocities", "Masses", "Bonds", "Angles", "Dihedrals", "Impropers", "Ellipsoids",
             "Lines", "Triangles", "Bodies", "Pair Coeffs", "PairIJ Coeffs", "Bond Coeffs", "Angle Coeffs")


def _read_data(path: str, lines: list, opts: dict):
    stated = [m.group(1) for ln in lines[:1] + [ln for ln in lines if ln.lstrip().startswith("#")]
              for m in re.finditer(r"\bunits\s*=?\s*([A-Za-z]+)", ln) if m.group(1).lower() in UNITS]
    units = opts.get("units") or (stated[0] if stated else "si")      # the title (write_data: units = si)
    n_atoms, style, rows, section = None, None, [], None
    for lineno, raw in enumerate(lines[1:], start=2):
        line, _, comment = raw.partition("#")
        line = line.strip()
        if not line:
            continue
        if line in _SECTIONS:
            section = line
            if section == "Atoms" and comment.strip():
                style = comment.strip().split()[0].lower()
            continue
        if section is None:
            m = re.fullmatch(r"(\d+)\s+atoms", line)
            n_atoms = int(m.group(1)) if m else n_atoms
        elif section == "Atoms":
            rows.append((lineno, line.split()))
    where = f"{path}"
    if n_atoms is None or not rows:
        raise AggregateError(f"{where}: not a LAMMPS data file with atoms (need 'N atoms' and an Atoms section)")
    if len(rows) != n_atoms:
        raise AggregateError(f"{where}: header says {n_atoms} atoms, the Atoms section has {len(rows)}")
    ncol = len(rows[0][1])
    if style is None:
        style = next((s for s, (n, _, d) in _STYLES.items() if ncol in (n, n + 3) and (d is not None) == ("radius" not in opts)), None)
    if style not in _STYLES:
        raise AggregateError(f"{where}: Atoms section of {ncol} columns, atom_style {style!r}: readable styles are "
                             f"{', '.join(_STYLES)} (sphere: id type diameter density x y z)")
    n, ix, idia = _STYLES[style]
    data = []
    for lineno, f in rows:
        if len(f) not in (n, n + 3):
            raise AggregateError(f"{where}:{lineno}: atom_style {style} needs {n} columns (or {n + 3} with image "
                                 f"flags), got {len(f)}")
        data.append(_floats(f[:n], f"{where}:{lineno}"))
    data = np.array(data)
    order = np.argsort(data[:, 0], kind="stable")
    data = data[order]
    if idia is None and "radius" not in opts:
        raise AggregateError(f"{where}: atom_style {style} has no diameter; give radius= (m), e.g. "
                             f"'data,radius=5e-7:FILE', or write atom_style sphere")
    radii = data[:, idia] / 2.0 if idia is not None else None
    meta = next((m.group(1) for m in (re.match(r"#\s*metadata\s*:\s*(\{.*\})\s*$", ln.strip()) for ln in lines)
                 if m), None)
    try:
        meta = json.loads(meta) if meta else {}
    except json.JSONDecodeError:
        meta = {}
    return data[:, ix:ix + 3], radii, units, dict(meta if isinstance(meta, dict) else {}, atom_style=style)


# -- LAMMPS / LIGGGHTS text dump ------------------------------------------------------------------
def _dump_frames(path: str, lines: list) -> list:
    frames, i, cur = [], 0, None
    while i < len(lines):
        line = lines[i].strip()
        if not line.startswith("ITEM:"):
            if line:
                raise AggregateError(f"{path}:{i + 1}: expected an 'ITEM:' line, got {line[:60]!r}")
            i += 1
            continue
        item = line[5:].strip()
        if item.startswith("TIMESTEP"):
            cur = {"timestep": lines[i + 1].strip() if i + 1 < len(lines) else "?", "box": []}
            frames.append(cur)
            i += 2
        elif cur is None:
            raise AggregateError(f"{path}:{i + 1}: a dump frame starts with ITEM: TIMESTEP")
        elif item.startswith("NUMBER OF ATOMS"):
            cur["n"] = int(_floats(lines[i + 1].split()[:1], f"{path}:{i + 2}")[0])
            i += 2
        elif item.startswith("BOX BOUNDS"):
            cur["box"] = [_floats(lines[i + k].split()[:2], f"{path}:{i + k + 1}") for k in (1, 2, 3)]
            i += 4
        elif item.startswith("ATOMS"):
            n = cur.get("n")
            if n is None:
                raise AggregateError(f"{path}:{i + 1}: ITEM: ATOMS before ITEM: NUMBER OF ATOMS")
            cur["columns"], cur["first"] = item.split()[1:], i + 2
            cur["rows"] = [ln.split() for ln in lines[i + 1:i + 1 + n]]
            i += 1 + n
        else:                                   # TIME, UNITS, and whatever a newer LAMMPS adds: one value line
            cur[item.lower()] = lines[i + 1].strip() if i + 1 < len(lines) else ""
            i += 2
    if not frames:
        raise AggregateError(f"{path}: no dump frame (ITEM: TIMESTEP)")
    return frames


def _read_dump(path: str, lines: list, opts: dict):
    frames = _dump_frames(path, lines)
    fr, k = _pick(frames, opts, path)
    where = f"{path} (frame {k}, timestep {fr['timestep']})"
    cols = [c.lower() for c in fr.get("columns", [])]
    if "rows" not in fr:
        raise AggregateError(f"{where}: no ITEM: ATOMS section")
    pos = next((p for p in (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
                if all(c in cols for c in p)), None)
    rad = next((c for c in ("radius", "diameter") if c in cols), None)
    if pos is None or (rad is None and "radius" not in opts):
        raise AggregateError(f"{where}: columns {' '.join(cols)} lack " + ("x y z" if pos is None else "radius") +
                             " (need x y z (or xu, xs) and radius or diameter; or give radius=)")
    if len(fr["rows"]) != fr["n"] or any(len(r) != len(cols) for r in fr["rows"]):
        raise AggregateError(f"{where}: expected {fr['n']} rows of {len(cols)} columns after ITEM: ATOMS")
    data = np.array([_floats(r, f"{path}:{fr['first'] + m}") for m, r in enumerate(fr["rows"])])
    if "id" in cols:
        data = data[np.argsort(data[:, cols.index("id")], kind="stable")]
    x = data[:, [cols.index(c) for c in pos]]
    if pos[0].startswith("xs"):
        if len(fr["box"]) != 3:
            raise AggregateError(f"{where}: scaled coordinates {pos[0]} need ITEM: BOX BOUNDS")
        lo, hi = np.array(fr["box"])[:, 0], np.array(fr["box"])[:, 1]
        x = lo + x * (hi - lo)
    radii = None if rad is None else data[:, cols.index(rad)] * (0.5 if rad == "diameter" else 1.0)
    return x, radii, opts.get("units") or fr.get("units", "si"), {"timestep": fr["timestep"], "frame": k}


# -- extended XYZ -------------------------------------------------------------------------------
def _read_extxyz(path: str, lines: list, opts: dict):
    try:
        from ase.io import read
    except ImportError:
        raise AggregateError(f"{path}: reading extended XYZ needs ASE (Debian's python3-ase: make setup)") from None
    try:
        frames = read(path, index=":", format="extxyz")
    except Exception as exc:                    # ASE raises many types on a malformed file
        raise AggregateError(f"{path}: not readable as extended XYZ: {' '.join(str(exc).split())[:200]}") from None
    atoms, k = _pick(frames, opts, path)
    arrays = {name.lower(): v for name, v in atoms.arrays.items()}
    rad = next((c for c in ("radius", "radii", "diameter") if c in arrays), None)
    if rad is None and "radius" not in opts:
        raise AggregateError(f"{path}: no radius column (Properties have {', '.join(atoms.arrays)}; need radius, "
                             f"radii or diameter, or give radius=)")
    radii = None if rad is None else np.asarray(arrays[rad], dtype=float).reshape(-1) * (0.5 if rad == "diameter" else 1)
    units = opts.get("units") or atoms.info.get("units", "m")
    meta = {key: (v.item() if isinstance(v, np.generic) else v) for key, v in atoms.info.items()
            if isinstance(v, (str, int, float, bool, np.generic)) and key != "units"}
    return atoms.get_positions(), radii, str(units), dict(meta, frame=k)


def is_builtin(spec: str) -> bool:
    """Whether ``spec`` names a builtin aggregate (monomer, doublet, tetrahedron, rod:N)."""
    k = spec.strip().lower()
    return k in ("monomer", "doublet", "tetrahedron") or k.startswith("rod:")


def resolve_aggregate(spec: str, radius: float | None = None,
                      overlap_tol: float = DEFAULT_OVERLAP_TOL) -> Aggregate:
    """Builtin name (needs ``radius``) or an aggregate file of any of :data:`FORMATS` (:func:`load_any`).

    Builtin names take precedence over file names.  For a file, if
    ``radius`` is given it must match the file's radius (rel. 1e-6), else
    :class:`AggregateError`.  Files are returned as stored (not recentred).
    """
    if not isinstance(spec, (str, os.PathLike)):
        raise AggregateError(f"aggregate spec must be a string or path, got {type(spec).__name__}")
    s = os.fspath(spec)
    if is_builtin(s):
        if radius is None:
            raise AggregateError(f"builtin {s!r} needs a radius")
        return builtin_aggregate(s, radius)
    path = parse_spec(s)[0]
    if not os.path.exists(path):
        raise AggregateError(
            f"{s!r} is neither a builtin ({', '.join(BUILTIN_NAMES)}) nor an existing file")
    agg = load_any(s, overlap_tol=overlap_tol)
    if radius is not None and abs(agg.radius - float(radius)) > RADIUS_REL_TOL * float(radius):
        raise AggregateError(f"{path}: file radius {agg.radius!r} m differs from requested {radius!r} m")
    return agg


_READERS = {"lammps-data": _read_data, "lammps-dump": _read_dump, "extxyz": _read_extxyz}


def load_any(spec: str, overlap_tol: float = DEFAULT_OVERLAP_TOL,
             contact_tol: float = DEFAULT_CONTACT_TOL) -> Aggregate:
    """Read and validate an aggregate in any of :data:`FORMATS` (the selection in the module docstring).

    Lengths are converted to m from the file's units (stated in the file or by ``units=``); the radius
    is checked by :func:`check_length_units`, then as the project's CSV (``geometry.validate_aggregate``).
    Raises :class:`AggregateError` (the message names the file).  Centres as stored (not recentred).
    """
    path, fmt, opts = parse_spec(spec)
    try:
        with open(path, encoding="utf-8-sig") as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise AggregateError(f"cannot read aggregate file {path!r}: {exc}") from None
    fmt = fmt or detect_format(path, lines)
    if fmt == "csv":
        if opts:
            raise AggregateError(f"{spec!r}: the project's CSV takes no options (got {', '.join(opts)})")
        return load_aggregate(path, overlap_tol, contact_tol)
    if fmt == "lammps-data" and "frame" in opts:
        raise AggregateError(f"{spec!r}: a LAMMPS data file has one configuration; frame= is for dumps and "
                             f"extended XYZ")
    x, radii, units, meta = _READERS[fmt](path, lines, opts)
    scale = _unit(units, path)
    if "radius" in opts:
        if radii is not None:
            raise AggregateError(f"{path}: radius= given but the file has a radius column")
        radii = np.full(len(x), _floats([opts["radius"]], f"{spec!r}: radius=")[0] / scale)
    radii = np.asarray(radii, dtype=float) * scale
    check_length_units(float(np.median(radii)), path, str(units))
    try:
        P, a = validate_aggregate(np.asarray(x, dtype=float) * scale, radii, overlap_tol, contact_tol)
    except AggregateError as exc:
        raise AggregateError(f"{path}: {exc}") from None
    return Aggregate(P, a, dict(meta, source=os.path.basename(path), format=fmt, units=str(units)))


# -- writers ----------------------------------------------------------------------------------------
def format_of_output(spec: str, what: str = "output") -> tuple:
    """(path, format) of an output ``[FORMAT:]PATH`` (the format from the extension)."""
    path, fmt, opts = parse_spec(spec)
    if opts:
        raise AggregateError(f"{what} {spec!r}: options ({', '.join(opts)}) are for reading")
    fmt = fmt or _by_extension(path)
    if fmt is None:
        exts = ", ".join(f"{e} {n}" for n, (_, es) in FORMATS.items() for e in es[:1])
        raise AggregateError(f"{what} {path!r}: unknown extension (use {exts}, or FORMAT:PATH)")
    return path, fmt


def _g(v) -> str:
    return f"{v:.17g}"


def _comment(meta: Mapping) -> str:
    return json.dumps(dict(meta), sort_keys=True, default=str)


def lammps_data_text(agg: Aggregate, density: float, meta: Mapping | None = None) -> str:
    """A LAMMPS data file (atom_style sphere, units si) of ``agg``: one atom type, molecule-free,
    a box of the spheres' extent; ``meta`` as a ``# metadata:`` comment (LAMMPS skips comments)."""
    P, d = np.asarray(agg.centres), 2.0 * agg.radius
    lo, hi = P.min(axis=0) - 2 * agg.radius, P.max(axis=0) + 2 * agg.radius
    out = [f"LAMMPS data file: aggregate of {agg.n} equal spheres, atom_style sphere, units = si (m, kg/m^3)\n",
           f"# metadata: {_comment(dict(agg.metadata, **(meta or {})))}\n",
           "# read in LAMMPS/LIGGGHTS with: units si; atom_style sphere; read_data FILE\n\n",
           f"{agg.n} atoms\n1 atom types\n\n"]
    out += [f"{_g(lo[k])} {_g(hi[k])} {c}lo {c}hi\n" for k, c in enumerate("xyz")]
    out.append("\nAtoms # sphere\n\n")
    out += [f"{i + 1} 1 {_g(d)} {_g(density)} {_g(p[0])} {_g(p[1])} {_g(p[2])}\n" for i, p in enumerate(P)]
    return "".join(out)


def dump_frame_text(timestep: int, time_s: float, x, radius: float, body) -> str:
    """One LAMMPS text-dump frame (units si; ITEM: TIME in s): ``id type mol x y z radius``, ``type`` and
    ``mol`` the sphere's aggregate (1, 2, ...); the box is the spheres' extent (f f f: not periodic)."""
    P = np.asarray(x, dtype=float)
    body = np.asarray(body, dtype=int)
    lo, hi = P.min(axis=0) - radius, P.max(axis=0) + radius
    out = [f"ITEM: TIMESTEP\n{int(timestep)}\nITEM: TIME\n{_g(time_s)}\nITEM: UNITS\nsi\n"
           f"ITEM: NUMBER OF ATOMS\n{len(P)}\nITEM: BOX BOUNDS ff ff ff\n"]
    out += [f"{_g(lo[k])} {_g(hi[k])}\n" for k in range(3)]
    out.append("ITEM: ATOMS id type mol x y z radius\n")
    r = _g(radius)
    out += [f"{i + 1} {b} {b} {_g(p[0])} {_g(p[1])} {_g(p[2])} {r}\n" for i, (p, b) in enumerate(zip(P, body))]
    return "".join(out)


def _info_value(v) -> str:
    if isinstance(v, bool):
        return "T" if v else "F"
    if isinstance(v, (int, float, np.integer, np.floating)):
        return _g(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    text = str(v).replace("\\", "/").replace('"', "'")
    return f'"{text}"'


def extxyz_frame_text(x, radius: float, body, info: Mapping | None = None) -> str:
    """One extended-XYZ frame: species X, ``pos`` and ``radius`` in m, ``body`` (the sphere's aggregate,
    1, 2, ...); ``info`` (scalars) and ``units="m"`` on the comment line."""
    P = np.asarray(x, dtype=float)
    pairs = dict(info or {}, units="m")
    comment = " ".join(['Properties=species:S:1:pos:R:3:radius:R:1:body:I:1 pbc="F F F"'] +
                       [f"{k}={_info_value(v)}" for k, v in pairs.items() if re.fullmatch(r"[A-Za-z_]\w*", k)])
    r = _g(radius)
    rows = [f"X {_g(p[0])} {_g(p[1])} {_g(p[2])} {r} {int(b)}\n" for p, b in zip(P, body)]
    return f"{len(P)}\n{comment}\n" + "".join(rows)


def save_any(spec: str, agg: Aggregate, density: float = 1000.0, meta: Mapping | None = None) -> str:
    """Write ``agg`` as ``[FORMAT:]PATH`` (format from the extension); returns the format.  ``meta``: the
    conversion's parameters, in the file's comment (and in the sidecar the caller writes)."""
    path, fmt = format_of_output(spec)
    body = np.ones(agg.n, dtype=int)
    if fmt == "csv":
        save_aggregate(path, agg, metadata=dict(agg.metadata, **(meta or {})))
    elif fmt == "lammps-data":
        atomic_write_text(path, lammps_data_text(agg, density, meta))
    elif fmt == "lammps-dump":
        atomic_write_text(path, dump_frame_text(0, 0.0, agg.centres, agg.radius, body))
    else:
        info = {k: v for k, v in dict(agg.metadata, **(meta or {})).items() if not isinstance(v, (dict, list))}
        atomic_write_text(path, extxyz_frame_text(agg.centres, agg.radius, body, info))
    return fmt
