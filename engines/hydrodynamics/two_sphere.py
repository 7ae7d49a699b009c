"""Exact two-sphere resistance functions for two EQUAL rigid spheres.

References
----------
[JO84]  D. J. Jeffrey & Y. Onishi 1984, J. Fluid Mech. 139, 261-290 (A, B, C, G
        and the recurrences; eqs 1.6-1.9 tensor forms, 3.6-3.17, 4.6-4.18, 5.6, 7.3-7.10).
[J92]   D. J. Jeffrey 1992, Phys. Fluids A 4, 16-29 (G, H, M; eqs 19-81).
[T23]   A. K. Townsend 2023, Phys. Fluids 35, 127126 (arXiv:1802.08226),
        "Generating, from scratch, the near-field asymptotic forms of scalar
        resistance functions for two unequal rigid spheres in low-Reynolds-number
        flow": corrected recurrences (eqs 5-8, 18) and near-field forms (eqs 16-46).
[KK91]  S. Kim & S. J. Karrila 1991, Microhydrodynamics, ch. 11 (tensor forms,
        eq 11.8 ff.; X^C bispherical solution, sec 11.3).
[DBB87] L. Durlofsky, J. F. Brady & G. Bossis 1987, J. Fluid Mech. 180, 21 (grand
        resistance layout), the paper's eqs 2-3.

Scalars and their normalisation (equal spheres, radius a, viscosity mu)
-----------------------------------------------------------------------
``resistance_scalars(s)`` returns the Jeffrey-Onishi dimensionless scalars at
s = r/a (r: centre-to-centre distance; for equal spheres J&O's s = 2r/(a1+a2) is
the same number).  For lambda = 1 every (1,1) and (1,2) scalar has the same
normalisation [JO84 eq 1.9, J92 eq 8]:

    X^A, Y^A          by 6 pi mu a        (force / velocity)
    Y^B               by 4 pi mu a^2      (torque / velocity = force / angular velocity)
    X^C, Y^C          by 8 pi mu a^3      (torque / angular velocity)
    X^G, Y^G          by 4 pi mu a^2      (stresslet / velocity = force / strain rate)
    Y^H               by 8 pi mu a^3      (stresslet / angular velocity)
    X^M, Y^M, Z^M     by (20/3) pi mu a^3 (stresslet / strain rate)

so an isolated sphere has X^A_11 = Y^A_11 = X^C_11 = Y^C_11 = X^M_11 = Y^M_11 =
Z^M_11 = 1 and all other scalars 0 (s -> infinity).  Validity: s >= 2; accuracy
1e-4 relative (1e-6 absolute near zeros), measured in tests/test_two_sphere.py,
for s from 2 + 1e-8 to infinity.  s == 2 exactly returns +-inf for the
scalars with 1/xi or log(1/xi) terms.

How the values are computed (the table's generator, _generate_two_sphere_table.py, has the details)
-----------------------------------------------------------------------------------------------
scalar(s) = singular(s) + regular(s), xi = s - 2, t = 1/s, u = 4 t^2:
  * singular part: g1 phi1 + g2 phi2 + g3 phi3 with the near-contact
    coefficients g of [T23] eqs 16-46 and closed-form basis functions
    (even series: 1/(1-u), -log(1-u), -(1-u) log(1-u); odd series: 2t/(1-u),
    2 atanh(2t), -2t (1-u) log(1-u); ``near_contact.singular_terms``),
    i.e. g1/xi + g2 log(1/xi) + g3 xi log(1/xi) + regular;
  * regular part: the Jeffrey-Onishi far-field series (320 terms, recurrences of
    [JO84]/[J92] as corrected by [T23]) with those basis functions' own Taylor
    series subtracted, tabulated for 2.08 <= s <= 8 (cubic Hermite in t, values
    and exact derivatives), a fitted asymptotic model c0 + c1 xi + c2 xi^2 log xi
    + ... for xi < 0.08 (``near_contact.fit_basis``), and the raw series (31 terms)
    for s > 8.
  * X^C: exact bispherical solution [KK91 sec 11.3],
    X^C_11 = sinh^3(al) sum_{n>=0} csch^3((2n+1) al), X^C_12 = -sinh^3(al) sum_{n>=1} csch^3(2n al),
    s = 2 cosh(al); contact values 7 zeta(3)/8 and -zeta(3)/8 ([T23] eqs 26-27);
    for s > 8 its Taylor series in t (coefficients from the exact solution).

Tensor assembly and sign convention
-----------------------------------
With d the unit vector from sphere 1 to sphere 2 and (alpha, beta) in {1, 2}
[JO84 eq 1.6; J92 eq 5; KK91 eq 11.8]:

    A^{ab}_ij  = X^A_ab d_i d_j + Y^A_ab (delta_ij - d_i d_j)
    B^{ab}_ij  = Y^B_ab eps_ijk d_k
    C^{ab}_ij  = X^C_ab d_i d_j + Y^C_ab (delta_ij - d_i d_j)
    G^{ab}_ijk = X^G_ab (d_i d_j - delta_ij/3) d_k + Y^G_ab (d_i delta_jk + d_j delta_ik - 2 d_i d_j d_k)
    H^{ab}_ijk = Y^H_ab (eps_ikl d_l d_j + eps_jkl d_l d_i)
    M^{ab}_ijkl = X^M_ab d0 + Y^M_ab d1 + Z^M_ab d2          (J92 eq 8, d0, d1, d2 below)

and  F_a = mu[A^{ab}.(U_inf - U_b) + Bt^{ab}.(Omega_inf - Omega_b) + Gt^{ab}:E_b],
     T_a = mu[B^{ab}.(U_inf - U_b) + C^{ab}.(Omega_inf - Omega_b) + Ht^{ab}:E_b],
     S_a = mu[G^{ab}.(U_inf - U_b) + H^{ab}.(Omega_inf - Omega_b) + M^{ab}:E_b]
(tilde = transpose of the (b, a) block, Lorentz reciprocity).  In the project
convention  R . [V - V_inf ; -e_inf] = [-F_H ; -S_H]  (ARCHITECTURE.md) this is
R = [[A, Bt, Gt], [B, C, Ht], [G, H, M]] times the prefactors above; it is
symmetric and, for s > 2, positive definite.  Equal-sphere symmetry
(reflection in the mid-plane, [JO84 eq 1.8]):  X_22 = X_11, X_21 = X_12 for
A, C, H, M;  Y^B_22 = -Y^B_11, Y^B_21 = -Y^B_12, X^G_22 = -X^G_11, Y^G_22 = -Y^G_11
(and likewise 21 = -12).  Blocks are dimensionless (a = mu = 1): 6 pi, 4 pi,
8 pi, 4 pi, 8 pi, 20 pi/3 times the scalars; the 5-vectors are those of basis.BASIS.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, fields

import numpy as np

from .basis import BASIS
from .near_contact import fit_basis, singular_terms

__all__ = ["TwoSphereScalars", "SCALAR_NAMES", "resistance_scalars", "assemble_pair_blocks",
           "scalars_from_pair_blocks", "pair_resistance", "TABLE_PATH"]

SCALAR_NAMES = ("XA11", "XA12", "YA11", "YA12", "YB11", "YB12", "XC11", "XC12",
                "YC11", "YC12", "XG11", "XG12", "YG11", "YG12", "YH11", "YH12",
                "XM11", "XM12", "YM11", "YM12", "ZM11", "ZM12")

TABLE_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "two_sphere_table.npz")


@dataclass(frozen=True)
class TwoSphereScalars:
    """The 22 Jeffrey-Onishi scalars (normalisation in the module docstring), each (P,).

    Supports field-wise ``+``, ``-``, unary ``-`` and multiplication by a number,
    so ``exact - farfield`` gives the lubrication correction scalars.
    """
    XA11: np.ndarray
    XA12: np.ndarray
    YA11: np.ndarray
    YA12: np.ndarray
    YB11: np.ndarray
    YB12: np.ndarray
    XC11: np.ndarray
    XC12: np.ndarray
    YC11: np.ndarray
    YC12: np.ndarray
    XG11: np.ndarray
    XG12: np.ndarray
    YG11: np.ndarray
    YG12: np.ndarray
    YH11: np.ndarray
    YH12: np.ndarray
    XM11: np.ndarray
    XM12: np.ndarray
    YM11: np.ndarray
    YM12: np.ndarray
    ZM11: np.ndarray
    ZM12: np.ndarray

    def as_array(self) -> np.ndarray:
        """(22, P) array in the order of SCALAR_NAMES."""
        return np.stack([np.asarray(getattr(self, n), dtype=float) for n in SCALAR_NAMES])

    @classmethod
    def from_array(cls, arr) -> "TwoSphereScalars":
        """Inverse of :meth:`as_array`: (22, P) -> scalars."""
        arr = np.asarray(arr, dtype=float)
        if arr.shape[0] != 22:
            raise ValueError("expected an array of shape (22, P)")
        return cls(*[arr[i] for i in range(22)])

    def __add__(self, other):
        if not isinstance(other, TwoSphereScalars):
            return NotImplemented
        return TwoSphereScalars.from_array(self.as_array() + other.as_array())

    def __sub__(self, other):
        if not isinstance(other, TwoSphereScalars):
            return NotImplemented
        return TwoSphereScalars.from_array(self.as_array() - other.as_array())

    def __neg__(self):
        return TwoSphereScalars.from_array(-self.as_array())

    def __mul__(self, k):
        if isinstance(k, TwoSphereScalars):
            return NotImplemented
        return TwoSphereScalars.from_array(self.as_array() * np.asarray(k, dtype=float))

    __rmul__ = __mul__

    def __len__(self):
        return int(np.asarray(self.XA11).shape[0])


assert tuple(f.name for f in fields(TwoSphereScalars)) == SCALAR_NAMES

# ---------------------------------------------------------------------------
# table
# ---------------------------------------------------------------------------
_TABLE = None


def _hermite_to_cubic(R, dR, h):
    """Per-interval coefficients a0..a3 (in x = (t - t_j)/h) of the cubic Hermite interpolant."""
    r0, r1 = R[:-1], R[1:]
    m0, m1 = h * dR[:-1], h * dR[1:]
    return np.ascontiguousarray(np.stack([r0, m0, 3 * (r1 - r0) - 2 * m0 - m1, 2 * (r0 - r1) + m0 + m1]))


def _table():
    global _TABLE
    if _TABLE is None:
        with np.load(TABLE_PATH) as z:
            if tuple(str(n) for n in z["names"]) != SCALAR_NAMES:
                raise RuntimeError("two_sphere_table.npz has unexpected scalar order")
            tn = z["t_nodes"]
            _TABLE = dict(
                g=z["singular"].astype(float),                # (22, 3)
                odd=z["parity"].astype(bool),                 # (22,)
                g_even=(z["singular"] * (z["parity"] == 0)[:, None]).T.copy(),   # (3, 22)
                g_odd=(z["singular"] * (z["parity"] == 1)[:, None]).T.copy(),
                t0=float(tn[0]), h=float(tn[1] - tn[0]), n=tn.size, t_hi=float(tn[-1]),
                cubic=_hermite_to_cubic(z["R"].astype(float), z["dR"].astype(float),
                                        float(tn[1] - tn[0])),       # (4, N-1, 22)
                xi_c=float(z["xi_c"]), fit=z["fit"].astype(float),  # (22, K)
                far=z["far"].astype(float),                   # (22, N_FAR+1)
                s_far=1.0 / float(z["t_min"]),
                provenance=str(z["provenance"]),
            )
    return _TABLE


def _singular(s):
    """(P, 22) singular parts g1 phi1 + g2 phi2 + g3 phi3 (module docstring), for s <= 8."""
    t = 1.0 / s
    xi = s - 2.0
    omu = xi * (s + 2.0) * t * t
    ev, od = singular_terms(xi, t, omu)                                # (P, 3) each
    if np.all(xi > 0):
        T = _table()
        return ev @ T["g_even"] + od @ T["g_odd"]
    return _singular_masked(ev, od)   # s == 2 exactly


def _singular_masked(ev, od):
    """(P, 22) sum_k g_k phi_k with the terms of vanishing g_k left out (no 0 * inf at xi = 0)."""
    T = _table()
    g = T["g"]
    basis = np.where(T["odd"][None, :, None], od[:, None, :], ev[:, None, :])   # (P, 22, 3)
    with np.errstate(invalid="ignore"):
        terms = np.where(g[None] != 0.0, basis * g[None], 0.0)
    return terms.sum(axis=-1)


def _scalars_from_gap(xi):
    """(P, 22) scalars as a function of the gap xi = s - 2 >= 0 directly.

    For xi < 0.08 this evaluates the near-contact form ([T23] eqs 16-46 with the
    fitted regular part, ``near_contact``) without forming s = 2 + xi, so gaps below double
    precision of s (xi < 1e-16) are representable; used e.g. to take the
    xi -> 0 limits of Batchelor's H and B, which converge like 1/log(1/xi).
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float)).ravel()
    if np.isnan(xi).any() or (xi < 0).any():
        raise ValueError("_scalars_from_gap: xi must be >= 0")
    T = _table()
    out = np.empty((xi.size, 22))
    near = xi < T["xi_c"]
    if (~near).any():
        out[~near] = _scalar_array(2.0 + xi[~near])
    if near.any():
        x = xi[near]
        t = 1.0 / (2.0 + x)
        omu = x * (4.0 + x) * t * t                # 1 - 4 t^2 from the gap, no cancellation
        ev, od = singular_terms(x, t, omu)
        out[near] = _singular_masked(ev, od) + fit_basis(x, T["fit"].shape[1]) @ T["fit"].T
    return out


def _scalar_array(s):
    """(P, 22) scalars (order SCALAR_NAMES) for validated s."""
    T = _table()
    out = np.empty((s.size, 22))
    xi = s - 2.0
    near = xi < T["xi_c"]
    far = s > T["s_far"]
    mid = ~(near | far)
    if near.any():
        sn = s[near]
        out[near] = _singular(sn) + fit_basis(xi[near], T["fit"].shape[1]) @ T["fit"].T
    if mid.any():
        allmid = bool(mid.all())
        sm = s if allmid else s[mid]
        x = (1.0 / sm - T["t0"]) / T["h"]
        j = np.clip(np.floor(x).astype(np.intp), 0, T["n"] - 2)
        x = (x - j)[:, None]
        C = T["cubic"]                                         # (4, N-1, 22)
        reg = C[3].take(j, axis=0)
        for k in (2, 1, 0):
            reg *= x
            reg += C[k].take(j, axis=0)
        reg += _singular(sm)
        if allmid:
            return reg
        out[mid] = reg
    if far.any():
        t = 1.0 / s[far]
        c = T["far"]                                            # (22, K)
        pw = np.cumprod(np.broadcast_to(t[:, None], (t.size, c.shape[1] - 1)), axis=1)
        out[far] = c[:, 0] + pw @ c[:, 1:].T
    return out


def resistance_scalars(s) -> TwoSphereScalars:
    """Jeffrey-Onishi resistance scalars of two equal spheres at s = r/a >= 2.

    Parameters
    ----------
    s : array_like, shape (P,) (a scalar is accepted and treated as P = 1)
        centre-to-centre distance over the radius (dimensionless), s >= 2.

    Returns
    -------
    TwoSphereScalars with fields of shape (P,); normalisation as in the module
    docstring ([JO84] eq 1.9, [J92] eq 8: X^A, Y^A by 6 pi mu a; Y^B, X^G, Y^G by
    4 pi mu a^2; X^C, Y^C, Y^H by 8 pi mu a^3; X^M, Y^M, Z^M by 20 pi mu a^3 / 3).
    Values: [JO84]/[J92] far-field series joined exactly to the [T23] near-field
    forms (eqs 16-46), accuracy 1e-4 relative (1e-6 absolute) for 2 + 1e-8 <= s <= inf.

    Raises
    ------
    ValueError if any s is NaN or s < 2 (overlapping spheres; the caller regularises).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float)).ravel()
    if np.isnan(s).any():
        raise ValueError("resistance_scalars: s contains NaN")
    if (s < 2.0).any():
        raise ValueError(f"resistance_scalars: s = r/a must be >= 2 (overlap), got min {s.min():.6g}")
    arr = _scalar_array(s)
    return TwoSphereScalars(*[arr[:, i] for i in range(22)])


# ---------------------------------------------------------------------------
# tensor assembly
# ---------------------------------------------------------------------------
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_I3 = np.eye(3)

#: sign of the (2,2) [and (2,1)] scalar relative to (1,1) [and (1,2)], JO84 eq 1.8, J92 eq 9
_PARITY_SIGN = {"A": 1.0, "B": -1.0, "C": 1.0, "G": -1.0, "H": 1.0, "M": 1.0}


def _tensors_generic(d):
    """Geometric tensors from their index definitions ([JO84] eq 1.6, [J92] eq 8,
    [KK91] eq 7.12), projected on basis.BASIS: slow reference for _tensors."""
    dd = np.einsum("pi,pj->pij", d, d)
    ed = np.einsum("ijk,pk->pij", _EPS, d)                           # eps_ijk d_k
    G_x = np.einsum("pij,pk->pijk", dd - _I3 / 3.0, d)
    G_y = (np.einsum("pi,jk->pijk", d, _I3) + np.einsum("pj,ik->pijk", d, _I3)
           - 2.0 * np.einsum("pij,pk->pijk", dd, d))
    H_y = np.einsum("ikl,pl,pj->pijk", _EPS, d, d) + np.einsum("jkl,pl,pi->pijk", _EPS, d, d)
    I = _I3
    d0 = 1.5 * np.einsum("pij,pkl->pijkl", dd - I / 3.0, dd - I / 3.0)
    dddd = np.einsum("pij,pkl->pijkl", dd, dd)
    t1 = (np.einsum("pi,jl,pk->pijkl", d, I, d) + np.einsum("pj,il,pk->pijkl", d, I, d)
          + np.einsum("pi,jk,pl->pijkl", d, I, d) + np.einsum("pj,ik,pl->pijkl", d, I, d))
    d1 = 0.5 * (t1 - 4.0 * dddd)
    d2 = 0.5 * (np.einsum("ik,jl->ijkl", I, I)[None] + np.einsum("jk,il->ijkl", I, I)[None]
                - np.einsum("ij,kl->ijkl", I, I)[None] + np.einsum("pij,kl->pijkl", dd, I)
                + np.einsum("ij,pkl->pijkl", I, dd) + dddd - t1)
    to55 = lambda m4: np.einsum("mij,pijkl,nkl->pmn", BASIS, m4, BASIS)
    return dict(
        dd=dd, perp=_I3[None] - dd, ed=ed,
        Gx=np.einsum("mij,pijk->pmk", BASIS, G_x), Gy=np.einsum("mij,pijk->pmk", BASIS, G_y),
        Hy=np.einsum("mij,pijk->pmk", BASIS, H_y),
        M0=to55(d0), M1=to55(d1), M2=to55(d2),
    )


def _tensors(d):
    """Same as _tensors_generic in closed form.  With b_m = B^(m).d and a_m = d.B^(m).d:
    G_x -> a_m d_k,  G_y -> 2 b_mk - 2 a_m d_k,  H_y -> 2 (d x b_m)_k,
    d0 -> 3/2 a_m a_n,  d1 -> 2 b_m.b_n - 2 a_m a_n,  d2 -> delta_mn + a_m a_n / 2 - 2 b_m.b_n."""
    dd = d[:, :, None] * d[:, None, :]
    ed = np.einsum("ijk,pk->pij", _EPS, d)
    b = np.einsum("mij,pj->pmi", BASIS, d)                          # (P, 5, 3)
    a = np.einsum("pmi,pi->pm", b, d)                                # (P, 5)
    ad = a[:, :, None] * d[:, None, :]
    aa = a[:, :, None] * a[:, None, :]
    bb = np.einsum("pmi,pni->pmn", b, b)
    return dict(
        dd=dd, perp=_I3[None] - dd, ed=ed,
        Gx=ad, Gy=2.0 * b - 2.0 * ad, Hy=2.0 * np.cross(d[:, None, :], b),
        M0=1.5 * aa, M1=2.0 * bb - 2.0 * aa, M2=np.eye(5)[None] + 0.5 * aa - 2.0 * bb,
    )


def _blocks(T, sc, pref):
    """Per-(a,b) blocks as dict of (P, ., .) arrays for scalar fields sc (callable name->(P,))."""
    out = {}
    for a in (0, 1):
        for b in (0, 1):
            same = (a == b)
            suf = "11" if same else "12"
            def S(letter, kind):
                v = sc(kind + letter + suf)
                return v if a == 0 else _PARITY_SIGN[letter] * v
            w = lambda v: v[:, None, None]
            out["A", a, b] = pref["A"] * (w(S("A", "X")) * T["dd"] + w(S("A", "Y")) * T["perp"])
            out["B", a, b] = pref["B"] * w(S("B", "Y")) * T["ed"]
            out["C", a, b] = pref["C"] * (w(S("C", "X")) * T["dd"] + w(S("C", "Y")) * T["perp"])
            out["G", a, b] = pref["G"] * (w(S("G", "X")) * T["Gx"] + w(S("G", "Y")) * T["Gy"])
            out["H", a, b] = pref["H"] * w(S("H", "Y")) * T["Hy"]
            out["M", a, b] = pref["M"] * (w(S("M", "X")) * T["M0"] + w(S("M", "Y")) * T["M1"]
                                          + w(S("M", "Z")) * T["M2"])
    return out


_PREF = {"A": 6 * np.pi, "B": 4 * np.pi, "C": 8 * np.pi, "G": 4 * np.pi, "H": 8 * np.pi, "M": 20 * np.pi / 3}


def assemble_pair_blocks(d, sc: TwoSphereScalars) -> np.ndarray:
    """Dimensionless (a = mu = 1) 22x22 two-sphere grand resistance, (P, 22, 22).

    Layout [U1, Omega1, U2, Omega2 | e1, e2] (ARCHITECTURE.md; 5-vectors in
    basis.BASIS), sign convention  R . [V - V_inf ; -e_inf] = [-F_H ; -S_H],
    i.e. R = [[A, Bt, Gt], [B, C, Ht], [G, H, M]] ([JO84] eq 1.6, [J92] eqs 5-8,
    [KK91] eq 11.8) with the prefactors 6 pi, 4 pi, 8 pi, 4 pi, 8 pi, 20 pi/3 and
    the equal-sphere parity rules of the module docstring.  Linear in ``sc``.

    d : (P, 3) unit vectors from sphere 1 to sphere 2 (normalised here); a single
        direction (1, 3) broadcasts against P scalar sets and vice versa.
    """
    d = np.atleast_2d(np.asarray(d, dtype=float))
    if d.shape[-1] != 3:
        raise ValueError("assemble_pair_blocks: d must have shape (P, 3)")
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    arr = sc.as_array()
    if arr.ndim == 1:
        arr = arr[:, None]
    P = max(d.shape[0], arr.shape[1])           # one direction or one scalar set broadcasts
    if d.shape[0] != P:
        if d.shape[0] != 1:
            raise ValueError("assemble_pair_blocks: d and scalars have different lengths")
        d = np.repeat(d, P, axis=0)
    if arr.shape[1] != P:
        if arr.shape[1] != 1:
            raise ValueError("assemble_pair_blocks: d and scalars have different lengths")
        arr = np.repeat(arr, P, axis=1)
    idx = {n: i for i, n in enumerate(SCALAR_NAMES)}
    T = _tensors(d)
    B = _blocks(T, lambda n: arr[idx[n]], _PREF)
    R = np.zeros((P, 22, 22))
    for a in (0, 1):
        for b in (0, 1):
            ra, rb = 6 * a, 6 * b              # FT rows/cols
            ea, eb = 12 + 5 * a, 12 + 5 * b    # S rows / e cols
            R[:, ra:ra + 3, rb:rb + 3] = B["A", a, b]
            R[:, ra + 3:ra + 6, rb:rb + 3] = B["B", a, b]                         # T_a <- U_b
            R[:, ra:ra + 3, rb + 3:rb + 6] = np.swapaxes(B["B", b, a], 1, 2)      # F_a <- Omega_b
            R[:, ra + 3:ra + 6, rb + 3:rb + 6] = B["C", a, b]
            R[:, ea:ea + 5, rb:rb + 3] = B["G", a, b]                             # S_a <- U_b
            R[:, ea:ea + 5, rb + 3:rb + 6] = B["H", a, b]                         # S_a <- Omega_b
            R[:, ra:ra + 3, eb:eb + 5] = np.swapaxes(B["G", b, a], 1, 2)          # F_a <- e_b
            R[:, ra + 3:ra + 6, eb:eb + 5] = np.swapaxes(B["H", b, a], 1, 2)      # T_a <- e_b
            R[:, ea:ea + 5, eb:eb + 5] = B["M", a, b]
    return R


_PINV = None


def _pinv():
    """(22, 484) least-squares extractor for d = e_z (assembly is linear in the scalars)."""
    global _PINV
    if _PINV is None:
        E = np.zeros((484, 22))
        ez = np.array([[0.0, 0.0, 1.0]])
        for i in range(22):
            u = np.zeros((22, 1))
            u[i] = 1.0
            E[:, i] = assemble_pair_blocks(ez, TwoSphereScalars.from_array(u))[0].ravel()
        # for d = e_z the 22 patterns occupy disjoint entries (orthogonal columns), so the
        # least-squares inverse is exactly E^T / |column|^2 (no round-off cross-talk)
        E[np.abs(E) < 1e-12] = 0.0          # round-off of the closed forms (e.g. 1 + 1/3 - 4/3)
        gram = E.T @ E
        assert np.allclose(gram, np.diag(np.diag(gram)))
        _PINV = E.T / np.diag(gram)[:, None]
    return _PINV


def scalars_from_pair_blocks(R) -> TwoSphereScalars:
    """Inverse of :func:`assemble_pair_blocks` for blocks built with d = e_z.

    R : (P, 22, 22) dimensionless pair matrices in the project layout (e.g. an
    inverted 22x22 Rotne-Prager mobility) -> the 22 J&O-normalised scalars
    (least-squares projection: each scalar is the average of its own entries,
    exact for matrices of the assembled form).
    """
    R = np.asarray(R, dtype=float)
    if R.ndim == 2:
        R = R[None]
    arr = _pinv() @ R.reshape(R.shape[0], 484).T
    return TwoSphereScalars.from_array(arr)


def pair_resistance(s, d) -> np.ndarray:
    """Exact dimensionless two-sphere grand resistance (P, 22, 22) at s = r/a and direction d.

    Convenience for ``assemble_pair_blocks(d, resistance_scalars(s))``; see both
    for conventions (project sign convention, a = mu = 1, valid for s >= 2).
    """
    return assemble_pair_blocks(d, resistance_scalars(s))
