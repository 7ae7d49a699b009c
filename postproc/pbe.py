"""Population balance of shear aggregation with the collision efficiencies: the discrete Smoluchowski
equation (scipy) and a stochastic Marcus-Lushnikov / Gillespie Monte Carlo with the same kernel.

Equations (``docs/paper_results.md``): for number concentrations N_k (1/m^3) of aggregates of k
primary spheres, k = 1..K,

    dN_k/dt = 1/2 sum_{i+j=k} beta_ij N_i N_j - N_k sum_{j=1..K} beta_kj N_j,
    beta_ij = alpha_ij (4/3) gamma (R_i + R_j)^3          (eq 10 with the efficiency alpha_ij)

with R_k = a k_R k^(1/d_R) (:class:`RadiusLaw`, fitted to a library's R_out(n) by
:func:`fit_radius_law`).  Truncation: an aggregate that would exceed K spheres leaves the system
and its mass is booked in ``lost`` (dM_lost/dt = 1/2 sum_{i+j>K} (i+j) beta_ij N_i N_j, in
monomers per m^3), so sum_k k N_k + lost = N_0 holds to the solver's tolerance.  The Monte Carlo
simulates the same truncated system in a volume V (integer counts, same kernel, an event between
sizes i < j at rate beta_ij c_i c_j / V, between two of size i at beta_ii c_i (c_i - 1) / (2 V)):
its mean over realisations tends to the ODE solution as V grows (finite-size corrections O(1/(N_0 V))).

Pure numpy/scipy (figures: matplotlib Agg); no ``yade``.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Union

import numpy as np
from scipy.integrate import solve_ivp

from engines.outputs import write_sidecar

__all__ = ["RadiusLaw", "fit_radius_law", "shear_kernel", "alpha_matrix", "PBESolution", "solve_pbe",
           "monte_carlo", "MonteCarloRun", "mean_size", "time_to_mean_size", "growth_figure"]


@dataclass(frozen=True)
class RadiusLaw:
    """R_k = radius * prefactor * k^exponent (m); a fractal power law, exponent = 1/d_f.

    n_range: the sizes the law was fitted on (None: not fitted)."""

    radius: float
    prefactor: float = 1.0
    exponent: float = 1.0 / 3.0
    n_range: Optional[tuple] = None

    def __post_init__(self) -> None:
        for name in ("radius", "prefactor", "exponent"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RadiusLaw: {name} must be finite and > 0, got {v}")

    def __call__(self, k) -> np.ndarray:
        return self.radius * self.prefactor * np.asarray(k, float) ** self.exponent


def fit_radius_law(n: Sequence[int], r_out_m: Sequence[float], radius: float) -> RadiusLaw:
    """Least squares of ln(R_out/a) = ln k_R + (1/d_R) ln n over a library (e.g. its summary.csv
    columns n, r_out_m); needs two distinct sizes."""
    n = np.asarray(n, float)
    r = np.asarray(r_out_m, float)
    if n.shape != r.shape or n.size == 0:
        raise ValueError("n and r_out_m must be non-empty and of one length")
    if np.any(n < 1) or np.any(~np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("sizes must be >= 1 and R_out finite and > 0")
    if np.ptp(n) == 0:
        raise ValueError("need at least two distinct sizes to fit R_out(n)")
    A = np.column_stack([np.ones_like(n), np.log(n)])
    (lk, e), *_ = np.linalg.lstsq(A, np.log(r / radius), rcond=None)
    return RadiusLaw(radius=float(radius), prefactor=float(np.exp(lk)), exponent=float(e),
                     n_range=(int(n.min()), int(n.max())))


def alpha_matrix(K: int, alpha: Union[float, np.ndarray, Callable]) -> np.ndarray:
    """alpha_ij for sizes 1..K as a (K, K) matrix: a number, a (K, K) array, or a vectorised
    callable alpha(i, j) of the sizes (e.g. a fitted correlation with SA per size)."""
    i, j = np.meshgrid(np.arange(1, K + 1), np.arange(1, K + 1), indexing="ij")
    if callable(alpha):
        a = np.asarray(alpha(i, j), float)
    else:
        a = np.broadcast_to(np.asarray(alpha, float), (K, K))
    if a.shape != (K, K):
        raise ValueError(f"alpha must give a ({K}, {K}) matrix, got shape {a.shape}")
    if np.any(~np.isfinite(a)) or np.any(a < 0):
        raise ValueError("alpha must be finite and >= 0")
    if not np.allclose(a, a.T, rtol=1e-12, atol=0):
        raise ValueError("alpha_ij must be symmetric (alpha_ij = alpha_ji)")
    return np.array(a)


def shear_kernel(K: int, shear_rate: float, radius_law: RadiusLaw, alpha=1.0) -> np.ndarray:
    """beta_ij = alpha_ij (4/3) gamma (R_i + R_j)^3 (m^3/s), sizes 1..K."""
    if not (math.isfinite(shear_rate) and shear_rate > 0):
        raise ValueError(f"shear_rate must be finite and > 0, got {shear_rate}")
    R = radius_law(np.arange(1, K + 1))
    return alpha_matrix(K, alpha) * (4.0 / 3.0) * shear_rate * (R[:, None] + R[None, :]) ** 3


def _check_kernel(beta) -> np.ndarray:
    b = np.asarray(beta, float)
    if b.ndim != 2 or b.shape[0] != b.shape[1] or b.shape[0] < 1:
        raise ValueError(f"beta must be a square (K, K) matrix, got shape {b.shape}")
    if np.any(~np.isfinite(b)) or np.any(b < 0) or not np.allclose(b, b.T, rtol=1e-12, atol=0):
        raise ValueError("beta must be finite, >= 0 and symmetric")
    return b


def _initial(n0, K):
    n0 = np.asarray(n0, float)
    if n0.ndim == 0:
        n0 = np.concatenate([[float(n0)], np.zeros(K - 1)])
    if n0.shape != (K,) or np.any(n0 < 0) or np.any(~np.isfinite(n0)):
        raise ValueError(f"initial concentrations must be a number (monomers) or K = {K} values >= 0")
    return n0


@dataclass(frozen=True)
class PBESolution:
    """t (s), N (len(t), K) number concentrations (1/m^3) of sizes 1..K, lost (monomers/m^3 beyond K)."""

    t: np.ndarray
    N: np.ndarray
    lost: np.ndarray

    @property
    def mass(self) -> np.ndarray:
        """sum_k k N_k + lost (monomers/m^3): conserved."""
        return self.N @ np.arange(1, self.N.shape[1] + 1) + self.lost


def solve_pbe(beta, n0, t_eval, method: str = "LSODA", rtol: float = 1e-8, atol: Optional[float] = None) -> PBESolution:
    """The truncated discrete Smoluchowski equation (module doc) from n0 (monomers/m^3, or K values)
    at times t_eval (s, increasing, from 0 or later); scipy's solve_ivp."""
    b = _check_kernel(beta)
    K = b.shape[0]
    y0 = np.concatenate([_initial(n0, K), [0.0]])
    t_eval = np.asarray(t_eval, float)
    if t_eval.ndim != 1 or t_eval.size == 0 or np.any(np.diff(t_eval) < 0) or t_eval[0] < 0:
        raise ValueError("t_eval must be non-empty, >= 0 and increasing")
    size = np.arange(1, K + 1)
    S = size[:, None] + size[None, :]
    inside = S <= K
    idx = np.where(inside, S - 1, K)          # product's slot; K collects the lost ones
    total = S.astype(float)

    def rhs(_t, y):
        N = y[:K]
        P = b * N[:, None] * N[None, :]
        gain = 0.5 * np.bincount(idx.ravel(), weights=P.ravel(), minlength=K + 1)[:K]
        dN = gain - N * (b @ N)
        lost = 0.5 * np.sum(P[~inside] * total[~inside])
        return np.concatenate([dN, [lost]])

    def jac(_t, y):
        N = y[:K]
        J = np.zeros((K + 1, K + 1))
        BN = b * N[None, :]                   # d(P_ij)/dN_i = b_ij N_j
        for k in range(1, K):                 # gain of size k+1 from i + j = k + 1
            i = np.arange(k)
            J[k, i] += BN[i, k - 1 - i]       # 1/2 * 2 (symmetry)
        J[:K, :K] -= np.diag(b @ N) + N[:, None] * b
        J[K, :K] = np.sum(np.where(~inside, b * total * N[None, :], 0.0), axis=1)
        return J

    t0 = min(0.0, float(t_eval[0]))
    sol = solve_ivp(rhs, (t0, float(t_eval[-1])), y0, method=method, t_eval=t_eval, rtol=rtol,
                    atol=atol if atol is not None else 1e-12 * float(y0.sum()), jac=jac)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return PBESolution(t=sol.t, N=sol.y[:K].T, lost=sol.y[K])


@dataclass(frozen=True)
class MonteCarloRun:
    """One realisation: t (s), counts (len(t), K) per volume, as concentrations N = counts / V, lost, events."""

    t: np.ndarray
    N: np.ndarray
    lost: np.ndarray
    events: int
    volume: float


def monte_carlo(beta, n0: float, volume: float, t_eval, rng: np.random.Generator, max_events: int = 10_000_000) -> MonteCarloRun:
    """Marcus-Lushnikov process (Gillespie's direct method) of the truncated system: n0 monomers/m^3 in
    ``volume`` m^3 (round(n0 V) particles), states recorded at t_eval (s, increasing)."""
    b = _check_kernel(beta)
    K = b.shape[0]
    m0 = int(round(float(n0) * float(volume)))
    if m0 < 2:
        raise ValueError(f"n0 * volume = {n0 * volume:g}: need at least 2 particles")
    t_eval = np.asarray(t_eval, float)
    if t_eval.ndim != 1 or t_eval.size == 0 or np.any(np.diff(t_eval) < 0) or t_eval[0] < 0:
        raise ValueError("t_eval must be non-empty, >= 0 and increasing")
    c = np.zeros(K, np.int64)
    c[0] = m0
    out = np.zeros((len(t_eval), K))
    lost_out = np.zeros(len(t_eval))
    lost, t, k_out, events = 0, 0.0, 0, 0
    while k_out < len(t_eval):
        sizes = np.flatnonzero(c)
        cs = c[sizes].astype(float)
        rate = b[np.ix_(sizes, sizes)] * np.outer(cs, cs)
        rate[np.diag_indices_from(rate)] = 0.5 * b[sizes, sizes] * cs * (cs - 1)
        rate = np.triu(rate) / volume
        flat = rate.ravel()
        total = flat.sum()
        t_next = t + rng.exponential(1.0 / total) if total > 0 else math.inf
        while k_out < len(t_eval) and t_eval[k_out] < t_next:
            out[k_out] = c
            lost_out[k_out] = lost
            k_out += 1
        if k_out >= len(t_eval):
            break
        if events >= max_events:
            raise RuntimeError(f"more than {max_events} events")
        e = int(np.searchsorted(np.cumsum(flat), rng.random() * total, side="right"))
        e = min(e, flat.size - 1)
        a, bb = sizes[e // len(sizes)], sizes[e % len(sizes)]
        c[a] -= 1
        c[bb] -= 1
        s = a + bb + 2                          # sizes are index + 1
        if s <= K:
            c[s - 1] += 1
        else:
            lost += s
        t = t_next
        events += 1
    return MonteCarloRun(t=t_eval, N=out / volume, lost=lost_out / volume, events=events, volume=float(volume))


# --------------------------------------------------------------------------- growth and its figure
def mean_size(N: np.ndarray) -> np.ndarray:
    """Number-average size sum k N_k / sum N_k of the retained population, per time."""
    N = np.atleast_2d(N)
    k = np.arange(1, N.shape[1] + 1)
    return (N @ k) / N.sum(axis=1)


def time_to_mean_size(t, size, target: float) -> float:
    """First time the mean size reaches ``target`` (linear interpolation; inf if never)."""
    t, size = np.asarray(t, float), np.asarray(size, float)
    above = np.flatnonzero(size >= target)
    if above.size == 0:
        return math.inf
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (target - size[k - 1]) * (t[k] - t[k - 1]) / (size[k] - size[k - 1]))


def growth_figure(path: str, solutions: dict, shear_rate: float, meta: Optional[dict] = None,
                  target_sizes: Sequence[float] = (2.0, 3.0, 5.0)) -> dict:
    """Mean size against gamma t for several kernels (``solutions``: label -> PBESolution, the first the
    reference, e.g. alpha = 1); PNG + JSON sidecar with the curves and how much later each reaches
    the target mean sizes (ratio of times to the reference's).  Returns the sidecar dict."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not solutions:
        raise ValueError("no solutions to plot")
    labels = list(solutions)
    ref = labels[0]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    data, slower = {}, {}
    t_ref = {s: time_to_mean_size(solutions[ref].t, mean_size(solutions[ref].N), s) for s in target_sizes}
    for lab in labels:
        sol = solutions[lab]
        m = mean_size(sol.N)
        ax.plot(shear_rate * sol.t, m, label=lab)
        data[lab] = {"gamma_t": (shear_rate * sol.t).tolist(), "mean_size": m.tolist(),
                     "lost_fraction": (sol.lost / sol.mass).tolist()}
        slower[lab] = {str(s): (time_to_mean_size(sol.t, m, s) / t_ref[s]
                                if math.isfinite(t_ref[s]) and t_ref[s] > 0 else None) for s in target_sizes}
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel("number-average size (primary spheres)")
    ax.legend()
    ax.set_title("discrete Smoluchowski equation, shear kernel")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    side = dict(meta or {}, figure="mean size vs gamma t", reference=ref, curves=data,
                time_ratio_to_reference=slower)
    write_sidecar(path, side)
    return side
