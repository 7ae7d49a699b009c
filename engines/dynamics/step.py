"""What one step of the controller is: :class:`Step`, :class:`StepError` and the controller constants.

The floor below :mod:`engines.dynamics.control` (the schemes and the driver) and
:mod:`engines.dynamics.rk` (the embedded Runge-Kutta steps): both build a :class:`Step` and read
these constants, and neither imports the other's caller.  Pure (imports only ``numpy`` and
:mod:`engines.errors`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Generic, Optional, TypeVar

import numpy as np

from ..errors import StepError

__all__ = ["Step", "StepError", "SCHEMES", "DEFAULT_TOL", "SAFETY", "MAX_GROWTH", "MAX_SHRINK", "GUARD_SHRINK",
           "RK_SAFETY", "RK_MAX_GROWTH", "RK_MAX_SHRINK", "RK_FIRST_GROWTH", "PI_I", "PI_P"]

SCHEMES = ("auto", "rk3", "rk5", "heun", "euler")

#: the tolerance (units of a) each adaptive scheme takes when StepControl.tol is None (the default),
#: chosen by bench/bench_encounter.py: rk at 1e-4 a left the min gap of close misses up to 1.2 % off
#: the converged reference (the accuracy target: 1 %), at 3e-5 a at most 0.45 %, for +20-27 %
#: evaluations; heun keeps its 1e-4 a (the flexible runs' setting)
DEFAULT_TOL = {"rk3": 3e-5, "rk5": 3e-5, "heun": 1e-4, "euler": 1e-4}

#: step-size control constants of the Heun controller (engines.dynamics.control)
SAFETY = 0.9
MAX_GROWTH = 2.0
MAX_SHRINK = 0.2
#: a step whose predictor (or any rk stage) fails the system's gap guard is retried this much shorter
GUARD_SHRINK = 0.5

#: step-size control constants of the embedded Runge-Kutta pairs (engines.dynamics.rk): safety factor,
#: the bounds of the PI controller's factor, the first step's largest growth, the PI exponents
RK_SAFETY = 0.9
RK_MAX_GROWTH = 5.0
RK_MAX_SHRINK = 0.2
RK_FIRST_GROWTH = 100.0
PI_I, PI_P = 0.7, 0.4

V = TypeVar("V")   # a system's velocities at one state (engines.dynamics.control.System)


@dataclass(frozen=True)
class Step(Generic[V]):
    """One accepted step: apply U, Om (per moving unit) for dt.

    err: the error estimate (units of a; 0 for euler); dt_next: the proposal for the next step;
    rejected: trial steps rejected before this one; evaluations: velocity evaluations it took;
    start: the system's velocities at the step's start state (forces, gaps, contact update ...);
    dense: rk schemes, the step's dense output (``rk.Dense``; None otherwise);
    end, end_state: rk schemes, the velocities at the new state and the new state itself (the
    first stage of the next step: FSAL); None otherwise; ratio: rk schemes, err / tol_eff.
    """

    dt: float
    U: np.ndarray
    Om: np.ndarray
    err: float
    dt_next: float
    rejected: int
    evaluations: int
    start: Any
    dense: Any = None
    end: Any = None
    end_state: Any = None
    ratio: Optional[float] = None
