"""Whole runs in the current YADE process: one encounter, one aggregate in shear.

Several scenes run one after another in one process (``O.reset()`` and a
leak-free rebuild each time); the campaign workers reuse this.  Scripts in
``yade_scripts/`` parse the command line and call these functions.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np
from yade import O

from scipy.spatial.transform import Rotation

from ..aggregates import Aggregate, place_aggregate
from ..aggregates.morphology import Morphology, morphology, outer_radius
from ..config import RunConfig
from ..dynamics import FLEXIBLE_COLUMNS, MODES, encounter_system
from ..dynamics.rk import positions_at
from ..hydrodynamics.bodymap import BodyMap
from ..encounter import TRAJECTORY_COLUMNS, EncounterMonitor, EncounterOutcome, EncounterSetup
from ..outputs import write_frame, write_sidecar
from ..resources import require_memory
from . import engine as yade_engine
from .scene import build_free_scene, build_rigid_scene
from .dump import DumpOptions, trajectory_dump
from .vtk import VtkOptions, vtk_frames

if TYPE_CHECKING:        # pandas is imported where a table is made (a one-off encounter's start pays no 0.25 s)
    import pandas as pd

__all__ = ["run_encounter", "EncounterRun", "run_shear_single", "ShearRun", "MODES",
           "SHEAR_COLUMNS", "FLEXIBLE_COLUMNS"]

@dataclass(frozen=True)
class EncounterRun:
    """Outcome plus, on request, the trajectory and the final positions.

    r_out_i, r_out_j: outer radii (m).
    trajectory: with ``run_encounter(..., trajectory=True)``, a DataFrame (TRAJECTORY_COLUMNS) of
        j's centre relative to i's at every step; else None.
    positions: with ``run_encounter(..., return_positions=True)``, the world sphere centres (m)
        at the end of the run as ``(xi, xj)``, arrays (n_i, 3) and (n_j, 3) in the row order of
        agg_i.centres / agg_j.centres (for 'aggregated': the contact geometry); else None.
    """

    outcome: EncounterOutcome
    r_out_i: float
    r_out_j: float
    trajectory: Optional[pd.DataFrame] = None
    positions: Optional[tuple] = None

    def save(self, meta: dict, out: Optional[str] = None, trajectory: Optional[str] = None) -> None:
        """Write the outcome row to ``out`` and the trajectory to ``trajectory`` (CSVs, each with a
        JSON sidecar of ``meta`` plus the outer radii)."""
        meta = dict(meta, r_out_i_m=self.r_out_i, r_out_j_m=self.r_out_j, outcome=self.outcome.outcome,
                    end=self.outcome.end)
        if out:
            import pandas as pd
            write_frame(out, pd.DataFrame([self.outcome.as_row()]))
            write_sidecar(out, meta)
        if trajectory:
            write_frame(trajectory, self.trajectory)
            write_sidecar(trajectory, meta)


def _check_radius(cfg: RunConfig, *aggs: Aggregate) -> float:
    a = cfg.radius
    for agg in aggs:
        if abs(agg.radius - a) > 1e-9 * a:
            raise ValueError(f"aggregate radius {agg.radius} differs from the run's radius {a}")
    return a


def run_encounter(agg_i: Aggregate, agg_j: Aggregate, setup: EncounterSetup, cfg: RunConfig,
                  trajectory: bool = False, return_positions: bool = False,
                  vtk: Optional[VtkOptions] = None, system: Callable = encounter_system,
                  dump: Optional[DumpOptions] = None) -> EncounterRun:
    """One encounter of rigid aggregates i (centre at the origin) and j (paper section 2.3).

    setup: start placement and stop criteria (engines.encounter); cfg: physics and numerics.
    The encounter geometry is the simple shear's (u = gamma y e_z): other flows are refused.
    trajectory: also return j's path relative to i; return_positions: also return the final world
    sphere centres (m) as ``EncounterRun.positions``; vtk: VTK frames for ParaView (engines.yade.vtk);
    dump: the trajectory as a LAMMPS dump or extended XYZ at a fixed strain interval (engines.yade.dump);
    system: (cfg, the body of each sphere (N,)) -> the system of the step controller to run (default:
    ``engines.dynamics.encounter_system``, the two rigid bodies); its state must be the sphere centres
    and it must give ``min_inter_gap(x)``, the smallest surface gap between spheres of different bodies.
    Refused before any work: bodies that start in contact or overlapping (engines.encounter.StartError),
    a solve that needs more memory than available (engines.resources.MemoryLimitError).
    Rebuilds the YADE scene (``O.reset()``) and installs its engine (engines.yade.engine.install_engine).
    """
    t0 = time.perf_counter()
    cfg.require_simple_shear("an encounter")
    a = _check_radius(cfg, agg_i, agg_j)
    Ri = outer_radius(agg_i.centres, a)
    Rj = outer_radius(agg_j.centres, a)
    r_sum = Ri + Rj
    xi, xj = setup.place(agg_i.centres, agg_j.centres, r_sum, a)
    require_memory(agg_i.n + agg_j.n, cfg.hydro.level, "an encounter", cfg.hydro.lubrication_cutoff)
    scene = build_rigid_scene([xi, xj], a)
    stepper = system(cfg, scene.body_of_sphere)
    mon = EncounterMonitor(setup, r_sum, a, cfg.shear_rate)
    body = BodyMap.of(scene.body_of_sphere).inv        # i is body 0, j body 1
    sel_i, sel_j = np.flatnonzero(body == 0), np.flatnonzero(body == 1)
    n_i, n_j = float(sel_i.size), float(sel_j.size)

    def locate(state, step):   # the stop events inside an rk step, from its dense output
        def pose(tau):
            x = positions_at(step, stepper, state, tau)
            rel = x[sel_j].sum(axis=0) / n_j - x[sel_i].sum(axis=0) / n_i   # = the centres' mean
            return rel, stepper.min_inter_gap(x)
        return mon.scan(pose, float(O.time), step.dt)

    engine = yade_engine.StokesianEngine(scene, stepper, locate=locate)
    yade_engine.install_engine(engine)
    O.dt = cfg.control.dt
    rows = [] if trajectory else None

    def observe(t, steps):
        c = scene.centres()
        gap = stepper.min_inter_gap(scene.positions())
        if rows is not None:
            rel = c[1] - c[0]
            rows.append((t, rel[0], rel[1], rel[2], gap))
        return mon.update(t, c[0], c[1], gap, steps)

    frames = vtk_frames(vtk)
    dumped = trajectory_dump(dump, scene, engine, scene.body_of_sphere + 1, a, cfg.shear_rate)
    out = observe(0.0, 0)
    while out is None:
        yade_engine.step()
        frames.step(engine.steps)
        dumped.step()
        out = observe(O.time, engine.steps)
    frames.close(outcome=out)
    dumped.close(outcome=out)
    res = EncounterOutcome(
        outcome=out, steps=engine.steps, t_end_s=float(O.time), strain_end=float(O.time * cfg.shear_rate),
        min_gap_m=float(mon.min_gap), max_y_dev=mon.max_y_dev(), wall_s=time.perf_counter() - t0,
        evaluations=engine.evaluations, end=mon.end)
    if rows is not None:
        import pandas as pd
    traj = None if rows is None else pd.DataFrame(rows, columns=list(TRAJECTORY_COLUMNS))
    final = None
    if return_positions:
        x = scene.positions()
        final = (x[:agg_i.n].copy(), x[agg_i.n:].copy())
    return EncounterRun(res, Ri, Rj, traj, final)


# ---------------------------------------------------------------------------
# one aggregate in shear (Figs 7-8)
# ---------------------------------------------------------------------------

#: columns of ShearRun.table: time, the aggregate's angular velocity (rad/s), its n1 axis
SHEAR_COLUMNS = ("t_s", "omega_x", "omega_y", "omega_z", "n1_x", "n1_y", "n1_z")
#: the moving units of a mode's scene (engines.dynamics.Mode.units): one clump per rigid body, or
#: every sphere on its own
_SCENES = {"bodies": lambda x0, a: build_rigid_scene([x0], a), "spheres": build_free_scene}


@dataclass(frozen=True)
class ShearRun:
    """Time series of one aggregate in shear and what it cost.

    table: DataFrame, one row per step at the step's start state: SHEAR_COLUMNS (+ FLEXIBLE_COLUMNS
        in flexible mode); steps, evaluations (velocity evaluations), wall_s;
    morphology: of the aggregate as it started (engines.aggregates.morphology.Morphology).
    """

    table: pd.DataFrame
    steps: int
    evaluations: int
    wall_s: float
    morphology: Morphology
    rate: float

    def summary(self) -> str:
        """One line: cost, shape anisotropy, mean omega_x / (rate/2) (1 for a sphere in simple shear)."""
        return (f"{self.steps} steps, {self.evaluations} solves, {self.wall_s:.2f} s wall; "
                f"SA = {self.morphology.shape_anisotropy:.3f}, mean omega_x / (gamma/2) = "
                f"{self.table['omega_x'].to_numpy().mean() / (self.rate / 2):.4f}")

    def save(self, out: str, meta: dict) -> None:
        """Write the time series to the CSV ``out`` with a JSON sidecar of ``meta``, the costs and the
        aggregate's morphology."""
        m = self.morphology
        write_frame(out, self.table)
        write_sidecar(out, dict(meta, steps=self.steps, evaluations=self.evaluations, n_primary=m.n_primary,
                                shape_anisotropy=m.shape_anisotropy, r_out_m=m.outer_radius))


def run_shear_single(agg: Aggregate, cfg: RunConfig, strain: float, mode: str = "rigid",
                     orientation: Optional[tuple] = None, max_steps: int = 10_000_000,
                     vtk: Optional[VtkOptions] = None, dump: Optional[DumpOptions] = None) -> ShearRun:
    """One aggregate (centre of mass at the origin) in the run's flow for ``strain`` (rate x time).

    mode "rigid": a YADE clump (RigidStepper); "flexible": free spheres held by
    JKR bonds and Becker-Briesen springs, formed at the start wherever spheres
    touch (FlexibleStepper).  orientation: a quaternion (x, y, z, w) applied to the
    aggregate about its centre of mass first (None: as given); vtk: VTK frames for ParaView
    (engines.yade.vtk; every N steps, or with ``interval_s`` at a fixed time interval up to the
    strain's end, from the steps' dense output); dump: the trajectory as a LAMMPS dump or extended XYZ
    (engines.yade.dump).  Rows are recorded at
    every step's start state; omega is the aggregate's angular velocity (rad/s), n1 its
    longest principal semi-axis direction (eq 14), sign kept continuous in time.
    A solve that needs more memory than available is refused first (engines.resources.MemoryLimitError).
    Rebuilds the YADE scene (``O.reset()``) and installs its engine (engines.yade.engine).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {sorted(MODES)}, got {mode!r}")
    if not (np.isfinite(strain) and strain > 0):
        raise ValueError(f"strain must be > 0, got {strain}")
    m = MODES[mode]
    t0 = time.perf_counter()
    if orientation is not None:
        agg = Aggregate(place_aggregate(agg, Rotation.from_quat(orientation)), agg.radius, agg.metadata)
    a = _check_radius(cfg, agg)
    require_memory(agg.n, cfg.hydro.level, "a shear run", cfg.hydro.lubrication_cutoff)
    x0 = np.asarray(agg.centres) - np.asarray(agg.centres).mean(axis=0)
    scene = _SCENES[m.units](m.prepare(x0, cfg), a)
    engine = yade_engine.StokesianEngine(scene, m.build(cfg, scene.body_of_sphere))
    yade_engine.install_engine(engine)
    O.dt = cfg.control.dt
    rows = []
    n1_prev = None
    dumped = trajectory_dump(dump, scene, engine, np.ones(agg.n, dtype=int), a, cfg.shear_rate)
    t_end = strain / cfg.shear_rate
    frames = vtk_frames(vtk, scene, t_end)
    while engine.steps < max_steps:
        x = scene.positions()
        t = float(O.time)
        if t >= t_end * (1 - 1e-12):
            break
        mark = frames.mark(engine)          # frames at a time interval: the step's start (engines.yade.vtk)
        yade_engine.step()
        frames.step(engine.steps, mark)
        dumped.step()
        om, extra = m.record(x, engine.last.start, a)
        n1 = morphology(x, a, reference_axis=n1_prev).n1 if agg.n > 1 else np.full(3, np.nan)
        n1_prev = n1 if agg.n > 1 else None
        rows.append((t, float(om[0]), float(om[1]), float(om[2]), float(n1[0]), float(n1[1]), float(n1[2]))
                    + extra)
    frames.close(mode=mode, strain=strain)
    dumped.close(mode=mode, strain=strain)
    import pandas as pd
    table = pd.DataFrame(rows, columns=list(SHEAR_COLUMNS + m.columns))
    return ShearRun(table, engine.steps, engine.evaluations, time.perf_counter() - t0, morphology(agg.centres, a),
                    cfg.shear_rate)
