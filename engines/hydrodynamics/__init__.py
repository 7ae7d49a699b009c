"""Stokesian Dynamics (Durlofsky, Brady & Bossis 1987; the paper's eqs 1-3).

Public entry point: :func:`mobility_solve` (SI in and out).  See ARCHITECTURE.md
for the unit convention and matrix layout.

Modules (dimensionless inside, a = mu = 1): ``levels`` (what F, FT, FTS resolve;
matrix indices), ``basis`` (5-vectors), ``farfield`` (RPY grand mobility M_inf),
``near_contact`` (basis of the near-contact model), ``two_sphere`` (exact two-sphere
resistance), ``lubrication`` (pair corrections R2B_exact - R2B_inf), ``resistance``
(grand resistance R, ``ft_system``), ``ftsystem`` (the products of R that the solve
needs), ``solve`` (:func:`mobility_solve`), ``compiled`` (the numba far-field kernel);
rigid bodies: ``bodymap`` (the body map, the kinematics J, the bodies' frames), ``bodies``
(repeated rigid-body SD solves), ``body_far`` (the body-level far field), ``solvers`` (the one
interface of the three and the factory that picks one from a HydroModel).
"""
from .resistance import HydroModel, OverlapError, grand_resistance
from .solve import MobilityResult, mobility_solve

__all__ = ["mobility_solve", "MobilityResult", "HydroModel", "OverlapError", "grand_resistance"]
