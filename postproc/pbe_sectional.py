"""A mass-conserving sectional population balance: the fixed pivot technique of Kumar & Ramkrishna
(Chem. Eng. Sci. 51 (1996) 1311-1332) on a geometric size grid, the gel-time estimate, and the
analytic solutions it is checked against.

Grid (:func:`size_grid`): pivots x_1 = 1, 2, ..., m (every size while the geometric spacing would be
below one sphere, m = ceil(1/(r - 1))), then m r, m r^2, ... up to the first pivot >= ``max_size``.
On the integer pivots the method is the discrete Smoluchowski equation itself.

Fixed pivot (their eq 26 for pure aggregation): N_i (1/m^3) is the number of aggregates represented
by pivot x_i.  An event between pivots j and k makes v = x_j + x_k; with x_i <= v < x_{i+1} the new
aggregate is shared between the two pivots as

    eta_i = (x_{i+1} - v)/(x_{i+1} - x_i),   eta_{i+1} = (v - x_i)/(x_{i+1} - x_i),

so that each event conserves number (eta_i + eta_{i+1} = 1) and mass (eta_i x_i + eta_{i+1} x_{i+1} = v)
exactly:

    dN_i/dt = sum_{j >= k} (1 - delta_jk / 2) eta_i(x_j + x_k) beta_jk N_j N_k - N_i sum_k beta_ik N_k.

A v beyond the last pivot cannot be represented: its mass is booked in ``lost``
(dL/dt = 1/2 sum_{v > x_M} v beta_jk N_j N_k, primaries/m^3), so sum_i x_i N_i + L = N_0 holds to the
solver's tolerance and ``mass_retained`` = 1 - L/N_0 is the mass balance.  Solver: scipy's BDF with the
analytic Jacobian (LSODA fails on grids beyond 1e6 spheres with a gelling kernel: the large pivots'
rates make the system very stiff).  The run stops (an event of
``solve_ivp``) when the loss reaches ``loss_limit``: past it the grid no longer holds the population.

Gelation (kernels of homogeneity > 1): the second moment M2 = sum x^2 N diverges at the gel time
t_gel, and the Smoluchowski equation of finite aggregates stops describing the mass after it.
:func:`gel_time_estimate` extrapolates the last state of a run: t_gel ~ t + M2 / (dM2/dt) (exact for
M2 ~ 1/(t_gel - t), the product kernel's law, an estimate otherwise; tested on the product kernel).

Analytic solutions for N_k(0) = N_0 delta_k1 (tau = beta_0 N_0 t), the checks of ``tests/test_pbe_sectional.py``:

* constant beta_0 (Smoluchowski 1917): N_k = N_0 (tau/2)^(k-1) / (1 + tau/2)^(k+1);
* sum beta_0 (i + j) (Golovin, Izv. Geophys. Ser. 5 (1963) 482): T = 1 - e^(-tau),
  N_k = N_0 (1 - T) (k T)^(k-1) e^(-k T) / k!;
* product beta_0 i j before the gel point tau = 1 (McLeod, Q. J. Mech. Appl. Math. 15 (1962) 193;
  Ernst, Ziff & Hendriks 1984): N_k = N_0 k^(k-3) tau^(k-1) e^(-k tau) / (k-1)!.

Pure numpy/scipy; no ``yade``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import gammaln

__all__ = ["SizeGrid", "size_grid", "FixedPivot", "SectionalSolution", "solve_sectional", "gel_time_estimate",
           "time_to_mean_size", "constant_kernel_solution", "sum_kernel_solution", "product_kernel_solution"]


@dataclass(frozen=True)
class SizeGrid:
    """Pivots x (primary spheres, increasing, x[0] = 1), the geometric ratio and the largest size asked."""

    x: np.ndarray
    ratio: float
    max_size: float

    def to_dict(self) -> dict:
        return {"method": "fixed pivot (Kumar & Ramkrishna 1996) on a geometric grid", "ratio": self.ratio,
                "pivots": len(self.x), "integer_pivots": int(np.sum(self.x == np.round(self.x))),
                "largest_pivot": float(self.x[-1]), "max_size_asked": self.max_size,
                "x": [float(v) for v in self.x]}


def size_grid(max_size: float = 1e5, ratio: float = 2.0 ** 0.25) -> SizeGrid:
    """The grid of the module doc: integers 1..m, then geometric with ``ratio`` to >= ``max_size``."""
    if not (math.isfinite(ratio) and 1.0 < ratio <= 2.0):
        raise ValueError(f"grid ratio must lie in (1, 2], got {ratio}")
    if not (math.isfinite(max_size) and 2 <= max_size <= 1e15):
        raise ValueError(f"max_size must lie in [2, 1e15] primary spheres, got {max_size}")
    m = int(math.ceil(1.0 / (ratio - 1.0 + 1e-15)))
    ints = np.arange(1.0, min(m, math.ceil(max_size)) + 1.0)
    if ints[-1] >= max_size:
        return SizeGrid(x=ints, ratio=float(ratio), max_size=float(max_size))
    k = int(math.ceil(math.log(max_size / ints[-1]) / math.log(ratio) - 1e-12))
    geo = ints[-1] * ratio ** np.arange(1, k + 1)
    return SizeGrid(x=np.concatenate([ints, geo]), ratio=float(ratio), max_size=float(max_size))


class FixedPivot:
    """The right-hand side and Jacobian of the fixed pivot equations (module doc) for pivots ``x`` and a
    symmetric kernel matrix ``beta`` (m^3/s) between them; state y = (N_1..N_M, L)."""

    def __init__(self, x, beta):
        x = np.asarray(x, float)
        b = np.asarray(beta, float)
        M = x.size
        if b.shape != (M, M) or np.any(~np.isfinite(b)) or np.any(b < 0) or not np.allclose(b, b.T, rtol=1e-12, atol=0):
            raise ValueError(f"beta must be a finite, non-negative, symmetric ({M}, {M}) matrix")
        if M < 1 or x[0] != 1 or np.any(np.diff(x) <= 0):
            raise ValueError("pivots must increase from 1")
        self.x, self.beta, self.M = x, b, M
        v = x[:, None] + x[None, :]
        i = np.clip(np.searchsorted(x, v, side="right") - 1, 0, M - 1)   # x_i <= v
        inside = v <= x[-1] * (1 + 1e-14)
        hi = np.minimum(i + 1, M - 1)
        span = np.where(hi > i, x[hi] - x[i], 1.0)
        w_hi = np.where((hi > i) & inside, (v - x[i]) / span, 0.0)
        self.lo = np.where(inside, i, M).ravel()          # slot M: beyond the grid (mass lost)
        self.hi = np.where(inside, hi, M).ravel()
        self.w_lo = np.where(inside, 1.0 - w_hi, 0.0).ravel()
        self.w_hi = w_hi.ravel()
        self.lost_v = np.where(inside, 0.0, v)
        self.col = np.tile(np.arange(M), M)               # the k of each flattened (j, k)
        self.row = np.repeat(np.arange(M), M)             # the j

    def rhs(self, _t, y):
        M, b = self.M, self.beta
        N = y[:M]
        bn = b @ N
        P = (b * N[:, None] * N[None, :]).ravel()
        gain = 0.5 * (np.bincount(self.lo, weights=self.w_lo * P, minlength=M + 1)
                      + np.bincount(self.hi, weights=self.w_hi * P, minlength=M + 1))[:M]
        lost = 0.5 * float(self.lost_v.ravel() @ P)
        return np.concatenate([gain - N * bn, [lost]])

    def jac(self, _t, y):
        M, b = self.M, self.beta
        N = y[:M]
        Q = (b * N[None, :]).ravel()                      # d(1/2 sum_jk P_jk ...)/dN_j = sum_k ... b_jk N_k
        J = np.zeros((M + 1, M + 1))
        g = (np.bincount(self.lo * M + self.row, weights=self.w_lo * Q, minlength=(M + 1) * M)
             + np.bincount(self.hi * M + self.row, weights=self.w_hi * Q, minlength=(M + 1) * M))
        J[:, :M] = g.reshape(M + 1, M)
        J[M, :M] = (self.lost_v * b) @ N
        J[:M, :M] -= np.diag(b @ N) + N[:, None] * b
        return J


@dataclass(frozen=True)
class SectionalSolution:
    """t (s), N (len(t), M) per pivot x (1/m^3), lost (primaries/m^3 beyond the grid), n0 (monomers/m^3),
    stopped ("end": the last time asked; "loss limit": the loss reached the limit at t[-1])."""

    t: np.ndarray
    x: np.ndarray
    N: np.ndarray
    lost: np.ndarray
    n0: float
    stopped: str

    def moment(self, p: int) -> np.ndarray:
        return self.N @ self.x ** p

    @property
    def mass_retained(self) -> np.ndarray:
        """sum x N / N_0 per time: the fraction of the initial mass left in the grid's sizes."""
        return self.moment(1) / self.n0 if self.n0 > 0 else np.ones(len(self.t))

    @property
    def mean_size(self) -> np.ndarray:
        """Number-average size M1/M0 (primary spheres) of the modelled population."""
        m0 = self.moment(0)
        return np.divide(self.moment(1), m0, out=np.ones_like(m0), where=m0 > 0)

    @property
    def mass_mean_size(self) -> np.ndarray:
        """Mass-average size M2/M1 (primary spheres)."""
        m1 = self.moment(1)
        return np.divide(self.moment(2), m1, out=np.ones_like(m1), where=m1 > 0)


def solve_sectional(x, beta, n0: float, t_eval, loss_limit: Optional[float] = 1e-3, rtol: float = 1e-8,
                    method: str = "BDF", until_stop: Optional[int] = None) -> SectionalSolution:
    """The fixed pivot equations (module doc) from n0 monomers/m^3 at times t_eval (s, >= 0, increasing);
    stops early when the mass beyond the grid reaches ``loss_limit`` x n0 (None: never).  ``until_stop``:
    instead of t_eval's points, that many points evenly from 0 to where the run stopped (t_eval[-1] or the
    loss limit; the solver's dense output).  n0 = 0: the empty system, zero at every time (no solver call)."""
    fp = FixedPivot(x, beta)
    n0 = float(n0)
    if not (math.isfinite(n0) and n0 >= 0):
        raise ValueError(f"n0 must be finite and >= 0, got {n0}")
    t_eval = np.asarray(t_eval, float)
    if t_eval.ndim != 1 or t_eval.size == 0 or np.any(np.diff(t_eval) <= 0) or t_eval[0] < 0 or not np.all(np.isfinite(t_eval)):
        raise ValueError("t_eval must be non-empty, finite, >= 0 and strictly increasing")
    if loss_limit is not None and not (0 < loss_limit < 1):
        raise ValueError(f"loss_limit must lie in (0, 1), got {loss_limit}")
    if until_stop is not None and until_stop < 2:
        raise ValueError(f"until_stop must be >= 2 points, got {until_stop}")
    M = fp.M
    if n0 == 0 or not np.any(fp.beta > 0):
        t = np.linspace(0.0, t_eval[-1], until_stop) if until_stop else t_eval
        N = np.zeros((t.size, M))
        N[:, 0] = n0
        return SectionalSolution(t=t, x=fp.x, N=N, lost=np.zeros(t.size), n0=n0, stopped="end")
    y0 = np.zeros(M + 1)
    y0[0] = n0
    events = None
    if loss_limit is not None:
        def limit(_t, y):
            return y[M] - loss_limit * n0
        limit.terminal, limit.direction = True, 1
        events = limit
    sol = solve_ivp(fp.rhs, (0.0, float(t_eval[-1])), y0, method=method, t_eval=None if until_stop else t_eval,
                    rtol=rtol, atol=1e-14 * n0, jac=fp.jac, events=events, dense_output=bool(until_stop))
    if sol.status < 0:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    stopped = "loss limit" if sol.status == 1 else "end"
    if until_stop:
        t = np.linspace(0.0, float(sol.t[-1]), until_stop)
        y = sol.sol(t)
        if stopped == "loss limit":                  # the event's own state at the last time
            y[:, -1] = sol.y_events[0][0]
    else:
        t, y = sol.t, sol.y
        if stopped == "loss limit":                  # keep the event's state as the last time
            t = np.r_[t, sol.t_events[0][0]]
            y = np.column_stack([y, sol.y_events[0][0]])
    return SectionalSolution(t=t, x=fp.x, N=np.maximum(y[:M].T, 0.0), lost=y[M], n0=n0, stopped=stopped)


def gel_time_estimate(x, beta, sol: SectionalSolution) -> float:
    """t_gel ~ t + M2/(dM2/dt) at the last state of ``sol`` (module doc; s).  inf where M2 does not grow."""
    fp = FixedPivot(x, beta)
    y = np.r_[sol.N[-1], sol.lost[-1]]
    dm2 = float(fp.rhs(0.0, y)[:fp.M] @ fp.x ** 2)
    m2 = float(sol.N[-1] @ fp.x ** 2)
    return float(sol.t[-1] + m2 / dm2) if dm2 > 0 else math.inf


def time_to_mean_size(t, size, target: float) -> float:
    """First time the mean size ``size`` (per time ``t``) reaches ``target`` (linear interpolation; inf if never)."""
    t, size = np.asarray(t, float), np.asarray(size, float)
    above = np.flatnonzero(size >= target)
    if above.size == 0:
        return math.inf
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (target - size[k - 1]) * (t[k] - t[k - 1]) / (size[k] - size[k - 1]))


def _sizes(k):
    k = np.asarray(k, float)
    if np.any(k < 1) or np.any(k != np.round(k)):
        raise ValueError("analytic solutions are for integer sizes k >= 1")
    return k


def constant_kernel_solution(k, tau: float) -> np.ndarray:
    """N_k/N_0 for the constant kernel at tau = beta_0 N_0 t (module doc)."""
    k = _sizes(k)
    return np.exp((k - 1) * math.log(tau / 2) - (k + 1) * math.log1p(tau / 2)) if tau > 0 else (k == 1) * 1.0


def sum_kernel_solution(k, tau: float) -> np.ndarray:
    """N_k/N_0 for beta_0 (i + j) at tau = beta_0 N_0 t (Golovin; module doc)."""
    k = _sizes(k)
    if tau <= 0:
        return (k == 1) * 1.0
    T = -math.expm1(-tau)
    return np.exp(math.log1p(-T) + (k - 1) * np.log(k * T) - k * T - gammaln(k + 1))


def product_kernel_solution(k, tau: float) -> np.ndarray:
    """N_k/N_0 for beta_0 i j at tau = beta_0 N_0 t < 1, before the gel point (module doc)."""
    k = _sizes(k)
    if not (0 <= tau < 1):
        raise ValueError(f"the product kernel's solution holds before gelation (0 <= tau < 1), got {tau}")
    if tau == 0:
        return (k == 1) * 1.0
    return np.exp((k - 3) * np.log(k) + (k - 1) * math.log(tau) - k * tau - gammaln(k))
