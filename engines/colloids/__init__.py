"""Colloidal interactions (Frungieri & Vanni, section 2.1, eqs 4-9; Table 1 defaults).

* ``params``   : ``ColloidParams`` (validated, SI) and its derived JKR numbers.
* ``central``  : the laws as pure functions of the gap: van der Waals with retardation
  (eq 4), JKR bond (eqs 5-6), ``stable_time_step``.
* ``laws``     : which law acts on a pair: the joined law with hysteresis
  ``central_force(h, bonded, params) -> CentralForce(force, stiffness)``, the law between
  spheres of different rigid bodies (``UnbondedLaw``, with its reach) and the lifting
  of pair forces to sphere forces.
* ``contacts`` : ``ContactTable`` (per-contact state) whose ``update`` forms/breaks bonds,
  applies the Becker-Briesen springs (eqs 7-9) with plastic yield, and returns
  per-sphere forces and torques.

Sign conventions: gap h = r - 2a (> 0 apart); force positive = repulsive; stiffness =
-dF/dh.  See ``docs/colloids.md``.  No ``yade`` import.
"""
from .params import ColloidParams, RETARDATION_MODELS
from .central import (CentralForce, retardation_factor, vdw_force, vdw_energy, jkr_force,
                      stable_time_step, SK_SWITCH)
from .laws import UnbondedLaw, central_force, in_contact, interaction_reach, pair_forces
from .contacts import (ContactTable, ContactUpdate, as_rotation_matrices, spring_state,
                       spring_forces, torsion_angle)

__all__ = ["ColloidParams", "RETARDATION_MODELS", "CentralForce", "retardation_factor",
           "vdw_force", "vdw_energy", "jkr_force", "stable_time_step", "SK_SWITCH",
           "central_force", "in_contact", "UnbondedLaw", "interaction_reach", "pair_forces",
           "ContactTable", "ContactUpdate", "as_rotation_matrices", "spring_state", "spring_forces",
           "torsion_angle"]
