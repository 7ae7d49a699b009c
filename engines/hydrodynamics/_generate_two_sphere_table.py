"""Generator of the equal-sphere resistance table ``data/two_sphere_table.npz``.

Run:  ``/usr/bin/python3 engines/hydrodynamics/_generate_two_sphere_table.py``
(from the repository root; about 10 minutes, dominated by the 320-term
recurrences; needs numpy only).  Setting TWO_SPHERE_COEFFS=<file.pkl> reuses
pickled coefficients (a dict name -> longdouble array) from an earlier run.

Validity of the product: s = r/a in [2, inf], equal spheres (lambda = 1),
J&O normalisation (see two_sphere.py).

Method (provenance; also stored in the .npz ``provenance`` string)
------------------------------------------------------------------
1. Far-field series.  Every scalar except X^C is a power series in t = 1/s
   (s = r/a, equal spheres, lambda = 1) whose coefficients come from the
   Jeffrey & Onishi (1984, JFM 139, 261) / Jeffrey (1992, Phys Fluids A 4, 16)
   recurrences for P_npq, V_npq, Q_npq, in the corrected form of Townsend (2023,
   Phys Fluids 35, 127126; arXiv:1802.08226), eqs (5)-(8), (18) there:
     X^A, X^G, X^M:  axisymmetric recurrence (J&O 3.6-3.9; Townsend 5-8),
                     initial P_n00 = V_n00 = delta_{1n} (A) or delta_{2n} (M);
     Y^A, Y^B, Y^C, Y^G, Y^H, Y^M: J&O 4.6-4.11 / 7.3-7.5 / J 58, with
                     P_100 = 1 (A, B, G), Q_100 = 1 (C, H), P_200 = 1 (M);
     Z^M:            Jeffrey 1992 eqs 73-76, P_200 = 1.
   The series coefficient functions are (Townsend eqs 9, 21, 29; Ichiki et al.
   2013 eqs 94, 105, 115, 120, 125, 131), at lambda = 1,
     f_k = 2^k sum_q P_1(k-q)q  (X^A, Y^A),     2 * 2^k sum_q Q_1(k-q)q  (Y^B),
           2^k sum_q Q_1(k-q)q (Y^C),  3/4 2^k sum_q P_2(k-q)q  (X^G, Y^G),
           -3/8 2^k sum_q P^C_2(k-q)q (Y^H),  2^k sum_q P_2(k-q)q  (X^M, Y^M, Z^M),
   and the scalar is  sum_k (+-) f_k (2 s)^-k  over the even (11) or odd (12)
   powers (J&O 3.15-3.16 etc.; signs as in Townsend's near-field forms).
   M_TERMS = 320 coefficients are computed in extended (80-bit) precision.
2. Near-contact singular terms.  With u = 4/s^2 = 4 t^2, 1 - u = xi (4 + xi)/(2+xi)^2,
   xi = s - 2, the near-field forms (Townsend 2023 eqs 16-46, which correct
   J&O 1984 and Jeffrey 1992)  g1/xi + g2 log(1/xi) + g3 xi log(1/xi) + const
   are written with the basis functions
     even series: 1/(1-u),         -log(1-u),            -(1-u) log(1-u)
     odd  series: 2t/(1-u),    2 atanh(2t),          -2t (1-u) log(1-u)
   (``near_contact.singular_terms``, the definition the run time evaluates too)
   which have the same singular behaviour and known Taylor series in t.  Their
   coefficients are SUBTRACTED from the far-field coefficients; the regular
   remainder R(t) = sum r_k t^k converges at contact t = 1/2 like sum k^-3
   (it is C^1 there, ~ xi^2 log xi).  The tail k > M_TERMS is added from a fit
   r_k 2^-k ~ a k^-3 + b k^-4 of the last coefficients.  The exact scalar is
   then  singular(t) + R(t)  for every s >= 2 (no matching point, no overlap
   region needed).
3. X^C has the exact bispherical-coordinate solution (Jeffery 1915; Kim &
   Karrila 1991, section 11.3; Townsend eqs 26-27 for the contact values):
     X^C_11 = sinh^3(al) sum_{n>=0} csch^3((2n+1) al),
     X^C_12 = -sinh^3(al) sum_{n>=1} csch^3(2n al),     cosh(al) = s/2,
   with the singular part -+ (1/8) xi log(1/xi) subtracted the same way; its
   Taylor coefficients in t (far field) by a Cauchy integral (FFT on |t| = 0.3).
4. Table: R(t) and dR/dt at NODES uniform nodes of t in [T_MIN, 1/(2+XI_C)]
   (s in [2+XI_C, 1/T_MIN]) for cubic Hermite interpolation of the REGULAR part
   only; for s > 1/T_MIN the first N_FAR+1 series coefficients are stored and
   summed directly.
5. Near contact, xi < XI_C: the series converges too slowly at t -> 1/2
   (remainder coefficients ~ k^-3 cos(c sqrt k)), so the regular part is a
   least-squares fit of the asymptotic form  c0 + c1 xi + sum_p (a_p xi^p log xi
   + b_p xi^p)  (N_FIT terms, ``near_contact.fit_basis``) to the series on [XI_C, XI_FIT_MAX]; checked against
   the exact X^C and the exact Stimson-Jeffery X^A_11 + X^A_12 (tests).

Date: 2026-12-14.
"""
from __future__ import annotations

import os
import time
from math import comb

import numpy as np

try:
    from .near_contact import N_FIT, fit_basis, singular_terms
except ImportError:  # run as a script (no parent package): near_contact.py sits next to this file
    from near_contact import N_FIT, fit_basis, singular_terms

LD = np.longdouble
M_TERMS = 320          # number of series coefficients (powers t^0 .. t^M_TERMS)
T_MIN = 1.0 / 8.0      # table covers s in [2, 8]
NODES = 2401           # uniform nodes in t
N_FAR = 30             # series terms stored for s > 8 (t^0..t^30; (1/4)^30 ~ 1e-18)

NAMES = ("XA11", "XA12", "YA11", "YA12", "YB11", "YB12", "XC11", "XC12",
         "YC11", "YC12", "XG11", "XG12", "YG11", "YG12", "YH11", "YH12",
         "XM11", "XM12", "YM11", "YM12", "ZM11", "ZM12")


# ---------------------------------------------------------------------------
# Recurrences (vectorised over n and s for each (p, q); dependencies are at
# lower p + q only, so we sweep k = p + q upwards).
# ---------------------------------------------------------------------------
def _binom_table(nmax):
    B = np.zeros((2 * nmax + 3, 2 * nmax + 3), dtype=LD)
    for a in range(2 * nmax + 3):
        for b in range(a + 1):
            B[a, b] = LD(comb(a, b))
    return B


def _get(A, S, p_idx, q_idx):
    """A[S, p_idx, q_idx] with zero where an index is negative."""
    ok = (p_idx >= 0) & (q_idx >= 0)
    return np.where(ok, A[S, np.maximum(p_idx, 0), np.maximum(q_idx, 0)], 0)


def recurrence(family, n0, M, init="P"):
    """P, V, Q arrays [n, p, q] for one family, p + q <= M.

    family 'X': J&O 1984 eqs 3.6-3.9 (Townsend 2023 eqs 5-8).
    family 'Y': J&O 1984 eqs 4.6-4.11 (Townsend eq 18).
    family 'Z': Jeffrey 1992 eqs 73-76.
    init 'P': P_n0,0,0 = V_n0,0,0 = 1;  init 'Q': Q_n0,0,0 = 1.
    """
    Nn = M + 3
    P = np.zeros((Nn, M + 1, M + 1), dtype=LD)
    V = np.zeros_like(P)
    Q = np.zeros_like(P)
    if init == "P":
        P[n0, 0, 0] = V[n0, 0, 0] = 1
    else:
        Q[n0, 0, 0] = 1
    Bt = _binom_table(Nn)
    s_lo = 2 if family == "Z" else 1
    for k in range(1, M + 1):
        for q in range(0, k + 1):
            p = k - q
            nmax = min(p + 1, Nn - 1)
            n = np.arange(1, nmax + 1)[None, :].astype(LD)
            ni = np.arange(1, nmax + 1)[None, :]
            if q < s_lo:
                continue
            si = np.arange(s_lo, q + 1)[:, None]
            s = si.astype(LD)
            if family == "X":
                C = Bt[ni + si, ni]
                a = n * (2 * n + 1) * (2 * n * s - n - s + 2) / (2 * (n + 1) * (2 * s - 1) * (n + s))
                b = n * (2 * n - 1) / (2 * (n + 1))
                c = n * (4 * n ** 2 - 1) / (2 * (n + 1) * (2 * s + 1))
                Pm = _get(P, si, q - si, p - ni + 1)
                Pm2 = _get(P, si, q - si, p - ni - 1)
                Vm = _get(V, si, q - si - 2, p - ni + 1)
                Pn = np.sum(C * (a * Pm - b * Pm2 - c * Vm), axis=0)
                Vn = Pn - 2 * n[0] / ((n[0] + 1) * (2 * n[0] + 3)) * np.sum(C * Pm2, axis=0)
                P[ni[0], p, q] = Pn
                V[ni[0], p, q] = Vn
            elif family == "Y":
                C = Bt[ni + si, ni + 1]
                a = ((2 * n + 1) / (2 * (n + 1)) * (3 * (n + s) - (n * s + 1) * (2 * n * s - s - n + 2))
                     / (s * (n + s) * (2 * s - 1)))
                b = n * (2 * n - 1) / (2 * (n + 1))
                c = n * (4 * n ** 2 - 1) / (2 * (n + 1) * (2 * s + 1))
                d = 2 * (4 * n ** 2 - 1) / (3 * (n + 1))
                Pm = _get(P, si, q - si, p - ni + 1)
                Pm2 = _get(P, si, q - si, p - ni - 1)
                Vm = _get(V, si, q - si - 2, p - ni + 1)
                Qm = _get(Q, si, q - si - 1, p - ni + 1)
                Pn = np.sum(C * (a * Pm + b * Pm2 + c * Vm - d * Qm), axis=0)
                Vn = Pn + 2 * n[0] / ((n[0] + 1) * (2 * n[0] + 3)) * np.sum(C * Pm2, axis=0)
                Qq = _get(Q, si, q - si - 1, p - ni)
                Pq = _get(P, si, q - si, p - ni)
                Qn = np.sum(C * (s / (n + 1) * Qq - 3 / (2 * n * s * (n + 1)) * Pq), axis=0)
                P[ni[0], p, q] = Pn
                V[ni[0], p, q] = Vn
                Q[ni[0], p, q] = Qn
            else:  # Z
                C = Bt[ni + si, ni + 2]
                Pm = _get(P, si, q - si, p - ni + 1)
                Pm2 = _get(P, si, q - si, p - ni - 1)
                Vm = _get(V, si, q - si - 2, p - ni + 1)
                Qm = _get(Q, si, q - si - 1, p - ni + 1)
                t1 = -2 * (2 * n + 1) * (2 * n - 1) / (n + 1) * Qm
                t2 = n * (2 * n + 1) * (2 * n - 1) / (2 * (n + 1) * (2 * s + 1)) * Vm
                t3 = ((2 * n + 1) / (n + 1) * (n * s * (n + s - 2 * n * s - 2) - 4 * (2 * n * s - 4 * s - 4 * n + 2))
                      / (2 * s * (n + s) * (2 * s - 1))) * Pm
                t4 = n * (2 * n - 1) / (2 * (n + 1)) * Pm2
                Pn = np.sum(C * (t1 + t2 + t3 + t4), axis=0)
                Vn = Pn + 2 * n[0] / ((n[0] + 1) * (2 * n[0] + 3)) * np.sum(C * Pm2, axis=0)
                Qq = _get(Q, si, q - si - 1, p - ni)
                Pq = _get(P, si, q - si, p - ni)
                Qn = np.sum(C * (s / (n + 1) * Qq - 2 / (n * s * (n + 1)) * Pq), axis=0)
                P[ni[0], p, q] = Pn
                V[ni[0], p, q] = Vn
                Q[ni[0], p, q] = Qn
    return P, V, Q


def fk(A, n, M):
    """sum_q A[n, k-q, q] for k = 0..M  (lambda = 1 form of Townsend eq 9)."""
    return np.array([sum(A[n, k - q, q] for q in range(k + 1)) for k in range(M + 1)], dtype=LD)


def far_field_coefficients(M=M_TERMS):
    """Coefficients c[name][k] of t^k (t = 1/s) for all scalars except X^C.

    Coefficient of s^-k is f_k 2^-k where f_k carries the 2^k of Townsend eq 9,
    so c_k = sum_q P_1(k-q)q (etc.).  Parity and sign per J&O / Townsend.
    """
    out = {}
    Pxa, _, _ = recurrence("X", 1, M)
    Pya, _, Qya = recurrence("Y", 1, M)
    Pyc, _, Qyc = recurrence("Y", 1, M, init="Q")
    Pxm, _, _ = recurrence("X", 2, M)
    Pym, _, _ = recurrence("Y", 2, M)
    Pzm, _, _ = recurrence("Z", 2, M)
    k = np.arange(M + 1)
    even = (k % 2 == 0)
    odd = ~even

    def split(c, sign11, sign12, par11):
        c11 = np.where(even if par11 == "even" else odd, c, 0) * sign11
        c12 = np.where(odd if par11 == "even" else even, c, 0) * sign12
        return c11, c12

    out["XA11"], out["XA12"] = split(fk(Pxa, 1, M), 1, -1, "even")
    out["YA11"], out["YA12"] = split(fk(Pya, 1, M), 1, -1, "even")
    out["YB11"], out["YB12"] = split(2 * fk(Qya, 1, M), 1, -1, "odd")
    out["YC11"], out["YC12"] = split(fk(Qyc, 1, M), 1, 1, "even")
    out["XG11"], out["XG12"] = split(LD(0.75) * fk(Pxa, 2, M), 1, -1, "odd")
    out["YG11"], out["YG12"] = split(LD(0.75) * fk(Pya, 2, M), 1, -1, "odd")
    out["YH11"], out["YH12"] = split(LD(-0.375) * fk(Pyc, 2, M), 1, 1, "even")
    out["XM11"], out["XM12"] = split(fk(Pxm, 2, M), 1, 1, "even")
    out["YM11"], out["YM12"] = split(fk(Pym, 2, M), 1, 1, "even")
    out["ZM11"], out["ZM12"] = split(fk(Pzm, 2, M), 1, -1, "even")
    return out


# ---------------------------------------------------------------------------
# Near-contact singular coefficients (g1, g2, g3) of  g1/xi + g2 log(1/xi)
# + g3 xi log(1/xi), lambda = 1, from Townsend 2023 eqs (16)-(46) (which
# correct J&O 1984 eqs 3.17, 4.15-4.16, 5.6, 7.10 and Jeffrey 1992 eqs 19b,
# 27b, 35b, 48b, 64b, 79b), and the parity of each far-field series.
# ---------------------------------------------------------------------------
SINGULAR = {
    "XA11": (1 / 4, 9 / 40, 3 / 112), "XA12": (-1 / 4, -9 / 40, -3 / 112),
    "YA11": (0, 1 / 6, 0), "YA12": (0, -1 / 6, 0),
    "YB11": (0, -1 / 4, -1 / 8), "YB12": (0, 1 / 4, 1 / 8),
    "XC11": (0, 0, -1 / 8), "XC12": (0, 0, 1 / 8),
    "YC11": (0, 1 / 5, 47 / 250), "YC12": (0, 1 / 20, 31 / 500),
    "XG11": (3 / 8, 27 / 80, 117 / 560), "XG12": (-3 / 8, -27 / 80, -117 / 560),
    "YG11": (0, 1 / 8, 1 / 16), "YG12": (0, -1 / 8, -1 / 16),
    "YH11": (0, 1 / 40, 137 / 2000), "YH12": (0, 1 / 10, 113 / 2000),
    "XM11": (3 / 20, 27 / 200, 353 / 2800), "XM12": (3 / 20, 27 / 200, 493 / 2800),
    "YM11": (0, 3 / 25, 57 / 2500), "YM12": (0, 3 / 100, 333 / 2500),
    "ZM11": (0, 0, -3 / 40), "ZM12": (0, 0, 3 / 40),
}
# 0: series in even powers of t, 1: odd powers
PARITY = {n: (0 if n.endswith("11") else 1) for n in NAMES}
for _n in ("YB11", "YB12", "XG11", "XG12", "YG11", "YG12"):
    PARITY[_n] = 1 - PARITY[_n]

XI_C = 0.08            # below xi_c the regular part is the fitted asymptotic model
XI_FIT_MAX = 0.25      # fit window [XI_C, XI_FIT_MAX]
# N_FIT (model terms 1, xi, xi^2 L, xi^2, xi^3 L, xi^3, ..., L = log xi) and fit_basis: near_contact


def singular_basis_coefficients(M, parity):
    """Taylor coefficients in t of the three singular basis functions (3, M+1).

    even: 1/(1-u), -log(1-u), -(1-u)log(1-u);  odd: 2t/(1-u), 2 atanh(2t),
    -2t(1-u)log(1-u);  u = 4 t^2.
    """
    m = np.arange(M + 1)
    b = np.zeros((3, M + 1), dtype=LD)
    two = np.power(LD(2), m.astype(LD))
    if parity == 0:
        mm = m[m % 2 == 0]
        j = mm // 2
        b[0, mm] = 1
        b[1, mm[1:]] = LD(1) / j[1:]
        b[2, 2] = 1
        b[2, mm[2:]] = -LD(1) / (j[2:] * (j[2:] - 1))
    else:
        mm = m[m % 2 == 1]
        j = (mm - 1) // 2
        b[0, mm] = 1
        b[1, mm] = LD(2) / mm
        b[2, 3] = 1
        b[2, mm[2:]] = -LD(1) / (j[2:] * (j[2:] - 1))
    return b * two


def singular_basis(s):
    """Singular basis functions (``near_contact.singular_terms``) at s (real or complex
    array), shape (2, 3, P): [even, odd] x [phi1, phi2, phi3]."""
    s = np.asarray(s)
    t = 1 / s
    xi = s - 2
    omu = xi * (s + 2) * t * t               # 1 - 4/s^2 without cancellation
    ev, od = singular_terms(xi, t, omu)
    return np.moveaxis(np.stack([ev, od]), -1, 1)


def horner(c, t):
    """sum_k c[..., k] t^k  (c: (..., K), t: (P,)) -> (..., P)."""
    out = np.zeros(c.shape[:-1] + t.shape, dtype=np.result_type(c, t))
    for k in range(c.shape[-1] - 1, -1, -1):
        out = out * t + c[..., k:k + 1]
    return out


def xc_exact(s, K=3000):
    """X^C_11, X^C_12 from the bispherical solution (Jeffery 1915; Kim & Karrila
    1991 sec 11.3), s = 2 cosh(alpha); works for complex s (complex step)."""
    s = np.asarray(s, dtype=complex)
    al = np.arccosh(s / 2)[None, :]
    k = np.arange(1, K + 1)[:, None]
    e2 = np.exp(-2 * al)
    ratio = np.exp(-(k - 1) * al) * (1 - e2) / (1 - np.exp(-2 * k * al))   # sinh(al)/sinh(k al)
    r3 = ratio ** 3
    x11 = np.sum(r3[0::2], axis=0)
    x12 = -np.sum(r3[1::2], axis=0)
    return x11, x12


def build(M=M_TERMS, verbose=True, coeffs=None):
    t0 = time.time()
    c = far_field_coefficients(M) if coeffs is None else coeffs
    if verbose:
        print(f"recurrences to {M} terms: {time.time() - t0:.1f} s")
    names_series = [n for n in NAMES if not n.startswith("XC")]
    g = np.array([SINGULAR[n] for n in NAMES], dtype=float)
    par = np.array([PARITY[n] for n in NAMES])
    # remainder coefficients r_k (of t^k)
    r = {}
    for n in names_series:
        b = singular_basis_coefficients(M, PARITY[n])
        r[n] = c[n] - np.array(SINGULAR[n], dtype=LD) @ b
    k = np.arange(M + 1).astype(LD)

    def regular(svals):
        """Regular part R(s) and dR/dt, (22, P), series (or X^C exact)."""
        svals = np.asarray(svals, dtype=float)
        tt = (1 / svals.astype(LD))
        R = np.zeros((22, svals.size))
        dR = np.zeros((22, svals.size))
        for i, n in enumerate(NAMES):
            if n.startswith("XC"):
                h = 1e-20
                tc = 1 / svals + 1j * h
                x11, x12 = xc_exact(1 / tc)
                sbc = singular_basis(1 / tc)
                j = 0 if n == "XC11" else 1
                val = (x11, x12)[j] - np.tensordot(g[i], sbc[par[i]], axes=(0, 0))
                R[i] = val.real
                dR[i] = val.imag / h
            else:
                R[i] = np.asarray(horner(r[n], tt), dtype=float)
                dR[i] = np.asarray(horner(r[n][1:] * k[1:], tt), dtype=float)
        return R, dR

    # --- table on t in [T_MIN, 1/(2+XI_C)] (covers xi >= XI_C, s <= 1/T_MIN)
    t_hi = 1.0 / (2.0 + XI_C)
    tn = np.linspace(T_MIN, t_hi, NODES)
    Rn, dRn = regular(1 / tn)
    # --- asymptotic model for xi < XI_C (least squares on [XI_C, XI_FIT_MAX])
    xf = XI_C + (XI_FIT_MAX - XI_C) * 0.5 * (1 - np.cos(np.linspace(0, np.pi, 400)))
    Rf, _ = regular(2 + xf)
    A = fit_basis(xf)
    scale = np.abs(A).max(axis=0)
    coef, *_ = np.linalg.lstsq(A / scale, Rf.T, rcond=None)
    fitc = (coef / scale[:, None]).T                       # (22, N_FIT)
    resid = np.abs(A @ fitc.T - Rf.T).max(axis=0)
    # extrapolation uncertainty: spread of alternative fits (windows, orders) on [0, XI_C]
    xs = np.linspace(XI_C, 0.32, 500)
    Rs, _ = regular(2 + xs)
    xq = np.concatenate([[0.0], np.geomspace(1e-12, XI_C, 200)])
    base = fit_basis(xq) @ fitc.T
    spread = np.zeros(22)
    for xc in (XI_C, XI_C + 0.02):
        for xmax in (0.2, 0.25, 0.3):
            for nf in (12, 14, 16):
                m = (xs >= xc) & (xs <= xmax)
                Am = fit_basis(xs[m], nf)
                sc_ = np.abs(Am).max(axis=0)
                co, *_ = np.linalg.lstsq(Am / sc_, Rs[:, m].T, rcond=None)
                alt = fit_basis(xq, nf) @ (co / sc_[:, None])
                spread = np.maximum(spread, np.abs(alt - base).max(axis=0))
    # --- far field s > 1/T_MIN: raw series coefficients (X^C: exact at runtime)
    farc = np.zeros((22, N_FAR + 1))
    for i, n in enumerate(NAMES):
        if not n.startswith("XC"):
            farc[i] = np.asarray(c[n][:N_FAR + 1], dtype=float)
    # X^C Taylor coefficients in t from the exact solution by a Cauchy integral
    # (FFT on |t| = rho); coefficient error ~ eps / rho^m, harmless for t <= T_MIN.
    rho, nfft = 0.3, 512
    tk = rho * np.exp(2j * np.pi * np.arange(nfft) / nfft)
    x11, x12 = xc_exact(1 / tk, K=200)
    for i, v in ((NAMES.index("XC11"), x11), (NAMES.index("XC12"), x12)):
        cf = np.fft.fft(v) / nfft
        cx = (cf[:N_FAR + 1] / rho ** np.arange(N_FAR + 1)).real
        cx[np.arange(N_FAR + 1) % 2 != PARITY[NAMES[i]]] = 0.0     # exact parity
        cx[np.abs(cx) < 1e-9] = 0.0                              # exact zeros (leading t^0 / t^3 / t^6)
        farc[i] = cx
    farc[NAMES.index("XC11"), 0] = 1.0
    rco = np.zeros((22, M + 1))
    for i, n in enumerate(NAMES):
        if not n.startswith("XC"):
            rco[i] = np.asarray(r[n], dtype=float)
    info = dict(c=c, r=r, regular=regular, resid=resid, spread=spread)
    return dict(names=np.array(NAMES), singular=g, parity=par, t_nodes=tn, R=Rn.T.copy(), dR=dRn.T.copy(),
                xi_c=XI_C, fit=fitc, far=farc, t_min=T_MIN, r_coeffs=rco,
                fit_spread=spread, fit_resid=resid, m_terms=M), info


PROVENANCE = (
    "Equal-sphere (lambda=1) two-sphere resistance scalars, Jeffrey-Onishi normalisation. "
    "Far-field series from the Jeffrey & Onishi 1984 (JFM 139) / Jeffrey 1992 (Phys Fluids A 4) "
    "P,V,Q recurrences (corrected forms, Townsend 2023 Phys Fluids 35 / arXiv:1802.08226), "
    f"{M_TERMS} terms in 80-bit precision; singular near-contact terms (Townsend 2023 eqs 16-46) "
    "subtracted via closed-form basis functions of u=4/s^2; regular remainder tabulated "
    f"(R, dR/dt at {NODES} uniform nodes of t=1/s in [{T_MIN}, 1/(2+{XI_C})], cubic Hermite); "
    f"for xi<{XI_C} the regular part is a least-squares asymptotic model "
    f"({N_FIT} terms 1, xi, xi^2 log xi, ...) fitted on [{XI_C},{XI_FIT_MAX}]; for s>{1/T_MIN:g} the first "
    f"{N_FAR + 1} series coefficients. X^C from the exact bispherical solution. "
    "Generated by engines/hydrodynamics/_generate_two_sphere_table.py on "
)


def _cached_coeffs():
    """Optional: reuse coefficients pickled by a previous run (env TWO_SPHERE_COEFFS)."""
    path = os.environ.get("TWO_SPHERE_COEFFS")
    if path and os.path.exists(path):
        import pickle
        with open(path, "rb") as fh:
            return pickle.load(fh)
    return None


def main():
    import datetime
    data, info = build(coeffs=_cached_coeffs())
    here = os.path.dirname(os.path.abspath(__file__))
    os.makedirs(os.path.join(here, "data"), exist_ok=True)
    out = os.path.join(here, "data", "two_sphere_table.npz")
    data["provenance"] = np.array(PROVENANCE + datetime.date.today().isoformat())
    np.savez_compressed(out, **data)
    print("near-contact model: fit residual / spread of alternative fits (max abs) per scalar:")
    for n, e, sp in zip(NAMES, info["resid"], info["spread"]):
        print(f"  {n}: {e:.1e} / {sp:.1e}")
    print("wrote", out, os.path.getsize(out), "bytes")


if __name__ == "__main__":
    main()
