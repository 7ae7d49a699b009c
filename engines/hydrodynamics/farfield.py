"""Far-field (Rotne-Prager-Yamakawa level) FTS grand mobility ``M_inf``.

Dimensionless throughout (ARCHITECTURE.md): sphere radius a = 1, viscosity mu = 1,
so lengths are in a, forces in mu a^2/s, torques and stresslets in mu a^3/s.

Convention (Durlofsky, Brady & Bossis 1987, JFM 180, section 2, the grand mobility
whose inverse (plus lubrication) is the R of the paper's eq (2)):

    [V - V_inf(x) ; Omega - Omega_inf ; -e_inf] = M_inf . [F ; L ; S]

where F, L, S are the force, torque and stresslet exerted by each particle **on the
fluid** (F = -F_H, L = -T_H, S = -S_H of ARCHITECTURE.md; at force balance F and L are
the external force and torque).  The strain is written as the orthonormal 5-vector of
``basis.BASIS`` (e_m = E : B^(m), s_m = S : B^(m)), which keeps M_inf symmetric.

Construction (DBB 1987 section 2 and Appendix; Kim & Karrila 1991, ch. 3 and 7):
the disturbance of sphere j is its exact single-sphere field

    u_j(x) = (1 + nabla^2/6) J(x - x_j).F_j  +  R(x - x_j).L_j  -  (1 + nabla^2/10) K(x - x_j):S_j,

(J: Oseen tensor J_ik = (delta_ik/r + r_i r_k/r^3)/(8 pi); R: rotlet, u = L x r/(8 pi r^3);
K_ikl = d_l J_ik: stresslet field u = 3 r (r.S.r)/(8 pi r^5)), and sphere i responds
through the Faxén laws for translation, rotation and stresslet (Kim & Karrila 1991,
ch. 3; DBB 1987 section 2)

    U_i = (1 + nabla^2/6) u(x_i),  Omega_i = 1/2 curl u(x_i),  -e_inf -> (1 + nabla^2/10) e(u)(x_i).

Because nabla^4 J = 0 and the rotlet is harmonic, every pair block is a finite
polynomial in 1/rho.  With, for the block (i, j) = (receiver, source),

    r = x_j - x_i,   rho = |r|,   e = r / rho,   D_n = e.B^(n).e,   V^(n) = B^(n).e  (3-vector),

the blocks are (this module's closed forms; 1/(8 pi) etc. explicit, a = mu = 1):

    UF   U_i <- F_j : (1/8pi)[(1/rho + 2/(3 rho^3)) I + (1/rho - 2/rho^3) ee]          (RPY)
    OF   Om_i <- F_j: Om = e x F / (8 pi rho^2)
    UL   U_i <- L_j : U  = e x L / (8 pi rho^2)               (= OF; = OF(j,i)^T)
    OL   Om_i <- L_j: (3 ee - I) / (16 pi rho^3)
    EF   e_i <- F_j : [EF]_{n,k} = g1 D_n e_k + 2 g2 V^(n)_k,
                      g1 = 3/(8 pi rho^2) - 1/(pi rho^4),  g2 = 1/(5 pi rho^4)
    US   U_i <- S_j : -[EF]^T                                   (= EF(j,i)^T, EF odd in e)
    EL   e_i <- L_j : [EL]_{n,k} = -3/(8 pi rho^3) (e x V^(n))_k
    OS   Om_i <- S_j: [EL]^T                                    (= EL(j,i)^T, EL even in e)
    ES   e_i <- S_j : [ES]_{n,m} = m1 D_n D_m + 2 m2 V^(n).V^(m) + m3 delta_nm,
                      m1 = -15/(8 pi rho^3) + 21/(4 pi rho^5),
                      m2 =   3/(8 pi rho^3) -  3/(2 pi rho^5),
                      m3 =   3/(10 pi rho^5)

and the self blocks are I3/(6 pi), I3/(8 pi), (3/(20 pi)) I5 (Stokes, rotation, and
S = -(20 pi/3) e_inf of a single sphere).  The Faxén operators combine to
(1 + nabla^2/3) on J for UF (the RPY tensor), (1 + 4 nabla^2/15) on nabla J for EF/US
and (1 + nabla^2/5) on nabla nabla J for ES.

In two-sphere mobility-function form (Jeffrey & Onishi 1984; Kim & Karrila 1991 ch. 11),
with d = (x2 - x1)/s, "e" the -e_inf row, and the normalisations U = a.F/(6 pi),
Om = b.F/(4 pi) with b_ij = y^b eps_ijk d_k, Om = c.L/(8 pi), e = g:F/(4 pi) with g_klm = x^g (d_k d_l - delta_kl/3) d_m
+ y^g (d_k delta_lm + d_l delta_km - 2 d_k d_l d_m), e = h.L/(8 pi) with
h_klm = y^h (eps_kmn d_n d_l + eps_lmn d_n d_k), e = m:S/(20 pi/3) with x^m, y^m, z^m
the eigenvalues of (20 pi/3) [ES] on the axisymmetric mode B^(1), the (xz, yz) modes
B^(3), B^(4) and the (xx - yy, xy) modes B^(0), B^(2) (for d = e_z [ES] is diagonal in
``basis.BASIS``; x^m is then exactly K&K's x^m), the (1,2) functions are

    x^a = 3/(2s) - 1/s^3,  y^a = 3/(4s) + 1/(2s^3),  y^b = -1/(2 s^2),
    x^c = 1/s^3,  y^c = -1/(2 s^3),  x^g = 3/(2 s^2) - 12/(5 s^4),  y^g = 4/(5 s^4),
    y^h = -3/(2 s^3),  x^m = -5/s^3 + 12/s^5,  y^m = 5/(2 s^3) - 8/s^5,  z^m = 2/s^5.

RPY + Faxén is exact for the (1,2) functions through the orders shown (the first
reflection corrections enter later, e.g. at s^-7 in x^a), and the (1,1) functions are
the single-sphere values (exact corrections start at s^-4, e.g. x^a_11 = 1 - 15/(4 s^4)).
A force- and torque-free pair in pure strain gives the relative-velocity function
A(s) = 5/s^3 - 8/s^5 + 25/s^6 + O(s^-8) of Batchelor & Green (1972), correct through
s^-6 (tested; the s^-8 coefficient is not).

Validity: the pair formulae are exact Faxén/multipole results for non-overlapping
spheres, rho >= 2 (touching included), where M_inf is symmetric positive definite
(it is a Gram matrix of the Oseen operator over the sphere surfaces).  For rho < 2
the same non-overlapping expressions are returned (no overlap correction); positive
definiteness is then not guaranteed.  Coincident centres raise ValueError.

Nothing is inverted here.  Cost: O(N^2) vectorised numpy.  Every scalar entry of the
(i, j) blocks is one array over all pairs, written into a strided view of M; receivers
are taken in chunks of ~_CHUNK_BYTES of rows so those writes stay in cache.  Measured
(2-core Xeon VM, OMP_NUM_THREADS=1): FTS N = 40 ~0.7 ms, N = 160 ~12 ms, N = 320 ~60 ms.
"""
from __future__ import annotations

import numpy as np

from .. import jit
from . import compiled, levels
from .basis import BASIS

__all__ = ["grand_mobility", "pair_mobility", "fts_mobility", "as_positions"]

_PI = np.pi
_I3 = np.eye(3)
_B = np.asarray(BASIS)  # (5, 3, 3)


def _split(a: np.ndarray, shape) -> np.ndarray:
    """Reshape *without copying* (raises if numpy would need a copy), so writes land in M."""
    v = a.view()
    v.shape = shape
    return v


#: receivers per chunk are chosen so that one chunk of rows of M is about this many bytes
#: (keeps the strided per-entry writes in cache; tuned on the 2-core reference machine)
_CHUNK_BYTES = 4 << 20


def _assemble(x: np.ndarray, lv: levels.Level) -> np.ndarray:
    """Core builder.  x: (B, N, 3) validated.  Returns (B, kN, kN) in the ARCHITECTURE layout
    (k = ``lv.unknowns``).

    Structure-of-arrays: every scalar entry of the (receiver i, source j) block is an
    array over (b, i, j) written once into a strided view of M (no fancy-index scatter,
    no (N, N, 11, 11) temporary).  Receivers are processed in chunks so that the rows of
    M being written stay in cache.  The diagonal i = j is given rho = inf, so every pair
    expression vanishes there; the self blocks are written afterwards.
    """
    nb, n, _ = x.shape
    k = lv.unknowns
    M = np.empty((nb, k * n, k * n))
    kt = lv.ft_unknowns
    views = [_split(M[:, :kt * n, :kt * n], (nb, n, kt, n, kt))]   # [b, i, a, j, c]
    if lv.has_stresslet:
        s0 = 6 * n
        views += [_split(M[:, s0:, s0:], (nb, n, 5, n, 5)),       # e_i <- S_j
                  _split(M[:, s0:, :s0], (nb, n, 5, n, 6)),       # e_i <- (F, L)_j
                  _split(M[:, :s0, s0:], (nb, n, 6, n, 5))]       # (U, Om)_i <- S_j
    step = max(1, int(_CHUNK_BYTES // (nb * k * k * n * 8)))
    for i0 in range(0, n, step):
        i1 = min(n, i0 + step)
        _fill_rows(x, i0, i1, lv, [v[:, i0:i1] for v in views])
    ii = np.arange(n)
    ft = views[0]
    ft[:, ii, 0:3, ii, 0:3] = _I3 / (6.0 * _PI)
    if lv.has_rotation:
        ft[:, ii, 3:6, ii, 3:6] = _I3 / (8.0 * _PI)
    if lv.has_stresslet:
        views[1][:, ii, :, ii, :] = np.eye(5) * (3.0 / (20.0 * _PI))
    return M


def _fill_rows(x, i0, i1, lv, views):
    """Pair entries for receivers i0..i1-1 and all sources (self blocks left zero)."""
    r = x[:, None, :, :] - x[:, i0:i1, None, :]      # r[b, i, j] = x_j - x_i
    rho2 = np.einsum("bija,bija->bij", r, r)
    loc = np.arange(i1 - i0)
    rho2[:, loc, loc + i0] = np.inf                  # diagonal: all pair terms -> 0
    if np.any(rho2 == 0.0):
        raise ValueError("two sphere centres coincide")
    inv = 1.0 / np.sqrt(rho2)                        # 1/rho, 0 on the diagonal
    e = [r[..., a] * inv for a in range(3)]          # unit vector components (B,N,N)
    inv2 = inv * inv
    inv3 = inv2 * inv

    ft = views[0]
    c8 = 1.0 / (8.0 * _PI)

    # UF: (1/8pi)[(1/rho + 2/(3 rho^3)) I + (1/rho - 2/rho^3) ee]   (RPY; DBB 1987 section 2)
    a_iso = c8 * (inv + (2.0 / 3.0) * inv3)
    a_dd = c8 * (inv - 2.0 * inv3)
    _write_dyad(ft, 0, 0, e, a_dd, a_iso)

    if lv.has_rotation:
        # Om_i <- F_j and U_i <- L_j:  e x (.) / (8 pi rho^2);  [e x]_ac = eps_abc e_b
        w = c8 * inv2
        we = [w * ea for ea in e]
        zero = np.zeros_like(w)
        ex = [[zero, -we[2], we[1]], [we[2], zero, -we[0]], [-we[1], we[0], zero]]
        for a in range(3):
            for cc in range(3):
                ft[:, :, 3 + a, :, cc] = ex[a][cc]
                ft[:, :, a, :, 3 + cc] = ex[a][cc]
        # OL: (3 ee - I) / (16 pi rho^3)
        cdd = (3.0 / (16.0 * _PI)) * inv3
        _write_dyad(ft, 3, 3, e, cdd, -(1.0 / (16.0 * _PI)) * inv3)

    if lv.has_stresslet:
        inv4 = inv2 * inv2
        inv5 = inv4 * inv
        # V^(n)_a = B^(n)_ab e_b and D_n = e.B^(n).e   (lists of (B,N,N) arrays)
        V = [[_lincomb(_B[q, a], e) for a in range(3)] for q in range(5)]
        D = [V[q][0] * e[0] + V[q][1] * e[1] + V[q][2] * e[2] for q in range(5)]
        g1 = (3.0 * c8) * inv2 - inv4 / _PI
        g2x2 = (2.0 / (5.0 * _PI)) * inv4
        hh = -(3.0 / (8.0 * _PI)) * inv3
        m1 = -(15.0 / (8.0 * _PI)) * inv3 + (21.0 / (4.0 * _PI)) * inv5
        m2x2 = (3.0 / (4.0 * _PI)) * inv3 - (3.0 / _PI) * inv5
        m3 = (3.0 / (10.0 * _PI)) * inv5

        se, sf, fs = views[1], views[2], views[3]
        g1e = [g1 * ea for ea in e]
        he = [hh * ea for ea in e]
        m1D = [m1 * Dq for Dq in D]
        for q in range(5):
            Vq = V[q]
            for kk in range(3):
                ef = D[q] * g1e[kk] + g2x2 * Vq[kk]            # EF: e_i <- F_j
                k1, k2 = (kk + 1) % 3, (kk + 2) % 3
                el = he[k1] * Vq[k2] - he[k2] * Vq[k1]          # EL: (e x V^(q))_k h
                sf[:, :, q, :, kk] = ef
                sf[:, :, q, :, 3 + kk] = el
                fs[:, :, kk, :, q] = -ef                        # US = -EF^T (odd in e)
                fs[:, :, 3 + kk, :, q] = el                     # OS = EL^T (even in e)
            for p in range(q, 5):
                Vp = V[p]
                es = m1D[q] * D[p] + m2x2 * (Vq[0] * Vp[0] + Vq[1] * Vp[1] + Vq[2] * Vp[2])
                if p == q:
                    es += m3
                    se[:, :, q, :, q] = es
                else:
                    se[:, :, q, :, p] = es
                    se[:, :, p, :, q] = es


#: up to this many spheres :func:`grand_mobility` builds the pair blocks as (P, 11, 11)
#: arrays (few numpy calls: small N is dominated by per-call overhead); beyond it the chunked
#: structure-of-arrays builder :func:`_assemble` (memory-friendly for large N)
PAIRWISE_MAX_N = 8

_CROSS = np.zeros((3, 3, 3))   # [e]x_ac = sum_b _CROSS[a, b, c] e_b  (= eps_abc)
for _a, _b, _c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _CROSS[_a, _b, _c], _CROSS[_a, _c, _b] = 1.0, -1.0


def _assemble_pairwise(x: np.ndarray, lv: levels.Level) -> np.ndarray:
    """M_inf of one configuration x (N,3) at level ``lv`` from (P, 11, 11) pair blocks (same formulae
    as :func:`_fill_rows`, module docstring; identical to :func:`_assemble` up to round-off; the
    levels F and FT are the sub-blocks of FTS, so they nest exactly)."""
    n = x.shape[0]
    k = lv.unknowns
    kt = lv.ft_unknowns
    M = np.zeros((k * n, k * n))
    nft = kt * n
    ft = _split(M[:nft, :nft], (n, kt, n, kt))
    ii = np.arange(n)
    ft[ii, 0:3, ii, 0:3] = _I3 / (6.0 * _PI)
    if lv.has_rotation:
        ft[ii, 3:6, ii, 3:6] = _I3 / (8.0 * _PI)
    if lv.has_stresslet:
        _split(M[nft:, nft:], (n, 5, n, 5))[ii, :, ii, :] = np.eye(5) * (3.0 / (20.0 * _PI))
    if n < 2:
        return M
    i, j = np.nonzero(~np.eye(n, dtype=bool))           # receiver i, source j, all ordered pairs
    r = x[j] - x[i]
    rho2 = np.einsum("pa,pa->p", r, r)
    if np.any(rho2 == 0.0):
        raise ValueError("two sphere centres coincide")
    inv = 1.0 / np.sqrt(rho2)
    e = r * inv[:, None]
    inv2 = inv * inv
    inv3 = inv2 * inv
    inv4 = inv2 * inv2
    inv5 = inv4 * inv
    c8 = 1.0 / (8.0 * _PI)
    ee = e[:, :, None] * e[:, None, :]
    X = np.einsum("abc,pb->pac", _CROSS, e)              # [e]x
    blk = np.empty((i.size, 11, 11))
    blk[:, 0:3, 0:3] = (c8 * (inv - 2.0 * inv3))[:, None, None] * ee + (c8 * (inv + (2.0 / 3.0) * inv3))[:, None, None] * _I3
    w = (c8 * inv2)[:, None, None] * X
    blk[:, 3:6, 0:3] = w                                # Om_i <- F_j
    blk[:, 0:3, 3:6] = w                                # U_i <- L_j
    blk[:, 3:6, 3:6] = ((3.0 / (16.0 * _PI)) * inv3)[:, None, None] * ee - ((1.0 / (16.0 * _PI)) * inv3)[:, None, None] * _I3
    V = np.einsum("qab,pb->pqa", _B, e)                  # V^(q) = B^(q) e
    D = np.einsum("pqa,pa->pq", V, e)                    # D_q = e B^(q) e
    g1 = (3.0 * c8) * inv2 - inv4 / _PI
    g2x2 = (2.0 / (5.0 * _PI)) * inv4
    EF = (g1[:, None] * D)[:, :, None] * e[:, None, :] + g2x2[:, None, None] * V
    EL = (-(3.0 / (8.0 * _PI)) * inv3)[:, None, None] * np.cross(e[:, None, :], V)
    blk[:, 6:, 0:3] = EF
    blk[:, 6:, 3:6] = EL
    blk[:, 0:3, 6:] = -np.swapaxes(EF, 1, 2)             # US = -EF^T
    blk[:, 3:6, 6:] = np.swapaxes(EL, 1, 2)              # OS = EL^T
    m1 = -(15.0 / (8.0 * _PI)) * inv3 + (21.0 / (4.0 * _PI)) * inv5
    m2x2 = (3.0 / (4.0 * _PI)) * inv3 - (3.0 / _PI) * inv5
    m3 = (3.0 / (10.0 * _PI)) * inv5
    blk[:, 6:, 6:] = (m1[:, None, None] * D[:, :, None] * D[:, None, :] + m2x2[:, None, None] * (V @ np.swapaxes(V, 1, 2))
                      + m3[:, None, None] * np.eye(5))
    ft[i, :, j, :] = blk[:, :kt, :kt]
    if lv.has_stresslet:
        _split(M[nft:, nft:], (n, 5, n, 5))[i, :, j, :] = blk[:, 6:, 6:]
        _split(M[nft:, :nft], (n, 5, n, 6))[i, :, j, :] = blk[:, 6:, :6]
        _split(M[:nft, nft:], (n, 6, n, 5))[i, :, j, :] = blk[:, :6, 6:]
    return M


def _lincomb(coef: np.ndarray, comps):
    """sum_b coef[b] * comps[b] over the non-zero coefficients (comps: list of arrays)."""
    out = None
    for b in range(3):
        if coef[b] != 0.0:
            term = coef[b] * comps[b]
            out = term if out is None else out + term
    return np.zeros_like(comps[0]) if out is None else out


def _write_dyad(view, ra, ca, e, c_dd, c_iso):
    """view[:, :, ra+a, :, ca+c] = c_dd e_a e_c + c_iso delta_ac (symmetric 3x3 block)."""
    ce = [c_dd * ea for ea in e]
    for a in range(3):
        for cc in range(a, 3):
            v = ce[a] * e[cc]
            if a == cc:
                v += c_iso
                view[:, :, ra + a, :, ca + a] = v
            else:
                view[:, :, ra + a, :, ca + cc] = v
                view[:, :, ra + cc, :, ca + a] = v


def as_positions(x) -> np.ndarray:
    """Centres x as a float (N, 3) array, N >= 1; ValueError for another shape or NaN/inf."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise ValueError(f"x must have shape (N, 3) with N >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x contains NaN or inf")
    return x


def grand_mobility(x: np.ndarray, level: str = "FTS", backend: str = "auto") -> np.ndarray:
    """Far-field grand mobility M_inf of N equal spheres (a = mu = 1), RPY + Faxén level.

    Parameters
    ----------
    x : (N, 3) array of dimensionless centres (units of a).
    level : "F"  -> (3N, 3N), U_i at 3i..3i+2;
            "FT" -> (6N, 6N), (U_i, Omega_i) at 6i..6i+5;
            "FTS"-> (11N, 11N), FT block (6N) first, then the 5-vector strain block at
                    6N + 5i .. 6N + 5i + 4 (``basis.BASIS``).

    backend : "auto" (default), "numba" or "numpy": N >= 2 is built by the compiled kernel
            (``compiled.mobility``, same numbers to round-off) where numba is importable ("auto")
            or asked for; "numpy" by this module's numpy builders.

    Returns the symmetric matrix M with [V - V_inf; Omega - Omega_inf; -e_inf] = M.[F; L; S]
    (DBB 1987 section 2; F, L, S exerted by the particles on the fluid).  Block formulae in
    the module docstring.  Positive definite for non-overlapping spheres (|x_i - x_j| >= 2).
    Raises ValueError for a wrong shape, NaN/inf, coincident centres or an unknown level.
    """
    lv = levels.level(level)
    x = as_positions(x)
    if x.shape[0] >= 2 and jit.resolve_backend(backend) == "numba":
        return compiled.mobility(x, lv.name)
    if x.shape[0] <= PAIRWISE_MAX_N:
        return _assemble_pairwise(x, lv)
    return _assemble(x[None], lv)[0]


def fts_mobility(x: np.ndarray, stresslet_first: bool = False, backend: str = "auto") -> np.ndarray:
    """(11N, 11N) FTS grand mobility M_inf of centres x (N, 3), in either of two row/column orders.

    stresslet_first: False -> [FT | S] (the :func:`grand_mobility` layout), True -> [S | FT] (the
    order the Cholesky of ``resistance.ft_system`` and ``bodies`` factor, no permuting copy).
    backend: "auto" (the compiled kernel ``compiled.fts_mobility`` where numba is importable),
    "numba" or "numpy" (this module's builder, permuted): same numbers to round-off.
    Refuses (ValueError) a wrong shape, NaN/inf and coincident centres.
    """
    x = as_positions(x)
    if jit.resolve_backend(backend) == "numba":
        return compiled.fts_mobility(x, stresslet_first)
    M = grand_mobility(x, "FTS", backend="numpy")
    if not stresslet_first:
        return M
    n = x.shape[0]
    n5, n6 = 5 * n, 6 * n
    P = np.empty_like(M)
    P[:n5, :n5] = M[n6:, n6:]
    P[:n5, n5:] = M[n6:, :n6]
    P[n5:, :n5] = M[:n6, n6:]
    P[n5:, n5:] = M[:n6, :n6]
    return P


def pair_mobility(s, level: str = "FTS") -> np.ndarray:
    """Two-sphere M_inf for x1 = 0, x2 = s e_z, vectorised over separations.

    s : (P,) array (a scalar is treated as P = 1) of centre-to-centre distances in units
        of a (s > 0; the formulae are the non-overlapping ones, exact for s >= 2).
    Returns (P, 2k, 2k) with k = 3, 6, 11 for "F", "FT", "FTS"; layout as
    :func:`grand_mobility` for N = 2, i.e. for FTS [U1, Om1, U2, Om2 | e1, e2] (22 x 22).
    """
    lv = levels.level(level)
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.ndim != 1:
        raise ValueError(f"s must be a scalar or 1-d array, got shape {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s <= 0.0):
        raise ValueError("separations must be finite and > 0")
    x = np.zeros((s.size, 2, 3))
    x[:, 1, 2] = s
    return _assemble(x, lv)
