"""Rotation in shear (the paper's Figs 7-8): which aggregates, how long, run rigid and flexible.

Pure at import (the task function imports the YADE adapter in the worker, on first use).

* :data:`TARGETS`: the paper's two aggregates, a rod-like 12-sphere one (S.A. near 3.3) and a
  round 6-sphere one (S.A. near 1.5); :func:`pick_aggregate` takes from a library's summary.csv
  the aggregate of that size whose S.A. is nearest (a file given by the user overrides it);
* :class:`RotationScale`: how many Jeffery orbits each mode runs (``SCALES``: ``full`` three
  orbits in both modes; ``quick`` three rigid, 0.6 flexible: one half orbit), with a margin on the equivalent
  spheroid's period (the measured period may be longer);
* :func:`start_quaternion`: the start orientation, longest axis n1 in the shear plane at
  ``tilt`` from the flow direction (towards the way it turns: the first flip comes at once, so
  every orbit simulated is a complete one), shortest axis along the vorticity;
* :func:`rotation_tasks` / :func:`run_rotation_task`: one task per aggregate and mode, its
  time-series CSV (+ sidecar) written by the worker; a table whose sidecar records the same task
  is reused (a killed campaign resumes).

The analysis (period, aligned fraction, figures, rotation_summary.json) is postproc.rotation;
``yade_scripts/rotation.py`` runs both (``make rotation``).
"""
from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

__all__ = ["Target", "TARGETS", "RotationScale", "SCALES", "read_library", "pick_aggregate",
           "start_quaternion", "RotationTask", "rotation_tasks", "done", "run_rotation_task", "table_path",
           "equivalent_aspect_ratio"]


@dataclass(frozen=True)
class Target:
    """An aggregate the study wants: its label, size and shape anisotropy (eq 15)."""

    label: str
    n: int
    sa: float


TARGETS = (Target("rod-like", 12, 3.3), Target("round", 6, 1.5))


@dataclass(frozen=True)
class RotationScale:
    """How long each mode runs, in orbits of the equivalent spheroid (Jeffery: 2 pi (r + 1/r)).

    rigid_orbits, flexible_orbits: orbits simulated per mode (times ``margin``: the strain covers
    a period up to that much longer than the spheroid's); rigid_max_strain_step: the rigid
    steps' bound (strain units; the tables record every step, and the figures need the flips
    resolved); tilt_deg: the start angle of n1 to the flow direction.
    """

    name: str
    rigid_orbits: float
    flexible_orbits: float
    margin: float = 1.15
    rigid_max_strain_step: float = 0.1
    tilt_deg: float = 70.0

    def __post_init__(self) -> None:
        for f in ("rigid_orbits", "flexible_orbits", "margin", "rigid_max_strain_step"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"RotationScale.{f} must be finite and > 0, got {v}")
        if not (0.0 <= self.tilt_deg < 90.0):
            raise ValueError(f"RotationScale.tilt_deg must be in [0, 90), got {self.tilt_deg}")

    def orbits(self, mode: str) -> float:
        return self.rigid_orbits if mode == "rigid" else self.flexible_orbits

    def note(self) -> str:
        """What the scale leaves out, for the figures' titles ('' at full scale)."""
        if self.name == "full":
            return ""
        return f"{self.name}: rigid {self.rigid_orbits:g} orbits, flexible {self.flexible_orbits:g}"


SCALES = {
    "full": RotationScale("full", rigid_orbits=3.0, flexible_orbits=3.0),
    # the flexible runs cost about 9 s per unit strain on one core (bond springs bound the step):
    # 0.6 orbit (one complete half orbit from the start at 70 deg) keeps `make rotation
    # ROT_SCALE=quick` to a few minutes on 2 cores
    "quick": RotationScale("quick", rigid_orbits=3.0, flexible_orbits=0.6),
}


def read_library(folder: str) -> pd.DataFrame:
    """The library's summary.csv (columns file, n, sa, ...; files relative to ``folder``).
    ValueError naming what is missing."""
    path = os.path.join(folder, "summary.csv")
    if not os.path.isfile(path):
        raise ValueError(f"no aggregate library at {folder!r}: {path!r} does not exist "
                         f"(make aggregates, or pass the library folder)")
    df = pd.read_csv(path)
    missing = {"file", "n", "sa"} - set(df.columns)
    if missing:
        raise ValueError(f"{path!r} lacks the columns {sorted(missing)}")
    return df


def pick_aggregate(summary: pd.DataFrame, folder: str, target: Target) -> dict:
    """The aggregate of ``target.n`` spheres with S.A. nearest ``target.sa``: {label, file, n, sa}
    (file: the path, folder joined).  ValueError when the library has none of that size."""
    rows = summary[summary["n"] == target.n]
    if rows.empty:
        sizes = sorted(int(v) for v in summary["n"].unique())
        raise ValueError(f"the library {folder!r} has no {target.n}-sphere aggregate (sizes {sizes[:3]}..{sizes[-3:]}); "
                         f"give the {target.label} aggregate's file")
    best = rows.iloc[int(np.argmin(np.abs(rows["sa"].to_numpy(dtype=float) - target.sa)))]
    return {"label": target.label, "file": os.path.join(folder, str(best["file"])), "n": int(best["n"]),
            "sa": float(best["sa"])}


def equivalent_aspect_ratio(semi_axes) -> float:
    """a1 / sqrt(a2 a3) of the inertia-equivalent ellipsoid (postproc.rotation uses the same)."""
    a1, a2, a3 = (float(v) for v in semi_axes)
    return a1 / np.sqrt(a2 * a3)


def start_quaternion(principal_axes, tilt_deg: float) -> tuple:
    """Quaternion (x, y, z, w) that turns an aggregate (its principal axes: Morphology.principal_axes,
    columns for I1 >= I2 >= I3) so that the longest axis n1 (I3) lies in the shear plane at
    ``tilt_deg`` from the flow direction z, turned about the vorticity x the way the shear turns it
    (n1 = (0, -sin tilt, cos tilt)), and the shortest (I1) along x."""
    V = np.array(principal_axes, dtype=float)
    if np.linalg.det(V) < 0:
        V[:, 1] = -V[:, 1]
    # the target frame of (I1, I2, I3) axes is Rx(tilt) (x, y, z)
    R = Rotation.from_rotvec([np.radians(tilt_deg), 0.0, 0.0]).as_matrix() @ V.T
    return tuple(float(q) for q in Rotation.from_matrix(R).as_quat())


@dataclass(frozen=True)
class RotationTask:
    """One run: aggregate ``label`` (file) in ``mode`` for ``strain``, started at ``quat``; ``cfg``: RunConfig."""

    label: str
    file: str
    mode: str
    strain: float
    quat: tuple
    cfg: object
    out: str

    @property
    def key(self) -> str:
        return f"{self.label}:{self.mode}"

    def record(self) -> dict:
        """What determines the table (its sidecar's ``task``: a table is reused only if this matches)."""
        return {"label": self.label, "file": os.path.abspath(self.file), "mode": self.mode, "strain": self.strain,
                "quat": list(self.quat), "config": self.cfg.to_dict()}


def table_path(out_dir: str, label: str, mode: str) -> str:
    return os.path.join(out_dir, "tables", f"{label}_{mode}.csv")


def rotation_tasks(aggs: list, cfg, scale: RotationScale, out_dir: str, modes=("rigid", "flexible")) -> list:
    """One task per aggregate (dicts with label, file, aggregate: an engines.aggregates.Aggregate,
    morphology) and mode; the strain is orbits x margin x the equivalent spheroid's period."""
    tasks = []
    for a in aggs:
        m = a["morphology"]
        r = equivalent_aspect_ratio(m.semi_axes)
        quat = start_quaternion(m.principal_axes, scale.tilt_deg)
        for mode in modes:
            c = cfg
            if mode == "rigid" and cfg.control.max_strain_step > scale.rigid_max_strain_step:
                c = dataclasses.replace(cfg, control=dataclasses.replace(
                    cfg.control, max_strain_step=scale.rigid_max_strain_step))
            strain = scale.orbits(mode) * scale.margin * 2 * np.pi * (r + 1 / r)
            tasks.append(RotationTask(a["label"], a["file"], mode, float(round(strain, 6)), quat, c,
                                      table_path(out_dir, a["label"], mode)))
    return tasks


def done(task: RotationTask) -> bool:
    """The task's table exists and its sidecar records this very task."""
    side = task.out + ".json"
    if not (os.path.isfile(task.out) and os.path.isfile(side)):
        return False
    try:
        with open(side, encoding="utf-8") as fh:
            meta = json.load(fh)
    except (OSError, ValueError):
        return False
    return json.loads(json.dumps(task.record())) == meta.get("task")


def run_rotation_task(task: RotationTask) -> dict:
    """Run one task in this process (YADE), write its table (+ sidecar); returns {key, wall_s, steps}."""
    from ..aggregates import load_aggregate
    from ..yade.runs import run_shear_single

    agg = load_aggregate(task.file)
    run = run_shear_single(agg, task.cfg, task.strain, mode=task.mode, orientation=task.quat)
    run.save(task.out, {"script": "rotation.py", "task": task.record(), "wall_s": run.wall_s})
    return {"key": task.key, "wall_s": run.wall_s, "steps": run.steps}
