"""Embedded Runge-Kutta steps for rigid bodies on the rotation group, with dense output.

Pure kernel (no ``yade``).  Used by :func:`engines.dynamics.control.advance` for the
schemes ``"rk3"`` (Bogacki & Shampine 1989, 3(2), FSAL: 3 evaluations per step) and
``"rk5"`` (Dormand & Prince 1980, 5(4), FSAL: 6 per step) of systems whose velocities do
not depend on the step (``implicit = False``: the rigid bodies of
:mod:`engines.dynamics.rigid`).

Orientations as exact rotations (Runge-Kutta-Munthe-Kaas; Iserles, Munthe-Kaas, Norsett &
Zanna 2000, sec 5).  Each moving unit k (a body) has its centre X_k and an orientation
Q_k(t) = exp([theta_k(t)]x) Q_k(t_n); the rotation vector theta_k obeys

    d theta / dt = dexp^-1_theta(Omega) = Omega - theta x Omega / 2
                   + (1 - (|theta|/2) cot(|theta|/2)) / |theta|^2  theta x (theta x Omega)

(Omega the spatial angular velocity), an ODE in a vector space starting at theta = 0, to which
the Runge-Kutta pair is applied together with dX/dt = U.  The state after a step is the exact
rigid motion (X_n + dX, exp([theta]x)) that the system's ``move`` applies, i.e. the constant
velocities U = dX/h, Omega = theta/h over the step (what the YADE engine sets on DOF-blocked
clumps).

Error measure (units of the sphere radius a): the difference of the embedded pair per unit,
in the *relative pose* of the units when there are several (the common translation does not
change an encounter's outcome):

    err = max_k ( |delta X_k - mean_l delta X_l| + |delta theta_k| l_k ) / (a tol_eff)

(one unit: |delta X| + |delta theta| l), l_k the unit's lever arm (``system.lever``).  The
tolerance loosens with the smallest gap g between units at the step's start,
tol_eff = tol min(max_loosen, max(1, g / gap_scale)) (StepControl): an error of 1e-4 a
matters at a gap of 0.01 a, less at 10 a.  Every stage state passes the system's gap guard
(``admissible``; a stage that fails it retries the step GUARD_SHRINK = 0.5 times shorter); a
system may also cap the first trial step (``step_cap(state, start)``: the rigid system's gap
closing rate), so that the guard rarely has to reject.  The step sizes are the PI controller's
(below).

Dense output, used to locate events (contact, the miss plane) and the smallest gap inside a
step (:class:`Dense`): rk5, the free fourth-order continuous extension of Dormand-Prince
(Shampine 1986) on (dX, theta); rk3, the cubic Hermite interpolant of the end points (both
derivatives are known: the FSAL stage), third order.  (The Hermite interpolant on rk5 steps
left the min gap of close misses up to 1 % off at tol 1e-4 a: the interpolant, not the step,
set the error.)

Step-size control: a PI controller (Gustafsson 1991; Hairer & Wanner, Solving ODEs II, sec
IV.2).  With k = q + 1 (q the lower order) and r = max(err/tol_eff, 1e-10) the error ratio, an
accepted step proposes h_new = h fac, fac = 0.9 r_n^(-0.7/k) r_(n-1)^(0.4/k) (r_(n-1) the
previous accepted step's ratio) bounded to [0.2, 5], at most 1 right after a rejection, and
h_new at most dt_max.  The approach to contact, where the error grows step after step, then
costs few rejected steps.  The first step (no previous ratio) takes fac = min(100, 0.9
r^(-1/k)) instead: it may grow up to 100 times (its error ratio says how far the initial guess
was from the tolerance).  A step with err > tol_eff is rejected and retried with h max(0.2,
0.9 r^(-1/k)).  The constants are in :mod:`engines.dynamics.step`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .step import (GUARD_SHRINK, PI_I, PI_P, RK_FIRST_GROWTH, RK_MAX_GROWTH, RK_MAX_SHRINK, RK_SAFETY, Step,
                   StepError)

__all__ = ["Tableau", "BS3", "DP5", "TABLEAUX", "Dense", "dexpinv", "loosening", "rk_advance", "truncated",
           "positions_at"]


@dataclass(frozen=True)
class Tableau:
    """An explicit embedded Runge-Kutta pair (Butcher tableau); the last stage is at the new state (FSAL)."""

    name: str
    a: tuple          # lower-triangular rows a[i] (length i) for stages i = 1..s-1
    b: tuple          # weights of the higher-order solution (propagated)
    b_low: tuple      # weights of the embedded lower-order solution
    order_low: int    # q: the error estimate is O(h^(q+1))
    dense: Optional[tuple] = None   # continuous extension: rows P[i] with b_i(s) = sum_j P[i][j] s^(j+1)

    @property
    def stages(self) -> int:
        return len(self.b)


BS3 = Tableau(
    "rk3",
    a=((1 / 2,), (0.0, 3 / 4), (2 / 9, 1 / 3, 4 / 9)),
    b=(2 / 9, 1 / 3, 4 / 9, 0.0),
    b_low=(7 / 24, 1 / 4, 1 / 3, 1 / 8),
    order_low=2,
)

DP5 = Tableau(
    "rk5",
    a=((1 / 5,), (3 / 40, 9 / 40), (44 / 45, -56 / 15, 32 / 9),
       (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
       (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
       (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)),
    b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0),
    b_low=(5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40),
    order_low=4,
    # the free fourth-order continuous extension of Dormand-Prince 5(4) (Shampine 1986, Math. Comp.
    # 46, 135; Hairer, Norsett & Wanner, Solving ODEs I, sec II.6): b_i(s), b_i(1) = b_i
    dense=((1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432),
           (0.0, 0.0, 0.0, 0.0),
           (0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799),
           (0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072),
           (0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632),
           (0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844),
           (0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423)),
)

TABLEAUX = {t.name: t for t in (BS3, DP5)}


def dexpinv(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """d theta/dt for Q = exp([theta]x) Q0 rotating at spatial angular velocity w (rows: units)."""
    th2 = np.einsum("kj,kj->k", theta, theta)
    th = np.sqrt(th2)
    small = th < 1e-4
    safe = np.where(small, 1.0, th)
    half = 0.5 * safe
    coef = np.where(small, 1.0 / 12.0 + th2 / 720.0, (1.0 - half / np.tan(half)) / (safe * safe))
    txw = _cross(theta, w)
    return w - 0.5 * txw + coef[:, None] * _cross(theta, txw)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b for (K, 3) arrays (np.cross's generic path costs more than the arithmetic)."""
    out = np.empty_like(b)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


@dataclass(frozen=True)
class Dense:
    """Dense output of one step: per unit, translation dX(tau) and rotation vector theta(tau).

    h: the step (s); dX, th: the increments over the whole step; U0, K0 and U1, K1: dX/dt and
    d theta/dt at the start and at the end.  With ``stages`` (the tableau's continuous extension P
    and every stage's (U, K)): dX(tau) = h sum_i b_i(s) U_i, s = tau/h (rk5: fourth order);
    otherwise the cubic Hermite interpolant of the end points (third order; rk3).
    :meth:`velocities` gives the constant velocities that carry the start state to the
    interpolated state at tau (for the system's ``move``).
    """

    h: float
    dX: np.ndarray
    th: np.ndarray
    U0: np.ndarray
    K0: np.ndarray
    U1: np.ndarray
    K1: np.ndarray
    stages: Optional[tuple] = None   # (P (S, 4), Us (S, K, 3), Ks (S, K, 3))

    def increments(self, tau: float):
        """(dX(tau), theta(tau)) per unit."""
        s = tau / self.h
        if self.stages is not None:
            P, Us, Ks = self.stages
            w = self.h * (P @ np.array([s, s * s, s ** 3, s ** 4]))
            # = np.tensordot(w, Us, axes=1), bit for bit (the same (1, S) x (S, 3K) product that tensordot
            # forms, without its Python overhead)
            w1 = w.reshape(1, -1)
            S = w1.shape[1]
            return (np.dot(w1, Us.reshape(S, -1)).reshape(Us.shape[1:]),
                    np.dot(w1, Ks.reshape(S, -1)).reshape(Ks.shape[1:]))
        h10 = (s ** 3 - 2 * s ** 2 + s) * self.h
        h01 = -2 * s ** 3 + 3 * s ** 2
        h11 = (s ** 3 - s ** 2) * self.h
        return (h10 * self.U0 + h01 * self.dX + h11 * self.U1,
                h10 * self.K0 + h01 * self.th + h11 * self.K1)

    def velocities(self, tau: float):
        """(U, Omega): constant velocities over [0, tau] that reach the interpolated state at tau."""
        if tau <= 0:
            return self.U0.copy(), self.K0.copy()
        dX, th = self.increments(tau)
        return dX / tau, th / tau


def _error(dX_err: np.ndarray, th_err: np.ndarray, lever: np.ndarray, radius: float) -> float:
    if dX_err.shape[0] > 1:
        dX_err = dX_err - dX_err.mean(axis=0)
    e = np.linalg.norm(dX_err, axis=1) + np.linalg.norm(th_err, axis=1) * lever
    return float(e.max() / radius)


def loosening(control, gap: float, radius: float) -> float:
    """The factor tol_eff / tol at a smallest gap ``gap`` (m) between units (module docstring)."""
    if not np.isfinite(gap):
        return 1.0
    return float(min(control.max_loosen, max(1.0, gap / (control.gap_scale * radius))))


def _reusable(previous, state, radius: float) -> bool:
    """Whether ``previous`` (a Step) ended at ``state`` (so its last stage is this step's first)."""
    if previous is None or previous.end is None or not isinstance(state, np.ndarray):
        return False
    return state.shape == previous.end_state.shape and \
        float(np.max(np.abs(state - previous.end_state))) <= 1e-9 * radius


def rk_advance(system, state, proposal: float, tableau: Tableau, previous=None):
    """One accepted embedded-RK step of ``system`` from ``state`` (see the module docstring).

    ``previous``: the step taken before (None for the first): its last stage is reused as this
    step's first when it ended at ``state`` (FSAL), and its error ratio enters the PI control.
    Returns a :class:`~engines.dynamics.step.Step` whose ``dense`` is a :class:`Dense`, ``end`` the velocities at the
    new state, ``ratio`` the error ratio err / tol_eff.
    """
    c = system.control
    evaluations = 0
    v1 = previous.end if _reusable(previous, state, system.radius) else None
    if v1 is None:
        v1 = system.velocities(state, 0.0)
        evaluations += 1
    lever = system.lever(state, v1)
    tol0 = c.tolerance(tableau.name)
    tol = tol0 * loosening(c, getattr(v1, "min_gap", np.inf), system.radius)
    h = min(proposal, system.dt_max)
    cap = getattr(system, "step_cap", None)
    if cap is not None:
        h = min(h, cap(state, v1))
    rejected = 0
    s = tableau.stages
    U1, W1 = v1.U, v1.Om
    while True:
        if h < c.dt_min:
            raise StepError(
                f"time step {h:.3g} s fell below dt_min = {c.dt_min:.3g} s (tol = {tol0:g} a); "
                f"the motion cannot be integrated stably at this tolerance")
        Us, Ks, vs = [U1], [W1], [v1]
        ok = True
        for i in range(1, s):
            row = tableau.a[i - 1]
            dX = h * sum(a * u for a, u in zip(row, Us) if a != 0.0)
            th = h * sum(a * k for a, k in zip(row, Ks) if a != 0.0)
            trial = system.move(state, v1, dX / h, th / h, h)
            if not system.admissible(state, v1, trial):
                ok = False
                break
            v = system.velocities(trial, h)
            evaluations += 1
            vs.append(v)
            Us.append(v.U)
            Ks.append(dexpinv(th, v.Om))
        if not ok:
            h *= GUARD_SHRINK
            rejected += 1
            continue
        db = [bh - bl for bh, bl in zip(tableau.b, tableau.b_low)]
        dX_err = h * sum(d * u for d, u in zip(db, Us) if d != 0.0)
        th_err = h * sum(d * k for d, k in zip(db, Ks) if d != 0.0)
        err = _error(dX_err, th_err, lever, system.radius) / tol
        k = tableau.order_low + 1.0
        if err <= 1.0:
            dX = h * sum(b * u for b, u in zip(tableau.b, Us) if b != 0.0)
            th = h * sum(b * k_ for b, k_ in zip(tableau.b, Ks) if b != 0.0)
            r = max(err, 1e-10)
            if previous is None or previous.ratio is None:
                fac = min(RK_FIRST_GROWTH, RK_SAFETY * r ** (-1.0 / k))
            else:
                fac = RK_SAFETY * r ** (-PI_I / k) * max(previous.ratio, 1e-10) ** (PI_P / k)
                fac = min(RK_MAX_GROWTH, max(RK_MAX_SHRINK, fac))
            if rejected:
                fac = min(fac, 1.0)        # no growth right after a rejection
            ext = None if tableau.dense is None else (np.asarray(tableau.dense), np.asarray(Us), np.asarray(Ks))
            dense = Dense(h, dX, th, U1, W1, Us[-1], Ks[-1], ext)
            return Step(h, dX / h, th / h, err * tol, min(h * fac, system.dt_max), rejected, evaluations, v1,
                        dense=dense, end=vs[-1], end_state=trial, ratio=err)
        h *= max(RK_MAX_SHRINK, RK_SAFETY * err ** (-1.0 / k))
        rejected += 1


def truncated(step, tau: float):
    """The step cut at tau (0 < tau <= step.dt) along its dense output (an event inside the step)."""
    U, Om = step.dense.velocities(tau)
    return Step(tau, U, Om, step.err, step.dt_next, step.rejected, step.evaluations, step.start,
                dense=None, end=None, end_state=None, ratio=step.ratio)


def positions_at(step, system, state, tau: float):
    """The system's state at tau inside ``step`` (from its dense output)."""
    U, Om = step.dense.velocities(tau)
    return system.move(state, step.start, U, Om, max(tau, 1e-300))

