"""The public Stokesian Dynamics entry point: :func:`mobility_solve` (SI in and out).

Physics (the paper's eqs 2-3; Durlofsky, Brady & Bossis 1987):  with the
grand resistance R (see ``resistance``) and force balance on each sphere,
F_H + F_ext = 0, the velocities follow from

    R_FU (V - V_inf) = F_ext + R_FE e_inf                                     (eq 3)

and the stresslets from  S_H = R_SE e_inf - R_SU (V - V_inf)  (eq 2, FTS only).

Rigid bodies: spheres grouped into aggregates move as V_i = J_i W_b with
W_b = (U_b, Omega_b) at the body's centre X_b (mean of its sphere centres:
equal spheres) and J_i = [[I, -[r_i]x], [0, I]], r_i = x_i - X_b.  Projecting
eq 3 onto rigid motions (principle of virtual work) gives the 6B x 6B system

    (Sigma^T R_FU Sigma) (W - W_inf) = Sigma^T (F_ext + R_FU V'_inf + R_FE e_inf)

where W_inf = (u_inf(X_b), Omega_inf) and V'_inf = (E_inf . r_i, 0) is the
part of the undisturbed motion that is not a rigid motion of the body.  Every
symmetric positive definite system is solved by Cholesky factorisation
(LAPACK dpotrf/dpotrs), with an LU fallback; never by explicit inverses or
Schur complements of the lubricated matrix.

What is formed (``resistance.ft_system``): only R_FU is a dense matrix (kN x kN,
lubrication included; it is the matrix factorised above).  R_FE e_inf and the
stresslet R_SE e_inf - R_SU (V - V_inf) are matrix-vector products: at level FTS
M_inf is factorised once (dpotrf of the permuted [S; FT] mobility), [M_inf^-1]_FF
comes from dpotri on the trailing 6N x 6N block of that factor (the inverse of the
far-field Schur complement M_FF - M_FS M_SS^-1 M_SF), and M_inf^-1 acts on vectors
by triangular solves, the pair corrections by their 22 x 22 blocks.  The full
11N x 11N inverse is never formed (``mobility_solve(..., ft_method="full")`` takes the
reference path that slices ``grand_resistance``).

Units: SI at this interface; inside, a = mu = 1 and the time unit is 1 s
(ARCHITECTURE.md).  Valid for equal spheres, Stokes flow (Re << 1), gaps
down to ``HydroModel.min_gap`` (units of a).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.linalg as sla

from ..flows import LinearFlow, Quiescent
from . import levels
from .basis import from_5, to_5
from .bodymap import BodyMap, BodySolution, kinematics
from .ftsystem import FTSystem
from .resistance import HydroModel, ft_system

__all__ = ["MobilityResult", "mobility_solve", "HydroModel", "GeneralBodySD"]

@dataclass(frozen=True)
class MobilityResult:
    """Velocities from :func:`mobility_solve` (SI).

    velocities (N,3) m/s, angular_velocities (N,3) rad/s, stresslets (N,3,3)
    N m (the hydrodynamic stresslet S_H on each sphere; None below level FTS).
    With bodies: body_velocities (B,3) at body_centres (B,3), body_angular_velocities (B,3).
    ``residual`` is the relative residual ||K y - b|| / ||b|| of the final solve;
    ``n_regularised`` the number of pairs evaluated at the minimum gap;
    ``min_gap`` the smallest surface gap (m) among lubricated pairs (inf if none).
    """

    velocities: np.ndarray
    angular_velocities: np.ndarray
    stresslets: Optional[np.ndarray]
    body_velocities: Optional[np.ndarray] = None
    body_angular_velocities: Optional[np.ndarray] = None
    body_centres: Optional[np.ndarray] = None
    level: str = "FTS"
    n_lubricated_pairs: int = 0
    n_regularised: int = 0
    min_gap: float = float("inf")
    residual: float = 0.0
    factorisation: str = "cholesky"


def _as_vectors(name: str, v, n: int) -> np.ndarray:
    if v is None:
        return np.zeros((n, 3))
    a = np.asarray(v, dtype=float)
    if a.shape != (n, 3):
        raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    return a


def _spd_solve(K: np.ndarray, b: np.ndarray):
    """Solve K y = b for symmetric positive definite K; Cholesky, LU as fallback."""
    try:
        c = sla.cho_factor(K, lower=False, check_finite=False)
        y = sla.cho_solve(c, b, check_finite=False)
        how = "cholesky"
    except np.linalg.LinAlgError:
        lu = sla.lu_factor(K, check_finite=False)
        y = sla.lu_solve(lu, b, check_finite=False)
        how = "lu"
    nb = np.linalg.norm(b)
    res = float(np.linalg.norm(K @ y - b) / nb) if nb > 0 else 0.0
    return y, how, res


def mobility_solve(
    centres,
    radius: float,
    viscosity: float,
    flow: Optional[LinearFlow] = None,
    forces=None,
    torques=None,
    bodies=None,
    level: str = "FTS",
    lubrication: bool = True,
    *,
    model: Optional[HydroModel] = None,
    body_forces=None,
    body_torques=None,
    pair_drag=None,
    ft_method: str = "auto",
) -> MobilityResult:
    """Velocities of N equal rigid spheres (or of rigid bodies made of them) in Stokes flow.

    Parameters (SI):
      centres (N,3) m; radius a (m) > 0; viscosity mu (Pa s) > 0;
      flow: a :class:`engines.flows.LinearFlow` (default: fluid at rest),
        e.g. ``engines.flows.SimpleShear(gamma)`` for the paper's u = gamma y e_z;
      forces, torques (N,3): external force (N) and torque (N m) on each sphere;
      bodies (N,) ints: rigid-body id of each sphere (None: all spheres free);
      body_forces, body_torques (B,3): extra external loads on each body
        (torque about the body centre), bodies ordered by sorted id;
      level "F" | "FT" | "FTS"; lubrication on/off;
      model: a full :class:`HydroModel` (overrides level/lubrication), for the
        cutoff, the minimum gap and the overlap tolerance;
      pair_drag: (pairs (P,2), C (P,3,3) in N s/m), free spheres only: an extra
        resistance to the relative translation of each pair, force -C (U_j - U_i)
        on j and the opposite on i.  This is how a linearised implicit step of
        stiff bonds enters: C = dt k n n^T gives (R + dt K)(V - V_inf) =
        F + R_FE e_inf - dt K V_inf (backward Euler on the bond force);
      ft_method: how R_FU, R_FE, R_SE, R_SU are obtained (``resistance.ft_system``): "auto" the
        fast path (no full inverse of M_inf at level FTS), "full" slices of ``grand_resistance``
        (the reference path; the tests compare the two).
    Equations: the paper's eqs 2-3 (see module docstring).  At level F the
    spheres' rotation is not resolved: free spheres must be torque-free and
    are reported rotating with Omega_inf.
    """
    if model is None:
        model = HydroModel(level=level, lubrication=bool(lubrication))
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive length in m, got {radius}")
    if not (np.isfinite(viscosity) and viscosity > 0):
        raise ValueError(f"viscosity must be positive (Pa s), got {viscosity}")
    X = np.asarray(centres, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3 or X.shape[0] < 1:
        raise ValueError(f"centres must have shape (N, 3), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("centres contain NaN or inf")
    n = X.shape[0]
    flow = Quiescent() if flow is None else flow
    F = _as_vectors("forces", forces, n)
    T = _as_vectors("torques", torques, n)
    a, mu = float(radius), float(viscosity)
    lvl = model.level
    lv = levels.level(lvl)
    k = lv.ft_unknowns  # velocity unknowns per sphere: U, or (U, Omega)

    # --- dimensionless (a = mu = 1, time unit 1 s) ---
    x = X / a
    Ft, Tt = F / (mu * a * a), T / (mu * a ** 3)
    E = flow.strain_rate
    Om_inf = flow.angular_velocity
    e5 = to_5(E)
    gr: FTSystem = ft_system(x, model, bodies=bodies, method=ft_method)
    Rff = gr.rff
    if lv.has_stresslet:
        ev = np.tile(e5, n)
        rfe_e = gr.apply_fe(ev)
    else:
        rfe_e = None

    if bodies is None:
        if not lv.has_rotation and np.any(T != 0):
            raise ValueError("level 'F' does not resolve rotation: free spheres must be torque-free "
                             "(use level 'FT' or 'FTS', or group spheres into bodies)")
        if body_forces is not None or body_torques is not None:
            raise ValueError("body_forces/body_torques need bodies")
        b = _sphere_load(lv, Ft, Tt)
        if rfe_e is not None:
            b = b + rfe_e
        if pair_drag is not None:
            Rff = Rff.copy()
            b = b - _add_pair_drag(Rff, pair_drag, n, k, mu * a, flow.velocity(x))
        y, how, res = _spd_solve(Rff, b)
        dv = y.reshape(n, k)
        U = dv[:, :3] + flow.velocity(x)  # flow.velocity is linear: u(x/a) = u(X)/a
        Om = dv[:, 3:6] + Om_inf if lv.has_rotation else np.tile(Om_inf, (n, 1))
        dV = y
        body_out = (None, None, None)
    else:
        if pair_drag is not None:
            raise ValueError("pair_drag acts between free spheres; it cannot be combined with bodies")
        bodies = np.asarray(bodies)
        if bodies.shape != (n,):
            raise ValueError(f"bodies must have shape ({n},), got {bodies.shape}")
        bm = BodyMap.of(bodies)
        inv, B = bm.inv, bm.n_bodies
        bf = _as_vectors("body_forces", body_forces, B) / (mu * a * a)
        bt = _as_vectors("body_torques", body_torques, B) / (mu * a ** 3)
        W, Xb, r, J, Vp, how, res = _rigid_solve(x, E, Ft, Tt, bm, Rff, rfe_e, lv, bf, bt,
                                                 not lv.has_rotation and bool(np.any(T != 0)))
        Ub = W[:, :3] + flow.velocity(Xb)
        Omb = W[:, 3:] + Om_inf
        U = Ub[inv] + np.cross(Omb[inv], r)
        Om = Omb[inv]
        dV = (np.einsum("iad,id->ia", J, W[inv]) - Vp).ravel()
        body_out = (Ub * a, Omb, Xb * a)

    S = None
    if lv.has_stresslet:
        s5 = gr.stresslet(ev, dV).reshape(n, 5)  # R_SE e_inf - R_SU (V - V_inf)
        S = from_5(s5) * mu * a ** 3
    min_gap = float(gr.gaps.min() * a) if gr.gaps.size else float("inf")
    return MobilityResult(
        velocities=U * a,
        angular_velocities=Om,
        stresslets=S,
        body_velocities=body_out[0],
        body_angular_velocities=body_out[1],
        body_centres=body_out[2],
        level=lvl,
        n_lubricated_pairs=int(gr.pairs.shape[0]),
        n_regularised=gr.n_regularised,
        min_gap=min_gap,
        residual=res,
        factorisation=how,
    )


class GeneralBodySD:
    """The rigid-body solve of :func:`mobility_solve` as a body solver (``solvers.BodySolver``):
    any level, lubrication on or off (dimensionless, a = mu = 1).

    x_ref: unused (the signature of the other body solvers); bodies (N,): body id of each sphere, or
    a ``bodymap.BodyMap``; model: the HydroModel; ft_method: as :func:`mobility_solve`'s.
    """

    def __init__(self, x_ref, bodies, model: HydroModel, ft_method: str = "auto"):
        self.map = BodyMap.of(bodies)
        self.model = model
        self.ft_method = ft_method

    def solve(self, x: np.ndarray, E: np.ndarray, forces: np.ndarray) -> BodySolution:
        """Body velocities relative to the undisturbed flow, W - W_inf, at centres x (N, 3) in the
        strain rate E (3, 3), with an external force (N, 3) on each sphere (torque-free spheres):
        the numbers of ``mobility_solve(x, 1, 1, forces=forces, bodies=...)``."""
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        lv = levels.level(self.model.level)
        Ft = _as_vectors("forces", forces, n)
        gr: FTSystem = ft_system(x, self.model, bodies=self.map.inv, method=self.ft_method)
        rfe_e = gr.apply_fe(np.tile(to_5(E), n)) if lv.has_stresslet else None
        B = self.map.n_bodies
        W, Xb, _, _, _, _, res = _rigid_solve(x, E, Ft, np.zeros((n, 3)), self.map, gr.rff, rfe_e, lv,
                                              np.zeros((B, 3)), np.zeros((B, 3)), False)
        p = gr.pairs
        inter = int(np.count_nonzero(self.map.inv[p[:, 0]] != self.map.inv[p[:, 1]])) if p.size else 0
        return BodySolution(W[:, :3], W[:, 3:], Xb, res, inter)


def _sphere_load(lv, Fs: np.ndarray, Ts: np.ndarray) -> np.ndarray:
    """The spheres' loads in the FT unknowns' order: (F, T) per sphere, or F at level F."""
    return (np.hstack([Fs, Ts]) if lv.has_rotation else Fs).ravel()


def _rigid_solve(x, E, Ft, Tt, bm: BodyMap, Rff, rfe_e, lv, bf, bt, body_torques_from_spheres: bool):
    """The 6B x 6B rigid-body system of the module docstring (dimensionless): body velocities
    W - W_inf (B, 6) of bodies ``bm`` at centres x (N, 3) in the strain rate E, with sphere loads Ft,
    Tt (N, 3), body loads bf, bt (B, 3), R_FU = Rff and R_FE e_inf = rfe_e (None below FTS);
    body_torques_from_spheres: level F, the sphere torques act on the bodies directly.
    Returns (W, centres, offsets r, J (N, k, 6), V'_inf (N, k), factorisation, residual)."""
    n, k = x.shape[0], lv.ft_unknowns
    inv, order, starts, B = bm.inv, bm.order, bm.starts, bm.n_bodies
    Xb = bm.centres(x)
    r = bm.offsets(x, Xb)
    # J_i: (n, k, 6) maps body motion (U_b, Om_b) to sphere motion (its first k rows: U at level F)
    J = np.ascontiguousarray(kinematics(r)[:, :k])
    # Sigma^T R Sigma without forming Sigma: reduce spheres of each body (contiguous after sorting).
    Rs = Rff.reshape(n, k, n, k)[order][:, :, order]
    Js = J[order]
    RJ = np.einsum("iajb,jbc->iajc", Rs, Js)  # (n,k,n,6)
    RS = np.add.reduceat(RJ, starts, axis=2)  # (n,k,B,6)
    JRS = np.einsum("iad,iaBc->idBc", Js, RS)  # (n,6,B,6)
    K = np.add.reduceat(JRS, starts, axis=0).reshape(6 * B, 6 * B)
    K = 0.5 * (K + K.T)
    if not lv.has_rotation:
        # level F resolves no sphere rotation: give each sphere its own Stokes rotational
        # resistance 8 pi (a = mu = 1), so a one-sphere body is defined (it turns at
        # Omega_inf + T/(8 pi mu a^3)) and larger bodies feel their spheres' rotational drag.
        nb = bm.counts
        for c in range(3):
            K[6 * np.arange(B) + 3 + c, 6 * np.arange(B) + 3 + c] += 8 * np.pi * nb
    # right-hand side: sphere loads + strain part of u_inf + R_FE e_inf
    Vp = np.zeros((n, k))
    Vp[:, :3] = r @ E.T
    load = _sphere_load(lv, Ft, Tt) + Rff @ Vp.ravel()
    if rfe_e is not None:
        load = load + rfe_e
    bvec = np.einsum("iad,ia->id", J, load.reshape(n, k))
    bb = np.zeros((B, 6))
    np.add.at(bb, inv, bvec)
    bb[:, :3] += bf
    bb[:, 3:] += bt
    if body_torques_from_spheres:
        # sphere torques at level F act on the body directly (no sphere rotation unknowns)
        np.add.at(bb[:, 3:], inv, Tt)
    y, how, res = _spd_solve(K, bb.ravel())
    W = y.reshape(B, 6)
    return W, Xb, r, J, Vp, how, res


def _add_pair_drag(Rff: np.ndarray, pair_drag, n: int, k: int, scale: float, u_inf: np.ndarray) -> np.ndarray:
    """Add the relative-translation resistances to Rff (in place); returns D . V_inf (dimensionless)."""
    pairs, C = pair_drag
    pairs = np.asarray(pairs, dtype=np.intp).reshape(-1, 2)
    C = np.asarray(C, dtype=float).reshape(-1, 3, 3) / scale
    if pairs.shape[0] != C.shape[0]:
        raise ValueError("pair_drag: pairs and blocks differ in length")
    if not np.all(np.isfinite(C)):
        raise ValueError("pair_drag contains NaN or inf")
    if pairs.size == 0:
        return np.zeros(n * k)
    i, j = pairs[:, 0], pairs[:, 1]
    ti = k * i[:, None] + np.arange(3)  # translational rows of i
    tj = k * j[:, None] + np.arange(3)
    Rff[ti[:, :, None], tj[:, None, :]] -= C
    Rff[tj[:, :, None], ti[:, None, :]] -= np.swapaxes(C, 1, 2)
    selfb = np.zeros((n, 3, 3))
    np.add.at(selfb, i, C)
    np.add.at(selfb, j, C)
    tr = k * np.arange(n)[:, None] + np.arange(3)
    Rff[tr[:, :, None], tr[:, None, :]] += selfb
    du = u_inf[j] - u_inf[i]
    f = np.zeros((n, k))
    cj = np.einsum("pab,pb->pa", C, du)
    np.add.at(f[:, :3], j, cj)
    np.add.at(f[:, :3], i, -cj)
    return f.ravel()
