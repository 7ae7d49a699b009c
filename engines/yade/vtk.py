"""VTK frames of a run for ParaView, in YADE's own convention (its VTKRecorder).

YADE's ``VTKRecorder`` works in this build (docs/yade.md): called directly (not placed in
``O.engines``) it writes the current scene's spheres to ``<prefix>-spheres.<iter>.vtu``
(UnstructuredGrid, one vertex per sphere: point data ``radii`` (m), ``id`` (YADE body id),
``clumpId`` (the clump of a rigid aggregate's member, -1 for a lone sphere); Points in m,
written by YADE as Float32).  :class:`VtkFrames` calls it every ``every`` steps of a run and
at its end, and writes ``<prefix>.pvd``, the time index ParaView opens (one DataSet per frame,
timestep = simulation time in s), with a JSON sidecar.  Frames are ASCII (readable by a plain XML
parser; tests/test_vtk.py has one).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

from yade import O
from yade.wrapper import VTKRecorder

from ..outputs import atomic_write_text, write_sidecar

__all__ = ["VtkOptions", "VtkFrames", "vtk_frames"]


@dataclass(frozen=True)
class VtkOptions:
    """Where and how often: folder (created), every (a frame each ``every`` steps, >= 1), prefix of the
    files, meta (recorded in the .pvd's sidecar: the caller's parameters)."""

    folder: str
    every: int = 1
    prefix: str = "frame"
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.every, int) and not isinstance(self.every, bool) and self.every >= 1):
            raise ValueError(f"VtkOptions.every must be an integer >= 1, got {self.every!r}")
        if not self.prefix or os.sep in self.prefix:
            raise ValueError(f"VtkOptions.prefix must be a plain file-name prefix, got {self.prefix!r}")


class VtkFrames:
    """Frames of the current YADE scene (build the scene first): the start at once, ``step(n)`` after
    each step, ``close(**extra)`` at the end (a last frame, the .pvd and its sidecar)."""

    def __init__(self, options: VtkOptions):
        self.options = options
        os.makedirs(options.folder, exist_ok=True)
        self._base = os.path.join(options.folder, options.prefix)
        self._rec = VTKRecorder(fileName=self._base + "-", recorders=["spheres", "ids", "clumpId"], ascii=True)
        self.frames: list = []           # (time s, file name relative to the folder)
        self.record()

    def record(self) -> None:
        """One frame of the scene as it is now (a frame at the same YADE iteration is written once)."""
        name = f"{self.options.prefix}-spheres.{O.iter}.vtu"
        if self.frames and self.frames[-1][1] == name:
            return
        self._rec()
        self.frames.append((float(O.time), name))

    def step(self, steps: int) -> None:
        """After the run's step number ``steps`` (the first frame is the start, before any step)."""
        if steps % self.options.every == 0:
            self.record()

    def close(self, **extra) -> str:
        """A last frame, ``<prefix>.pvd`` listing every frame with its time, and its sidecar (the
        options' meta and ``extra``); returns the .pvd."""
        self.record()
        rows = "\n".join(f'    <DataSet timestep="{t:.17g}" group="" part="0" file={quoteattr(f)}/>'
                         for t, f in self.frames)
        pvd = self._base + ".pvd"
        atomic_write_text(pvd, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                               f'  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n')
        write_sidecar(pvd, dict(self.options.meta, **extra, vtk_every=self.options.every, vtk_frames=len(self.frames),
                                vtk_convention="YADE VTKRecorder spheres: radii, id, clumpId; Points in m"))
        return pvd


class _NoFrames:
    def step(self, steps: int) -> None:
        pass

    def close(self, **extra) -> None:
        return None


def vtk_frames(options):
    """:class:`VtkFrames` of the current scene for ``options``, or (None) an object that records nothing."""
    return _NoFrames() if options is None else VtkFrames(options)
