"""Aggregates of equal spheres: geometry, morphology, Monte Carlo aggregation, library growth.

Pure kernels (numpy/scipy, no ``yade``); SI units.

* ``geometry``: the aggregate file format and its validation, builtins (monomer, doublet,
  rod:N, tetrahedron), random orientation, placement, merging (re-exported here).
* ``formats``: the particle-code formats (LAMMPS data, LAMMPS/LIGGGHTS dump, extended XYZ) in and
  out, and ``resolve_aggregate`` (a builtin or a file of any format).
* ``morphology``: R_out (exact minimal enclosing ball), inertia ellipsoid and shape
  anisotropy (eqs 12-15), radius of gyration, fractal fit.
* ``montecarlo``: Monte Carlo sampling of shear-aggregation events (eq 10, sec 2.2).
* ``growth``: a library grown by the Monte Carlo with any realisation of its events
  (flux-weighted impact points, contact-gap closing, size sink); the DEM realisation itself
  is ``engines.yade.realise``.
"""
from .geometry import (BUILTIN_NAMES, DEFAULT_CONTACT_TOL, DEFAULT_OVERLAP_TOL, RADIUS_REL_TOL, Aggregate,
                       AggregateError, builtin_aggregate, load_aggregate, merge_aggregates, place_aggregate,
                       random_quaternion, random_rotation, randomly_oriented, save_aggregate,
                       validate_aggregate)
from .formats import load_any, resolve_aggregate, save_any

__all__ = ["AggregateError", "Aggregate", "DEFAULT_OVERLAP_TOL", "DEFAULT_CONTACT_TOL", "RADIUS_REL_TOL",
           "BUILTIN_NAMES", "validate_aggregate", "load_aggregate", "save_aggregate", "builtin_aggregate",
           "resolve_aggregate", "random_rotation", "random_quaternion", "place_aggregate", "randomly_oriented", "merge_aggregates",
           "load_any", "save_any"]
