"""The products of the grand resistance that ``mobility_solve`` needs: :class:`FTSystem`.

Stokesian Dynamics (Durlofsky, Brady & Bossis 1987, DBB eq 2.17; the paper's eqs 2-3):
with R = M_inf^-1 + C partitioned by [FT; S] unknowns (ARCHITECTURE.md layout),

    R_FU (V - V_inf) = F_ext + R_FE e_inf                  (eq 3)
    S_H = R_SE e_inf - R_SU (V - V_inf)                   (eq 2, level FTS)

so only R_FU is needed as a matrix; R_FE, R_SE and R_SU act on vectors.  An
:class:`FTSystem` holds R_FU and provides those products.  Two implementations,
built by ``resistance.ft_system``:

* :class:`DenseFTSystem`: slices of the full R of ``resistance.grand_resistance``
  (the reference path; also N = 2 and the levels F and FT);
* :class:`FactoredFTSystem`: level FTS without the full inverse of M_inf, M_inf^-1
  applied through the Cholesky factor of the permuted far-field mobility and the pair
  corrections C through their 22 x 22 blocks.

Dimensionless (a = mu = 1).
"""
from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.linalg import lapack

from . import levels

__all__ = ["FTSystem", "DenseFTSystem", "FactoredFTSystem"]


@dataclass(frozen=True)
class FTSystem(abc.ABC):
    """What ``mobility_solve`` needs of the grand resistance R (built by ``resistance.ft_system``).

    With R = M_inf^-1 + C (DBB eq 2.17; C = sum over pairs of R2B_exact - R2B_inf):

    * ``rff``: the dense (kN x kN) block R_FU = [M_inf^-1]_FF + C_FF, lubrication included
      (k = ``levels.Level.ft_unknowns``: 3, 6, 6 for F, FT, FTS).  This is the matrix that
      is factorised to solve eq 3.
    * :meth:`apply`, :meth:`apply_fe`, :meth:`apply_se`, :meth:`apply_su`, :meth:`stresslet`:
      the products R w, R_FE e, R_SE e, R_SU v (FTS only; e, v, w flat 5N / 6N / 11N vectors,
      ARCHITECTURE layout); ValueError at a level without the S block.
    * ``pairs``, ``gaps``, ``n_regularised``: the lubricated pairs, as in
      ``resistance.GrandResistance``.

    Two implementations: :class:`DenseFTSystem` (slices of the full R of
    ``resistance.grand_resistance``: the reference path, and N = 2, levels F and FT) and
    :class:`FactoredFTSystem` (level FTS without the full inverse of M_inf).
    """

    rff: np.ndarray
    level: str
    n: int
    pairs: np.ndarray
    gaps: np.ndarray
    n_regularised: int

    @abc.abstractmethod
    def apply(self, w: np.ndarray) -> np.ndarray:
        """R w (11N,) for a full (11N,) vector w (FTS)."""

    @abc.abstractmethod
    def apply_fe(self, e: np.ndarray) -> np.ndarray:
        """R_FE e (6N,) for a flat strain vector e (5N,)."""

    @abc.abstractmethod
    def apply_se(self, e: np.ndarray) -> np.ndarray:
        """R_SE e (5N,)."""

    @abc.abstractmethod
    def apply_su(self, v: np.ndarray) -> np.ndarray:
        """R_SU v (5N,) for a flat (U, Omega) vector v (6N,)."""

    @abc.abstractmethod
    def stresslet(self, e: np.ndarray, v: np.ndarray) -> np.ndarray:
        """R_SE e - R_SU v (5N,); with e = e_inf, v = V - V_inf it is S_H (eq 2)."""

    def _need_s(self) -> None:
        if not levels.level(self.level).has_stresslet:
            raise ValueError(f"level {self.level!r} has no stresslet (S) block")


@dataclass(frozen=True)
class DenseFTSystem(FTSystem):
    """:class:`FTSystem` as slices of ``full``, the whole R of ``resistance.grand_resistance``.

    The reference path (``resistance.ft_system(..., method="full")``), and what N = 2 (its closed
    form, no inversion) and the levels F and FT (no S block) use.
    """

    full: np.ndarray  # (kN, kN), layout of levels.global_indices(n, level)

    def apply(self, w: np.ndarray) -> np.ndarray:
        self._need_s()
        w = np.asarray(w, dtype=float)
        return self.full @ w

    def apply_fe(self, e: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        self._need_s()
        return self.full[:n6, n6:] @ e

    def apply_se(self, e: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        self._need_s()
        return self.full[n6:, n6:] @ e

    def apply_su(self, v: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        self._need_s()
        return self.full[n6:, :n6] @ v

    def stresslet(self, e: np.ndarray, v: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        self._need_s()
        return self.full[n6:, n6:] @ e - self.full[n6:, :n6] @ v


@dataclass(frozen=True)
class FactoredFTSystem(FTSystem):
    """:class:`FTSystem` at level FTS without the full inverse of M_inf (the fast path).

    ``factor``: the lower Cholesky factor L of the permuted far-field mobility
    P M_inf P^T = L L^T, P = [S; FT] (Fortran order, only the lower triangle is
    meaningful).  M_inf^-1 w takes two triangular solves with it (dpotrs, O(N^2)), and
    C w the pair blocks directly (O(P)): ``pair_blocks`` (P, 22, 22) in the two-sphere
    layout and ``pair_index`` (P, 22), the global index of each of their 22 unknowns
    (both None without lubricated pairs).
    """

    factor: np.ndarray
    pair_blocks: Optional[np.ndarray] = None
    pair_index: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        self._need_s()

    def apply(self, w: np.ndarray) -> np.ndarray:
        """R w for a full (11N,) vector w: M_inf^-1 w by dpotrs + C w pair by pair."""
        w = np.asarray(w, dtype=float)
        n6 = 6 * self.n
        wp = np.concatenate([w[n6:], w[:n6]])  # permuted order [S; FT]
        z, info = lapack.dpotrs(self.factor, wp, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
        n5 = 5 * self.n
        out = np.concatenate([z[n5:], z[:n5]])
        if self.pair_blocks is not None:
            loc = np.matmul(self.pair_blocks, w[self.pair_index][:, :, None])
            out += np.bincount(self.pair_index.ravel(), weights=loc.ravel(), minlength=out.size)
        return out

    def apply_fe(self, e: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        return self.apply(np.concatenate([np.zeros(n6), e]))[:n6]

    def apply_se(self, e: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        return self.apply(np.concatenate([np.zeros(n6), e]))[n6:]

    def apply_su(self, v: np.ndarray) -> np.ndarray:
        n6 = 6 * self.n
        return self.apply(np.concatenate([v, np.zeros(5 * self.n)]))[n6:]

    def stresslet(self, e: np.ndarray, v: np.ndarray) -> np.ndarray:
        """One product R [-v; e]."""
        n6 = 6 * self.n
        return self.apply(np.concatenate([-np.asarray(v, dtype=float), e]))[n6:]
