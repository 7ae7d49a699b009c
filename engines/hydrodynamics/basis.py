"""Orthonormal basis of symmetric traceless 3x3 tensors (the "5-vector" form).

Stokesian Dynamics reduces the stresslet S and the rate of strain E to
5-vectors because both are symmetric and traceless (Durlofsky, Brady &
Bossis 1987, section 2; the paper's eq 2).  We use an *orthonormal* basis
under the double contraction A:B = A_ij B_ij, so that

    S = sum_m s_m B^(m),   s_m = S : B^(m),   S : E = s . e,

and a fourth-order tensor M_ijkl acting on E becomes the symmetric 5x5
matrix  M_mn = B^(m)_ij M_ijkl B^(n)_kl.  Orthonormality keeps every
resistance/mobility matrix in this package symmetric.

Basis (indices x=0, y=1, z=2):
    B0 = (xx - yy)/sqrt(2)
    B1 = (xx + yy - 2 zz)/sqrt(6)
    B2 = (xy + yx)/sqrt(2)
    B3 = (xz + zx)/sqrt(2)
    B4 = (yz + zy)/sqrt(2)

This is the single place that defines the basis; every module imports it.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BASIS", "to_5", "from_5"]

_s2 = 1.0 / np.sqrt(2.0)
_s6 = 1.0 / np.sqrt(6.0)

#: BASIS[m] is the m-th 3x3 basis tensor; shape (5, 3, 3).
BASIS = np.zeros((5, 3, 3))
BASIS[0, 0, 0], BASIS[0, 1, 1] = _s2, -_s2
BASIS[1, 0, 0], BASIS[1, 1, 1], BASIS[1, 2, 2] = _s6, _s6, -2.0 * _s6
BASIS[2, 0, 1] = BASIS[2, 1, 0] = _s2
BASIS[3, 0, 2] = BASIS[3, 2, 0] = _s2
BASIS[4, 1, 2] = BASIS[4, 2, 1] = _s2
BASIS.setflags(write=False)


def to_5(tensor: np.ndarray) -> np.ndarray:
    """Project (..., 3, 3) tensors onto the basis: returns (..., 5).

    The symmetric traceless part is what survives; an antisymmetric part or
    a trace is discarded (the basis is orthogonal to both).
    """
    return np.einsum("...ij,mij->...m", np.asarray(tensor, dtype=float), BASIS)


def from_5(vec: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_5`: (..., 5) -> symmetric traceless (..., 3, 3)."""
    return np.einsum("...m,mij->...ij", np.asarray(vec, dtype=float), BASIS)

