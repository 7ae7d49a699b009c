"""Body solvers: the one interface of the rigid-body hydrodynamic solves and the factory that picks one.

Pure kernel (no ``yade``), dimensionless (a = mu = 1, ARCHITECTURE.md).  A body solver is built
for fixed rigid bodies of equal spheres (``SOLVERS[kind](x_ref, bodies, model)``) and answers

    solve(x, E, forces) -> bodymap.BodySolution

the body velocities relative to the undisturbed flow, W - W_inf, at sphere centres x (N, 3) in the
strain rate E (3, 3), with an external force (N, 3) on each sphere (torque-free spheres).  Three
implementations, one equation (the paper's eqs 2-3 projected on rigid motions):

* ``"general"``: :class:`engines.hydrodynamics.solve.GeneralBodySD`, the rigid-body path of
  ``mobility_solve``: any level, lubrication on or off;
* ``"rigid"``: :class:`engines.hydrodynamics.bodies.RigidBodyHydro`, the intra-body corrections
  cached in the bodies' frames (level FTS with lubrication; equal to "general" to round-off);
* ``"far"``: :class:`engines.hydrodynamics.body_far.BodyFarField`, the body-level far field, for
  bodies farther apart than ``HydroModel.body_far_gap``.

A frame-caching solver (rigid, far) raises ``bodymap.ShapeChanged`` when x is not a rigid motion
of the bodies it was built for; its user builds a new one (:func:`body_solver`).
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .bodies import RigidBodyHydro, supports
from .body_far import BodyFarField
from .bodymap import BodyMap, BodySolution
from .resistance import HydroModel
from .solve import GeneralBodySD

__all__ = ["BodySolver", "SOLVERS", "solver_kind", "body_solver"]


class BodySolver(Protocol):
    """What a body solver answers (module docstring)."""

    def solve(self, x: np.ndarray, E: np.ndarray, forces: np.ndarray) -> BodySolution: ...


#: the body solvers by kind, each built as ``SOLVERS[kind](x_ref, bodies, model)``
SOLVERS = {"general": GeneralBodySD, "rigid": RigidBodyHydro, "far": BodyFarField}


def solver_kind(model: HydroModel, n_spheres: int, n_bodies: int, gap: float = np.inf) -> str:
    """Which body solver ``model`` asks for, for n_spheres spheres in n_bodies bodies whose smallest
    inter-body surface gap is ``gap`` (units of a): "far" beyond ``model.body_far_gap`` (level FTS,
    two bodies or more); else "rigid" where :class:`RigidBodyHydro` implements the model (level FTS
    with lubrication; N >= 2 spheres, and two spheres only as two one-sphere bodies); else "general"."""
    g = model.body_far_gap
    if g is not None and gap > g and n_bodies >= 2 and model.level == "FTS":
        return "far"
    if supports(model) and n_spheres >= 2 and not (n_spheres <= 2 and n_bodies != n_spheres):
        return "rigid"
    return "general"


def body_solver(x_ref: np.ndarray, bodies, model: HydroModel, gap: float = np.inf) -> BodySolver:
    """The body solver that ``model`` asks for (:func:`solver_kind`), built for centres x_ref (N, 3)
    grouped by ``bodies`` (ids or a ``bodymap.BodyMap``)."""
    x_ref = np.asarray(x_ref, dtype=float)
    bm = BodyMap.of(bodies)
    return SOLVERS[solver_kind(model, x_ref.shape[0], bm.n_bodies, gap)](x_ref, bm, model)
