"""Pair (lubrication) corrections R2B_exact - R2B_inf of Stokesian Dynamics (a = mu = 1).

Durlofsky, Brady & Bossis 1987 (the paper's ref [3]; the paper's eq 2):

    R = (M_inf)^-1 + sum_pairs ( R2B_exact - R2B_inf )                    (DBB eq 2.17)

This module gives the summand for each pair; ``resistance`` adds it to M_inf^-1.

* ``R2B_exact`` is the exact two-sphere resistance (``two_sphere``, Jeffrey &
  Onishi 1984, Jeffrey 1992) and ``R2B_inf`` the inverse of the same pair's
  far-field (RPY) mobility ``farfield.pair_mobility`` at the same level, so the
  correction removes the double counting of the far field.  For N = 2,
  M_inf^-1 + correction = R2B_exact restricted to the level.
* The correction is axisymmetric about the line of centres d, so it is fixed by the
  22 Jeffrey-Onishi scalar functions of s = r/a (``two_sphere.SCALAR_NAMES``; those
  absent at a level, ``levels.Level.scalar_mask``, are zero): blocks are assembled for
  d = e_z from unit-scalar templates and rotated onto d.
* The scalars come from :class:`CorrectionTable`, a cubic spline of xi * Delta X in
  t = ln xi (xi = s - 2) on 1e-9 <= xi <= 12 (``XI_LO``, ``XI_HI``, 6000 nodes), which
  follows the 1/xi and log(1/xi) singularities (~1e-7 relative, tested against the
  direct evaluation); outside that range they are evaluated directly (two_sphere
  scalars and a 22 x 22 (or smaller) inversion of the pair mobility per pair).

Blocks are in the two-sphere layout [U1, Omega1, U2, Omega2 | e1, e2] (22 x 22,
ARCHITECTURE.md), sign convention R . [V - V_inf ; -e_inf] = [-F_H ; -S_H], with d the
unit vector from sphere 1 to sphere 2.  Which pairs get a correction, and the
regularisation of near-contact gaps, is decided in ``resistance``.
"""
from __future__ import annotations

import numpy as np

from . import farfield, levels, two_sphere
from .basis import BASIS

__all__ = ["pair_correction_blocks", "pair_blocks_from_scalars", "rotation_taking_z_to", "rotation_5",
           "rotate_pair_blocks", "CorrectionTable", "correction_table", "correction_scalars_direct",
           "farfield_scalars_direct", "templates", "XI_LO", "XI_HI"]


def rotation_taking_z_to(d: np.ndarray) -> np.ndarray:
    """(P,3,3) proper rotations Q with Q e_z = d (d: (P,3) unit vectors).

    Rodrigues form Q = I + [k]x + [k]x^2 /(1 + c), k = e_z x d, c = d_z; the
    antiparallel case d = -e_z uses a rotation by pi about e_x.
    """
    d = np.asarray(d, dtype=float)
    c = d[:, 2]
    k = np.stack([-d[:, 1], d[:, 0], np.zeros_like(c)], axis=1)  # e_z x d
    K = np.zeros((d.shape[0], 3, 3))
    K[:, 0, 2], K[:, 1, 2] = k[:, 1], -k[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -k[:, 1], k[:, 0]
    K[:, 0, 1], K[:, 1, 0] = -k[:, 2], k[:, 2]
    anti = c < -1 + 1e-12
    denom = np.where(anti, 1.0, 1.0 + c)
    Q = np.eye(3) + K + (K @ K) / denom[:, None, None]
    if np.any(anti):
        Q[anti] = np.diag([1.0, -1.0, -1.0])
    return Q


def rotation_5(Q: np.ndarray) -> np.ndarray:
    """Induced rotation of 5-vectors: Q5[m, n] = B^m : (Q B^n Q^T), shape (P,5,5)."""
    QBQ = Q[:, None] @ BASIS[None] @ np.swapaxes(Q, 1, 2)[:, None]  # (P,5,3,3): Q B^n Q^T
    return np.swapaxes(QBQ.reshape(-1, 5, 9) @ BASIS.reshape(5, 9).T, 1, 2)


def rotate_pair_blocks(blocks_z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Rotate (P,22,22) two-sphere blocks computed along e_z to lie along d."""
    Q = rotation_taking_z_to(d)
    Q5 = rotation_5(Q)
    P = d.shape[0]
    T = np.zeros((P, 22, 22))
    for k in range(4):
        T[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = Q
    T[:, 12:17, 12:17] = Q5
    T[:, 17:22, 17:22] = Q5
    return T @ blocks_z @ np.swapaxes(T, 1, 2)


def pair_correction_blocks(s: np.ndarray, d: np.ndarray, level: str, *, direct: bool = False) -> np.ndarray:
    """Lubrication corrections R2B_exact - R2B_inf for pairs at separations s along d.

    Returns (P, 22, 22) in the two-sphere layout; entries outside ``level``'s
    unknowns are zero.  R2B_inf is the inverse of the pair's far-field
    mobility *at the same level* (DBB eq 2.17), so that for two spheres
    M_inf^-1 + correction = R2B_exact restricted to the level.

    The correction is axisymmetric about d, so it is fixed by 22 scalar
    functions of s (the Jeffrey-Onishi forms).  By default they come from
    :class:`CorrectionTable` (a cubic spline of xi * Delta X in log xi, which
    follows the 1/xi and log(1/xi) singularities; its error against the direct
    evaluation is tested); ``direct=True`` evaluates two_sphere.resistance_scalars
    and inverts the pair mobility for every pair instead.
    """
    s = np.asarray(s, dtype=float)
    if direct or np.any(s - 2.0 > XI_HI) or np.any(s - 2.0 < XI_LO):
        dx = correction_scalars_direct(s, level)
    else:
        dx = correction_table(level)(s)
    return pair_blocks_from_scalars(dx, d)


def pair_blocks_from_scalars(sc: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(P, 22, 22) two-sphere blocks along the unit vectors d (P, 3) of J&O scalars sc (P, 22)."""
    blocks_z = (sc @ templates()).reshape(-1, 22, 22)
    return rotate_pair_blocks(blocks_z, d)


def templates() -> np.ndarray:
    """(22, 484): the aligned (d = e_z) two-sphere blocks of each unit J&O scalar."""
    global _TEMPLATES
    if _TEMPLATES is None:
        ez = np.tile([0.0, 0.0, 1.0], (22, 1))
        _TEMPLATES = two_sphere.assemble_pair_blocks(ez, two_sphere.TwoSphereScalars.from_array(np.eye(22)))
        _TEMPLATES = _TEMPLATES.reshape(22, 484)
    return _TEMPLATES


_TEMPLATES = None


def _pair_scalars_direct(s: np.ndarray, level: str):
    """J&O-normalised scalars (P, 22) of (R2B_exact - R2B_inf, R2B_inf) at ``level`` (direct evaluation)."""
    exact = two_sphere.resistance_scalars(s).as_array().T  # (P, 22)
    exact = exact * np.asarray(levels.level(level).scalar_mask, dtype=float)
    inf = farfield_scalars_direct(s, level)
    return exact - inf, inf


def farfield_scalars_direct(s: np.ndarray, level: str) -> np.ndarray:
    """(P, 22) J&O-normalised scalars of R2B_inf = inverse RPY pair mobility (any s > 0)."""
    sel = levels.level(level).pair_sel
    r_inf = np.zeros((s.size, 22, 22))
    r_inf[:, sel[:, None], sel[None, :]] = np.linalg.inv(farfield.pair_mobility(s, level))
    return two_sphere.scalars_from_pair_blocks(r_inf).as_array().T


def correction_scalars_direct(s: np.ndarray, level: str) -> np.ndarray:
    """(P, 22) J&O-normalised scalars of R2B_exact - R2B_inf at ``level`` (direct evaluation)."""
    return _pair_scalars_direct(s, level)[0]


#: the range of gaps xi = s - 2 covered by :class:`CorrectionTable` (outside it the
#: scalars are evaluated directly), and its number of spline nodes
XI_LO, XI_HI, _NT = 1e-9, 12.0, 6000


class CorrectionTable:
    """Splines of the pair scalars: f_k(t) = xi * X_k(xi), t = ln xi, for the correction
    R2B_exact - R2B_inf (columns 0..21) and for R2B_inf itself (columns 22..43).

    xi * (g1/xi + g2 log(1/xi) + g3 xi log(1/xi) + regular) is smooth in
    t = ln xi, so a cubic spline on a uniform t grid (6000 nodes over
    1e-9 <= xi <= 12) interpolates it to ~1e-7 relative (tested against the
    direct evaluation); X = f / xi.  Generated at first use from
    two_sphere.resistance_scalars (the exact functions) and
    farfield.pair_mobility (the RPY pair), per level.
    """

    def __init__(self, level: str):
        self.level = level
        self.t = np.linspace(np.log(XI_LO), np.log(XI_HI), _NT)
        path = _cache_path(level)
        try:
            c = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            c = self._coefficients()
            _save_quietly(path, c)
        self.c = np.ascontiguousarray(c)
        self.h = self.t[1] - self.t[0]

    def _coefficients(self) -> np.ndarray:
        from scipy.interpolate import CubicSpline

        xi = np.exp(self.t)
        delta, inf = _pair_scalars_direct(2.0 + xi, self.level)
        f = xi[:, None] * np.hstack([delta, inf])
        return CubicSpline(self.t, f, axis=0, bc_type="not-a-knot").c  # (4, NT-1, 44)

    def evaluate(self, s: np.ndarray, cols: slice) -> np.ndarray:
        xi = np.asarray(s, dtype=float) - 2.0
        t = np.log(xi)
        k = np.minimum(np.maximum(((t - self.t[0]) / self.h).astype(np.intp), 0), _NT - 2)
        u = (t - self.t[k])[:, None]
        c = self.c[:, :, cols]
        f = ((c[0, k] * u + c[1, k]) * u + c[2, k]) * u + c[3, k]
        return f / xi[:, None]

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """(P, 22) correction scalars R2B_exact - R2B_inf."""
        return self.evaluate(s, slice(0, 22))

    def farfield(self, s: np.ndarray) -> np.ndarray:
        """(P, 22) scalars of R2B_inf (the inverse RPY pair mobility)."""
        return self.evaluate(s, slice(22, 44))


def _cache_path(level: str) -> str:
    """Where a level's spline coefficients are kept between processes (0.27 s to compute, 10 ms to load): beside
    this module, keyed by everything they depend on (the sources and the two-sphere data they are made from, the
    table's range, numpy's and scipy's versions, OpenBLAS's kernels), so a stale file is never read; the numbers
    are those computed (np.save is exact)."""
    import hashlib
    import os

    import scipy

    from ..blas import openblas_core
    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256(repr((level, XI_LO, XI_HI, _NT, np.__version__, scipy.__version__, openblas_core())).encode())
    for name in ("lubrication.py", "two_sphere.py", "farfield.py", "levels.py", "basis.py",
                 os.path.join("data", "two_sphere_table.npz")):
        with open(os.path.join(here, name), "rb") as fh:
            h.update(fh.read())
    return os.path.join(here, "__pycache__", f"correction_table.{level}.{h.hexdigest()[:20]}.npy")


def _save_quietly(path: str, c: np.ndarray) -> None:
    """Save atomically; a checkout that cannot be written computes the table in every process instead."""
    import os
    import tempfile
    tmp = None
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".npy")
        with os.fdopen(fd, "wb") as fh:
            np.save(fh, c, allow_pickle=False)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None and os.path.exists(tmp):     # a failed write leaves no partial file behind
            os.unlink(tmp)


_TABLES: dict = {}


def correction_table(level: str) -> CorrectionTable:
    """The (cached) :class:`CorrectionTable` of a level."""
    tab = _TABLES.get(level)
    if tab is None:
        tab = _TABLES[level] = CorrectionTable(level)
    return tab
