"""VTK frames of a run for ParaView, in YADE's own convention (its VTKRecorder).

YADE's ``VTKRecorder`` works in this build (docs/yade.md): called directly (not placed in
``O.engines``) it writes the current scene's spheres to ``<prefix>-spheres.<iter>.vtu``
(UnstructuredGrid, one vertex per sphere: point data ``radii`` (m), ``id`` (YADE body id),
``clumpId`` (the clump of a rigid aggregate's member, -1 for a lone sphere); Points in m,
written by YADE as Float32).  :class:`VtkFrames` calls it every ``every`` steps of a run and
at its end, and writes ``<prefix>.pvd``, the time index ParaView opens (one DataSet per frame,
timestep = simulation time in s), with a JSON sidecar.  Frames are ASCII (readable by a plain XML
parser; tests/test_vtk.py has one).

At a fixed time interval instead (``VtkOptions.interval_s``; shear_single.py's
``--vtk-every-strain``: an animation of a Jeffery orbit that does not jump with the adaptive
step): a frame at every t = k interval_s, k = 0, 1, ..., that the run reaches, the spheres where the
step that holds t puts them: its dense output (rk schemes: engines.dynamics.rk.positions_at) or, for
the other schemes, the step's own constant velocities (what YADE's NewtonIntegrator does over the
step).  YADE's recorder writes only the scene as it is, so these frames are written here, in its
format (:func:`write_vtu`: the same point data radii, id, clumpId; Points as Float64), named
``<prefix>-strain.<k>.vtu``; no extra frame at the end (the spacing stays uniform).
"""
from __future__ import annotations

import os
import math
from dataclasses import dataclass, field
from typing import Optional
from xml.sax.saxutils import quoteattr

import numpy as np

from yade import O
from yade.wrapper import VTKRecorder

from ..dynamics.rk import positions_at
from ..outputs import atomic_write_text, write_sidecar

__all__ = ["VtkOptions", "VtkFrames", "vtk_frames", "write_vtu", "positions_in_step"]


@dataclass(frozen=True)
class VtkOptions:
    """Where and how often: folder (created), every (a frame each ``every`` steps, >= 1), prefix of the
    files, meta (recorded in the .pvd's sidecar: the caller's parameters); interval_s: instead of
    ``every``, a frame every interval_s seconds of simulated time (s, > 0; see the module doc)."""

    folder: str
    every: int = 1
    prefix: str = "frame"
    meta: dict = field(default_factory=dict, compare=False)
    interval_s: Optional[float] = None

    def __post_init__(self) -> None:
        if not (isinstance(self.every, int) and not isinstance(self.every, bool) and self.every >= 1):
            raise ValueError(f"VtkOptions.every must be an integer >= 1, got {self.every!r}")
        if self.interval_s is not None:
            if not (isinstance(self.interval_s, (int, float)) and math.isfinite(self.interval_s)
                    and self.interval_s > 0):
                raise ValueError(f"VtkOptions.interval_s must be finite and > 0, got {self.interval_s!r}")
            if self.every != 1:
                raise ValueError("VtkOptions: give every (steps) or interval_s (time), not both")
        if not self.prefix or os.sep in self.prefix:
            raise ValueError(f"VtkOptions.prefix must be a plain file-name prefix, got {self.prefix!r}")


def write_vtu(path: str, points, radii, ids, clump_ids) -> None:
    """One frame in YADE VTKRecorder's layout (ASCII UnstructuredGrid, one vertex cell per sphere, point
    data radii (m), id, clumpId; Points (N, 3) in m, Float64), written atomically."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    n = len(pts)

    def arr(name, typ, values, comps=""):
        text = " ".join(repr(float(v)) if typ == "Float64" else str(int(v)) for v in np.ravel(values))
        return f'        <DataArray type="{typ}" Name="{name}"{comps} format="ascii">\n          {text}\n        </DataArray>\n'
    body = ("<PointData>\n" + arr("radii", "Float64", radii) + arr("id", "Float64", ids)
            + arr("clumpId", "Float64", clump_ids) + "      </PointData>\n      <CellData>\n      </CellData>\n"
            "      <Points>\n" + arr("Points", "Float64", pts, ' NumberOfComponents="3"') + "      </Points>\n"
            "      <Cells>\n" + arr("connectivity", "Int64", range(n)) + arr("offsets", "Int64", range(1, n + 1))
            + arr("types", "UInt8", [1] * n) + "      </Cells>\n")
    atomic_write_text(path, '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" '
                            'byte_order="LittleEndian">\n  <UnstructuredGrid>\n'
                            f'    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n      {body}'
                            "    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n")


def positions_in_step(system, state, step, tau: float) -> np.ndarray:
    """Sphere centres (N, 3) at ``tau`` (s) into the accepted ``step`` taken from ``state``: its dense
    output (rk schemes), else its constant velocities (what YADE moves the scene by over the step)."""
    if step.dense is not None:
        moved = positions_at(step, system, state, tau)
    else:
        moved = system.move(state, step.start, step.U, step.Om, tau)
    return np.asarray(getattr(moved, "x", moved), dtype=float)


class VtkFrames:
    """Frames of the current YADE scene (build the scene first): the start at once, ``step(n)`` after
    each step, ``close(**extra)`` at the end (a last frame, the .pvd and its sidecar).  With
    ``options.interval_s`` (the scene's ``scene`` needed: engines.yade.scene.Scene): ``mark(engine)``
    before each step, ``step(n, mark)`` after it writes the frames at the interval that the step
    covered (module doc), none after ``end_s`` (s: the run's nominal end; None: no limit)."""

    def __init__(self, options: VtkOptions, scene=None, end_s: Optional[float] = None):
        self.options = options
        os.makedirs(options.folder, exist_ok=True)
        self._base = os.path.join(options.folder, options.prefix)
        self.frames: list = []           # (time s, file name relative to the folder)
        if options.interval_s is None:
            self._rec = VTKRecorder(fileName=self._base + "-", recorders=["spheres", "ids", "clumpId"], ascii=True)
            self.record()
            return
        if scene is None:
            raise ValueError("VtkFrames: frames at a time interval need the run's scene")
        self.scene = scene
        ids = list(scene.sphere_ids)
        self._ids = np.asarray(ids, dtype=float)
        self._clumps = np.asarray([O.bodies[i].clumpId for i in ids], dtype=float)
        self._t0 = float(O.time)
        self._end = math.inf if end_s is None else float(end_s)
        self._write(0, scene.positions())

    def _write(self, k: int, x) -> None:
        name = f"{self.options.prefix}-strain.{k}.vtu"
        write_vtu(os.path.join(self.options.folder, name), x, np.full(len(x), self.scene.radius), self._ids,
                  self._clumps)
        self.frames.append((self._t0 + k * self.options.interval_s, name))

    def mark(self, engine):
        """Before a step (interval mode): (start time, the state the step starts from, engine); else None."""
        if self.options.interval_s is None:
            return None
        system = engine.system
        x = self.scene.positions()
        R = self.scene.orientations() if system.uses_orientations else None
        return float(O.time), system.observe(x, R, engine.last), engine

    def record(self) -> None:
        """One frame of the scene as it is now (a frame at the same YADE iteration is written once)."""
        name = f"{self.options.prefix}-spheres.{O.iter}.vtu"
        if self.frames and self.frames[-1][1] == name:
            return
        self._rec()
        self.frames.append((float(O.time), name))

    def step(self, steps: int, mark=None) -> None:
        """After the run's step number ``steps`` (the first frame is the start, before any step); in
        interval mode with ``mark`` (:meth:`mark`, taken before the step) the frames inside the step."""
        if mark is None:
            if self.options.interval_s is None and steps % self.options.every == 0:
                self.record()
            return
        t_start, state, engine = mark
        step, dt = engine.last, self.options.interval_s
        t_end = min(t_start + step.dt, self._end)
        k = len(self.frames)
        while self._t0 + k * dt <= t_end + 1e-9 * dt:
            tau = min(max(self._t0 + k * dt - t_start, 0.0), step.dt)
            self._write(k, positions_in_step(engine.system, state, step, tau))
            k += 1

    def close(self, **extra) -> str:
        """A last frame (not in interval mode), ``<prefix>.pvd`` listing every frame with its time, and
        its sidecar (the options' meta and ``extra``); returns the .pvd."""
        if self.options.interval_s is None:
            self.record()
        rows = "\n".join(f'    <DataSet timestep="{t:.17g}" group="" part="0" file={quoteattr(f)}/>'
                         for t, f in self.frames)
        pvd = self._base + ".pvd"
        atomic_write_text(pvd, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                               f'  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n')
        write_sidecar(pvd, dict(self.options.meta, **extra, vtk_every=self.options.every, vtk_frames=len(self.frames),
                                vtk_interval_s=self.options.interval_s,
                                vtk_convention="YADE VTKRecorder spheres: radii, id, clumpId; Points in m"))
        return pvd


class _NoFrames:
    def mark(self, engine) -> None:
        return None

    def step(self, steps: int, mark=None) -> None:
        pass

    def close(self, **extra) -> None:
        return None


def vtk_frames(options, scene=None, end_s: Optional[float] = None):
    """:class:`VtkFrames` of the current scene (``scene``, ``end_s``: for frames at a time interval) for
    ``options``, or (None) an object that records nothing."""
    return _NoFrames() if options is None else VtkFrames(options, scene, end_s)
