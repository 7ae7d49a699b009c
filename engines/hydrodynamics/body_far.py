"""Body-level far field: rigid aggregates far apart, each as one "particle" with its exact own resistance.

Pure kernel (no ``yade``), dimensionless (a = mu = 1, ARCHITECTURE.md).  The far-field (multipole) truncation of the Stokesian Dynamics of
:class:`engines.hydrodynamics.bodies.RigidBodyHydro` when the bodies are far apart.

**Each body alone** (computed once, in its body frame).  With R the body's own grand
resistance (M_inf^-1 of its spheres + its intra-body pair corrections,
``resistance.grand_resistance``, the paper's eq 2; DBB eq 2.17) mapping
w = [-(V - V_inf); e_inf] to the spheres' hydrodynamic [F^H, L^H; S^H], a rigid motion
V_k - V_inf,k = J_k dW - (E_inf r_k, 0) (dW = W - W_inf at the body centre, r_k the offsets)
gives w = A z, z = [-dW; e_inf], with A's FT rows [J_k | C_k^T] and S rows [0 | I_5],
C_k[m, :] = B^m r_k (``basis.BASIS``).  The body's force, torque and stresslet about its
centre are

    F = sum F_k,  L = sum (L_k + r_k x F_k),  S = sum (S_k + B^m : r_k F_k)  =  A^T [F_k, L_k; S_k],

(the first moment of the surface tractions about the centre; its symmetric traceless part
is the stresslet), so the body's 11 x 11 grand resistance is R_b = A^T R A (symmetric,
positive definite) and its grand mobility M_b = R_b^-1 maps what it exerts on the fluid,
[F_p, L_p; S_p] = -[F^H, L^H; S^H], to [dW'; -e'] relative to the linear flow it sees.

**Coupling** (per solve).  Body c's disturbance at body b's centre is that of a point
force, torque and stresslet at c's centre: the FTS far-field pair blocks of two unit
spheres at the body centres (``farfield.grand_mobility``: RPY; their Faxen a^2 terms are of
the order of the multipoles this model drops).  The bodies' grand mobility is then SD's
(mobility form, DBB eq 2.13) with the self blocks replaced by the rotated M_b
(M_b -> T M_b T^T, T = diag(Q, Q, D(Q)), D the induced rotation of 5-vectors):

    [W - W_inf; -e_inf] = M [FT_p; S_p],  FT_p = the external force and torque on each body,

solved for the stresslets (5B unknowns) and then the velocities.

**Exact limits** (tested): one-sphere bodies give two-sphere far-field SD exactly (M_b is
the RPY self term, the coupling the RPY pair); one body alone is exactly
:class:`RigidBodyHydro` of that body.  **Error**: the dropped moments (quadrupole and up)
and the inter-body lubrication corrections; relative error of the coupling
O((R_out / d)^2) at centre distance d.  Use it only beyond a gap where the measured error is
small: ``HydroModel.body_far_gap`` (engines.dynamics.rigid switches to it above that smallest
inter-body gap; bench/bench_encounter.py measures the outcomes it changes).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import farfield
from .basis import BASIS
from .bodymap import BodySolution, RigidFrames, kinematics
from .lubrication import rotation_5
from .resistance import HydroModel, grand_resistance

__all__ = ["BodyFarField", "body_grand_resistance"]


def _rigid_map(r: np.ndarray) -> np.ndarray:
    """(11n, 11) A: body [-dW; e_inf] -> the spheres' w = [-(V - V_inf); e_inf] for offsets r (n, 3)."""
    n = r.shape[0]
    A = np.zeros((11 * n, 11))
    A[:6 * n, :6] = kinematics(r).reshape(6 * n, 6)
    U_rows = (6 * np.arange(n)[:, None] + np.arange(3)).ravel()
    A[U_rows, 6:] = np.einsum("mij,kj->kim", BASIS, r).reshape(3 * n, 5)    # rows C_k^T: E(e) r_k
    A[6 * n:, 6:] = np.tile(np.eye(5), (n, 1))
    return A


def body_grand_resistance(x: np.ndarray, model: HydroModel):
    """(R_D, R_C): one rigid body of spheres at centres x (n, 3), about its centre (mean of x),
    layout [F, L; S] <- [-dW; e_inf]: R_D = A^T M_inf^-1 A (far field), R_C = A^T C A (its own
    pair corrections); R_D + R_C is the body's grand resistance (module docstring)."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    A = _rigid_map(x - x.mean(axis=0))
    bodies = np.zeros(n, dtype=int)
    far = dataclasses.replace(model, lubrication=False)
    R_full = grand_resistance(x, model, bodies=bodies).matrix            # (11n, 11n), FTS layout
    R_far = grand_resistance(x, far, bodies=bodies).matrix
    RD = A.T @ R_far @ A
    RC = A.T @ (R_full - R_far) @ A
    return 0.5 * (RD + RD.T), 0.5 * (RC + RC.T)


class BodyFarField(RigidFrames):
    """Body-level solves of fixed rigid bodies of equal spheres (module docstring).

    x_ref (N, 3): a reference configuration (units of a; it defines each body's frame);
    bodies (N,): body id of each sphere; model: the HydroModel (level FTS, lubrication on or
    off: only the bodies' own resistances use it).
    """

    def __init__(self, x_ref: np.ndarray, bodies: np.ndarray, model: HydroModel):
        if model.level != "FTS":
            raise ValueError("BodyFarField implements level FTS only")
        super().__init__(x_ref, bodies, model.backend)
        self.model = model
        x = np.asarray(x_ref, dtype=float)
        inv, B = self.inv, self.n_bodies
        parts = [body_grand_resistance(x[inv == b], model) for b in range(B)]
        self.M_far = np.stack([np.linalg.inv(rd) for rd, _ in parts])     # M_D = R_D^-1, body frames
        self.R_corr = np.stack([rc for _, rc in parts])
        ft = 6 * np.arange(B)[:, None] + np.arange(6)
        s = 6 * B + 5 * np.arange(B)[:, None] + np.arange(5)
        self._idx = np.hstack([ft, s])                                       # (B, 11) global indices
        self._ft, self._s = ft.ravel(), s.ravel()

    def solve(self, x: np.ndarray, E: np.ndarray, forces: np.ndarray) -> BodySolution:
        """Body velocities relative to the undisturbed flow, W - W_inf, at centres x (N,3).

        E (3,3): the strain rate of the undisturbed flow; forces (N,3): external force on each
        sphere (torque-free spheres).  Raises :class:`engines.hydrodynamics.bodies.ShapeChanged` when x is not a rigid
        motion of the reference.
        """
        x = np.asarray(x, dtype=float)
        B = self.n_bodies
        Xb, r, Q = self._rigid_pose(x)
        T = np.zeros((B, 11, 11))
        T[:, :3, :3] = Q
        T[:, 3:6, 3:6] = Q
        T[:, 6:, 6:] = rotation_5(Q)
        Tt = np.swapaxes(T, 1, 2)
        M = farfield.grand_mobility(Xb, "FTS", backend=self.model.backend) if B > 1 else np.zeros((11, 11))
        idx = self._idx
        M[idx[:, :, None], idx[:, None, :]] = T @ self.M_far @ Tt
        RC = T @ self.R_corr @ Tt                                            # (B, 11, 11) world frame
        f = np.asarray(forces, dtype=float)
        ft = np.hstack([self.map.sums(f), self.map.sums(np.cross(r, f))])
        e5 = np.einsum("mij,ij->m", BASIS, E)
        # unknowns [dW (6B); Pi (11B, layout FT then S)]; equations z = M Pi (11B) and the force balance (6B)
        n6, n11 = 6 * B, 11 * B
        fi, si = self._ft, self._s
        K = np.zeros((n6 + n11, n6 + n11))
        b = np.zeros(n6 + n11)
        K[:n6, :n6] = -np.eye(n6)                                            # z_FT = -dW
        K[:n6, n6:] = -M[fi]
        K[n6:n11, n6:] = M[si]
        b[n6:n11] = np.tile(e5, B)
        rows = n11 + np.arange(n6)
        K[rows, n6 + fi] = 1.0                                               # Pi_FT + R_C (z) |_FT = -F_ext
        for k in range(B):                                                  # B = 2 in an encounter
            sl = slice(n11 + 6 * k, n11 + 6 * k + 6)
            K[sl, 6 * k:6 * k + 6] = -RC[k, :6, :6]
            b[sl] = -ft[k] - RC[k, :6, 6:] @ e5
        y = np.linalg.solve(K, b)
        W = y[:n6].reshape(B, 6)
        return BodySolution(W[:, :3], W[:, 3:], Xb, 0.0, 0)
