"""A run's trajectory for OVITO, ASE and LAMMPS tools: a LAMMPS text dump or extended XYZ (``--dump FILE``).

Frames at a fixed strain interval (``every_strain``: times t_k = k every_strain / rate, from the start),
placed inside the run's adaptive steps from the step's dense output (rk schemes:
``engines.dynamics.rk.positions_at``; steps without one: the step's own constant velocities, the motion
YADE applies), and the run's last state as a last frame when it falls between two.  Each frame: every
sphere's centre (m) and radius (m) and the aggregate it belongs to (1, 2, ...: the dump's ``type`` and
``mol`` columns, extended XYZ's ``body``); texts from ``engines.aggregates.formats`` (17 significant
digits, units SI stated in each frame).  ``ITEM: TIMESTEP`` is the frame number (the steps are
adaptive), ``ITEM: TIME`` the time in s; extended XYZ's comment line has ``frame``, ``time_s``,
``strain`` and the run's scalar parameters.  The file is written at the end of the run (atomically)
with a JSON sidecar: the run's parameters, the frames' times, strains and the step each lies in.

Reads the scene and the engine, not ``yade`` itself (importable without it); the runs of
``engines.yade.runs`` drive it, the scripts' options are :func:`add_dump_options`.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..aggregates.formats import dump_frame_text, extxyz_frame_text, format_of_output
from ..dynamics.rk import positions_at
from ..errors import AggregateError, InputError
from ..outputs import atomic_write_text, write_sidecar

__all__ = ["DumpOptions", "TrajectoryDump", "trajectory_dump", "add_dump_options", "dump_from_args",
           "DEFAULT_EVERY_STRAIN"]

DEFAULT_EVERY_STRAIN = 0.1
_KINDS = ("lammps-dump", "extxyz")


@dataclass(frozen=True)
class DumpOptions:
    """path: the file (``[FORMAT:]PATH``; format from the extension: .dump/.lammpstrj a LAMMPS text dump,
    .xyz/.extxyz extended XYZ); every_strain: strain between frames (> 0); meta: the run's parameters
    (the sidecar, and extended XYZ's comment line)."""

    path: str
    every_strain: float = DEFAULT_EVERY_STRAIN
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.every_strain, (int, float)) and math.isfinite(self.every_strain)
                and self.every_strain > 0):
            raise ValueError(f"dump every_strain must be finite and > 0, got {self.every_strain!r}")
        try:
            _, kind = format_of_output(self.path, "--dump")
        except AggregateError as exc:
            raise ValueError(str(exc)) from None
        if kind not in _KINDS:
            raise ValueError(f"--dump {self.path!r}: a trajectory is a LAMMPS dump (.dump, .lammpstrj) or "
                             f"extended XYZ (.xyz, .extxyz), not {kind}")

    @property
    def file(self) -> str:
        return format_of_output(self.path)[0]

    @property
    def kind(self) -> str:
        return format_of_output(self.path)[1]


class TrajectoryDump:
    """Frames of a run: built after the scene (the start is frame 0), ``step()`` after each YADE step,
    ``close(**extra)`` at the end.  scene: ``engines.yade.scene.Scene``; engine: its StokesianEngine;
    labels (N,): the aggregate (1, 2, ...) of each sphere in the scene's order; rate: shear rate (1/s)."""

    def __init__(self, options: DumpOptions, scene, engine, labels, radius: float, rate: float):
        self.options, self.scene, self.engine = options, scene, engine
        self.labels = np.asarray(labels, dtype=int)
        self.radius, self.rate = float(radius), float(rate)
        self.period = options.every_strain / self.rate
        self.texts: list = []
        self.frames: list = []              # (time s, strain, steps completed before it)
        self.t = 0.0
        self._read(None)
        self._frame(0.0, self._x)

    def _read(self, last) -> None:
        sc = self.scene
        self._x = sc.positions()
        self._R = sc.orientations() if self.engine.system.uses_orientations else None
        self._before = last                 # the step before the next one (the flexible contact state)

    def _frame(self, t: float, x) -> None:
        k = len(self.frames)
        strain = t * self.rate
        if self.options.kind == "lammps-dump":
            self.texts.append(dump_frame_text(k, t, x, self.radius, self.labels))
        else:
            info = {key: v for key, v in self.options.meta.items() if isinstance(v, (str, int, float, bool))}
            info.update(frame=k, time_s=t, strain=strain, shear_rate=self.rate, radius_m=self.radius)
            self.texts.append(extxyz_frame_text(x, self.radius, self.labels, info))
        self.frames.append((t, strain, self.engine.steps - (t < self.t)))

    def step(self) -> None:
        """After a YADE step: the frames whose times fall inside it, from its dense output."""
        eng = self.engine
        step, system = eng.last, eng.system
        state = system.observe(self._x, self._R, self._before)
        t0, t1 = self.t, self.t + step.dt
        self.t = t1
        k = len(self.frames)
        while k * self.period <= t1 * (1 + 1e-12):
            tau = min(max(k * self.period - t0, 0.0), step.dt)
            if step.dense is not None:
                pos = positions_at(step, system, state, tau)
            else:
                pos = system.move(state, step.start, step.U, step.Om, max(tau, 1e-300))
            self._frame(k * self.period, getattr(pos, "x", pos))
            k += 1
        self._read(step)

    def close(self, **extra) -> str:
        """The last state (a frame when it falls between two), the file and its sidecar; returns the file."""
        if self.frames[-1][0] < self.t * (1 - 1e-12):
            self._frame(self.t, self._x)
        path = self.options.file
        atomic_write_text(path, "".join(self.texts))
        t, s, n = (list(v) for v in zip(*self.frames))
        write_sidecar(path, dict(self.options.meta, **extra, dump_format=self.options.kind,
                                 dump_every_strain=self.options.every_strain, dump_frames=len(self.frames),
                                 frame_time_s=t, frame_strain=s, frame_steps_before=n,
                                 dump_units="si: m, s; TIMESTEP is the frame number, TIME the time in s",
                                 dump_columns="id type mol x y z radius (type = mol = the aggregate, 1, 2, ...)"
                                 if self.options.kind == "lammps-dump" else
                                 "species pos radius body (body = the aggregate, 1, 2, ...)"))
        return path


class _NoDump:
    def step(self) -> None:
        pass

    def close(self, **extra) -> None:
        return None


def trajectory_dump(options: Optional[DumpOptions], scene, engine, labels, radius: float, rate: float):
    """:class:`TrajectoryDump` of the scene for ``options``, or (None) an object that records nothing."""
    return _NoDump() if options is None else TrajectoryDump(options, scene, engine, labels, radius, rate)


def add_dump_options(p) -> None:
    """``--dump FILE`` and ``--dump-every-strain X`` (a script's options)."""
    g = p.add_argument_group("trajectory for OVITO / ASE / LAMMPS tools (engines.yade.dump; docs/interop.md)")
    g.add_argument("--dump", default=None, metavar="FILE",
                   help="every sphere's centre, radius and aggregate at a fixed strain interval: FILE.dump or "
                        ".lammpstrj a LAMMPS text dump, FILE.xyz or .extxyz extended XYZ (units SI; + JSON sidecar)")
    g.add_argument("--dump-every-strain", type=float, default=DEFAULT_EVERY_STRAIN, metavar="X",
                   help=f"strain between frames (default: {DEFAULT_EVERY_STRAIN})")


def dump_from_args(args, meta: dict) -> Optional[DumpOptions]:
    """The DumpOptions of :func:`add_dump_options` (None without ``--dump``); InputError for a bad interval,
    an unknown extension or a file that cannot be written."""
    from ..outputs import check_writable

    if args.dump is None:
        if args.dump_every_strain != DEFAULT_EVERY_STRAIN:
            raise InputError("--dump-every-strain needs --dump FILE")
        return None
    try:
        opts = DumpOptions(args.dump, args.dump_every_strain, meta)
    except ValueError as exc:
        raise InputError(str(exc).replace("dump every_strain", "--dump-every-strain")) from None
    check_writable(opts.file, "--dump")
    if os.path.abspath(opts.file) in {os.path.abspath(p) for p in (getattr(args, "out", None),
                                                                     getattr(args, "trajectory", None)) if p}:
        raise InputError(f"--dump names the same file as another output: {opts.file!r}")
    return opts
