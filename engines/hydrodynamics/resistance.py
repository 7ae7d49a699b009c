"""Grand resistance matrix of Stokesian Dynamics (dimensionless, a = mu = 1).

Durlofsky, Brady & Bossis 1987 (the paper's ref [3]; the paper's eq 2):

    R = (M_inf)^-1 + sum_pairs ( R2B_exact - R2B_inf )                    (DBB eq 2.17)

* ``M_inf`` is the Rotne-Prager-Yamakawa grand mobility (``farfield``); it is
  well conditioned.  :func:`grand_resistance` (the full matrix) inverts it
  through its Cholesky factor (LAPACK dpotrf + dpotri).  :func:`ft_system`
  (what ``mobility_solve`` uses) never forms the full inverse: one dpotrf of
  the [S; FT]-permuted M_inf, dpotri on the trailing 6N x 6N block of the
  factor (the far-field Schur complement) for R_FF, and triangular solves for
  the products with R_FE, R_SE, R_SU (``ftsystem.FactoredFTSystem``).
* ``R2B_exact - R2B_inf`` are the pair (lubrication) corrections of ``lubrication``:
  the exact two-sphere resistance (``two_sphere``, Jeffrey & Onishi 1984, Jeffrey
  1992) minus the inverse of the same pair's far-field mobility, which removes the
  double counting of the far field.  For N = 2 the result equals ``R2B_exact``
  exactly.  This module decides which pairs get them and adds them into R.
* Pairs get the correction when their gap h = r - 2 is below
  ``HydroModel.lubrication_cutoff`` (units of a), weighted by :func:`correction_weight`:
  1 up to ``cutoff - taper``, then a C2 smoothstep to 0 at the cutoff, so the two-sphere
  mobilities are continuous in the separation.  Defaults (cutoff 7, taper 2): the
  correction is whole up to h = 5 and the far field alone beyond h = 7; the largest error
  of the two-sphere mobilities against the exact ones is 7e-5 (relative, the relative
  mobility G along the line of centres at h = 5; 1.5e-5 at h = 7), where a hard cut at
  h = 2 left a 0.26 % jump (tests/test_hydrodynamics.py).
* What each level (F, FT, FTS) resolves, and the matrix layout: ``levels``.

Near contact (documented regularisation, not a silent clamp): the exact
functions are singular as 1/h.  A pair with gap h < ``min_gap`` is evaluated
at h = ``min_gap``; the number of such pairs is returned
(``n_regularised``).  Overlap deeper than ``overlap_tol`` (units of a) is
refused with :class:`OverlapError`.  YADE contacts overlap slightly, and
rigid aggregates touch exactly (h = 0); both land on ``min_gap``.

Layout and sign convention: see ARCHITECTURE.md, "Layout of the hydrodynamic
matrices":  R . [V - V_inf ; -e_inf] = [-F_H ; -S_H].
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from scipy.linalg import lapack
from scipy.spatial import cKDTree

from .. import jit
from ..errors import OverlapError
from . import farfield, levels
from .ftsystem import DenseFTSystem, FactoredFTSystem, FTSystem
from .levels import LEVELS, global_indices
from .lubrication import (XI_HI, XI_LO, correction_scalars_direct, correction_table,
                          farfield_scalars_direct, pair_blocks_from_scalars, pair_correction_blocks)

__all__ = [
    "two_sphere_layout",
    "HydroModel",
    "OverlapError",
    "GrandResistance",
    "ft_system",
    "grand_resistance",
    "check_overlap",
    "correction_weight",
]


@dataclass(frozen=True)
class HydroModel:
    """Model choices for the hydrodynamics (all lengths in units of a).

    level:              "F", "FT" or "FTS" (DBB 1987 section 2).
    lubrication:        add the exact two-sphere corrections (R2B_exact - R2B_inf).
    lubrication_cutoff: gap h below which a pair gets the correction (weighted, see
                        ``lubrication_taper``).  Default 7: beyond it the far field alone is
                        within 1.5e-5 of the exact two-sphere mobilities (the correction
                        decays like s^-4 or faster).
    lubrication_taper:  width of the gap interval below the cutoff over which the correction
                        is faded out smoothly (C2 smoothstep); 0 = a hard cut (version 0.1
                        had cutoff 2, taper 0: a 0.26 % jump in G at h = 2).
    min_gap:            gaps below this are evaluated at this gap (the 1/h
                        singularity is regularised here).  Default 1e-8 is the
                        floor of the validated two-sphere functions.
    overlap_tol:        overlap (2 - s) beyond this is refused (default 0.01 = 1 % of a).
    rigid_min_gap:      the minimum gap for pairs inside one rigid body (touching members
                        of an aggregate).  Their relative motion is zero, so only the
                        finite rigid-motion part of the pair resistance matters; it
                        converges like h log h, so 1e-6 costs ~1e-5 relative while keeping
                        the 1/h entries (that cancel in the rigid projection) at 1e6
                        instead of 1e8, i.e. ~10 digits instead of ~8.
    body_far_gap:       rigid bodies whose smallest inter-body surface gap exceeds this move by
                        the body-level far field (``body_far``: each body's exact own resistance,
                        coupled through its force, torque and stresslet); None: full SD at every
                        gap.  At least ``lubrication_cutoff`` (the body-level model has no
                        inter-body pair corrections).  Error against full SD: O((R_out/d)^3),
                        measured by bench/bench_encounter.py.
    backend:            "auto" (default: the compiled kernels of ``engines.jit`` where numba is
                        importable), "numba" or "numpy": how the far field (and the rigid moves and
                        closest pairs of ``dynamics.rigid``) are computed.  Not a model choice (the
                        backends agree to round-off, ~1e-16 relative); recorded so that a run can be
                        repeated bit for bit (a round-off difference can flip a borderline outcome).
    """

    level: str = field(default="FTS", metadata={"choices": tuple(LEVELS)})
    lubrication: bool = True
    lubrication_cutoff: float = 7.0
    lubrication_taper: float = 2.0
    min_gap: float = 1e-8
    overlap_tol: float = 0.01
    rigid_min_gap: float = 1e-6
    body_far_gap: Optional[float] = field(default=None, metadata={"none_words": ("none", "off")})
    backend: str = field(default="auto", metadata={"choices": jit.BACKENDS})

    def __post_init__(self) -> None:
        levels.level(self.level)  # ValueError naming the valid levels
        if self.backend not in jit.BACKENDS:
            raise ValueError(f"backend must be one of {jit.BACKENDS}, got {self.backend!r}")
        if not isinstance(self.lubrication, (bool, np.bool_)):
            raise ValueError(f"lubrication must be a bool, got {self.lubrication!r}")
        if not (np.isfinite(self.lubrication_cutoff) and self.lubrication_cutoff > 0):
            raise ValueError(f"lubrication_cutoff must be > 0 (units of a), got {self.lubrication_cutoff}")
        if not (np.isfinite(self.lubrication_taper) and 0 <= self.lubrication_taper <= self.lubrication_cutoff):
            raise ValueError(f"lubrication_taper must be in [0, lubrication_cutoff] (units of a), got "
                             f"{self.lubrication_taper}")
        if not (np.isfinite(self.min_gap) and 1e-8 <= self.min_gap < 0.1):
            raise ValueError(
                f"min_gap must be in [1e-8, 0.1) (units of a; 1e-8 is the validated floor of the "
                f"two-sphere functions), got {self.min_gap}"
            )
        if not (np.isfinite(self.overlap_tol) and 0 <= self.overlap_tol < 1):
            raise ValueError(f"overlap_tol must be in [0, 1) (units of a), got {self.overlap_tol}")
        if not (np.isfinite(self.rigid_min_gap) and self.min_gap <= self.rigid_min_gap < 0.1):
            raise ValueError(f"rigid_min_gap must be in [min_gap, 0.1) (units of a), got {self.rigid_min_gap}")
        if self.body_far_gap is not None and not (np.isfinite(self.body_far_gap)
                                                  and self.body_far_gap >= self.lubrication_cutoff):
            raise ValueError(f"body_far_gap must be None or a gap >= lubrication_cutoff = {self.lubrication_cutoff:g} "
                             f"(units of a; the body-level model has no inter-body pair corrections), "
                             f"got {self.body_far_gap}")


@dataclass(frozen=True)
class GrandResistance:
    """The assembled dimensionless resistance and what went into it."""

    matrix: np.ndarray  # (kN, kN), layout of global_indices(n, level)
    level: str
    pairs: np.ndarray  # (P, 2) lubricated pairs (i < j)
    gaps: np.ndarray  # (P,) their true gaps (units of a), before regularisation
    n_regularised: int  # pairs evaluated at min_gap


def correction_weight(h: np.ndarray, model: HydroModel) -> np.ndarray:
    """Weight of the pair correction at true gaps h (units of a): 1 for h <= cutoff - taper, the C2
    smoothstep 1 - (10 t^3 - 15 t^4 + 6 t^5), t = (h - cutoff + taper) / taper, up to the cutoff,
    0 beyond it."""
    c, w = model.lubrication_cutoff, model.lubrication_taper
    if isinstance(h, float):   # one pair (the two-sphere path): plain float arithmetic, same values
        if w == 0:
            return 1.0 if h < c else 0.0
        t = min(max((h - (c - w)) / w, 0.0), 1.0)
        return 1.0 - t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    h = np.asarray(h, dtype=float)
    if w == 0:
        return np.where(h < c, 1.0, 0.0)
    t = np.clip((h - (c - w)) / w, 0.0, 1.0)
    return 1.0 - t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)


def check_overlap(x: np.ndarray, model: HydroModel) -> float:
    """Refuse overlaps beyond model.overlap_tol; returns the smallest gap (units of a)."""
    if x.shape[0] < 2:
        return np.inf
    tree = cKDTree(x)
    close = tree.query_pairs(2.0 - model.overlap_tol, output_type="ndarray")
    if close.size:
        r = np.linalg.norm(x[close[:, 0]] - x[close[:, 1]], axis=1)
        k = int(np.argmin(r))
        i, j = close[k]
        raise OverlapError(
            f"spheres {i} and {j} overlap by {2.0 - r[k]:.3g} a (centre distance {r[k]:.6g} a); "
            f"tolerated overlap is {model.overlap_tol:g} a"
        )
    d, _ = tree.query(x, k=2)
    return float(d[:, 1].min() - 2.0)


def grand_resistance(x: np.ndarray, model: HydroModel, bodies=None) -> GrandResistance:
    """Assemble R = M_inf^-1 + lubrication corrections for dimensionless centres x (N,3).

    bodies (N,) optional rigid-body ids: pairs inside one body use
    ``model.rigid_min_gap`` as their minimum gap, all others ``model.min_gap``.
    """
    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[0]
    check_overlap(x, model)
    if n == 2:
        return _two_sphere_resistance(x, model, bodies)
    M = farfield.grand_mobility(x, model.level, backend=model.backend)
    c, info = lapack.dpotrf(M, lower=0, overwrite_a=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"far-field mobility not positive definite (dpotrf info={info})")
    R, info = lapack.dpotri(c, lower=0, overwrite_c=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotri failed (info={info})")
    _mirror_upper(R)

    pairs, gaps, n_reg, blocks = _lubricated_pairs(x, model, bodies)
    if blocks is not None:
        _scatter_pairs(R, blocks, pairs, n, model.level)
    return GrandResistance(R, model.level, pairs, gaps, n_reg)


def _lubricated_pairs(x: np.ndarray, model: HydroModel, bodies):
    """The pairs that get the lubrication correction and their (P, 22, 22) blocks.

    Pairs (i < j, sorted) with centre distance below 2 + ``model.lubrication_cutoff``;
    gaps before regularisation; the count of pairs evaluated at the minimum gap
    (``model.rigid_min_gap`` inside one body, ``model.min_gap`` otherwise); the
    blocks R2B_exact - R2B_inf at ``model.level`` from :func:`pair_correction_blocks`
    (None when there is no pair or lubrication is off).
    """
    n = x.shape[0]
    pairs = np.zeros((0, 2), dtype=np.intp)
    gaps = np.zeros(0)
    n_reg = 0
    blocks = None
    if model.lubrication and n > 1:
        pairs = cKDTree(x).query_pairs(2.0 + model.lubrication_cutoff, output_type="ndarray")
        if pairs.size:
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
            rvec = x[pairs[:, 1]] - x[pairs[:, 0]]
            r = np.linalg.norm(rvec, axis=1)
            gaps = r - 2.0
            floor = np.full(r.shape, model.min_gap)
            if bodies is not None:
                bodies = np.asarray(bodies)
                floor[bodies[pairs[:, 0]] == bodies[pairs[:, 1]]] = model.rigid_min_gap
            s_eff = np.maximum(r, 2.0 + floor)
            n_reg = int(np.count_nonzero(gaps < floor))
            blocks = pair_correction_blocks(s_eff, rvec / r[:, None], model.level)
            blocks *= correction_weight(gaps, model)[:, None, None]
    return pairs, gaps, n_reg, blocks


def _two_sphere_resistance(x: np.ndarray, model: HydroModel, bodies) -> GrandResistance:
    """N = 2 without the 22x22 inversion: M_inf^-1 is the RPY pair resistance R2B_inf itself.

    Identical to the general path (same model, same regularisation):
    R = R2B_inf(s) [+ R2B_exact(s_eff) - R2B_inf(s_eff) when lubricated], both
    from ``lubrication.CorrectionTable`` (direct evaluation beyond its range).
    """
    lvl = model.level
    rvec = x[1] - x[0]
    r = float(np.sqrt(rvec @ rvec))
    same = bodies is not None and np.asarray(bodies)[0] == np.asarray(bodies)[1]
    sc, lubricated = two_sphere_scalars(r, model, same)
    pairs = np.array([[0, 1]], dtype=np.intp) if lubricated else np.zeros((0, 2), dtype=np.intp)
    gaps = np.array([r - 2.0]) if lubricated else np.zeros(0)
    floor = model.rigid_min_gap if same else model.min_gap
    n_reg = int(lubricated and r - 2.0 < floor)
    blocks = pair_blocks_from_scalars(sc, (rvec / r)[None, :])[0]
    src, dst = two_sphere_layout(lvl)
    R = np.empty((src[0].size, src[0].size))
    R[dst] = blocks[src]
    return GrandResistance(R, lvl, pairs, gaps, n_reg)


def two_sphere_scalars(r: float, model: HydroModel, same_body: bool = False):
    """(sc (1, 22), lubricated): the J&O scalars of the two-sphere resistance R2B_inf(r) [+ the
    weighted correction at the regularised separation] at centre distance r (units of a), as
    :func:`_two_sphere_resistance` uses them (``same_body``: the rigid-body gap floor)."""
    lvl = model.level
    gap = r - 2.0
    lubricated = bool(model.lubrication and gap < model.lubrication_cutoff)
    tab = correction_table(lvl)
    r_eff = max(r, 2.0 + (model.rigid_min_gap if same_body else model.min_gap))

    def tabulated(sep: float) -> bool:
        return XI_LO <= sep - 2.0 <= XI_HI

    if lubricated and tabulated(r) and tabulated(r_eff):   # one table lookup: far field at r, correction at r_eff
        both = tab.evaluate(np.array([r, r_eff]), slice(0, 44))
        return both[0:1, 22:44] + correction_weight(float(gap), model) * both[1:2, 0:22], lubricated
    s = np.array([r])
    sc = tab.farfield(s) if tabulated(r) else farfield_scalars_direct(s, lvl)
    if lubricated:
        s_eff = np.array([r_eff])
        sc = sc + correction_weight(float(gap), model) * (tab(s_eff) if s_eff[0] - 2.0 <= XI_HI
                                                   else correction_scalars_direct(s_eff, lvl))
    return sc, lubricated


_LAYOUT2: dict = {}


def two_sphere_layout(lvl: str):
    """(source, destination) index grids placing a 22-layout pair block at the global N = 2 indices."""
    t = _LAYOUT2.get(lvl)
    if t is None:
        lv = levels.level(lvl)
        sel = np.concatenate(lv.pair_local)  # sphere 1's then sphere 2's unknowns, 22-layout
        gi = global_indices(2, lv).ravel()
        t = _LAYOUT2[lvl] = (np.ix_(sel, sel), np.ix_(gi, gi))
    return t


def _mirror_upper(R: np.ndarray, nb: int = 128) -> None:
    """Copy the upper triangle of the square R onto its lower triangle, in place.

    Same values as ``R[tril] = R.T[tril]``, but block by block (nb x nb tiles), so
    the transposed reads stay in cache instead of a 2 x m^2/2 fancy-index gather.
    """
    m = R.shape[0]
    for i0 in range(0, m, nb):
        i1 = min(m, i0 + nb)
        R[i0:i1, :i0] = R[:i0, i0:i1].T
        D = R[i0:i1, i0:i1]
        il = _tril_cache(i1 - i0)
        D[il] = D.T[il]


_TRIL: dict = {}


def _tril_cache(b: int):
    t = _TRIL.get(b)
    if t is None:
        t = _TRIL[b] = np.tril_indices(b, -1)
    return t


def _scatter_pairs(R: np.ndarray, blocks: np.ndarray, pairs: np.ndarray, n: int, level: str) -> None:
    """Add two-sphere blocks (P, 22, 22) into the global matrix (no Python loop over pairs).

    ``level``'s unknowns (``levels.Level.pair_local``) are taken from each block and
    added at ``global_indices(n, level)``.  Off-diagonal sphere blocks (i, j) are unique
    per pair (i < j, pairs unique) and are added by flat fancy indexing into R's memory;
    the self blocks (i, i) accumulate over pairs and are summed per sphere by a sorted
    segment sum (np.add.reduceat; same sums as np.add.at, which is much slower), then
    added once per sphere.
    """
    lv = levels.level(level)
    l1, l2 = lv.pair_local
    gi = global_indices(n, lv)
    I, J = gi[pairs[:, 0]], gi[pairs[:, 1]]  # (P, k)
    b11 = blocks[:, l1[:, None], l1[None, :]]
    b12 = blocks[:, l1[:, None], l2[None, :]]
    b22 = blocks[:, l2[:, None], l2[None, :]]
    m = R.shape[0]
    if R.flags.c_contiguous:
        Rf, sr, sc = R.reshape(-1), m, 1
    elif R.flags.f_contiguous:
        Rf, sr, sc = R.T.reshape(-1), 1, m
    else:
        Rf = None
    if Rf is not None:
        Rf[(I[:, :, None] * sr + J[:, None, :] * sc).ravel()] += b12.ravel()
        Rf[(J[:, :, None] * sr + I[:, None, :] * sc).ravel()] += b12.transpose(0, 2, 1).ravel()
    else:
        R[I[:, :, None], J[:, None, :]] += b12
        R[J[:, :, None], I[:, None, :]] += b12.transpose(0, 2, 1)
    idx = np.concatenate([pairs[:, 0], pairs[:, 1]])
    vals = np.concatenate([b11, b22])
    order = np.argsort(idx, kind="stable")
    idx = idx[order]
    starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
    sums = np.add.reduceat(vals[order], starts, axis=0)
    G = gi[idx[starts]]
    R[G[:, :, None], G[:, None, :]] += sums


# ----------------------------------------------------------------------------- FT system
FT_METHODS = ("auto", "full")


def ft_system(x: np.ndarray, model: HydroModel, bodies=None, *, method: str = "auto") -> FTSystem:
    """The FT part of the grand resistance for dimensionless centres x (N,3): an ``ftsystem.FTSystem``.

    DBB eq 2.17, R = M_inf^-1 + C, partitioned by [FT; S] unknowns.  Only R_FF is needed
    as a matrix (it is factorised in :func:`mobility_solve` together with the lubrication,
    the paper's eq 3); R_FE, R_SE, R_SU only act on vectors (eqs 2-3).  So at level FTS
    (method "auto", N != 2) the full inverse of M_inf is never formed
    (``ftsystem.FactoredFTSystem``):

    1. one Cholesky factorisation (dpotrf) of the permuted mobility
           P M_inf P^T = [[M_SS, M_SF], [M_FS, M_FF]] = L L^T,  L = [[L11, 0], [L21, L22]];
       then L22 L22^T = M_FF - M_FS M_SS^-1 M_SF is the Schur complement of the far-field
       mobility (well conditioned, no lubrication in it), and
           [M_inf^-1]_FF = (L22 L22^T)^-1     (dpotri on the 6N x 6N block L22 alone);
    2. R_FF = [M_inf^-1]_FF + C_FF (the FT rows/columns of the pair blocks, scattered);
    3. products with R_FE, R_SE, R_SU: M_inf^-1 w by the triangular solves of L (dpotrs)
       plus C w from the pair blocks (no dense 11N x 11N matrix of them).

    Identical to slicing :func:`grand_resistance` up to round-off (tested).  Levels F
    and FT have no S block, N = 2 has its own closed form, and method="full" forces it:
    these slice :func:`grand_resistance` (the reference path, ``ftsystem.DenseFTSystem``).
    """
    if method not in FT_METHODS:
        raise ValueError(f"method must be one of {FT_METHODS}, got {method!r}")
    x = np.ascontiguousarray(x, dtype=float)
    n = x.shape[0]
    lvl = model.level
    lv = levels.level(lvl)
    if method == "full" or not lv.has_stresslet or n == 2:
        gr = grand_resistance(x, model, bodies=bodies)
        k = lv.ft_unknowns
        return DenseFTSystem(rff=gr.matrix[: k * n, : k * n], level=lvl, n=n, pairs=gr.pairs, gaps=gr.gaps,
                             n_regularised=gr.n_regularised, full=gr.matrix)
    check_overlap(x, model)
    n5 = 5 * n
    # P M P^T with P = [S; FT].  Ap is C-ordered and Ap.T (Fortran-ordered, same values) goes
    # to LAPACK in place; the lower triangle of Ap.T is the upper of Ap (Ap[n5:, :n5] is not read)
    Ap = farfield.fts_mobility(x, stresslet_first=True, backend=model.backend)
    c, info = lapack.dpotrf(Ap.T, lower=1, overwrite_a=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"far-field mobility not positive definite (dpotrf info={info})")
    L22 = np.asfortranarray(c[n5:, n5:])
    Rinv, info = lapack.dpotri(L22, lower=1, overwrite_c=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dpotri failed (info={info})")
    Rff = Rinv.T  # C-ordered; its upper triangle holds [M_inf^-1]_FF
    _mirror_upper(Rff)

    pairs, gaps, n_reg, blocks = _lubricated_pairs(x, model, bodies)
    pidx = None
    if blocks is not None:
        _scatter_pairs(Rff, blocks, pairs, n, "FT")  # FT-FT sub-blocks of the FTS blocks
        l1, l2 = lv.pair_local
        gi = global_indices(n, lv)
        pidx = np.empty((pairs.shape[0], 22), dtype=np.intp)
        pidx[:, l1] = gi[pairs[:, 0]]
        pidx[:, l2] = gi[pairs[:, 1]]
    return FactoredFTSystem(rff=Rff, level=lvl, n=n, pairs=pairs, gaps=gaps, n_regularised=n_reg,
                            factor=c, pair_blocks=blocks, pair_index=pidx)
