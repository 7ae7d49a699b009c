"""The hydrodynamic levels F, FT and FTS: the one table of what each level resolves.

Durlofsky, Brady & Bossis 1987 (JFM 180, section 2) truncate the multipole
expansion of each sphere's surface traction at the force (F), force and torque
(FT), or force, torque and stresslet (FTS).  The paper's eqs 2-3 are written at
FTS: R . [V - V_inf ; -e_inf] = [-F_H ; -S_H], with V = (U, Omega) per sphere and
the strain as an orthonormal 5-vector (``basis.BASIS``).  A lower level keeps the
leading unknowns of each sphere and drops the rest:

    level   unknowns per sphere                       in the grand matrices
    F       U (3)                                     3N  (U_i at 3i .. 3i+2)
    FT      U, Omega (6)                              6N  ((U, Omega)_i at 6i .. 6i+5)
    FTS     U, Omega (6) and the strain e (5)         11N (FT block 6i .. 6i+5, then
                                                           e_i at 6N + 5i .. 6N + 5i + 4)

(ARCHITECTURE.md, "Layout of the hydrodynamic matrices").  The two-sphere blocks
of ``two_sphere`` are always the full 22 x 22 FTS pair in the order
[U1, Omega1, U2, Omega2 | e1, e2]; :attr:`Level.pair_local` says where each
sphere's unknowns of a level sit in that layout, and :attr:`Level.scalar_mask` which of
the 22 Jeffrey-Onishi scalars (``two_sphere.SCALAR_NAMES``) exist at the level
(A at F; A, B, C at FT; all, G, H, M included, at FTS).

Every module of the package takes its level from here (:func:`level`); nothing
else encodes the sizes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

from .two_sphere import SCALAR_NAMES

__all__ = ["Level", "LEVELS", "level", "global_indices"]


def _index(*ranges) -> np.ndarray:
    """Read-only index array: the concatenation of the given (start, stop) ranges."""
    a = np.concatenate([np.arange(lo, hi) for lo, hi in ranges])
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Level:
    """What one level resolves (one instance per level, in :data:`LEVELS`).

    name:          "F", "FT" or "FTS".
    unknowns:      unknowns per sphere in the grand matrices (3, 6, 11).
    ft_unknowns:   of which in the FT block, i.e. velocity unknowns (3, 6, 6); the size
                   per sphere of R_FU, the matrix factorised for the paper's eq 3.
    has_rotation:  Omega is an unknown (FT, FTS).
    has_stresslet: the strain/stresslet block exists (FTS only).
    pair_local:    (sphere 1's, sphere 2's) indices of the level's unknowns in the
                   22 x 22 two-sphere layout [U1, Omega1, U2, Omega2 | e1, e2], each
                   in the local order of :func:`global_indices`.
    scalar_families: the Jeffrey-Onishi scalar families present ("XA", "YA", ...).
    """

    name: str
    unknowns: int
    ft_unknowns: int
    has_rotation: bool
    has_stresslet: bool
    pair_local: Tuple[np.ndarray, np.ndarray]
    scalar_families: Tuple[str, ...]

    @property
    def scalar_mask(self) -> Tuple[bool, ...]:
        """For each of ``two_sphere.SCALAR_NAMES``: does the scalar exist at this level."""
        return tuple(n[:2] in self.scalar_families for n in SCALAR_NAMES)

    @property
    def pair_sel(self) -> np.ndarray:
        """(2 k,) the 22-layout index of each unknown of the N = 2 global layout.

        The level's pair matrix in :func:`global_indices` order (e.g.
        ``farfield.pair_mobility``) is the 22 x 22 block restricted to ``[pair_sel, pair_sel]``.
        """
        sel = np.empty(2 * self.unknowns, dtype=np.intp)
        sel[global_indices(2, self).ravel()] = np.concatenate(self.pair_local)
        return sel

    def __repr__(self) -> str:
        return f"Level({self.name!r})"


#: the levels, by name (DBB 1987 section 2)
LEVELS: Dict[str, Level] = {
    "F": Level("F", unknowns=3, ft_unknowns=3, has_rotation=False, has_stresslet=False,
               pair_local=(_index((0, 3)), _index((6, 9))),
               scalar_families=("XA", "YA")),
    "FT": Level("FT", unknowns=6, ft_unknowns=6, has_rotation=True, has_stresslet=False,
                pair_local=(_index((0, 6)), _index((6, 12))),
                scalar_families=("XA", "YA", "YB", "XC", "YC")),
    "FTS": Level("FTS", unknowns=11, ft_unknowns=6, has_rotation=True, has_stresslet=True,
                 pair_local=(_index((0, 6), (12, 17)), _index((6, 12), (17, 22))),
                 scalar_families=("XA", "YA", "YB", "XC", "YC", "XG", "YG", "YH", "XM", "YM", "ZM")),
}


def level(name) -> Level:
    """The :class:`Level` called ``name``; ValueError naming the valid levels otherwise."""
    lv = LEVELS.get(name) if isinstance(name, str) else None
    if lv is None:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {name!r}")
    return lv


def global_indices(n: int, lvl) -> np.ndarray:
    """(n, k) array: the global matrix indices of sphere i's k unknowns, in local order.

    ``lvl``: a level name or :class:`Level`.  F: 3i..3i+2.  FT: 6i..6i+5.
    FTS: 6i..6i+5 then 6n+5i..6n+5i+4 (ARCHITECTURE.md).
    """
    lv = lvl if isinstance(lvl, Level) else level(lvl)
    i = np.arange(n)[:, None]
    k = lv.ft_unknowns
    ft = k * i + np.arange(k)
    if not lv.has_stresslet:
        return ft
    return np.hstack([ft, k * n + 5 * i + np.arange(5)])
