"""make setup's last step: build the numba caches of the compiled kernels (engines/jit.py) once.

A kernel wrapped by ``engines.jit.lazy_njit`` is compiled on its first call and cached beside its
module (``__pycache__/*.nbi``, ``*.nbc``); without this step the first encounter run in a fresh
checkout compiles every kernel it meets (several seconds each, once per checkout).  Here each kernel
is called once through the code that uses it, with the argument types of the runs (float64 and int64
arrays): two monomers and a doublet with a monomer in the rigid stepper, and the far-field grand
mobility at every level (which also stores the lubrication spline table of each level,
engines.hydrodynamics.lubrication: 0.27 s a process otherwise).  Returns in well under a second (numba not imported) where every kernel's
cache is newer than its source file; numba missing: nothing to build (the numpy paths run).
"""
from __future__ import annotations

import glob
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

#: (module file, kernel function) of every lazy_njit kernel (tests/test_sphere_alpha.py checks the list is complete)
KERNELS = (("engines/dynamics/rigid.py", "_move_kernel"), ("engines/dynamics/rigid.py", "_closest_kernel"),
           ("engines/hydrodynamics/bodies.py", "_two_sphere_kernel"), ("engines/hydrodynamics/bodies.py",
                                                                       "_project_kernel"),
           ("engines/hydrodynamics/bodymap.py", "_pose_kernel"), ("engines/hydrodynamics/compiled.py", "_fill"))


def fresh() -> bool:
    """Whether every kernel has a cache index newer than its source file (for this Python)."""
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    for path, fn in KERNELS:
        src = os.path.join(ROOT, path)
        mod = os.path.splitext(os.path.basename(path))[0]
        idx = glob.glob(os.path.join(os.path.dirname(src), "__pycache__", f"{mod}.{fn}-*.{tag}.nbi"))
        if not idx or max(os.path.getmtime(f) for f in idx) < os.path.getmtime(src):
            return False
    return True


def build() -> None:
    import numpy as np

    from engines.aggregates import builtin_aggregate
    from engines.config import RunConfig
    from engines.dynamics import encounter_system
    from engines.hydrodynamics import HydroModel, mobility_solve

    cfg = RunConfig()
    a = cfg.radius
    for pair in (("monomer", "monomer"), ("doublet", "monomer")):
        ci, cj = (builtin_aggregate(n, a).centres for n in pair)
        x = np.vstack([ci, cj + np.array([0.3, 1.5, -3.0]) * a])      # within the lubrication range
        body = np.repeat([0, 1], [len(ci), len(cj)])
        st = encounter_system(cfg, body)
        v = st.velocities(x)
        st.move(x, v, v.U, v.Om, 1e-3)
        st.min_inter_gap(x)
    x = np.array([[0.0, 0.0, 0.0], [2.5, 0.0, 0.0], [0.0, 3.0, 1.0]]) * a
    for level in ("F", "FT", "FTS"):
        mobility_solve(x, a, cfg.viscosity, cfg.flow, model=HydroModel(level=level, backend="numba"))


def main() -> int:
    from engines import jit
    if not jit.AVAILABLE or fresh():
        return 0
    t0 = time.perf_counter()
    build()
    state = "built" if fresh() else "built (some kernel caches are still missing: they compile on first use)"
    print(f"setup: numba kernel caches {state} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
