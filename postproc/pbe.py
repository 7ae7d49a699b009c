"""Population balance of shear aggregation with the collision efficiencies of the alpha table.

Three solvers of one equation (``docs/pbe.md``): for number concentrations N(x) (1/m^3) of aggregates
of x primary spheres,

    dN_k/dt = 1/2 sum_{i+j=k} beta_ij N_i N_j - N_k sum_j beta_kj N_j,
    beta_ij = alpha_ij (4/3) gamma (R_i + R_j)^3          (eq 10 with the efficiency alpha_ij)

with R the radius law of ``postproc.pbe_kernel`` (R_1 = a exactly; the fitted law for n >= 2).

* :func:`run_growth` (the report's and the command line's): the mass-conserving sectional method of
  ``postproc.pbe_sectional`` (fixed pivot on a geometric grid to >= 1e4 spheres), the mass balance,
  the gel time of the finite grid, what of the kernel lay outside the data (``postproc.pbe_figure``
  draws it);
* :func:`solve_pbe`: the discrete equation truncated at K (an aggregate beyond K leaves; its mass is
  booked in ``lost``: sum_k k N_k + lost = N_0), for small K and the checks;
* :func:`monte_carlo`: the Marcus-Lushnikov process (Gillespie's direct method) in a volume V, of
  the truncated system or, with a kernel function, of the whole one: its mean tends to the
  deterministic solution as N_0 V grows (finite-size corrections O(1/(N_0 V))).

Command line::

    python3 -m postproc.pbe (--alpha VALUE | --alpha-table alpha_table.csv) --out pbe.csv
        [--library DIR | --radius-law PREFACTOR,EXPONENT] [--figure pbe.png] [the GrowthParams options]

writes the moments per time of alpha = 1 and of the alpha given (CSV + JSON sidecar: grid, radius
law, mass balance, gel time, extrapolation) and optionally the figure; bad input: one line, status 2.
Pure numpy/scipy (figures: matplotlib Agg); no ``yade``.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Union

import numpy as np
from scipy.integrate import solve_ivp

from engines.cli import InputError, add_dataclass_options, dataclass_from_args, input_errors, run_script
from engines.colloids.params import ColloidParams
from engines.config import RunConfig
from engines.outputs import check_writable, write_frame, write_sidecar

from . import alpha_table as at
from . import pbe_figure as pfig
from . import pbe_kernel as pk
from . import pbe_sectional as ps

__all__ = ["shear_kernel", "alpha_matrix", "PBESolution", "solve_pbe", "monte_carlo", "MonteCarloRun", "mean_size",
           "GrowthParams", "Curve", "run_growth", "alpha_from_table", "monte_carlo_check",
           "write_growth", "main"]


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


def shear_kernel(K: int, shear_rate: float, radius_law: pk.RadiusLaw, alpha=1.0) -> np.ndarray:
    """beta_ij = alpha_ij (4/3) gamma (R_i + R_j)^3 (m^3/s), sizes 1..K (R_1 = a: ``pbe_kernel.RadiusLaw``)."""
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

    if not np.any(y0 > 0):                    # the empty system: nothing happens (no solver call)
        return PBESolution(t=t_eval, N=np.zeros((t_eval.size, K)), lost=np.zeros(t_eval.size))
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
    """Marcus-Lushnikov process (Gillespie's direct method): n0 monomers/m^3 in ``volume`` m^3
    (round(n0 V) particles), states recorded at t_eval (s, increasing).  ``beta``: a (K, K) matrix
    (the truncated system of sizes 1..K, module doc), or a vectorised kernel ``beta(i, j)`` (m^3/s) of
    integer sizes (e.g. ``pbe_kernel.shear_beta``'s law): then nothing is truncated (K = the number of
    particles) and the run stands beside the sectional solution."""
    m0 = int(round(float(n0) * float(volume)))
    if m0 < 2:
        raise ValueError(f"n0 * volume = {n0 * volume:g}: need at least 2 particles")
    if callable(beta):
        K, kernel = m0, beta
    else:
        b = _check_kernel(beta)
        K = b.shape[0]

        def kernel(i, j):
            return b[i - 1, j - 1]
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
        rate = np.asarray(kernel(sizes[:, None] + 1, sizes[None, :] + 1), float) * np.outer(cs, cs)
        rate[np.diag_indices_from(rate)] *= 0.5 * (cs - 1) / cs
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


# --------------------------------------------------------------------------- mean size
def mean_size(N: np.ndarray) -> np.ndarray:
    """Number-average size sum k N_k / sum N_k of the retained population, per time."""
    N = np.atleast_2d(N)
    k = np.arange(1, N.shape[1] + 1)
    return (N @ k) / N.sum(axis=1)


# --------------------------------------------------------------------------- the sectional growth run
@dataclass(frozen=True)
class GrowthParams:
    """The population balance's run (SI); defaults: the paper's Table 1 and its suspension (sec 2.2).

    radius: primary-sphere radius a, m (Table 1: 500 nm)
    shear_rate: shear rate gamma, 1/s (Table 1: 10)
    volume_fraction: solid volume fraction phi of the monomers at t = 0 (sec 2.2: 1e-4)
    max_size: largest aggregate the size grid holds, primary spheres (1e4 .. 1e12)
    grid_ratio: ratio of consecutive pivots of the geometric size grid, in (1, 2]
    strain: gamma t at which the run ends, unless the loss limit comes first
    loss_limit: fraction of the initial mass allowed beyond the grid, in (0, 0.01]; the run stops there
    times: output times, evenly spaced in gamma t (2 .. 100000)
    """

    radius: float = ColloidParams.radius
    shear_rate: float = RunConfig.shear_rate
    volume_fraction: float = 1e-4
    max_size: float = 1e5
    grid_ratio: float = 2.0 ** 0.25
    strain: float = 1e5
    loss_limit: float = 1e-3
    times: int = 400

    def __post_init__(self) -> None:
        checks = (("radius", 0, 1e-3), ("shear_rate", 0, 1e9), ("volume_fraction", 0, 0.74),
                  ("strain", 0, 1e12), ("loss_limit", 0, 0.01))
        for name, lo, hi in checks:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name} must be a number in ({lo:g}, {hi:g}], got {v!r}")
        if not (math.isfinite(self.max_size) and 1e4 <= self.max_size <= 1e12):
            raise ValueError(f"max_size must lie in [1e4, 1e12] primary spheres, got {self.max_size!r}")
        if not (math.isfinite(self.grid_ratio) and 1.0 < self.grid_ratio <= 2.0):
            raise ValueError(f"grid_ratio must lie in (1, 2], got {self.grid_ratio!r}")
        if not (isinstance(self.times, int) and 2 <= self.times <= 100000):
            raise ValueError(f"times must be an integer in [2, 100000], got {self.times!r}")

    @property
    def n0(self) -> float:
        """Monomers per m^3: phi / (4/3 pi a^3)."""
        return self.volume_fraction / (4.0 / 3.0 * math.pi * self.radius ** 3)

    @property
    def monomer_rate(self) -> float:
        """beta_11 N_0 at alpha = 1 with R_1 = a: (4/3) gamma (2a)^3 N_0 = 8 phi gamma / pi (1/s)."""
        return 8.0 * self.volume_fraction * self.shear_rate / math.pi


@dataclass(frozen=True)
class Curve:
    """One kernel's run: its alpha (None: 1), the sectional solution, the finite grid's gel time estimate
    (s; ``pbe_sectional.gel_time_estimate``), the same on smaller and larger grids, what lay outside the data."""

    label: str
    alpha: Optional[pk.AlphaModel]
    sol: ps.SectionalSolution
    gel_time_s: float
    gel_time_vs_max_size: dict
    extrapolated: dict


def _solve(params: GrowthParams, grid: ps.SizeGrid, beta: np.ndarray, times: int) -> ps.SectionalSolution:
    """Run to the strain or the loss limit, ``times`` outputs evenly up to where it stopped."""
    return ps.solve_sectional(grid.x, beta, params.n0, [params.strain / params.shear_rate],
                              loss_limit=params.loss_limit, until_stop=times)


def _extrapolated(sol: ps.SectionalSolution, beta: np.ndarray, law: pk.RadiusLaw,
                  alpha: Optional[pk.AlphaModel], shear_rate: float) -> dict:
    x, N, n0 = sol.x, sol.N, sol.n0
    out = {}
    for what, n_max in (("radius_law", law.n_range[1] if law.n_range else None),
                        ("alpha", alpha.n_max if alpha is not None else None)):
        if n_max is None:
            out[what] = {"data": None, "note": "a model choice without data (nothing extrapolated)" if what == "alpha"
                         else "a given law, not fitted"}
            continue
        beyond = (N[:, x > n_max] @ x[x > n_max]) / n0 if n0 > 0 else np.zeros(len(sol.t))
        passed = np.flatnonzero(sol.mass_mean_size > n_max)
        out[what] = {"data_largest_size": float(n_max), "mass_fraction_beyond_at_end": float(beyond[-1]),
                     "gamma_t_mass_mean_size_passes_it": float(shear_rate * sol.t[passed[0]]) if passed.size else None}
    if alpha is not None and alpha.n_max is not None:
        mask = alpha.outside(x[:, None], x[None, :])
        rates = np.einsum("ij,ti,tj->t", beta, N, N)
        outside = np.einsum("ij,ti,tj->t", beta * mask, N, N)
        frac = np.divide(outside, rates, out=np.zeros_like(rates), where=rates > 0)
        out["alpha"].update(source=alpha.source, mass_ratio_range=list(alpha.q_range) if alpha.q_range else None,
                            collision_rate_fraction_outside_at_end=float(frac[-1]),
                            collision_rate_fraction_outside_max=float(frac.max()),
                            rule="alpha held at the data's edge beyond it (a size > data_largest_size or a mass "
                                 "ratio outside mass_ratio_range)")
    sizes = [v["data_largest_size"] for v in out.values() if "data_largest_size" in v]
    out["data_largest_size"] = float(min(sizes)) if sizes else None
    return out


def run_growth(params: GrowthParams, law: pk.RadiusLaw, alphas: dict, gel_trend: Sequence[float] = (1e4, 1e6)) -> dict:
    """The sectional population balance (module doc) for each ``alphas`` entry (label -> AlphaModel, or
    None for alpha = 1): label -> :class:`Curve`.  ``gel_trend``: the other largest sizes whose grids' gel
    times are recorded beside this grid's (how the gel time depends on the grid's top)."""
    grid = ps.size_grid(params.max_size, params.grid_ratio)
    curves = {}
    for label, alpha in alphas.items():
        beta = pk.shear_beta(grid.x, params.shear_rate, law, alpha)
        sol = _solve(params, grid, beta, params.times)
        trend = {}
        for mx in sorted(set(gel_trend) | {params.max_size}):
            g = ps.size_grid(mx, params.grid_ratio)
            b = pk.shear_beta(g.x, params.shear_rate, law, alpha)
            s = _solve(params, g, b, 2)
            trend[f"{mx:g}"] = params.shear_rate * ps.gel_time_estimate(g.x, b, s)
        curves[label] = Curve(label=label, alpha=alpha, sol=sol, gel_time_s=ps.gel_time_estimate(grid.x, beta, sol),
                              gel_time_vs_max_size=trend,
                              extrapolated=_extrapolated(sol, beta, law, alpha, params.shear_rate))
    return curves


def monte_carlo_check(params: GrowthParams, law: pk.RadiusLaw, alpha: Optional[pk.AlphaModel], t_eval,
                      particles: int = 1000, runs: int = 4, seed: int = 0) -> dict:
    """The Marcus-Lushnikov process of the same kernel, untruncated (the kernel on every size up to
    ``particles``): mean and standard error over ``runs`` realisations of ``particles`` monomers of the
    number-average size at t_eval (s)."""
    if not (isinstance(particles, int) and 2 <= particles <= 5000):
        raise ValueError(f"particles must be an integer in [2, 5000], got {particles!r}")
    sizes = np.arange(1, particles + 1, dtype=float)        # every size the process can make: nothing truncated
    beta = pk.shear_beta(sizes, params.shear_rate, law, alpha)
    rng = np.random.default_rng(seed)
    vol = particles / params.n0
    runs_n = np.array([mean_size(monte_carlo(beta, params.n0, vol, t_eval, rng).N) for _ in range(runs)])
    return {"t_s": np.asarray(t_eval, float).tolist(), "mean_size": runs_n.mean(axis=0).tolist(),
            "stderr": (runs_n.std(axis=0, ddof=1) / math.sqrt(runs)).tolist() if runs > 1 else None,
            "particles": particles, "runs": runs, "seed": seed}


def alpha_from_table(table, sa_of_size: Optional[Callable] = None, corr=None) -> pk.AlphaModel:
    """alpha(x_i, x_j) from an alpha table (``postproc.alpha_table.read_table``): its correlation (``corr``,
    else fitted here) at S.A.(x) (``sa_of_size``, else the table's own mean S.A. per size), or, when no
    correlation can be fitted, its particle-cluster pairs (one size 1) interpolated in ln(mass ratio)."""
    n_i, n_j = table["n_i"].to_numpy(float), table["n_j"].to_numpy(float)
    n_max = float(max(n_i.max(), n_j.max()))
    if sa_of_size is None:
        sa_of_size = pk.sa_per_size(np.r_[n_i, n_j], np.r_[table["sa_i"].to_numpy(float), table["sa_j"].to_numpy(float)])
    why = ""
    if corr is None:
        try:
            corr = at.fit_correlation(table)
        except ValueError as exc:
            why = str(exc)
    if corr is not None:
        return pk.alpha_from_correlation(corr, sa_of_size, n_max, label="alpha from the table (correlation)")
    pc = table[(np.minimum(n_i, n_j) == 1)]
    if len(pc) < 2:
        raise ValueError(f"no correlation could be fitted ({why}) and fewer than two particle-cluster pairs")
    q = np.maximum(pc["n_i"], pc["n_j"]).to_numpy(float) / np.minimum(pc["n_i"], pc["n_j"]).to_numpy(float)
    return pk.alpha_from_pairs(q, pc["alpha"].to_numpy(float), n_max, label="alpha from the table (particle-cluster pairs)")


def write_growth(path: str, params: GrowthParams, law: pk.RadiusLaw, curves: dict, meta: Optional[dict] = None) -> dict:
    """CSV (one row per curve and time: gamma t, moments, mass retained, N per pivot) + JSON sidecar."""
    import pandas as pd
    frames = []
    for c in curves.values():
        s = c.sol
        d = pd.DataFrame({"curve": c.label, "gamma_t": params.shear_rate * s.t, "t_s": s.t, "number_m3": s.moment(0),
                          "mean_size": s.mean_size, "mass_mean_size": s.mass_mean_size, "mass_retained": s.mass_retained})
        pivots = pd.DataFrame(s.N, columns=[f"N_{v:.6g}" for v in s.x])
        frames.append(pd.concat([d, pivots], axis=1))
    write_frame(path, pd.concat(frames, ignore_index=True))
    side = dict(meta or {}, **pfig.summary(params, law, curves))
    write_sidecar(path, side)
    return side


# --------------------------------------------------------------------------- command line
PROG = "python3 -m postproc.pbe"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="The sectional population balance of shear aggregation "
                                "(mean sizes against gamma t for alpha = 1 and the alpha given; docs/pbe.md).")
    a = p.add_mutually_exclusive_group(required=True)
    a.add_argument("--alpha", type=float, default=None, help="a constant collision efficiency in (0, 1]")
    a.add_argument("--alpha-table", default=None, help="an alpha table CSV (postproc.alpha_table): its correlation, "
                   "or its particle-cluster pairs when none can be fitted")
    p.add_argument("--library", default=None, help="an aggregate library folder: R_out(n) and S.A. from its summary.csv "
                   "(default: from the alpha table's aggregates)")
    p.add_argument("--radius-law", default=None, metavar="PREFACTOR,EXPONENT",
                   help="R_out(n) = a PREFACTOR n^EXPONENT for n >= 2 instead of a fit (R_out(1) = a always)")
    p.add_argument("--out", required=True, help="the CSV to write (+ .json sidecar)")
    p.add_argument("--figure", default=None, help="also draw the figure to this PNG (+ .json sidecar)")
    add_dataclass_options(p, GrowthParams)
    return p


def _radius_law(args, radius: float, lib, table) -> pk.RadiusLaw:
    if args.radius_law is not None:
        parts = args.radius_law.split(",")
        if len(parts) != 2:
            raise InputError(f"--radius-law: expected PREFACTOR,EXPONENT, got {args.radius_law!r}")
        return pk.RadiusLaw(radius, float(parts[0]), float(parts[1]))
    if lib is not None:
        return pk.fit_radius_law(lib["n"], lib["r_out_m"], radius)
    if table is not None:
        return pk.fit_radius_law(np.r_[table["n_i"], table["n_j"]], np.r_[table["r_out_i_m"], table["r_out_j_m"]], radius)
    raise InputError("no radius law: give --library DIR or --radius-law PREFACTOR,EXPONENT with a constant --alpha")


def _read_inputs(args):
    import pandas as pd
    params = dataclass_from_args(GrowthParams, args)
    lib = None
    if args.library is not None:
        summary = os.path.join(args.library, "summary.csv")
        if not os.path.isfile(summary):
            raise InputError(f"--library {args.library}: no summary.csv there")
        try:
            lib = pd.read_csv(summary)
        except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
            raise InputError(f"{summary}: not a library summary ({' '.join(str(exc).split())})") from None
        if not {"n", "r_out_m", "sa"} <= set(lib.columns) or len(lib) == 0:
            raise InputError(f"{summary}: needs rows with columns n, r_out_m, sa")
    table = None
    if args.alpha_table is not None:
        if not os.path.isfile(args.alpha_table):
            raise InputError(f"--alpha-table {args.alpha_table}: no such file")
        try:
            table = at.read_table(args.alpha_table)
        except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
            raise InputError(f"{args.alpha_table}: not an alpha table ({' '.join(str(exc).split())})") from None
        if len(table) == 0:
            raise InputError(f"{args.alpha_table}: no rows (a header only)")
    law = _radius_law(args, params.radius, lib, table)
    if table is None:
        alpha = pk.constant_alpha(args.alpha)
    else:
        sa = pk.sa_per_size(lib["n"], lib["sa"]) if lib is not None else None
        alpha = alpha_from_table(table, sa)
    return params, law, alpha


def _main(argv) -> int:
    args = build_parser().parse_args(argv)
    with input_errors():
        params, law, alpha = _read_inputs(args)
    check_writable(args.out)
    check_writable(args.figure, "figure")
    curves = run_growth(params, law, {"alpha = 1": None, alpha.label: alpha})
    meta = {"alpha_table": args.alpha_table, "library": args.library, "alpha": alpha.to_dict()}
    side = write_growth(args.out, params, law, curves, meta)
    if args.figure:
        pfig.growth_figure(args.figure, params, law, curves, meta)
    for lab, c in side["curves"].items():
        print(f"{lab}: to gamma t = {c['gamma_t_end']:.4g} ({c['stopped']}), mass retained {c['mass_retained']:.5f}, "
              f"mean size {c['mean_size_end']:.4g}, gel at gamma t ~ {c['gel_gamma_t']:.4g} on this grid")
    print(args.out)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line (module doc); bad input: one line, status 2."""
    return run_script("pbe", _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
