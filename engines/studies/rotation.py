"""Rotation in shear (the paper's Figs 7-8): which aggregates, how long, run rigid and flexible.

Pure at import (the task function imports the YADE adapter in the worker, on first use).

* :data:`TARGETS`: the paper's two aggregates, a rod-like 12-sphere one (S.A. near 3.3) and a
  round 6-sphere one (S.A. near 1.5); :func:`pick_aggregate` takes from a library's summary.csv
  the aggregate of that size whose S.A. is nearest (a file given by the user overrides it:
  :func:`study_aggregates`);
* :class:`RotationScale`: how many Jeffery orbits each mode runs (``SCALES``: ``full`` three
  orbits in both modes; ``quick`` three rigid, 1.1 flexible: two or three half orbits), with a margin on the equivalent
  spheroid's period (the measured period may be longer); :func:`rotation_scale` (a scale by name,
  its orbits optionally overridden);
* :func:`start_quaternion`: the start orientation, longest axis n1 in the shear plane at
  ``tilt`` from the flow direction (towards the way it turns: the first flip comes at once, so
  every orbit simulated is a complete one), shortest axis along the vorticity;
* :func:`rotation_tasks` / :func:`run_rotation_task`: one task per aggregate and mode; the worker
  writes its time series ``OUT/tables/<label>_<mode>.csv`` (+ sidecar) and returns one summary
  row (:data:`RUN_COLUMNS`);
* :class:`RotationStudy` / :func:`run_rotation_tasks`: the tasks as a campaign
  (engines.campaign.Study, run by engines.campaign.run_campaign): ``OUT/rotation_runs.csv`` holds
  one row per task (key, steps, wall time, its table); the resume is the campaign's (its journal
  ``OUT/rotation_runs.csv.journal``, or a finished CSV its sidecar proves): finished tasks are not
  rerun (nor a task whose table's sidecar records it: the table is adopted), a task whose table is gone, or whose table's sidecar records another run, runs again, a
  failed task runs again on the next invocation; the sidecar has the campaign's lifecycle
  (``running`` -> ``complete``, ``n_rows``, ``csv_sha256``, BLAS and backend stamps).  The time
  series stay their own files: four runs of different lengths are not one table, and the
  analysis reads each whole;
* :func:`run_rotation`: the whole study of ``yade_scripts/rotation.py`` (``make rotation``): the
  aggregates, the tasks, the runs, then the analysis (period, the per-orbit descriptors, the
  figures 7a-c and 8a-c, rotation_summary.json/.csv), which is postproc.rotation's: the caller passes it in
  (:class:`RotationAnalysis`), so this library module never imports postproc.
"""
from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from typing import Optional, Protocol

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from ..campaign import Study

__all__ = ["Target", "TARGETS", "RotationScale", "SCALES", "rotation_scale", "read_library", "pick_aggregate",
           "study_aggregates", "start_quaternion", "RotationTask", "rotation_tasks", "done", "run_rotation_task",
           "table_path", "equivalent_aspect_ratio", "RUN_COLUMNS", "RUNS_NAME", "RUN_RECORD", "RotationStudy",
           "run_rotation_tasks",
           "RotationAnalysis", "RotationSpec", "run_rotation"]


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
    # 1.1 orbits (from the start at 70 deg: two or three complete half orbits, so the per-orbit
    # descriptors have a spread; one half orbit would give none) keep `make rotation
    # ROT_SCALE=quick` to about 5 min on 2 idle cores
    "quick": RotationScale("quick", rigid_orbits=3.0, flexible_orbits=1.1),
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


#: columns of OUT/rotation_runs.csv: one row per task (its time series: the file ``table``, relative to OUT)
RUN_COLUMNS = ("key", "label", "mode", "strain", "outcome", "steps", "wall_s", "table", "error")
#: the campaign CSV of the runs, in the output folder (journal and sidecar beside it)
RUNS_NAME = "rotation_runs.csv"


def _run_row(task: RotationTask, outcome: str, steps=None, wall_s=None, error: str = "") -> dict:
    return {"key": task.key, "label": task.label, "mode": task.mode, "strain": task.strain, "outcome": outcome,
            "steps": steps, "wall_s": wall_s, "table": os.path.join("tables", os.path.basename(task.out)),
            "error": error}


def run_rotation_task(task: RotationTask) -> dict:
    """Run one task in this process (YADE), write its table (+ sidecar); returns its row (RUN_COLUMNS).
    A table whose sidecar records this very task (:func:`done`: e.g. written before the runs had a
    journal) is that run's proof: adopted, its row from its sidecar, nothing run."""
    from ..aggregates import load_aggregate
    from ..yade.runs import run_shear_single

    if done(task):
        with open(task.out + ".json", encoding="utf-8") as fh:
            side = json.load(fh)
        return _run_row(task, "ok", side["steps"], side["wall_s"])
    agg = load_aggregate(task.file)
    run = run_shear_single(agg, task.cfg, task.strain, mode=task.mode, orientation=task.quat)
    run.save(task.out, {"script": "rotation.py", "task": task.record(), "wall_s": run.wall_s})
    return _run_row(task, "ok", run.steps, run.wall_s)


#: the runs' parameter record (the journal's fingerprint): the study and its row format only.  Every
#: parameter of a run is in its task (the journal keeps a digest of each), so another scale or
#: configuration reruns the tasks it changes instead of refusing the journal (rotation.py has no --restart)
RUN_RECORD = {"study": "rotation", "run_format": 1}


@dataclass(frozen=True)
class RotationStudy(Study):
    """The runs as a campaign (engines.campaign.Study): one task per aggregate and mode, the job
    :func:`run_rotation_task`, one row per run (:data:`RUN_COLUMNS`); a finished run whose table is
    gone, or whose table's sidecar records another run, runs again (:meth:`redo`)."""

    tasks: tuple
    out_csv: str
    sidecar: dict
    backend: Optional[str] = None
    label: str = "rotation"
    columns: tuple = RUN_COLUMNS
    record: dict = dataclasses.field(default_factory=lambda: dict(RUN_RECORD))

    @property
    def job(self):
        return run_rotation_task

    def error_row(self, task: RotationTask, message: str) -> dict:
        return _run_row(task, "error", error=message)

    def task_columns(self, task: RotationTask) -> dict:
        return {"key": task.key, "strain": task.strain}

    def redo(self, task: RotationTask) -> bool:
        return not done(task)


def run_rotation_tasks(tasks: list, out_dir: str, jobs: int, meta: dict):
    """Run the tasks not yet finished (engines.campaign.run_campaign, ``jobs`` local processes; 1: in
    this process), longest first; writes OUT/rotation_runs.csv and its sidecar (``meta`` and the
    campaign's lifecycle); returns the CampaignResult (rows sorted by key).  A failed run is rerun
    by the next invocation.  See the module docstring for the resume."""
    from ..campaign import CampaignOptions, run_campaign

    order = tuple(sorted(tasks, key=lambda t: -t.strain * (30.0 if t.mode == "flexible" else 1.0)))  # longest first
    study = RotationStudy(order, os.path.join(out_dir, RUNS_NAME), dict(meta, columns=list(RUN_COLUMNS)),
                          backend=tasks[0].cfg.hydro.backend if tasks else None)
    options = CampaignOptions(executor="local" if jobs > 1 else "serial", jobs=jobs, label="rotation",
                              retry_errors=True)

    def on_row(task, row, err):
        if err is None:
            print(f"[rotation] {task.key}: strain {task.strain:g}, {row['steps']} steps, {row['wall_s']:.1f} s "
                  f"-> {task.out}", file=sys.stderr, flush=True)
    return run_campaign(study, options, on_row=on_row)


def rotation_scale(name: str, orbits: Optional[str] = None) -> RotationScale:
    """``SCALES[name]``, or with ``orbits`` "RIGID,FLEXIBLE" its orbits per mode replaced (name
    "custom").  ValueError for anything else than two positive numbers."""
    scale = SCALES[name]
    if orbits is None:
        return scale
    parts = [float(v) for v in orbits.split(",")]
    if len(parts) != 2:
        raise ValueError(f"give two numbers RIGID,FLEXIBLE, got {orbits!r}")
    return dataclasses.replace(scale, name="custom", rigid_orbits=parts[0], flexible_orbits=parts[1])


def study_aggregates(library: str, given: dict, radius: float) -> list:
    """The study's aggregates, one per :data:`TARGETS` label: the file in ``given`` ({label: path or
    None}) or the library's pick; dicts with label, file, n, sa, morphology.  ValueError for a
    missing library, size or file, or a primary radius other than the run's ``radius``."""
    from ..aggregates import load_aggregate
    from ..aggregates.morphology import morphology

    summary = None if all(given.get(t.label) for t in TARGETS) else read_library(library)
    aggs = []
    for t in TARGETS:
        if given.get(t.label):
            a = {"label": t.label, "file": given[t.label]}
        else:
            a = pick_aggregate(summary, library, t)
        agg = load_aggregate(a["file"])
        if abs(agg.radius - radius) > 1e-6 * radius:
            raise ValueError(f"{a['file']!r}: primary radius {agg.radius:g} m differs from the run's {radius:g} m")
        m = morphology(agg.centres, agg.radius)
        aggs.append(dict(a, n=agg.n, sa=m.shape_anisotropy, morphology=m, centres=np.asarray(agg.centres),
                         radius=agg.radius))
    return aggs


class RotationAnalysis(Protocol):
    """The analysis of the runs (postproc.rotation is one: the script passes that module)."""

    def analyse_run(self, table: pd.DataFrame, rate: float, aspect_ratio: float) -> dict: ...

    def rotation_figures(self, agg: dict, tables: dict, rate: float, out_dir: str, meta: dict,
                         theta0: float = 0.0, note: str = "", start=None) -> list: ...

    def jeffery_period(self, r: float) -> float: ...

    def jeffery_fraction(self, r: float) -> float: ...

    def write_summary(self, out_dir: str, aggregates: list, scale: str, wall_s: float, meta: dict) -> str: ...


@dataclass(frozen=True)
class RotationSpec:
    """What ``make rotation`` runs: the library (its summary.csv), the files that override its picks
    (``rod``, ``round``: None = the library's), the output folder, the scale, the RunConfig and the
    local worker processes."""

    library: str
    out: str
    scale: RotationScale
    config: object
    jobs: int = 2
    rod: Optional[str] = None
    round: Optional[str] = None

    def __post_init__(self) -> None:
        if not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise ValueError(f"jobs must be an integer >= 1, got {self.jobs!r}")


def run_rotation(spec: RotationSpec, analysis: RotationAnalysis) -> int:
    """The study (see the module docstring): picks and checks the aggregates and the output folder
    (InputError), runs the tasks, analyses them with ``analysis``, prints one line per aggregate and
    mode and the summary's path (stdout).  Returns 0, or 1 when a run failed (its message on stderr;
    the finished runs are kept, the same command reruns the failed ones)."""
    from ..cli import input_errors
    from ..outputs import check_writable

    t0 = time.perf_counter()
    cfg, scale = spec.config, spec.scale
    with input_errors():
        aggs = study_aggregates(spec.library, {"rod-like": spec.rod, "round": spec.round}, cfg.radius)
    check_writable(spec.out, "--out", folder=True)
    tasks = rotation_tasks(aggs, cfg, scale, spec.out)
    meta = {"script": "rotation.py", "scale": scale, "library": spec.library, "config": cfg.to_dict()}
    res = run_rotation_tasks(tasks, spec.out, spec.jobs, meta)
    if res.errors or not res.complete:
        for key, msg in sorted(res.error_messages.items()):
            print(f"rotation.py: {key} failed: {(msg or '').splitlines()[0] if msg else 'error'}", file=sys.stderr)
        return 1
    rows = {r["key"]: r for r in res.rows}
    records = []
    for a in aggs:
        r = equivalent_aspect_ratio(a["morphology"].semi_axes)
        mine = [t for t in tasks if t.label == a["label"]]
        tables = {t.mode: pd.read_csv(t.out) for t in mine}
        modes = {}
        for t in mine:
            res_t = analysis.analyse_run(tables[t.mode], cfg.shear_rate, r)
            modes[t.mode] = dict(res_t, steps=int(rows[t.key]["steps"]), wall_s=float(rows[t.key]["wall_s"]),
                                 table=os.path.relpath(t.out, spec.out))
        info = {"label": a["label"], "file": a["file"], "n": a["n"], "sa": a["sa"], "aspect_ratio": r}
        quat = mine[0].quat
        start = Rotation.from_quat(quat).apply(a["centres"] - a["centres"].mean(axis=0))   # as the runs start
        pngs = analysis.rotation_figures(info, tables, cfg.shear_rate, spec.out, meta,
                                         theta0=float(np.radians(scale.tilt_deg)), note=scale.note(),
                                         start=(start, a["radius"]))
        records.append(dict(info, modes=modes, figures=[os.path.relpath(p, spec.out) for p in pngs],
                            jeffery={"aspect_ratio": r, "period_strain": analysis.jeffery_period(r),
                                     "frac_within_20deg": analysis.jeffery_fraction(r)}))
        for mode, v in modes.items():
            om, slow = v.get("omega_range") or {}, v.get("slow_fraction") or {}
            print(f"{a['label']} ({a['n']} spheres, S.A. {a['sa']:.2f}) {mode}: period {v['jeffery_period_strain']:.3g} "
                  f"strain ({v['period_method']}), {v['orbits']:.2f} orbits; per {v.get('orbit_unit')} "
                  f"({om.get('n', 0)}): omega_x/(gamma/2) range {om.get('lo', float('nan')):.3g}-"
                  f"{om.get('hi', float('nan')):.3g}, time below 0.5 {slow.get('lo', float('nan')):.3g}-"
                  f"{slow.get('hi', float('nan')):.3g}; Jeffery r = {r:.2f}: {v['jeffery_theory_period_strain']:.3g}")
    path = analysis.write_summary(spec.out, records, scale.name, time.perf_counter() - t0, meta)
    print(f"summary: {path}")
    return 0
