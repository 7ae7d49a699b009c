"""Compiled (numba) versions of the hot far-field kernel; numpy stays the reference.

Pure kernel (no ``yade``), dimensionless (a = mu = 1, ARCHITECTURE.md).  One function:

* :func:`fts_mobility` -- the FTS far-field grand mobility M_inf of N equal spheres, the
  closed-form RPY + Faxen pair blocks of :mod:`engines.hydrodynamics.farfield` (its module
  docstring gives every block: UF, OF, UL, OL, EF, US, EL, OS, ES; Durlofsky, Brady & Bossis
  1987, section 2; Kim & Karrila 1991, ch. 3 and 7), written by one loop over ordered pairs
  instead of ~100 numpy calls.  Identical to ``farfield.grand_mobility(x, "FTS")`` up to
  round-off (tests/test_compiled.py: 1e-15 relative), in either of two row/column orders:
  ``stresslet_first=False`` the ARCHITECTURE layout [FT (6N) | S (5N)], ``True`` the order
  [S (5N) | FT (6N)] that the Cholesky of ``resistance.ft_system`` and ``bodies`` factor (no
  permuting copy).

Kernel only: it validates nothing but coincident centres and imports nothing of the far-field
module; the callers (``farfield.grand_mobility``, ``farfield.fts_mobility``) validate the centres
and choose the backend (``engines.jit``: numba compiles the kernel on first use and caches it
beside this file; without numba, or with ``backend="numpy"``, they use the numpy builder: same
numbers).  Validity as ``farfield.grand_mobility``: non-overlapping spheres (|x_i - x_j| >= 2).
"""
from __future__ import annotations

import numpy as np

from ..jit import AVAILABLE, lazy_njit
from .basis import BASIS

__all__ = ["AVAILABLE", "fts_mobility", "mobility"]

_B = np.ascontiguousarray(np.asarray(BASIS, dtype=float))    # (5, 3, 3)


def _fill(x, B, M, ft0, s0, kt, has_s):
    """Write every block of M_inf into M (zeros on entry).  ft0, s0: first row/column of the FT and
    S blocks; kt: unknowns per sphere in the FT block (3: level F, 6: FT/FTS); has_s: write the
    stresslet blocks.  Receiver i, source j, r = x_j - x_i (farfield module docstring)."""
    n = x.shape[0]
    pi = np.pi
    c8 = 1.0 / (8.0 * pi)
    for i in range(n):
        a = ft0 + kt * i
        for k in range(3):
            M[a + k, a + k] = 1.0 / (6.0 * pi)
            if kt == 6:
                M[a + 3 + k, a + 3 + k] = c8
        if has_s:
            b = s0 + 5 * i
            for q in range(5):
                M[b + q, b + q] = 3.0 / (20.0 * pi)
    e = np.empty(3)
    V = np.empty((5, 3))
    D = np.empty(5)
    EF = np.empty((5, 3))
    EL = np.empty((5, 3))
    X = np.empty((3, 3))
    for i in range(n):
        ri = ft0 + kt * i
        si = s0 + 5 * i
        for j in range(n):
            if j == i:
                continue
            rho2 = 0.0
            for k in range(3):
                e[k] = x[j, k] - x[i, k]
                rho2 += e[k] * e[k]
            if rho2 == 0.0:
                raise ValueError("two sphere centres coincide")
            rho = np.sqrt(rho2)
            inv = 1.0 / rho
            for k in range(3):
                e[k] *= inv
            inv2 = inv * inv
            inv3 = inv2 * inv
            inv4 = inv2 * inv2
            inv5 = inv4 * inv
            cj = ft0 + kt * j
            sj = s0 + 5 * j
            # UF (RPY) and OL
            a_dd = c8 * (inv - 2.0 * inv3)
            a_iso = c8 * (inv + (2.0 / 3.0) * inv3)
            o_dd = (3.0 / (16.0 * pi)) * inv3
            o_iso = -(1.0 / (16.0 * pi)) * inv3
            for p in range(3):
                for c in range(3):
                    ee = e[p] * e[c]
                    uf = a_dd * ee
                    ol = o_dd * ee
                    if p == c:
                        uf += a_iso
                        ol += o_iso
                    M[ri + p, cj + c] = uf
                    if kt == 6:
                        M[ri + 3 + p, cj + 3 + c] = ol
            if kt != 6:
                continue
            # OF = UL = [w e]x, w = 1 / (8 pi rho^2): the same antisymmetric block at rows 3-5 x
            # columns 0-2 (OF) and rows 0-2 x columns 3-5 (UL)
            w = c8 * inv2
            X[0, 1], X[0, 2] = -w * e[2], w * e[1]
            X[1, 0], X[1, 2] = w * e[2], -w * e[0]
            X[2, 0], X[2, 1] = -w * e[1], w * e[0]
            for p in range(3):
                for c in range(3):
                    if p != c:
                        M[ri + 3 + p, cj + c] = X[p, c]
                        M[ri + p, cj + 3 + c] = X[p, c]
            if not has_s:
                continue
            # V^(q) = B^(q) e, D_q = e B^(q) e
            for q in range(5):
                dq = 0.0
                for p in range(3):
                    vp = B[q, p, 0] * e[0] + B[q, p, 1] * e[1] + B[q, p, 2] * e[2]
                    V[q, p] = vp
                    dq += vp * e[p]
                D[q] = dq
            g1 = (3.0 * c8) * inv2 - inv4 / pi
            g2x2 = (2.0 / (5.0 * pi)) * inv4
            hh = -(3.0 / (8.0 * pi)) * inv3
            for q in range(5):
                for k in range(3):
                    EF[q, k] = g1 * D[q] * e[k] + g2x2 * V[q, k]
                EL[q, 0] = hh * (e[1] * V[q, 2] - e[2] * V[q, 1])
                EL[q, 1] = hh * (e[2] * V[q, 0] - e[0] * V[q, 2])
                EL[q, 2] = hh * (e[0] * V[q, 1] - e[1] * V[q, 0])
                for k in range(3):
                    M[si + q, cj + k] = EF[q, k]          # e_i <- F_j
                    M[si + q, cj + 3 + k] = EL[q, k]      # e_i <- L_j
                    M[ri + k, sj + q] = -EF[q, k]         # U_i <- S_j (US = -EF^T)
                    M[ri + 3 + k, sj + q] = EL[q, k]      # Om_i <- S_j (OS = EL^T)
            m1 = -(15.0 / (8.0 * pi)) * inv3 + (21.0 / (4.0 * pi)) * inv5
            m2x2 = (3.0 / (4.0 * pi)) * inv3 - (3.0 / pi) * inv5
            m3 = (3.0 / (10.0 * pi)) * inv5
            for q in range(5):
                for p in range(5):
                    es = m1 * D[q] * D[p] + m2x2 * (V[q, 0] * V[p, 0] + V[q, 1] * V[p, 1] + V[q, 2] * V[p, 2])
                    if p == q:
                        es += m3
                    M[si + q, sj + p] = es


_fill_compiled = lazy_njit(_fill)


def fts_mobility(x: np.ndarray, stresslet_first: bool = False) -> np.ndarray:
    """(11N, 11N) FTS far-field grand mobility of centres x (N, 3) (units of a), module docstring.

    stresslet_first: False -> [FT | S] (``farfield.grand_mobility`` layout), True -> [S | FT].
    x must be valid centres (``farfield.as_positions``: shape, finite); coincident centres raise
    ValueError.  numba only (``farfield.fts_mobility`` chooses the backend).
    """
    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[0]
    M = np.zeros((11 * n, 11 * n))
    if stresslet_first:
        _fill_compiled(x, _B, M, 5 * n, 0, 6, True)
    else:
        _fill_compiled(x, _B, M, 0, 6 * n, 6, True)
    return M


def mobility(x: np.ndarray, level: str) -> np.ndarray:
    """The compiled M_inf at level "F" (3N), "FT" (6N) or "FTS" (11N), ``farfield`` layout (numba only;
    the levels are sub-blocks of one kernel, so they nest exactly).  x as :func:`fts_mobility`."""
    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[0]
    kt = {"F": 3, "FT": 6, "FTS": 6}[level]
    has_s = level == "FTS"
    M = np.zeros(((11 if has_s else kt) * n,) * 2)
    _fill_compiled(x, _B, M, 0, 6 * n, kt, has_s)
    return M
