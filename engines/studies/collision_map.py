"""Collision map of one aggregate pair (the paper's section 2.3 grid): tasks, rows, metadata, runs.

One file (~500 lines): the pair set-up every design shares, the grid design, the worker's task
function and the running of maps and tables (the adaptive design: ``adaptive_map``).

Pure at import (no ``yade``; the worker imports it on its first encounter).  The CSV format
(:data:`COLUMNS`, :data:`OUTCOMES`, the node positions, the aggregate digest) is
``engines.studies.map_format``, which post-processing reads.

Grid: aggregate i's centre of mass at the origin; j's starts at the cell
centres of the square [0, R_out,i + R_out,j]^2 (x > 0, y > 0), i.e.
x0 = (ix + 0.5)/n, y0 = (iy + 0.5)/n in units of R_out,i + R_out,j, in the
plane z = -upstream (R_out,i + R_out,j); ``reps`` encounters per node with
fresh random orientations of both aggregates (default 4, 1 for two
monomers).  ``extra_y0`` adds deflection runs at x0 = 0 beyond the grid
(rows with ix = -1, iy = index in the list; they never enter eq 11).

Orientations come from numpy SeedSequence(seed, spawn_key=(0, ix, iy, rep))
(extra rows: (1, k, rep)), never from the execution order.

Output: one CSV row per encounter (:data:`COLUMNS`; ``end``: the criterion that ended it,
``engines.encounter.END_REASONS``, empty for rows of journals written before it), sorted by (ix, iy, rep)
with the extra rows last; ``FILE.csv.json`` records every parameter and the
status; ``FILE.csv.journal`` is the resume record (a killed run started again
with the same options reruns nothing already finished; different physics with
the same output is refused unless restart).  A finished map is its CSV and sidecar:
without a journal, a sidecar that says complete with the CSV's ``n_rows`` and ``csv_sha256``
and this map's parameters makes a rerun a no-op (``engines.campaign.study``).  Trajectories (optional):
``DIR/ix{ix}_iy{iy}_rep{rep}.csv`` with ``engines.encounter.TRAJECTORY_COLUMNS``, the folder claimed by
its campaign (``DIR/campaign.json``: output and fingerprint, ``engines.campaign.folders``; another
campaign's folder is refused); asked for
on a campaign that already ran (some or all encounters journalled without one), the encounters
whose trajectory file is missing run again (deterministic: the same rows apart from ``wall_s``).
The sidecar of a complete map records ``n_rows`` and ``csv_sha256`` (the CSV it describes:
``postproc.efficiency`` refuses a CSV that is not complete or does not match its sidecar).

Table of pairs (:func:`read_table`): a whitespace table, first line a header
(``i j [options]``), then one pair per line ``i j [--opt value ...]``.

Exit status of :func:`run_maps` (:attr:`engines.campaign.CampaignsResult.exit_status`): 0 all encounters ran,
3 some ended in outcome 'error' (the CSV is still written), 1 a campaign is incomplete.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import shlex
import sys
from dataclasses import dataclass, field
from typing import Optional, Sequence

from .. import __version__
from ..aggregates import Aggregate, AggregateError, random_quaternion, resolve_aggregate
from ..aggregates.morphology import outer_radius
from ..campaign import (CampaignOptions, CampaignResult, CampaignsResult, ExecutorPool, Study, fingerprint,
                        run_campaign, run_campaigns, task_rng)
from ..campaign.folders import check_claim, claim
from ..errors import InputError
from ..config import RunConfig, model_record
from ..encounter import TRAJECTORY_COLUMNS, EncounterSetup, StartPlacement, StopCriteria, quaternion_columns
from ..encounter import check_starts, short_step_limit, unreachable_stop
from ..resources import campaign_footprint, require_campaign_memory, require_memory
from ..outputs import check_writable, format_bytes, write_csv_rows
from .map_format import COLUMNS, FORMAT, OUTCOMES, aggregate_digest, node_position

__all__ = ["EncounterTask", "encounter_grid", "MapSpec", "EncounterJob",
           "PairSetup", "prepare_setup", "GridDesign", "PreparedPair", "prepare_pair", "ENCOUNTER_MODE", "read_table", "default_pair_id", "check_pair_id", "trajectory_name",
           "write_trajectory", "run_prepared", "run_maps"]



# ---------------------------------------------------------------------------
# tasks
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class EncounterTask:
    """One encounter of the grid (paper sec 2.3): j starts at (x0, y0, -upstream) (R_out,i + R_out,j).

    kind "grid": node (ix, iy) of the n x n grid at the cell centres of [0, 1]^2;
    kind "extra": a deflection run beyond the grid (ix = -1, iy = index in the extra list, x0 = 0).
    quat_i, quat_j: orientations (x, y, z, w), from task_rng (seed, kind, ix, iy, rep).
    """

    kind: str
    ix: int
    iy: int
    rep: int
    x0: float
    y0: float
    quat_i: tuple
    quat_j: tuple

    @property
    def key(self) -> str:
        if self.kind == "grid":
            return f"g{self.ix:04d}.{self.iy:04d}.{self.rep:03d}"
        return f"x{self.iy:04d}.{self.rep:03d}"


def encounter_grid(grid_n: int, reps: int, seed: int, extra_y0: Sequence[float] = ()) -> list:
    """All tasks of one pair: grid_n^2 nodes x reps, then len(extra_y0) x reps deflection runs.

    Node (ix, iy) is at x0 = (ix + 0.5)/n, y0 = (iy + 0.5)/n (units of R_out,i + R_out,j).
    Orientations of i and j: two uniform random rotations from
    task_rng(seed, 0, ix, iy, rep) (grid) or task_rng(seed, 1, k, rep) (extra row k).
    """
    if int(grid_n) < 1:
        raise ValueError(f"grid_n must be >= 1, got {grid_n}")
    if int(reps) < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    if int(seed) < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")

    def quats(rng):
        return random_quaternion(rng), random_quaternion(rng)

    n = int(grid_n)
    tasks = []
    for ix in range(n):
        for iy in range(n):
            for rep in range(int(reps)):
                qi, qj = quats(task_rng(seed, 0, ix, iy, rep))
                tasks.append(EncounterTask("grid", ix, iy, rep, node_position(ix, n), node_position(iy, n), qi, qj))
    for k, y0 in enumerate(extra_y0):
        y0 = float(y0)
        if not (math.isfinite(y0) and y0 > 0):
            raise ValueError(f"extra y0 values must be finite and > 0, got {y0}")
        for rep in range(int(reps)):
            qi, qj = quats(task_rng(seed, 1, k, rep))
            tasks.append(EncounterTask("extra", -1, k, rep, 0.0, y0, qi, qj))
    return tasks


# ---------------------------------------------------------------------------
# what one map is
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class MapSpec:
    """Everything that defines one collision map (validated by :func:`prepare_pair`).

    i: aggregate i: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file.
    j: aggregate j (as i).
    pair_id: name of the pair in the rows (None: made from i and j).
    grid_n: grid nodes per side (paper: 20).
    reps: encounters per node with fresh random orientations (None: 4; 1 for two monomers).
    extra_y0: comma list of y0 (units of R_out,i + R_out,j) of extra runs at x0 = 0, e.g. 1.2,1.5,2,2.5,3.
    seed: seed of the random orientations (>= 0).
    upstream: z0 = -upstream (R_out,i + R_out,j) (engines.encounter.StartPlacement).
    stop: the encounters' stop criteria (engines.encounter.StopCriteria).
    config: physics and numerics (engines.config.RunConfig).
    out: output CSV (+ .json sidecar, + .journal resume record).
    out_dir: output folder: OUT_DIR/<pair_id>.csv when out is None (table mode: one CSV per pair).
    trajectories: write one trajectory CSV per encounter into this folder (given without a value: OUT.traj).
    """

    i: str = "monomer"
    j: str = "monomer"
    pair_id: Optional[str] = None
    grid_n: int = 20
    reps: Optional[int] = None
    extra_y0: tuple = ()
    seed: int = 0
    upstream: float = StartPlacement.upstream
    stop: StopCriteria = field(default_factory=StopCriteria)
    config: RunConfig = field(default_factory=RunConfig)
    out: Optional[str] = None
    out_dir: Optional[str] = None
    trajectories: Optional[str] = field(default=None, metadata={"argparse": {"nargs": "?", "const": "",
                                                                             "metavar": "DIR"}})

    @property
    def name(self) -> str:
        return self.pair_id or default_pair_id(self.i, self.j)

    @property
    def out_csv(self) -> Optional[str]:
        if self.out:
            return self.out
        return os.path.join(self.out_dir, self.name + ".csv") if self.out_dir else None


def _slug(spec: str) -> str:
    s = spec.strip()
    if os.path.exists(s) and not re.fullmatch(r"(?i)(monomer|doublet|tetrahedron|rod:\d+)", s):
        s = os.path.splitext(os.path.basename(s))[0]
    s = s.replace(":", "")
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s) or "agg"


def default_pair_id(spec_i: str, spec_j: str) -> str:
    return f"{_slug(spec_i)}__{_slug(spec_j)}"


_PAIR_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._+=-]{0,199}")


def check_pair_id(pair_id: str, origin: str = "") -> str:
    """A pair id is a name, not a path (it names OUT_DIR/<pair_id>.csv): letters, digits and
    ``. _ - + =``, not starting with a dot, at most 200 characters; InputError otherwise (prefixed
    with ``origin``, e.g. a table's FILE:LINE)."""
    if not isinstance(pair_id, str) or not _PAIR_ID.fullmatch(pair_id):
        where = f"{origin}: " if origin else ""
        raise InputError(f"{where}pair id {pair_id!r} is not a name: use letters, digits and . _ - + = (no '/', "
                         f"no leading '.', no spaces, at most 200 characters)")
    return pair_id


# ---------------------------------------------------------------------------
# the task function (runs in the workers)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PairSetup:
    """A validated pair: the aggregates, where j starts (``upstream``), the stop criteria, the
    configuration, the orientation seed, the output and the trajectory folder.  Every design of
    the pair (:class:`GridDesign`, ``engines.studies.adaptive_map.AdaptiveDesign``) shares it."""

    pair_id: str
    spec_i: str
    spec_j: str
    agg_i: Aggregate
    agg_j: Aggregate
    r_out_i: float
    r_out_j: float
    upstream: float
    stop: StopCriteria
    cfg: RunConfig
    seed: int
    out_csv: str
    traj_dir: Optional[str] = None

    def job(self, grid_n: int) -> EncounterJob:
        """The task function of this pair; ``grid_n``: the value of the rows' grid_n column."""
        return EncounterJob(self, int(grid_n))

    def check(self, tasks: Sequence[EncounterTask]) -> None:
        """Refuse (InputError) starts in contact (every task's, with its orientations) and a pair
        too large for the memory."""
        a = self.cfg.radius
        job = self.job(0)
        setups = [job.start(t) for t in tasks]
        check_starts(self.agg_i.centres, self.agg_j.centres, a, self.r_out_i + self.r_out_j, setups)
        stuck = [why for why in map(unreachable_stop, setups) if why]
        if stuck:
            raise InputError(f"{len(stuck)} of {len(setups)} encounters cannot end otherwise than 'undetermined' "
                             f"(first: {stuck[0]})")
        short = [w for w in (short_step_limit(su, self.cfg.control.max_strain_step) for su in setups) if w]
        if short:
            print(f"[{self.pair_id}] warning: {len(short)} of {len(setups)} encounters: {short[0]}",
                  file=sys.stderr, flush=True)
        require_memory(self.agg_i.n + self.agg_j.n, self.cfg.hydro.level, "an encounter",
                       self.cfg.hydro.lubrication_cutoff)

    def record(self) -> dict:
        """The parameters of the pair that determine every row (a design adds its own)."""
        stop = self.stop
        return {"format": FORMAT, "version": __version__,
                "pair_id": self.pair_id, "i": self.spec_i, "j": self.spec_j,
                "agg_i": {"n": self.agg_i.n, "sha256": aggregate_digest(self.agg_i)},
                "agg_j": {"n": self.agg_j.n, "sha256": aggregate_digest(self.agg_j)},
                "upstream": float(self.upstream), "seed": int(self.seed),
                "contact_gap_m": float(stop.contact_gap), "miss_factor": float(stop.miss_factor),
                "recede_factor": None if stop.recede_factor is None else float(stop.recede_factor),
                "max_strain": None if stop.max_strain is None else float(stop.max_strain),
                "max_steps": int(stop.max_steps), "config": self.cfg.to_dict()}

    def sidecar(self) -> dict:
        """The pair's sidecar keys beside its record (a design adds its own)."""
        return {"r_out_i_m": float(self.r_out_i), "r_out_j_m": float(self.r_out_j), "radius_m": self.cfg.radius,
                "model": model_record(self.cfg.to_dict(), ENCOUNTER_MODE),
                "outcomes": list(OUTCOMES), "trajectories": self.traj_dir, "journal": self.out_csv + ".journal"}


@dataclass(frozen=True)
class EncounterJob:
    """Everything a worker needs for any encounter of one pair (picklable, sent with each task): the
    pair set-up and the value of the rows' grid_n column."""

    setup: PairSetup
    grid_n: int

    @property
    def pair_id(self) -> str:
        return self.setup.pair_id

    def base_row(self, task: EncounterTask) -> dict:
        su = self.setup
        return {"pair_id": su.pair_id, "i": su.spec_i, "j": su.spec_j, "grid_n": self.grid_n,
                "ix": task.ix, "iy": task.iy, "x0": task.x0, "y0": task.y0, "upstream": su.upstream,
                "rep": task.rep, **quaternion_columns(task.quat_i, task.quat_j),
                "r_out_i_m": su.r_out_i, "r_out_j_m": su.r_out_j}

    def error_row(self, task: EncounterTask, message: str) -> dict:
        row = self.base_row(task)
        row.update(outcome="error", steps=None, strain=None, t_end_s=None, wall_s=None,
                   min_gap_m=None, max_y_dev=None, end=None)
        return row

    def start(self, task: EncounterTask) -> EncounterSetup:
        return EncounterSetup(StartPlacement(x0=task.x0, y0=task.y0, upstream=self.setup.upstream,
                                             quat_i=tuple(task.quat_i), quat_j=tuple(task.quat_j)), self.setup.stop)

    def __call__(self, task: EncounterTask) -> dict:
        """One encounter in this (worker) process: before its first import of yade it calls
        ``engines.yade.prepare_import()`` (OMP_NUM_THREADS=1 unless set, ``__main__.__builtins__``)."""
        if "yade" not in sys.modules:
            from ..yade import prepare_import
            prepare_import()
        from ..yade.runs import run_encounter   # imports yade once per worker process

        su = self.setup
        want_traj = su.traj_dir is not None
        run = run_encounter(su.agg_i, su.agg_j, self.start(task), su.cfg, trajectory=want_traj)
        o = run.outcome
        row = self.base_row(task)
        row.update(outcome=o.outcome, steps=int(o.steps), strain=float(o.strain_end), t_end_s=float(o.t_end_s),
                   wall_s=float(o.wall_s), min_gap_m=float(o.min_gap_m), max_y_dev=float(o.max_y_dev),
                   r_out_i_m=float(run.r_out_i), r_out_j_m=float(run.r_out_j), end=o.end)
        if want_traj:
            write_trajectory(os.path.join(su.traj_dir, trajectory_name(task)), run.trajectory)
        return row


def trajectory_name(task: EncounterTask) -> str:
    return f"ix{task.ix}_iy{task.iy}_rep{task.rep}.csv"


def write_trajectory(path: str, traj) -> None:
    """Atomic CSV of j's centre relative to i's (columns TRAJECTORY_COLUMNS, floats exact)."""
    cols = TRAJECTORY_COLUMNS
    write_csv_rows(path, cols, ({c: float(v) for c, v in zip(cols, vals)} for vals in zip(*(traj[c] for c in cols))))


# ---------------------------------------------------------------------------
# a map = a pair set-up (validated once) x a design (grid, adaptive, ...)
# ---------------------------------------------------------------------------

#: what one encounter simulates (the sidecars' model.mode)
ENCOUNTER_MODE = "rigid aggregates, inertialess (force- and torque-free), stop at first contact"


def prepare_setup(spec: MapSpec) -> PairSetup:
    """Validate the pair of ``spec`` (InputError before any work): output, seed, flow, aggregates,
    start placement, trajectory folder.  The design's own checks and :meth:`PairSetup.check` follow."""
    check_pair_id(spec.name)
    out_csv = spec.out_csv
    check_writable(out_csv, "--out")
    if spec.seed < 0:
        raise InputError(f"--seed must be >= 0, got {spec.seed}")
    cfg = spec.config
    try:
        cfg.require_simple_shear("a collision map")
    except ValueError as exc:
        raise InputError(str(exc)) from None
    a = cfg.radius
    try:
        agg_i = resolve_aggregate(spec.i, a)
        agg_j = resolve_aggregate(spec.j, a)
    except AggregateError as exc:
        raise InputError(str(exc)) from None
    try:   # the same checks every encounter's setup will run
        StartPlacement(upstream=spec.upstream)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    traj_dir = None
    if spec.trajectories is not None:
        traj_dir = os.path.abspath(spec.trajectories or (out_csv + ".traj"))
        check_writable(traj_dir, "--trajectories", folder=True)
    return PairSetup(pair_id=spec.name, spec_i=spec.i, spec_j=spec.j, agg_i=agg_i, agg_j=agg_j,
                     r_out_i=float(outer_radius(agg_i.centres, a)), r_out_j=float(outer_radius(agg_j.centres, a)),
                     upstream=float(spec.upstream), stop=spec.stop, cfg=cfg, seed=int(spec.seed), out_csv=out_csv,
                     traj_dir=traj_dir)


@dataclass(frozen=True)
class GridDesign:
    """The section-2.3 grid: ``grid_n`` x ``grid_n`` nodes x ``reps`` orientations, and the
    ``extra_y0`` deflection runs (see :func:`encounter_grid`)."""

    grid_n: int = 20
    reps: Optional[int] = None
    extra_y0: tuple = ()

    def validate(self) -> None:
        if self.grid_n < 1:
            raise InputError(f"--grid-n must be >= 1, got {self.grid_n}")
        if self.reps is not None and self.reps < 1:
            raise InputError(f"--reps must be >= 1, got {self.reps}")
        if not all(0 < v < 1e6 for v in self.extra_y0):
            raise InputError(f"--extra-y0 values must be in (0, 1e6) (units of R_out,i + R_out,j), "
                             f"got {list(self.extra_y0)}")

    def repetitions(self, setup: PairSetup) -> int:
        """reps, or its default: 4, 1 for two monomers."""
        both_monomers = setup.agg_i.n == 1 and setup.agg_j.n == 1
        return self.reps if self.reps is not None else (1 if both_monomers else 4)

    def study(self, setup: PairSetup) -> "PreparedPair":
        reps = self.repetitions(setup)
        n_tasks = (int(self.grid_n) ** 2 + len(self.extra_y0)) * reps
        require_campaign_memory(n_tasks, f"the map {setup.pair_id!r}")
        mem, disk = campaign_footprint(n_tasks)
        check_writable(setup.out_csv, "--out", need_bytes=disk)
        if n_tasks >= 20000:        # building the list takes ~0.3 ms a task: say so before the wait
            print(f"[{setup.pair_id}] {n_tasks} encounters ({self.grid_n} x {self.grid_n} nodes x {reps}): about "
                  f"{format_bytes(mem)} of memory and {format_bytes(disk)} of disk (journal and CSV); preparing "
                  f"them (~{max(1, round(n_tasks * 4e-4))} s) ...", file=sys.stderr, flush=True)
        try:
            tasks = encounter_grid(self.grid_n, reps, setup.seed, self.extra_y0)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        setup.check(tasks)
        # what determines every row (the journal fingerprint); reps/extra_y0 only add or drop tasks
        meta = dict(setup.record(), script="collision_map.py", grid_n=int(self.grid_n))
        if setup.traj_dir:      # another campaign's trajectories: refused before any work
            check_claim(setup.traj_dir, setup.out_csv, fingerprint(meta), restart=True, what="--trajectories")
        sidecar = dict(setup.sidecar())
        sidecar.update({
            "design": "grid", "reps": reps, "extra_y0": list(self.extra_y0), "n_tasks": len(tasks),
            "grid": "x0 = (ix + 0.5)/grid_n, y0 = (iy + 0.5)/grid_n in units of r_out_i_m + r_out_j_m; "
                    "z0 = -upstream (r_out_i_m + r_out_j_m); i's centre of mass at the origin",
            "extra_rows": "ix = -1 marks --extra-y0 runs (x0 = 0, iy = index in extra_y0): exclude from eq 11",
            "orientations": "quat (x, y, z, w) of i then j: two uniform rotations from "
                            "numpy SeedSequence(seed, spawn_key=(0, ix, iy, rep)) (extra rows: (1, iy, rep))",
            "columns": list(COLUMNS),
        })
        return PreparedPair(setup.job(self.grid_n), tasks, meta, sidecar, setup.out_csv, reps, setup=setup)


@dataclass(frozen=True)
class PreparedPair(Study):
    """A validated map, the :class:`engines.campaign.Study` of one pair and design: the task
    function, its tasks, the parameter record (meta: the fingerprint), the sidecar's static keys,
    the output CSV, the repetitions per node, the pair set-up and the CSV's columns."""

    job: EncounterJob
    tasks: list
    meta: dict
    sidecar: dict
    out_csv: str
    reps: int
    setup: Optional[PairSetup] = None
    columns: tuple = COLUMNS
    restart: bool = False       # the campaign's --restart (a trajectory folder of other parameters moves aside)

    @property
    def label(self) -> str:
        return self.job.setup.pair_id

    @property
    def record(self) -> dict:
        return self.meta

    @property
    def backend(self) -> str:
        return self.job.setup.cfg.hydro.backend

    def error_row(self, task, message: str) -> dict:
        return self.job.error_row(task, message)

    def task_columns(self, task) -> dict:
        return {"ix": task.ix, "iy": task.iy, "rep": task.rep, "x0": task.x0, "y0": task.y0,
                **quaternion_columns(task.quat_i, task.quat_j)}

    def redo(self, task) -> bool:
        """An encounter whose trajectory file is missing (asked for after it ran) runs again."""
        traj_dir = self.job.setup.traj_dir
        return bool(traj_dir) and not os.path.exists(os.path.join(traj_dir, trajectory_name(task)))

    def prepare(self) -> None:
        """The trajectory folder, claimed by this campaign (engines.campaign.folders)."""
        if self.job.setup.traj_dir:
            claim(self.job.setup.traj_dir, self.out_csv, fingerprint(self.meta), self.restart, self.label)

    def summary(self, result) -> dict:
        counts: dict = {}
        for r in result.rows:
            counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
        return {"outcome_counts": counts,
                "wall_s_total_encounters": float(sum((r.get("wall_s") or 0.0) for r in result.rows))}


def prepare_pair(spec: MapSpec) -> PreparedPair:
    """Validate a grid map (InputError before any work) and build its study: set-up x grid."""
    if not spec.out_csv:
        raise InputError("--out FILE.csv or --out-dir DIR is required")
    design = GridDesign(int(spec.grid_n), spec.reps, tuple(float(v) for v in spec.extra_y0))
    design.validate()
    return design.study(prepare_setup(spec))


def read_table(path: str) -> list:
    """Rows of a pair table as (lineno, i, j, [option tokens]); header line first."""
    try:
        with open(path) as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise InputError(f"cannot read table {path!r}: {exc}") from None
    rows, header = [], None
    for lineno, line in enumerate(lines, start=1):
        try:
            tok = shlex.split(line, comments=True)
        except ValueError as exc:
            raise InputError(f"{path}:{lineno}: {exc}") from None
        if not tok:
            continue
        if header is None:
            header = tok
            if len(tok) < 2 or [t.lower() for t in tok[:2]] != ["i", "j"]:
                raise InputError(f"{path}:{lineno}: the first line must be a header starting 'i j', got {line!r}")
            continue
        if len(tok) < 2 or tok[0].startswith("-") or tok[1].startswith("-"):
            raise InputError(f"{path}:{lineno}: expected 'i j [--option value ...]', got {line!r}")
        rows.append((lineno, tok[0], tok[1], tok[2:]))
    if not rows:
        raise InputError(f"{path}: no pairs (a header line, then one 'i j' pair per line)")
    return rows


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------

def run_prepared(pp: PreparedPair, options: CampaignOptions, pool: ExecutorPool) -> CampaignResult:
    """Run (or resume) one prepared map on ``pool`` (:func:`engines.campaign.run_campaign`: the
    sidecar, the CSV when complete); prints one line of outcome counts."""
    res = run_campaign(dataclasses.replace(pp, restart=options.restart), options, pool)
    counts: dict = {}
    for r in res.rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    summary = " ".join(f"{k}={v}" for k, v in sorted(counts.items()))
    print(f"{pp.job.pair_id}: {len(res.rows)}/{res.total} encounters ({summary}) -> {pp.out_csv}", flush=True)
    return res


def run_maps(specs: Sequence[MapSpec], options=CampaignOptions(),
             origins: Optional[Sequence[str]] = None,
             pool_options: Optional[CampaignOptions] = None) -> CampaignsResult:
    """Validate every map first (InputError before any work), then run them on one worker pool
    (:func:`engines.campaign.run_campaigns`).

    options: how they run (executor, jobs, progress, retry_errors, restart): one CampaignOptions for
    all maps, or one per map; each map's progress lines are labelled with its pair id.
    pool_options: the executor and jobs of the one worker pool (default: the first map's options).
    origins: where each spec came from (e.g. "pairs.txt:3"), to name it in error messages.
    """
    return run_campaigns(prepare_pair, specs, options, origins, pool_options, run=run_prepared)
