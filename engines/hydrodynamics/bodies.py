"""Rigid-body Stokesian Dynamics with the intra-body parts cached in each body's frame.

Pure kernel (no ``yade``), dimensionless (a = mu = 1, ARCHITECTURE.md).  Same
equations as :func:`engines.hydrodynamics.mobility_solve` with bodies (the
paper's eqs 2-3; Durlofsky, Brady & Bossis 1987, DBB eq 2.17), reorganised for
repeated solves of the same rigid bodies:

    K (W - W_inf) = Sigma^T (F_ext + [R w]_F),   K = Sigma^T R_FU Sigma,
    w = [V'_inf; e_inf],  R = M_inf^-1 + C_intra + C_inter,

with Sigma the sphere-to-body kinematics (J_i = [[I, -[r_i]x], [0, I]], ``bodymap.kinematics``),
V'_inf = (E_inf r_i, 0) the part of the undisturbed motion that is not rigid, and
C the pair (lubrication) corrections R2B_exact - R2B_inf (``lubrication``).

* **Intra-body pair corrections** (C_intra: pairs inside one body, most of the
  lubricated pairs of an aggregate, touching members at ``HydroModel.rigid_min_gap``)
  do not change as the body moves: their projections K_b = Sigma_b^T C_b Sigma_b
  (6 x 6) and G_b (6 x 5, the map e_inf -> Sigma_b^T [C_b w(e_inf)]_F) are computed
  once in the body's frame (its reference configuration) and rotated,
  K_b -> T K_b T^T, G_b -> T G_b D(Q)^T, T = diag(Q, Q), D the induced rotation of
  5-vectors (``lubrication.rotation_5``).  The rotation Q of each body is recovered
  from the sphere centres (``bodymap.RigidFrames``, Kabsch: the proper rotation taking the
  reference configuration onto the current one; exact for rigid motions).
* **Inter-body pair corrections** are evaluated per solve for the pairs of
  different bodies closer than the cutoff (few).
* **Far field**: one Cholesky factorisation P M_inf P^T = L L^T of the permuted
  grand mobility (P = [S; FT], as ``resistance.ft_system``), then
  Sigma^T [M_inf^-1]_FF Sigma = Y^T Y with Y = L22^-1 Sigma (one triangular solve
  with 6B right-hand sides instead of the 6N x 6N inverse), and [M_inf^-1 w]_F by
  two triangular solves.

Identical to ``mobility_solve`` up to round-off (tested to 1e-10 relative), level FTS
with lubrication only (other levels: ``mobility_solve``).  Stresslets are not
formed (the rigid dynamics does not need them).  Validity as ``mobility_solve``.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from ..jit import lazy_njit, resolve_backend
from . import farfield
from .basis import BASIS
from .bodymap import BodySolution, RigidFrames, ShapeChanged, kabsch_rotations, kinematics
from .lubrication import (XI_HI, XI_LO, correction_scalars_direct, correction_table, pair_correction_blocks,
                          rotation_5, rotation_taking_z_to, templates)
from .resistance import HydroModel, OverlapError, correction_weight, two_sphere_layout, two_sphere_scalars

_BASIS = np.ascontiguousarray(BASIS, dtype=float)

__all__ = ["RigidFrames", "RigidBodyHydro", "BodySolution", "ShapeChanged", "kabsch_rotations", "supports"]


def supports(model: HydroModel) -> bool:
    """Whether :class:`RigidBodyHydro` implements ``model`` (level FTS with lubrication)."""
    return model.level == "FTS" and bool(model.lubrication)


def rotation_z_to(dx, dy, dz, Q):
    """Write into Q (3, 3) the proper rotation with Q e_z = d for the unit vector d = (dx, dy, dz): Rodrigues'
    form Q = I + [k]x + [k]x^2 / (1 + d_z), k = e_z x d (antiparallel: pi about e_x), as
    ``lubrication.rotation_taking_z_to``; the compiled kernels' one copy (``engines.jit`` helper)."""
    if dz < -1.0 + 1e-12:
        for a in range(3):
            for b in range(3):
                Q[a, b] = 0.0
        Q[0, 0], Q[1, 1], Q[2, 2] = 1.0, -1.0, -1.0
    else:
        k0, k1 = -dy, dx
        den = 1.0 + dz
        kk = k0 * k0 + k1 * k1
        Q[0, 0] = 1.0 + (k0 * k0 - kk) / den
        Q[1, 1] = 1.0 + (k1 * k1 - kk) / den
        Q[2, 2] = 1.0 - kk / den
        Q[0, 1] = k0 * k1 / den
        Q[1, 0] = k0 * k1 / den
        Q[0, 2] = k1
        Q[2, 0] = -k1
        Q[1, 2] = -k0
        Q[2, 1] = k0


def _project_pairs(blocks: np.ndarray, pairs: np.ndarray, r: np.ndarray, bi: np.ndarray, bj: np.ndarray,
                   E: np.ndarray, e5: np.ndarray, n_bodies: int):
    """Rigid projections of pair corrections: (K (B,6,B,6), rhs (B,6)).

    blocks (P,22,22) in the two-sphere layout [U1, Om1, U2, Om2 | e1, e2]; pairs (P,2) sphere
    indices; r (N,3) offsets from the body centres; bi, bj (P,) body numbers of the pair's
    spheres; E (3,3) and e5 (5,) the strain rate.  K = sum J^T C_FF J, rhs = sum J^T [C w]_F with
    w = (E r_1, 0, E r_2, 0 | e5, e5).
    """
    P = pairs.shape[0]
    J = np.zeros((P, 12, 12))
    J[:, :6, :6] = kinematics(r[pairs[:, 0]])
    J[:, 6:, 6:] = kinematics(r[pairs[:, 1]])
    C = blocks[:, :12, :12]
    Kp = np.swapaxes(J, 1, 2) @ C @ J                      # (P, 12, 12)
    w = np.zeros((P, 22))
    w[:, 0:3] = r[pairs[:, 0]] @ E.T
    w[:, 6:9] = r[pairs[:, 1]] @ E.T
    w[:, 12:17] = e5
    w[:, 17:22] = e5
    f = np.einsum("pab,pb->pa", blocks[:, :12, :], w)        # (P, 12)
    fb = np.einsum("pba,pb->pa", J, f)                      # J^T f
    B = n_bodies
    O = (np.stack([bi, bj], axis=1)[:, :, None] == np.arange(B)).astype(float)    # (P, 2, B) one-hot bodies
    K = np.einsum("psa,ptb,psitj->aibj", O, O, Kp.reshape(P, 2, 6, 2, 6))        # (B, 6, B, 6)
    rhs = np.einsum("psa,psi->ai", O, fb.reshape(P, 2, 6))
    return K, rhs


def _project_kernel(sc, t_row, t_col, t_k, t_val, d, r, pairs, bi, bj, E, e5, basis, K, rhs):
    """Compiled :func:`_project_pairs` of the blocks of J&O scalars ``sc`` (P, 22, weights applied)
    along unit vectors d (P, 3), added into K (B, 6, B, 6) and rhs (B, 6).

    Per pair the aligned blocks B_z = sum_k sc_k template_k (``lubrication``; only the 12 velocity
    rows are needed; t_row, t_col, t_k, t_val: the templates' non-zero entries there) stay in the pair
    frame; the rigid maps are rotated into it instead: with T = diag(Q, Q, Q, Q | Q5, Q5) (Q e_z = d,
    Q5 the induced rotation of 5-vectors) and J the two spheres' rigid maps,
    J^T (T B_z T^T)_FF J = G^T B_z,FF G with G = T_F^T J, and J^T (T B_z T^T)_F. w = J^T T_F B_z,F. (T^T w).
    """
    P = sc.shape[0]
    Bz = np.empty((12, 22))
    Q = np.empty((3, 3))
    Q5 = np.empty((5, 5))
    QBQ = np.empty((5, 3, 3))
    J = np.zeros((12, 12))
    G = np.zeros((12, 12))
    BG = np.empty((12, 12))
    w = np.zeros(22)
    wz = np.empty(22)
    fz = np.empty(12)
    f = np.empty(12)
    for p in range(P):
        for a in range(12):
            for b in range(22):
                Bz[a, b] = 0.0
        for q in range(t_val.shape[0]):                 # the templates' non-zero entries
            Bz[t_row[q], t_col[q]] += t_val[q] * sc[p, t_k[q]]
        rotation_z_to(d[p, 0], d[p, 1], d[p, 2], Q)        # Q e_z = d
        for m in range(5):
            for a in range(3):
                for b in range(3):
                    v = 0.0
                    for c in range(3):
                        for e in range(3):
                            v += Q[a, c] * basis[m, c, e] * Q[b, e]
                    QBQ[m, a, b] = v
        for m in range(5):
            for n5 in range(5):
                v = 0.0
                for a in range(3):
                    for b in range(3):
                        v += basis[m, a, b] * QBQ[n5, a, b]
                Q5[m, n5] = v
        # J = diag(J_1, J_2), J_i = [[I, -[r_i]x], [0, I]]; w = (E r_1, 0, E r_2, 0 | e5, e5)
        for s_ in range(2):
            i = pairs[p, s_]
            o = 6 * s_
            for a in range(6):
                J[o + a, o + a] = 1.0
            rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
            # -[r]x = [[0, rz, -ry], [-rz, 0, rx], [ry, -rx, 0]]
            J[o + 0, o + 4], J[o + 0, o + 5] = rz, -ry
            J[o + 1, o + 3], J[o + 1, o + 5] = -rz, rx
            J[o + 2, o + 3], J[o + 2, o + 4] = ry, -rx
            for a in range(3):
                w[o + a] = E[a, 0] * rx + E[a, 1] * ry + E[a, 2] * rz
        for m in range(5):
            w[12 + m] = e5[m]
            w[17 + m] = e5[m]
        # G = T_F^T J (T_F = diag(Q, Q, Q, Q)); wz = T^T w
        for blk in range(4):
            o = 3 * blk
            for a in range(3):
                for b in range(12):
                    G[o + a, b] = Q[0, a] * J[o, b] + Q[1, a] * J[o + 1, b] + Q[2, a] * J[o + 2, b]
                wz[o + a] = Q[0, a] * w[o] + Q[1, a] * w[o + 1] + Q[2, a] * w[o + 2]
        for blk in range(2):
            o = 12 + 5 * blk
            for m in range(5):
                v = 0.0
                for n5 in range(5):
                    v += Q5[n5, m] * w[o + n5]
                wz[o + m] = v
        # B_z,FF G and B_z,F. wz
        for a in range(12):
            for b in range(12):
                v = 0.0
                for c in range(12):
                    v += Bz[a, c] * G[c, b]
                BG[a, b] = v
            v = 0.0
            for c in range(22):
                v += Bz[a, c] * wz[c]
            fz[a] = v
        # f = T_F fz (world frame), then J^T f and G^T B G into the bodies' blocks
        for blk in range(4):
            o = 3 * blk
            for a in range(3):
                f[o + a] = Q[a, 0] * fz[o] + Q[a, 1] * fz[o + 1] + Q[a, 2] * fz[o + 2]
        for sa in range(2):
            ba = bi[p] if sa == 0 else bj[p]
            for a in range(6):
                v = 0.0
                for c in range(12):
                    v += J[c, 6 * sa + a] * f[c]
                rhs[ba, a] += v
                for sb in range(2):
                    bb = bi[p] if sb == 0 else bj[p]
                    for b in range(6):
                        v = 0.0
                        for c in range(12):
                            v += G[c, 6 * sa + a] * BG[c, 6 * sb + b]
                        K[ba, a, bb, b] += v


_project_compiled = lazy_njit(_project_kernel, helpers=(rotation_z_to,))


def _two_sphere_kernel(sc, t_row, t_col, t_k, t_val, d, E, forces, basis, out):
    """Compiled :meth:`RigidBodyHydro._two_spheres`: the closed-form two-sphere resistance of J&O
    scalars sc (22,) in the pair frame (line of centres d = Q e_z), E and the forces (2, 3) rotated
    in, the 12 x 12 force balance solved, the velocities rotated out into out (2, 6) (U, Omega);
    returns the relative residual of the solve."""
    R = np.zeros((12, 22))
    for q in range(t_val.shape[0]):
        R[t_row[q], t_col[q]] += t_val[q] * sc[t_k[q]]
    Q = np.empty((3, 3))
    rotation_z_to(d[0], d[1], d[2], Q)                      # Q e_z = d
    Ep = Q.T @ E @ Q
    e5 = np.zeros(5)
    for m in range(5):
        v = 0.0
        for a in range(3):
            for b in range(3):
                v += basis[m, a, b] * Ep[a, b]
        e5[m] = v
    K = np.empty((12, 12))
    rhs = np.zeros(12)
    for a in range(12):
        v = 0.0
        for m in range(5):
            v += (R[a, 12 + m] + R[a, 17 + m]) * e5[m]
        rhs[a] = v
        for b in range(12):
            K[a, b] = R[a, b]
    for sph in range(2):
        for a in range(3):
            rhs[6 * sph + a] += forces[sph, 0] * Q[0, a] + forces[sph, 1] * Q[1, a] + forces[sph, 2] * Q[2, a]
    y = np.linalg.solve(K, rhs)
    res = 0.0
    nb = 0.0
    for a in range(12):
        v = -rhs[a]
        for b in range(12):
            v += K[a, b] * y[b]
        res += v * v
        nb += rhs[a] * rhs[a]
    for sph in range(2):
        for blk in range(2):
            o = 6 * sph + 3 * blk
            for a in range(3):
                out[sph, 3 * blk + a] = Q[a, 0] * y[o] + Q[a, 1] * y[o + 1] + Q[a, 2] * y[o + 2]
    return np.sqrt(res / nb) if nb > 0 else 0.0


_two_sphere_compiled = lazy_njit(_two_sphere_kernel, helpers=(rotation_z_to,))


_TT: list = []


def _template_entries():
    """The non-zero entries (row, col, scalar k, value) of the templates' 12 velocity rows."""
    if not _TT:
        T = templates().reshape(22, 22, 22)[:, :12, :]
        k, a, b = np.nonzero(T)
        _TT.append((a.astype(np.int64), b.astype(np.int64), k.astype(np.int64), np.ascontiguousarray(T[k, a, b])))
    return _TT[0]


def _inter_pair_terms(x, pairs, r, inv, E, e5, B, model: HydroModel):
    """(K (B,6,B,6), rhs (B,6)) of the inter-body pair corrections: ``_project_pairs`` of
    ``_pair_blocks`` (numpy) or the compiled kernel (same numbers to round-off), by model.backend."""
    if resolve_backend(model.backend) == "numpy":
        blocks = _pair_blocks(x, pairs, model.min_gap, model)
        return _project_pairs(blocks, pairs, r, inv[pairs[:, 0]], inv[pairs[:, 1]], E, e5, B)
    rv = x[pairs[:, 1]] - x[pairs[:, 0]]
    s = np.linalg.norm(rv, axis=1)
    se = np.maximum(s, 2.0 + model.min_gap)
    if np.any(se - 2.0 > XI_HI) or np.any(se - 2.0 < XI_LO):
        sc = correction_scalars_direct(se, "FTS")
    else:
        sc = correction_table("FTS")(se)
    sc = np.ascontiguousarray(sc * correction_weight(s - 2.0, model)[:, None])
    K = np.zeros((B, 6, B, 6))
    rhs = np.zeros((B, 6))
    _project_compiled(sc, *_template_entries(), np.ascontiguousarray(rv / s[:, None]), np.ascontiguousarray(r),
                      np.ascontiguousarray(pairs, dtype=np.int64), inv[pairs[:, 0]].astype(np.int64),
                      inv[pairs[:, 1]].astype(np.int64), np.ascontiguousarray(E, dtype=float),
                      np.ascontiguousarray(e5, dtype=float), _BASIS, K, rhs)
    return K, rhs


def _pair_blocks(x: np.ndarray, pairs: np.ndarray, floor: float, model: HydroModel) -> np.ndarray:
    """Weighted pair corrections (``resistance.correction_weight``) at gaps regularised to ``floor``."""
    rv = x[pairs[:, 1]] - x[pairs[:, 0]]
    s = np.linalg.norm(rv, axis=1)
    blocks = pair_correction_blocks(np.maximum(s, 2.0 + floor), rv / s[:, None], "FTS")
    blocks *= correction_weight(s - 2.0, model)[:, None, None]
    return blocks


def _solve_lower(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """L^-1 B for lower-triangular L: scipy.linalg.solve_triangular(L, B, lower=True), the same LAPACK
    call (dtrtrs on L, or on L^T transposed when L is not Fortran-ordered, as scipy chooses) without
    its validation overhead (~30 us per call at small N); raises LinAlgError for a singular L."""
    if L.flags.f_contiguous:
        x, info = lapack.dtrtrs(L, B, lower=1, trans=0)
    else:
        x, info = lapack.dtrtrs(L.T, B, lower=0, trans=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"triangular solve failed (dtrtrs info={info})")
    return x


class RigidBodyHydro(RigidFrames):
    """Repeated SD solves of fixed rigid bodies of equal spheres (module docstring).

    x_ref (N,3): a reference configuration (units of a; it defines each body's frame);
    bodies (N,): body id of each sphere (any integers; bodies numbered by sorted id);
    model: a HydroModel with ``supports(model)``.  Intra-body pairs closer than the
    lubrication cutoff get their corrections once here (``model.rigid_min_gap`` floor).
    """

    def __init__(self, x_ref: np.ndarray, bodies: np.ndarray, model: HydroModel):
        if not supports(model):
            raise ValueError("RigidBodyHydro implements level FTS with lubrication only")
        super().__init__(x_ref, bodies, model.backend)
        x = np.asarray(x_ref, dtype=float)
        self.model = model
        inv, B = self.inv, self.n_bodies
        same = inv[:, None] == inv[None, :]
        iu, ju = np.triu_indices(self.n, 1)
        d = np.linalg.norm(x[iu] - x[ju], axis=1)
        keep = same[iu, ju] & (d - 2.0 < model.lubrication_cutoff)
        self.intra_pairs = np.stack([iu[keep], ju[keep]], axis=1)
        self.inter_mask = ~same[iu, ju]
        self.iu, self.ju = iu, ju
        # body-frame projections of the intra-body corrections: K_b and G_b (e5 -> rhs, linear)
        self.K_intra = np.zeros((B, 6, 6))
        self.G_intra = np.zeros((B, 6, 5))
        p = self.intra_pairs
        if p.size:
            blocks = _pair_blocks(x, p, model.rigid_min_gap, model)
            bi = inv[p[:, 0]]
            K, _ = _project_pairs(blocks, p, self.ref, bi, bi, np.zeros((3, 3)), np.zeros(5), B)
            self.K_intra = K[np.arange(B), :, np.arange(B), :]
            for m in range(5):
                e5 = np.eye(5)[m]
                _, rhs = _project_pairs(blocks, p, self.ref, bi, bi, BASIS[m], e5, B)
                self.G_intra[:, :, m] = rhs
        # index of sphere i's FT unknowns in the 6N block; Sigma's rows
        self._ft = 6 * np.arange(self.n)[:, None] + np.arange(6)

    def solve(self, x: np.ndarray, E: np.ndarray, forces: np.ndarray) -> BodySolution:
        """Body velocities relative to the undisturbed flow, W - W_inf, at centres x (N,3).

        E (3,3): the strain rate of the undisturbed flow (its vorticity and uniform part do
        not enter W - W_inf); forces (N,3): external force on each sphere (torque-free spheres).
        Raises OverlapError for spheres of different bodies overlapping beyond
        ``model.overlap_tol``, :class:`ShapeChanged` when x is not a rigid motion of the reference.
        """
        model = self.model
        n, B, inv = self.n, self.n_bodies, self.inv
        if n == 2 and B == 2:
            return self._two_spheres(x, E, forces)
        Xb, r, Q = self._rigid_pose(x)
        e5 = np.einsum("mij,ij->m", BASIS, E)
        # --- inter-body pairs: overlap check and lubrication
        rv = x[self.ju] - x[self.iu]
        s = np.sqrt(np.einsum("pk,pk->p", rv, rv))
        inter = self.inter_mask & (s - 2.0 < model.lubrication_cutoff)
        if np.any(inter):
            k = np.flatnonzero(inter)
            worst = k[np.argmin(s[k])]
            if s[worst] < 2.0 - model.overlap_tol:
                i, j = self.iu[worst], self.ju[worst]
                raise OverlapError(f"spheres {i} and {j} overlap by {2.0 - s[worst]:.3g} a (centre distance "
                                   f"{s[worst]:.6g} a); tolerated overlap is {model.overlap_tol:g} a")
        pairs = np.stack([self.iu[inter], self.ju[inter]], axis=1)
        # --- far field: Cholesky of the permuted grand mobility
        n5, n6 = 5 * n, 6 * n
        Ap = farfield.fts_mobility(x, stresslet_first=True, backend=model.backend)   # P M_inf P^T, P = [S; FT]
        c, info = lapack.dpotrf(Ap.T, lower=1, overwrite_a=1, clean=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"far-field mobility not positive definite (dpotrf info={info})")
        J = kinematics(r)                                     # (N, 6, 6)
        Sigma = np.zeros((n6, 6 * B))
        cols = 6 * inv[:, None] + np.arange(6)
        Sigma[self._ft[:, :, None], cols[:, None, :]] = J
        Y = _solve_lower(c[n5:, n5:], Sigma)
        K = Y.T @ Y
        # [M_inf^-1 w]_F with w = [V'_inf; e_inf] (permuted order [S; FT])
        wp = np.empty(11 * n)
        wp[:n5] = np.tile(e5, n)
        Vp = np.zeros((n, 6))
        Vp[:, :3] = r @ E.T
        wp[n5:] = Vp.ravel()
        z, info = lapack.dpotrs(c, wp, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dpotrs failed (info={info})")
        load = z[n5:].reshape(n, 6).copy()
        load[:, :3] += forces
        b = np.einsum("nka,nk->na", J, load)
        rhs = self.map.sums(b)
        # --- intra-body corrections, rotated from the body frames
        T = np.zeros((B, 6, 6))
        T[:, :3, :3] = Q
        T[:, 3:, 3:] = Q
        Kbb = T @ self.K_intra @ np.swapaxes(T, 1, 2)
        e_body = np.einsum("bnm,n->bm", rotation_5(Q), e5)    # D(Q)^T e5
        rhs += np.einsum("bij,bj->bi", T, np.einsum("bjm,bm->bj", self.G_intra, e_body))
        K4 = K.reshape(B, 6, B, 6)
        K4[np.arange(B), :, np.arange(B), :] += Kbb
        # --- inter-body corrections
        if pairs.size:
            Kp, rp = _inter_pair_terms(x, pairs, r, inv, E, e5, B, model)
            K4 += Kp
            rhs += rp
        Kf = K4.reshape(6 * B, 6 * B)
        Kf = 0.5 * (Kf + Kf.T)
        bf = rhs.ravel()
        cf, info = lapack.dpotrf(Kf, lower=0, overwrite_a=0, clean=0)   # = sla.cho_factor(Kf) + cho_solve,
        if info == 0:                                                    # the same LAPACK calls without
            y, info = lapack.dpotrs(cf, bf, lower=0)                     # scipy's validation overhead
        if info != 0:
            y = sla.lu_solve(sla.lu_factor(Kf, check_finite=False), bf, check_finite=False)
        nb = np.linalg.norm(bf)
        res = float(np.linalg.norm(Kf @ y - bf) / nb) if nb > 0 else 0.0
        W = y.reshape(B, 6)
        return BodySolution(W[:, :3], W[:, 3:], Xb, res, int(pairs.shape[0]))

    def _two_spheres(self, x: np.ndarray, E: np.ndarray, forces: np.ndarray) -> BodySolution:
        """Two one-sphere bodies: the closed-form two-sphere resistance (no far-field inversion,
        ``resistance.two_sphere_scalars``; equal to the general path, DBB eq 2.17 for N = 2),
        solved in the pair's own frame (line of centres along e_z: the blocks need no rotation;
        E and the forces are rotated in, the velocities out)."""
        if self.inv[0] == self.inv[1]:
            raise AssertionError("two spheres in two bodies expected")
        order = np.argsort(self.inv)
        xs = x[order]
        rvec = xs[1] - xs[0]
        r = float(np.sqrt(rvec @ rvec))
        if self.backend == "numba":
            sc, lubricated = two_sphere_scalars(r, self.model)
            out = np.empty((2, 6))
            res = _two_sphere_compiled(np.ascontiguousarray(sc[0]), *_template_entries(), rvec / r,
                                       np.ascontiguousarray(E, dtype=float),
                                       np.ascontiguousarray(np.asarray(forces, dtype=float)[order]), _BASIS, out)
            return BodySolution(out[:, :3], out[:, 3:], xs, float(res), int(lubricated))
        Q = rotation_taking_z_to((rvec / r)[None, :])[0]          # pair frame -> world
        sc, lubricated = two_sphere_scalars(r, self.model)
        blocks = (sc @ templates()).reshape(22, 22)
        src, dst = two_sphere_layout("FTS")
        R = np.empty((22, 22))
        R[dst] = blocks[src]
        e5 = np.einsum("mij,ij->m", BASIS, Q.T @ E @ Q)
        b = R[:12, 12:] @ np.tile(e5, 2)
        b[[0, 1, 2, 6, 7, 8]] += (np.asarray(forces, dtype=float)[order] @ Q).ravel()
        K = R[:12, :12]
        y = sla.cho_solve(sla.cho_factor(K, lower=False, check_finite=False), b, check_finite=False)
        nb = np.linalg.norm(b)
        res = float(np.linalg.norm(K @ y - b) / nb) if nb > 0 else 0.0
        W = y.reshape(2, 6)
        return BodySolution(W[:, :3] @ Q.T, W[:, 3:] @ Q.T, xs, res, int(lubricated))
