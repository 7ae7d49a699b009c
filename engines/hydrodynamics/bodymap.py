"""Rigid bodies of equal spheres: the one body map, the sphere kinematics and the bodies' frames.

Pure kernel (no ``yade``), dimensionless (a = mu = 1, ARCHITECTURE.md).  Every rigid-body
computation of the library starts here:

* :class:`BodyMap`: which sphere belongs to which body (bodies numbered 0..B-1 by sorted id),
  the counts, the spheres sorted by body, and the body centres X_b (the mean of their sphere
  centres: equal spheres) and the offsets r_i = x_i - X_b of a configuration.  Built once from
  the body ids (:meth:`BodyMap.of`) and shared by the stepper
  (``engines.dynamics.rigid.RigidStepper``), the frames below and the solvers
  (``solve.mobility_solve``, ``bodies.RigidBodyHydro``, ``body_far.BodyFarField``).
* :func:`kinematics`: J_i = [[I, -[r_i]x], [0, I]], body motion (U_b, Omega_b) at the centre ->
  sphere motion (the paper's rigid-body constraint; DBB 1987), with :func:`cross_matrix` [r]x.
* :class:`RigidFrames`: fixed bodies and their frames: reference offsets and the rotation of
  each body recovered from the centres (Kabsch: the proper rotation taking the reference onto
  the current offsets, :func:`kabsch_rotations`; compiled or numpy, ``engines.jit``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..jit import lazy_njit, resolve_backend

__all__ = ["BodyMap", "BodySolution", "cross_matrix", "kinematics", "RigidFrames", "ShapeChanged", "kabsch_rotations",
           "smallest_rotation"]


def cross_matrix(r: np.ndarray) -> np.ndarray:
    """[r]x with [r]x w = r x w, shape (..., 3, 3)."""
    X = np.zeros(r.shape[:-1] + (3, 3))
    X[..., 0, 1], X[..., 0, 2] = -r[..., 2], r[..., 1]
    X[..., 1, 0], X[..., 1, 2] = r[..., 2], -r[..., 0]
    X[..., 2, 0], X[..., 2, 1] = -r[..., 1], r[..., 0]
    return X


def kinematics(r: np.ndarray) -> np.ndarray:
    """(..., 6, 6) J = [[I, -[r]x], [0, I]]: body motion (U, Omega) -> sphere motion at offset r."""
    J = np.zeros(r.shape[:-1] + (6, 6))
    J[..., :3, :3] = np.eye(3)
    J[..., 3:, 3:] = np.eye(3)
    J[..., :3, 3:] = -cross_matrix(r)
    return J


@dataclass(frozen=True, eq=False)
class BodyMap:
    """Sphere-to-body numbering of N spheres in B rigid bodies (independent of the positions).

    inv (N,) int64: the body number (0..B-1) of each sphere, bodies numbered by sorted unique id;
    n_bodies: B; counts (B,) float: spheres per body; order (N,): the spheres sorted by body
    (stable); starts (B,): where each body's spheres start in ``order``.
    """

    inv: np.ndarray
    n_bodies: int
    counts: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    onehot: np.ndarray = field(repr=False)     # (B, N) 0/1: sums over each body's spheres

    @classmethod
    def of(cls, bodies) -> "BodyMap":
        """The map of body ids ``bodies`` (N,) (any integers), or ``bodies`` itself if it is one."""
        if isinstance(bodies, BodyMap):
            return bodies
        _, inv = np.unique(np.asarray(bodies), return_inverse=True)
        inv = inv.astype(np.int64).reshape(-1)
        B = int(inv.max()) + 1
        counts = np.bincount(inv, minlength=B)
        order = np.argsort(inv, kind="stable")
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        onehot = (inv[None, :] == np.arange(B)[:, None]).astype(float)
        return cls(inv, B, counts.astype(float), order, starts, onehot)

    @property
    def n(self) -> int:
        """Number of spheres."""
        return int(self.inv.shape[0])

    def centres(self, x: np.ndarray) -> np.ndarray:
        """(B, 3) body centres of sphere centres x (N, 3): the mean of each body's spheres, summed in
        sphere order (as the compiled pose kernel sums)."""
        c = np.zeros((self.n_bodies, 3))
        np.add.at(c, self.inv, x)
        c /= self.counts[:, None]
        return c

    def offsets(self, x: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """(N, 3) r_i = x_i - X_b(i)."""
        return x - centres[self.inv]

    def sums(self, v: np.ndarray) -> np.ndarray:
        """(B, ...) the sum of per-sphere values v (N, ...) over each body's spheres (a 0/1 product)."""
        return self.onehot @ v


@dataclass(frozen=True)
class BodySolution:
    """Body velocities from a body solver's ``solve`` (``solvers.BodySolver``; dimensionless).

    U (B,3) at the body centres (B,3), Om (B,3); residual: ||K y - b|| / ||b|| of the 6B x 6B solve;
    n_inter_pairs: lubricated pairs between bodies.
    """

    U: np.ndarray
    Om: np.ndarray
    centres: np.ndarray
    residual: float
    n_inter_pairs: int


class ShapeChanged(ValueError):
    """The centres given to a rigid-body solve (``RigidFrames``) are not a rigid motion of its reference."""


def kabsch_rotations(ref: np.ndarray, cur: np.ndarray, inv: np.ndarray, n_bodies: int) -> np.ndarray:
    """(B, 3, 3) proper rotations Q_b minimising sum |Q_b ref_i - cur_i|^2 over the spheres of body b.

    ref, cur: (N, 3) offsets from each sphere's body centre.  Exact (to round-off) when cur is a
    rigid rotation of ref.  The rotation about the axis of a collinear body (and any rotation of a
    one-sphere body) is not fixed by the centres; everything cached for such a body is
    axisymmetric, and a canonical choice is returned so that the result is a smooth function of
    the centres (round-off in, round-off out): the smallest rotation taking the reference axis
    onto the current one (the identity for one sphere).
    """
    onehot = (inv[None, :] == np.arange(n_bodies)[:, None]).astype(float)     # (B, N)
    H = (onehot @ (ref[:, :, None] * cur[:, None, :]).reshape(-1, 9)).reshape(n_bodies, 3, 3)
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, 1, 2) @ np.swapaxes(U, 1, 2)))
    d[d == 0] = 1.0
    D = np.zeros((n_bodies, 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    Q = np.swapaxes(Vt, 1, 2) @ D @ np.swapaxes(U, 1, 2)
    degenerate = S[:, 1] <= 1e-9 * S[:, 0]
    if np.any(degenerate):
        for b in np.flatnonzero(degenerate):        # few bodies; not a loop over pairs
            Q[b] = np.eye(3) if S[b, 0] == 0 else smallest_rotation(U[b, :, 0], Vt[b, 0])
    return Q


def _pose_kernel(x, ref, inv, counts, Xb, r, Q):
    """Compiled RigidFrames._pose: body centres Xb, offsets r, Kabsch rotations Q (as
    :func:`kabsch_rotations`, the same canonical choice for collinear and one-sphere bodies), and the
    largest deviation of a sphere from its body's rigid motion of the reference (returned)."""
    B = Xb.shape[0]
    n = x.shape[0]
    for b in range(B):
        for a in range(3):
            Xb[b, a] = 0.0
    for i in range(n):
        for a in range(3):
            Xb[inv[i], a] += x[i, a]
    for b in range(B):
        for a in range(3):
            Xb[b, a] /= counts[b]
    H = np.zeros((B, 3, 3))
    for i in range(n):
        b = inv[i]
        for a in range(3):
            r[i, a] = x[i, a] - Xb[b, a]
        for a in range(3):
            for c in range(3):
                H[b, a, c] += ref[i, a] * r[i, c]
    for b in range(B):
        U, S, Vt = np.linalg.svd(H[b])
        if S[1] <= 1e-9 * S[0]:
            if S[0] == 0:
                for a in range(3):
                    for c in range(3):
                        Q[b, a, c] = 1.0 if a == c else 0.0
            else:                                   # smallest rotation taking u onto v
                u0, u1, u2 = U[0, 0], U[1, 0], U[2, 0]
                v0, v1, v2 = Vt[0, 0], Vt[0, 1], Vt[0, 2]
                cc = u0 * v0 + u1 * v1 + u2 * v2
                if cc < -1 + 1e-12:
                    if abs(u0) < 0.9:               # n = u x e_x
                        m0, m1, m2 = 0.0, u2, -u1
                    else:                           # n = u x e_y
                        m0, m1, m2 = -u2, 0.0, u0
                    nm = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
                    m = (m0 / nm, m1 / nm, m2 / nm)
                    for a in range(3):
                        for c in range(3):
                            Q[b, a, c] = 2.0 * m[a] * m[c] - (1.0 if a == c else 0.0)
                else:
                    k0, k1, k2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
                    K = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
                    KK = K @ K
                    for a in range(3):
                        for c in range(3):
                            Q[b, a, c] = (1.0 if a == c else 0.0) + K[a, c] + KK[a, c] / (1.0 + cc)
        else:
            V = Vt.T
            Ut = U.T
            R = V @ Ut
            det = np.linalg.det(R)
            d = 1.0 if det >= 0 else -1.0
            for a in range(3):
                for c in range(3):
                    Q[b, a, c] = V[a, 0] * Ut[0, c] + V[a, 1] * Ut[1, c] + d * V[a, 2] * Ut[2, c]
    dev = 0.0
    for i in range(n):
        b = inv[i]
        for a in range(3):
            v = Q[b, a, 0] * ref[i, 0] + Q[b, a, 1] * ref[i, 1] + Q[b, a, 2] * ref[i, 2] - r[i, a]
            if abs(v) > dev:
                dev = abs(v)
    return dev


_pose_compiled = lazy_njit(_pose_kernel)


def smallest_rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rotation by the smallest angle taking the unit vector u onto the unit vector v."""
    k = np.cross(u, v)
    c = float(u @ v)
    if c < -1 + 1e-12:                              # antiparallel: half turn about a fixed normal
        n = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        n /= np.linalg.norm(n)
        return 2.0 * np.outer(n, n) - np.eye(3)
    K = cross_matrix(k)
    return np.eye(3) + K + K @ K / (1.0 + c)

class RigidFrames:
    """Fixed rigid bodies of equal spheres and their frames: body numbering, centres (mean of the
    sphere centres), reference offsets, and the rotation of each body from centres (Kabsch).

    x_ref (N,3): a reference configuration (units of a; it defines each body's frame);
    bodies (N,): body id of each sphere (any integers; bodies numbered by sorted id), or a :class:`BodyMap`;
    backend: the pose (centres, Kabsch rotations) compiled or numpy (``engines.jit``).
    """

    #: largest deviation (units of a) of a sphere from its body's rigid motion of the reference
    SHAPE_TOL = 1e-8

    def __init__(self, x_ref: np.ndarray, bodies, backend: str = "auto"):
        self.backend = resolve_backend(backend)
        x = np.asarray(x_ref, dtype=float)
        self.map = bm = BodyMap.of(bodies)
        self.inv = bm.inv
        self.n = x.shape[0]
        self.n_bodies = bm.n_bodies
        self.counts = bm.counts
        self.ref = np.ascontiguousarray(x - self._centres(x)[bm.inv])

    def _centres(self, x: np.ndarray) -> np.ndarray:
        """The numpy backend's body centres: the 0/1 product ``BodyMap.sums`` over the counts (its
        numbers as they always were; the compiled pose sums in sphere order, as ``BodyMap.centres``)."""
        return self.map.sums(x) / self.counts[:, None]

    def _pose(self, x: np.ndarray):
        """(centres, offsets, rotations, largest deviation from a rigid motion of the reference)."""
        if self.backend == "numba":
            B = self.n_bodies
            Xb, r, Q = np.empty((B, 3)), np.empty((self.n, 3)), np.empty((B, 3, 3))
            dev = _pose_compiled(np.ascontiguousarray(x, dtype=float), self.ref, self.inv, self.counts, Xb, r, Q)
            return Xb, r, Q, float(dev)
        Xb = self._centres(x)
        r = x - Xb[self.inv]
        Q = kabsch_rotations(self.ref, r, self.inv, self.n_bodies)
        dev = float(np.abs(np.einsum("nij,nj->ni", Q[self.inv], self.ref) - r).max())
        return Xb, r, Q, dev

    def _rigid_pose(self, x: np.ndarray):
        """:meth:`_pose`, raising :class:`ShapeChanged` when x is not a rigid motion of the reference."""
        Xb, r, Q, dev = self._pose(x)
        if dev > self.SHAPE_TOL:
            raise ShapeChanged(f"a body moved {dev:.3g} a away from a rigid motion of its reference shape")
        return Xb, r, Q

    def matches(self, x: np.ndarray) -> bool:
        """Whether centres x (N,3) are a rigid motion of the reference (every sphere within SHAPE_TOL a)."""
        x = np.asarray(x, dtype=float)
        return x.shape == (self.n, 3) and self._pose(x)[3] <= self.SHAPE_TOL
