"""How an aggregate can be simulated: the one registry of modes (pure, no ``yade``).

* ``"rigid"``: each aggregate one rigid body (:class:`~engines.dynamics.rigid.RigidStepper`; in
  YADE one DOF-blocked clump per body);
* ``"flexible"``: every sphere free, held by JKR bonds and Becker-Briesen springs formed at the
  start wherever spheres touch (:class:`~engines.dynamics.flexible.FlexibleStepper`; in YADE one
  DOF-blocked sphere per sphere).

A :class:`Mode` says what the YADE adapter (``engines.yade.runs``) needs to run one: the moving
units of its scene, how the start geometry is prepared, how its system is built from a run's
configuration (``engines.config.RunConfig``), and what is recorded per step.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..colloids import UnbondedLaw
from .flexible import FlexibleStepper, aggregate_angular_velocity, to_bond_equilibrium
from .rigid import RigidStepper

__all__ = ["Mode", "MODES", "FLEXIBLE_COLUMNS", "encounter_system"]

#: extra columns of a shear run in flexible mode: shortest and longest bond (centre distance, m), bonds
FLEXIBLE_COLUMNS = ("bond_min_m", "bond_max_m", "n_bonds")


@dataclass(frozen=True)
class Mode:
    """How an aggregate is simulated (module docstring).

    units: "bodies" (one moving unit per rigid body) or "spheres" (every sphere its own unit);
    prepare: (x0 centred, cfg) -> the initial centres; build: (cfg, body of each sphere (N,)) -> the
    system; record: (x at a step's start, the step's start velocities, a) -> (omega (3,), extra
    columns); columns: the names of those extra columns.
    """

    units: str
    prepare: Callable
    build: Callable
    record: Callable
    columns: tuple = ()


def _rigid_record(x, start, a):
    return start.Om[0], ()


def _flexible_record(x, start, a):
    up = start.update
    b = up.table.bonded
    dist = up.gap[b] + 2 * a
    extra = (float(dist.min()) if dist.size else np.nan, float(dist.max()) if dist.size else np.nan, int(b.sum()))
    return aggregate_angular_velocity(x, start.U, start.Om, a), extra


MODES = {
    "rigid": Mode(
        units="bodies",
        prepare=lambda x0, cfg: x0,
        build=lambda cfg, body: RigidStepper(cfg.radius, cfg.viscosity, cfg.flow, body, None, cfg.hydro,
                                             cfg.control),
        record=_rigid_record),
    "flexible": Mode(
        units="spheres",
        prepare=lambda x0, cfg: to_bond_equilibrium(x0, cfg.colloids) if len(x0) > 1 else x0,
        build=lambda cfg, body: FlexibleStepper(cfg.colloids, cfg.flow, cfg.hydro, cfg.control),
        record=_flexible_record, columns=FLEXIBLE_COLUMNS),
}


def encounter_system(cfg, body) -> RigidStepper:
    """The system of an encounter of rigid aggregates: their bodies (``body`` (N,): the body of each
    sphere), the unbonded colloidal law between spheres of different bodies, the run's hydrodynamics
    and step control (cfg: an ``engines.config.RunConfig``)."""
    return RigidStepper(cfg.radius, cfg.viscosity, cfg.flow, body, UnbondedLaw(cfg.colloids), cfg.hydro, cfg.control)
