"""The near-contact model of the two-sphere resistance scalars: its basis functions.

One definition shared by the run time (``two_sphere``) and the table generator
(``_generate_two_sphere_table``, which fits the table's coefficients with it); numpy
only, no package import, so that the generator can also run as a script.

Near contact (gap xi = s - 2 -> 0, s = r/a, equal spheres) every Jeffrey-Onishi
scalar behaves as

    g1/xi + g2 log(1/xi) + g3 xi log(1/xi) + regular(xi)

(Jeffrey & Onishi 1984, JFM 139, eqs 3.17, 4.15-4.16, 5.6, 7.10; the coefficients g
of Townsend 2023, Phys Fluids 35, 127126, eqs 16-46, which correct J&O 1984 and
Jeffrey 1992).  Two parts:

* :func:`singular_terms`: closed-form functions with that singular behaviour and known
  Taylor series in t = 1/s (so the generator can subtract them from the far-field
  series), with u = 4 t^2 and 1 - u = xi (4 + xi) / (2 + xi)^2:

      even series:  1/(1-u),   -log(1-u),     -(1-u) log(1-u)
      odd series:   2t/(1-u),  2 atanh(2t),   -2t (1-u) log(1-u)

  (2 atanh(2t) = log1p(4/xi)).  The scalar's singular part is g1 phi1 + g2 phi2 + g3 phi3
  with the even or odd triple according to the parity of its far-field series.
* :func:`fit_basis`: the asymptotic model of the regular part used for xi < XI_C
  (0.08), 1, xi, xi^2 log xi, xi^2, xi^3 log xi, xi^3, ... (N_FIT terms), fitted by
  least squares to the converging series on [XI_C, 0.25] in the generator.
"""
from __future__ import annotations

import numpy as np

__all__ = ["N_FIT", "fit_basis", "singular_terms"]

#: number of terms of the near-contact model of the regular part (1, xi, xi^2 log xi, xi^2, ...)
N_FIT = 14


def singular_terms(xi, t, omu):
    """The even and the odd singular basis functions, each stacked on a last axis of 3.

    xi = s - 2, t = 1/s and omu = 1 - u = 1 - 4 t^2 (real or complex arrays of one
    shape; each caller computes omu its own way, without cancellation).  Returns
    ``(even, odd)``, each of shape xi.shape + (3,):

        even = [1/omu,    L,             phi3      ]
        odd  = [2t/omu,   log1p(4/xi),   2t * phi3 ]     L = -log(omu),  phi3 = omu L.

    For real input phi3 is 0 where xi = 0 (its limit; omu L would be 0 * inf); then
    1/omu, L and log1p(4/xi) are +inf.  Complex input (the generator's complex-step
    derivative) is evaluated as written.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        L = -np.log(omu)
        phi3 = omu * L
        if not np.iscomplexobj(phi3):
            phi3 = np.where(xi > 0, phi3, 0.0)
        even = np.stack([1.0 / omu, L, phi3], axis=-1)
        odd = np.stack([2.0 * t / omu, np.log1p(4.0 / xi), 2.0 * t * phi3], axis=-1)
    return even, odd


def fit_basis(xi, n=None):
    """Asymptotic model basis 1, xi, xi^2 log xi, xi^2, xi^3 log xi, xi^3, ... (n columns).

    xi: real gaps >= 0 (log xi taken as 0 at xi = 0, where its factors vanish);
    n defaults to N_FIT.  Returns xi.shape + (n,).
    """
    n = N_FIT if n is None else n
    xi = np.asarray(xi, dtype=float)
    cols = [np.ones_like(xi), xi]
    p = 2
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.where(xi > 0, np.log(np.where(xi > 0, xi, 1.0)), 0.0)
    while len(cols) < n:
        cols.append(xi ** p * L)
        if len(cols) < n:
            cols.append(xi ** p)
        p += 1
    return np.stack(cols, axis=-1)
