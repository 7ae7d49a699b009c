"""YADE adapters: the only engine code that imports ``yade``.

* ``scene``:   one scene type for both modes: each moving unit is a YADE body with all six
               DOFs blocked (a clump per rigid aggregate, or a lone sphere), so NewtonIntegrator
               keeps the Stokesian velocities the engine sets.
* ``engine``:  :class:`~engines.yade.engine.StokesianEngine`, one entry point per YADE step
               (PyRunner between ForceResetter and NewtonIntegrator) for any system of
               ``engines.dynamics``.
* ``runs``:    whole runs in the current process: one encounter, one aggregate in shear.
* ``realise``: the DEM realisation of a Monte Carlo aggregation event (paper sec 2.2).

Importing this package does not import ``yade``; its submodules do.  A process whose
``__main__`` is not a plain interpreter (mpi4py.futures or spawn workers) calls
:func:`prepare_import` before the first of them.
"""
from __future__ import annotations

import os

__all__ = ["prepare_import"]


def prepare_import() -> None:
    """Make this process ready to ``import yade`` (documented side effects, nothing else).

    * ``__main__.__builtins__`` becomes the builtins *module* if it is not one: yade's start-up
      runs ``__builtins__.x = ...`` in ``__main__``, and mpi4py.futures workers and spawn
      children have a dict (or nothing) there;
    * ``OMP_NUM_THREADS`` is set to 1 unless already set: yade's OpenMP would otherwise take
      every core, and a 40-sphere step costs 20x more (campaign workers already fill the cores).
    """
    import builtins
    import __main__

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if not isinstance(getattr(__main__, "__builtins__", None), type(builtins)):
        __main__.__builtins__ = builtins
