"""Inertialess dynamics: one step controller and the systems it advances (pure, no ``yade``).

* ``control``: :class:`StepControl` (the scheme: embedded Runge-Kutta rk5 (the default for rigid
  bodies) or rk3, adaptive Heun (the default for flexible aggregates), fixed Euler),
  :func:`advance` (one accepted step of any system, state in and out), :func:`integrate` (the
  pure driver).
* ``step``: :class:`Step` (one accepted step), :class:`StepError`, the controller constants.
* ``rk``: the embedded Runge-Kutta pairs on the rotation group, with dense output.
* ``rigid``: :class:`RigidStepper`, rigid aggregates (state: sphere centres); :func:`move_rigid`.
* ``flexible``: :class:`FlexibleStepper`, free spheres held by JKR bonds and Becker-Briesen
  springs, the normal bond stiffness implicit (state: :class:`FlexibleState`).
* ``modes``: :data:`MODES`, the one registry of how an aggregate can be simulated ("rigid",
  "flexible"), and :func:`encounter_system`, the system of an encounter.

The YADE adapter (``engines.yade.engine``) calls :func:`advance` once per YADE step.
"""
from .control import SCHEMES, Integration, Step, StepControl, StepError, System, advance, integrate
from .flexible import (FlexibleState, FlexibleStepper, FlexibleVelocities, aggregate_angular_velocity,
                       to_bond_equilibrium)
from .modes import FLEXIBLE_COLUMNS, MODES, Mode, encounter_system
from .rigid import PairLaw, RigidStepper, RigidVelocities, move_rigid, rotvec_matrix

__all__ = ["MODES", "Mode", "FLEXIBLE_COLUMNS", "encounter_system", "PairLaw", "SCHEMES", "StepControl", "StepError", "Step", "System", "Integration", "advance", "integrate",
           "RigidStepper", "RigidVelocities", "move_rigid", "rotvec_matrix",
           "FlexibleStepper", "FlexibleState", "FlexibleVelocities", "aggregate_angular_velocity",
           "to_bond_equilibrium"]
