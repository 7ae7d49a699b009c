"""One step controller for inertialess (Stokesian) dynamics: embedded RK, adaptive Heun, fixed Euler.

Pure kernel (no ``yade``).  Physics: with negligible inertia (the paper's
eq 3) the velocities of a configuration follow from force balance, so the
motion is a first-order system dX/dt = V(X).  A *system* (rigid bodies,
:mod:`engines.dynamics.rigid`; bonded free spheres,
:mod:`engines.dynamics.flexible`) supplies the velocity function and the move
function; this module decides the steps, once for every system.

Schemes (:class:`StepControl`):

* ``"rk5"``, ``"rk3"``: embedded Runge-Kutta pairs (Dormand-Prince 5(4), Bogacki-Shampine
  3(2)) on the rotation group, with dense output and an error measure on the relative pose
  of the bodies (:mod:`engines.dynamics.rk`); systems without implicit terms (rigid
  bodies).  ``"auto"`` (default) picks rk5 for those and heun for the others.
* ``"euler"``: X_{n+1} = X_n + dt V(X_n) with the fixed step ``dt``; the
  paper's scheme (dt = 1e-7 s).
* ``"heun"``: explicit trapezoidal rule (second order).  Predictor
  X* = move(X_n, V(X_n), dt), corrector V = (V(X_n) + V(X*))/2.  The
  difference of the two stages,

      err = (dt/2) max_k ( |U*_k - U_k| + |Omega*_k - Omega_k| l_k ) / a,

  (k over the moving units: bodies or spheres; l_k their lever arm, a the
  sphere radius) estimates the local error of the embedded Euler step in
  units of a.  A step with err > ``tol`` is rejected and retried with
  dt (tol/err)^(1/2) * SAFETY (at least MAX_SHRINK dt); an accepted step
  proposes dt (tol/err)^(1/2) * SAFETY (at most MAX_GROWTH dt) for the next,
  bounded by the system's ``dt_max``.  A step that would need dt < ``dt_min``
  raises :class:`StepError` (it cannot be stable at that tolerance); nothing
  runs into NaN.
* A system may refuse a predictor (``admissible``): the rigid system's gap
  guard rejects a predictor that closes the smallest gap between bodies by
  more than ``gap_fraction`` of itself, so a step never jumps a contact; the
  step is halved (GUARD_SHRINK).
* A system whose velocities depend on the step (``implicit = True``: the
  linearly implicit bonds of flexible aggregates) is re-evaluated at the start
  of every trial step; otherwise the start velocities are computed once.

State in and out: :func:`advance` takes a state and the proposed step and
returns a :class:`Step` (what to apply, for how long, the next proposal);
it keeps no state of its own.  :func:`integrate` is the pure driver (no YADE)
that moves a state with the system's own move function, as YADE's
NewtonIntegrator moves DOF-blocked bodies.

Units: SI (s for steps, the sphere radius a for the tolerance).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Protocol, TypeVar

import numpy as np

from .rk import TABLEAUX, rk_advance, truncated
from .step import DEFAULT_TOL, GUARD_SHRINK, MAX_GROWTH, MAX_SHRINK, SAFETY, SCHEMES, Step, StepError

__all__ = ["StepControl", "StepError", "Step", "Integration", "System", "advance", "integrate", "SCHEMES",
           "DEFAULT_TOL", "SAFETY", "MAX_GROWTH", "MAX_SHRINK", "GUARD_SHRINK"]

@dataclass(frozen=True)
class StepControl:
    """Time-step control.

    scheme:   "rk3" (adaptive Bogacki-Shampine 3(2) on the rotation group, dense output; rigid
              bodies), "rk5" (Dormand-Prince 5(4), likewise), "heun" (adaptive, 2nd order; any
              system, the implicit bonds of flexible aggregates included), "euler" (fixed, the
              paper's scheme), or "auto" (default): rk5 for systems without implicit terms (rigid
              bodies), heun otherwise (flexible aggregates).  bench/bench_encounter.py measures
              the choice.
    dt:       the initial (adaptive) or fixed (euler) step, s.  Paper: 1e-7 s.
    tol:      adaptive schemes: local error tolerance per step, units of the sphere radius a;
              None (default): the scheme's DEFAULT_TOL (rk3/rk5 3e-5, heun 1e-4): :meth:`tolerance`.
    dt_min:   smallest step (s) the controller may take before raising StepError.
    max_strain_step: largest step in strain units (dt_max = this / shear rate).
    gap_fraction: largest fraction of the smallest inter-body gap one predictor may close.
    gap_scale, max_loosen: rk schemes: the tolerance at a smallest inter-body gap g is
        tol min(max_loosen, max(1, g / (gap_scale a))) (engines.dynamics.rk); max_loosen = 1
        keeps it fixed.  Defaults 0.5 a and 10 (x10 beyond a gap of 5 a), chosen by
        bench/bench_encounter.py: over 150 sampled encounters (mono-mono, doublet-mono, 5-5, 10-10,
        20-20; 30 each) no outcome changed against the converged reference, the largest min-gap error
        of missed encounters was 0.32 % and of max(y) - y0 0.0025 a (fixed tolerance: 0.15 %,
        0.0015 a), for 21-31 % less CPU per encounter.
    """

    scheme: str = field(default="auto", metadata={"choices": SCHEMES})
    dt: float = 1e-3
    tol: Optional[float] = field(default=None, metadata={"none_words": ("auto", "none")})
    dt_min: float = 1e-12
    max_strain_step: float = 1.0
    gap_fraction: float = 0.8
    gap_scale: float = 0.5
    max_loosen: float = 10.0

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        for name in ("dt", "tol", "dt_min", "max_strain_step", "gap_fraction", "gap_scale", "max_loosen"):
            v = getattr(self, name)
            if v is None and name == "tol":
                continue
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"StepControl.{name} must be a positive number, got {v}")
        if self.max_loosen < 1:
            raise ValueError(f"StepControl.max_loosen must be >= 1, got {self.max_loosen}")
        if self.gap_fraction >= 1:
            raise ValueError(f"StepControl.gap_fraction must be < 1, got {self.gap_fraction}")
        if self.dt_min > self.dt:
            raise ValueError(f"StepControl.dt_min ({self.dt_min}) exceeds dt ({self.dt})")

    def resolved(self, implicit: bool) -> str:
        """The scheme used for a system (``implicit``: its velocities depend on the step).

        "auto" -> "heun" for implicit systems, "rk5" otherwise; an rk scheme for an implicit
        system is refused (the explicit pairs cannot take the stiff bonds' implicit terms).
        """
        if self.scheme == "auto":
            return "heun" if implicit else "rk5"
        if implicit and self.scheme.startswith("rk"):
            raise ValueError(f"scheme {self.scheme!r} needs velocities that do not depend on the step; "
                             f"the flexible (implicit-bond) system takes 'heun' or 'euler'")
        return self.scheme

    def tolerance(self, scheme: str) -> float:
        """The local error tolerance (units of a) of the resolved ``scheme``: tol, or DEFAULT_TOL[scheme]."""
        return float(DEFAULT_TOL[scheme] if self.tol is None else self.tol)

    def max_step(self, rate: float) -> float:
        """dt_max = max_strain_step / rate (s); inf for a fluid at rest."""
        return self.max_strain_step / rate if rate > 0 else np.inf


S = TypeVar("S")   # a system's state
V = TypeVar("V")   # a system's velocities at one state (see System)


class System(Protocol[S, V]):
    """What :func:`advance` needs of a system (see the module docstring).

    control: its StepControl; dt_max: largest step (s); radius: the sphere radius a (m), the unit of
    the error; implicit: velocities depend on dt (re-evaluated for every trial step).  The
    velocities object has U, Om ((K, 3) per moving unit) and, for the YADE engine,
    sphere_forces (N, 3) and sphere_torques ((N, 3) or None).
    """

    control: StepControl
    dt_max: float
    radius: float
    implicit: bool

    def velocities(self, state: S, dt: float) -> V: ...

    def move(self, state: S, start: V, U: np.ndarray, Om: np.ndarray, dt: float) -> S: ...

    def lever(self, state: S, start: V) -> np.ndarray: ...

    def admissible(self, state: S, start: V, trial: S) -> bool: ...


def advance(system: System, state, proposal: float, previous: Optional[Step] = None) -> Step:
    """Take one accepted step of ``system`` from ``state``; ``proposal`` is the step to try first (s).

    ``previous``: rk schemes, the step taken before (its last stage is reused when it ended at
    ``state``; its error ratio enters the step-size control); ignored by the other schemes.
    """
    c = system.control
    scheme = c.resolved(system.implicit)
    if scheme in ("rk3", "rk5"):
        return rk_advance(system, state, proposal, TABLEAUX[scheme], previous=previous)
    if scheme == "euler":
        v = system.velocities(state, c.dt)
        return Step(c.dt, v.U, v.Om, 0.0, c.dt, 0, 1, v)
    dt = min(proposal, system.dt_max)
    tol = c.tolerance(scheme)
    rejected = evaluations = 0
    v1 = lever = None
    if not system.implicit:                 # the start velocities do not depend on the step
        v1 = system.velocities(state, dt)
        evaluations += 1
    while True:
        if dt < c.dt_min:
            raise StepError(
                f"time step {dt:.3g} s fell below dt_min = {c.dt_min:.3g} s (tol = {tol:g} a); "
                f"the motion cannot be integrated stably at this tolerance")
        if system.implicit:
            v1 = system.velocities(state, dt)
            evaluations += 1
        trial = system.move(state, v1, v1.U, v1.Om, dt)
        if not system.admissible(state, v1, trial):
            dt *= GUARD_SHRINK
            rejected += 1
            continue
        v2 = system.velocities(trial, dt)
        evaluations += 1
        if lever is None or system.implicit:
            lever = system.lever(state, v1)
        dx = 0.5 * dt * (np.linalg.norm(v2.U - v1.U, axis=1) + np.linalg.norm(v2.Om - v1.Om, axis=1) * lever)
        err = float(dx.max() / system.radius)
        if err <= tol:
            fac = MAX_GROWTH if err == 0 else min(MAX_GROWTH, SAFETY * np.sqrt(tol / err))
            return Step(dt, 0.5 * (v1.U + v2.U), 0.5 * (v1.Om + v2.Om), err, min(dt * fac, system.dt_max),
                        rejected, evaluations, v1)
        dt *= max(MAX_SHRINK, SAFETY * np.sqrt(tol / err))
        rejected += 1


@dataclass(frozen=True)
class Integration:
    """Result of :func:`integrate`: final state, time (s), steps, rejected trials, velocity evaluations."""

    state: Any
    t: float
    steps: int
    rejected: int
    evaluations: int


def integrate(system: System, state, t_end: float, callback: Optional[Callable] = None,
              max_steps: int = 10_000_000) -> Integration:
    """Pure driver (no YADE): advance ``state`` to ``t_end`` (s) with the system's move function.

    rk schemes end exactly at ``t_end`` (the last step is cut along its dense output); the others
    stop at the first step boundary at or beyond it.

    ``callback(t, state, step)`` runs after every accepted step (``step`` describes the step just
    taken from the old state, ``state`` is the new one); it may return True to stop early.
    """
    t, steps, rejected, evaluations = 0.0, 0, 0, 0
    proposal = system.control.dt
    step = None
    while t < t_end * (1 - 1e-12) and steps < max_steps:
        step = advance(system, state, proposal, step)
        if step.dense is not None and t + step.dt > t_end:   # rk: end exactly at t_end (dense output)
            step = truncated(step, t_end - t)
        state = system.move(state, step.start, step.U, step.Om, step.dt)
        proposal = step.dt_next
        t += step.dt
        steps += 1
        rejected += step.rejected
        evaluations += step.evaluations
        if callback is not None and callback(t, state, step):
            break
    return Integration(state, t, steps, rejected, evaluations)
