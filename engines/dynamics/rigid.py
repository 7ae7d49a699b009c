"""Inertialess dynamics of rigid aggregates of equal spheres: velocities of one configuration.

Pure kernel (no ``yade`` import).  :class:`RigidStepper` is a system for the
step controller (:mod:`engines.dynamics.control`): its state is the (N, 3)
array of sphere centres (m), its moving units are the bodies.  The YADE
adapter (:mod:`engines.yade.engine`) calls :func:`engines.dynamics.advance`
once per YADE step, sets the returned body velocities on DOF-blocked clumps and
the returned step on ``O.dt``; YADE's NewtonIntegrator then moves them exactly
as :func:`move_rigid` does (``pos += U dt``, ``ori = q(Omega dt) ori``).

Physics: Stokesian Dynamics with negligible inertia (the paper's eq 3): at
every instant the body velocities follow from force balance between the
hydrodynamic and the colloidal forces (``engines.hydrodynamics.mobility_solve``).
Colloidal forces act along the line of centres between spheres of
*different* bodies (a :class:`PairLaw`, e.g. :class:`engines.colloids.UnbondedLaw`;
inside a rigid body they cancel by Newton's third law).

Solves: one body solver of ``engines.hydrodynamics.solvers`` (``solve(x, E, forces)`` ->
the body velocities relative to the flow), picked from the HydroModel by ``solver_kind`` and
kept for these bodies: at level FTS with lubrication ``RigidBodyHydro`` (intra-body pair
corrections computed once in each body's frame and rotated; equal to ``mobility_solve`` up to
round-off; for two one-sphere bodies the closed-form two-sphere resistance); otherwise
``GeneralBodySD`` (the rigid-body path of ``mobility_solve``).  With ``HydroModel.body_far_gap``
set, while the smallest gap between spheres of different bodies exceeds it the bodies move by
the body-level far field instead (``BodyFarField``: each body's exact own resistance, coupled
through its force, torque and stresslet).  A frame-caching solver is rebuilt whenever the shape
of a body changes (checked at every solve).  The body numbering is one
``engines.hydrodynamics.bodymap.BodyMap`` (:attr:`RigidStepper.bodies`), shared with the solvers.

Units: SI throughout (m, s, N).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Protocol

import numpy as np
from scipy.spatial import cKDTree

from .. import jit
from ..colloids.laws import pair_forces
from ..flows import LinearFlow
from ..hydrodynamics import HydroModel
from ..hydrodynamics.bodymap import BodyMap, ShapeChanged
from ..hydrodynamics.solvers import SOLVERS, solver_kind
from .control import StepControl
from .step import StepError

__all__ = ["RigidStepper", "RigidVelocities", "PairLaw", "move_rigid", "rotvec_matrix"]


class PairLaw(Protocol):
    """A central force between spheres of different bodies: ``force(h)`` (N, > 0 repulsive) for
    gaps h (P,) m, acting for gaps below ``reach`` (m)."""

    reach: float

    def force(self, h: np.ndarray) -> np.ndarray: ...


def rotvec_matrix(w: np.ndarray) -> np.ndarray:
    """Rotation matrices exp([w]x) for rotation vectors w (B,3) (Rodrigues), shape (B,3,3)."""
    w = np.asarray(w, dtype=float)
    th = np.linalg.norm(w, axis=-1)
    safe = np.where(th > 0, th, 1.0)
    k = w / safe[..., None]
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s, c = np.sin(th)[..., None, None], np.cos(th)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def move_rigid(x: np.ndarray, body: np.ndarray, centres: np.ndarray, U: np.ndarray,
               Om: np.ndarray, dt: float, backend: str = "auto") -> np.ndarray:
    """Positions after a rigid step: x' = X_b + U_b dt + exp(dt [Omega_b]x)(x - X_b).

    body (N,): body number (0..B-1) of each sphere.  backend: "auto" (the compiled kernel where
    numba is importable, ``engines.jit``), "numba" or "numpy"; same numbers to round-off.
    """
    if jit.resolve_backend(backend) == "numba":
        out = np.empty_like(x, dtype=float)
        _move_compiled(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(body, dtype=np.int64),
                       np.ascontiguousarray(centres, dtype=float), np.ascontiguousarray(U, dtype=float),
                       np.ascontiguousarray(Om, dtype=float), float(dt), out)
        return out
    Rm = rotvec_matrix(Om * dt)
    rel = x - centres[body]
    return centres[body] + U[body] * dt + np.einsum("nij,nj->ni", Rm[body], rel)


def _move_kernel(x, body, centres, U, Om, dt, out):
    """move_rigid's loop: Rodrigues' formula per body, applied to its spheres (written into out)."""
    nb = centres.shape[0]
    R = np.empty((nb, 3, 3))
    for b in range(nb):
        w0, w1, w2 = Om[b, 0] * dt, Om[b, 1] * dt, Om[b, 2] * dt
        th = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if th > 0:
            k0, k1, k2 = w0 / th, w1 / th, w2 / th
        else:
            k0, k1, k2 = 0.0, 0.0, 0.0
        s, c1 = np.sin(th), 1.0 - np.cos(th)
        # exp([w]x) = I + sin(th) K + (1 - cos(th)) K^2, K = [k]x, K^2 = k k^T - I
        R[b, 0, 0] = 1.0 + c1 * (k0 * k0 - 1.0)
        R[b, 1, 1] = 1.0 + c1 * (k1 * k1 - 1.0)
        R[b, 2, 2] = 1.0 + c1 * (k2 * k2 - 1.0)
        R[b, 0, 1] = -s * k2 + c1 * k0 * k1
        R[b, 1, 0] = s * k2 + c1 * k0 * k1
        R[b, 0, 2] = s * k1 + c1 * k0 * k2
        R[b, 2, 0] = -s * k1 + c1 * k0 * k2
        R[b, 1, 2] = -s * k0 + c1 * k1 * k2
        R[b, 2, 1] = s * k0 + c1 * k1 * k2
    for n in range(x.shape[0]):
        b = body[n]
        r0 = x[n, 0] - centres[b, 0]
        r1 = x[n, 1] - centres[b, 1]
        r2 = x[n, 2] - centres[b, 2]
        for a in range(3):
            out[n, a] = centres[b, a] + U[b, a] * dt + R[b, a, 0] * r0 + R[b, a, 1] * r1 + R[b, a, 2] * r2


def _closest_kernel(x, body):
    """(smallest squared centre distance, i, j) over sphere pairs i < j of different bodies."""
    n = x.shape[0]
    best, bi, bj = np.inf, -1, -1
    for i in range(n):
        for j in range(i + 1, n):
            if body[i] == body[j]:
                continue
            d0 = x[i, 0] - x[j, 0]
            d1 = x[i, 1] - x[j, 1]
            d2 = x[i, 2] - x[j, 2]
            d = d0 * d0 + d1 * d1 + d2 * d2
            if d < best:
                best, bi, bj = d, i, j
    return best, bi, bj


_move_compiled = jit.lazy_njit(_move_kernel)
_closest_compiled = jit.lazy_njit(_closest_kernel)


@dataclass(frozen=True)
class RigidVelocities:
    """Body velocities at one configuration (SI).

    U (B,3) m/s at the body centres (B,3) m; Om (B,3) rad/s; min_gap: smallest surface gap between
    spheres of different bodies (m, inf for one body); residual of the SD solve; sphere_forces (N,3):
    the colloidal forces on the spheres (N); min_pair: the sphere indices (i, j) of that gap.
    """

    U: np.ndarray
    Om: np.ndarray
    centres: np.ndarray
    min_gap: float
    residual: float
    sphere_forces: np.ndarray
    min_pair: Optional[tuple] = None

    @property
    def sphere_torques(self) -> None:
        """Colloidal torques on the spheres: none (central forces between bodies)."""
        return None


@dataclass(frozen=True)
class RigidStepper:
    """Rigid bodies made of equal spheres as a system of the step controller (state: centres (N,3), m).

    radius a (m), viscosity mu (Pa s), flow (LinearFlow), body: body id of each sphere (N,),
    pair_law: the central colloidal force between spheres of different bodies
    (:class:`PairLaw`, e.g. engines.colloids.UnbondedLaw; None: no colloidal forces),
    hydro: HydroModel, control: StepControl.  ``bodies``: the BodyMap of ``body`` (bodies numbered
    0..B-1 by sorted id, as the velocities are ordered).
    """

    radius: float
    viscosity: float
    flow: LinearFlow
    body: np.ndarray
    pair_law: Optional[PairLaw] = None
    hydro: HydroModel = field(default_factory=HydroModel)
    control: StepControl = field(default_factory=StepControl)

    #: velocities do not depend on the step (no implicit terms)
    implicit = False

    def __post_init__(self) -> None:
        body = np.asarray(self.body)
        bm = BodyMap.of(body)
        object.__setattr__(self, "body", body)
        object.__setattr__(self, "bodies", bm)
        object.__setattr__(self, "_backend", jit.resolve_backend(self.hydro.backend))
        object.__setattr__(self, "n_bodies", bm.n_bodies)
        object.__setattr__(self, "dt_max", self.control.max_step(self.flow.rate))
        object.__setattr__(self, "_cache", {})
        object.__setattr__(self, "_same", bm.inv[:, None] == bm.inv[None, :] if bm.n <= 64 else None)

    def _solver(self, x: np.ndarray, gap: float, rebuild: bool = False):
        """The body solver (``engines.hydrodynamics.solvers``) for dimensionless centres x whose smallest
        inter-body gap is ``gap`` (units of a): one per kind, kept for these bodies (``rebuild``: a new one)."""
        kind = solver_kind(self.hydro, x.shape[0], self.n_bodies, gap)
        h = None if rebuild else self._cache.get(kind)
        if h is None:
            h = self._cache[kind] = SOLVERS[kind](x, self.bodies, self.hydro)
        return h

    # -- one configuration -------------------------------------------------
    def inter_body_pairs(self, x: np.ndarray, reach: float):
        """Sphere pairs (i<j) of different bodies with gap < reach (m): (pairs, gaps, unit d i->j)."""
        a = self.radius
        pairs = cKDTree(x / a).query_pairs(2.0 + reach / a, output_type="ndarray")
        if pairs.size:
            pairs = pairs[self.bodies.inv[pairs[:, 0]] != self.bodies.inv[pairs[:, 1]]]
        if not pairs.size:
            return pairs.reshape(0, 2), np.zeros(0), np.zeros((0, 3))
        rv = x[pairs[:, 1]] - x[pairs[:, 0]]
        r = np.linalg.norm(rv, axis=1)
        return pairs, r - 2 * a, rv / r[:, None]

    def min_inter_gap(self, x: np.ndarray) -> float:
        """Smallest surface gap between spheres of different bodies (m); inf for one body."""
        return self.closest_pair(x)[0]

    def closest_pair(self, x: np.ndarray):
        """(smallest surface gap between spheres of different bodies (m), (i, j)); (inf, None) for one body."""
        if self.n_bodies < 2:
            return np.inf, None
        n = x.shape[0]
        if self._backend == "numba":
            d2, i, j = _closest_compiled(np.ascontiguousarray(x, dtype=float), self.bodies.inv)
            return float(np.sqrt(d2)) - 2 * self.radius, (int(i), int(j))
        if n <= 64:  # brute force beats building trees for small systems
            d2 = np.sum((x[:, None, :] - x[None, :, :]) ** 2, axis=-1)
            d2[self._same] = np.inf
            k = int(np.argmin(d2))
            return float(np.sqrt(d2.flat[k])) - 2 * self.radius, divmod(k, n)
        best, pair = np.inf, None
        for b in range(self.n_bodies):
            mine = np.flatnonzero(self.bodies.inv == b)
            other = np.flatnonzero(self.bodies.inv != b)
            d, idx = cKDTree(x[other]).query(x[mine], k=1)
            k = int(np.argmin(d))
            if d[k] < best:
                best, pair = float(d[k]), (int(mine[k]), int(other[idx[k]]))
        return best - 2 * self.radius, pair

    def step_cap(self, x: np.ndarray, start: "RigidVelocities") -> float:
        """Largest step (s) that closes the smallest inter-body gap by at most ``gap_fraction`` of
        itself at the start's closing rate (the gap guard, anticipated; inf when it opens)."""
        if start.min_pair is None:
            return np.inf
        i, j = start.min_pair
        bi, bj = self.bodies.inv[i], self.bodies.inv[j]
        d = x[j] - x[i]
        d /= np.linalg.norm(d)
        ui = start.U[bi] + np.cross(start.Om[bi], x[i] - start.centres[bi])
        uj = start.U[bj] + np.cross(start.Om[bj], x[j] - start.centres[bj])
        rate = float((uj - ui) @ d)                     # d gap / dt
        if rate >= 0:
            return np.inf
        return 0.9 * self.control.gap_fraction * start.min_gap / -rate

    def velocities(self, x: np.ndarray, dt: float = 0.0) -> RigidVelocities:
        """Body velocities at centres x (N,3) (the step ``dt`` does not enter: no implicit terms)."""
        x = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(x)):
            raise StepError("sphere positions are not finite")
        F = np.zeros_like(x)
        law = self.pair_law
        gap, pair = self.closest_pair(x)
        if law is not None and law.reach > 0 and gap <= law.reach:   # else no pair is within reach
            pairs, h, d = self.inter_body_pairs(x, law.reach)
            if pairs.size:
                F = pair_forces(F, pairs, law.force(h), d)
        a, mu = self.radius, self.viscosity
        hyd = self._solver(x / a, gap / a)
        try:
            sol = hyd.solve(x / a, self.flow.strain_rate, F / (mu * a * a))
        except ShapeChanged:   # other bodies than the cached ones: rebuild the solver
            hyd = self._solver(x / a, gap / a, rebuild=True)
            sol = hyd.solve(x / a, self.flow.strain_rate, F / (mu * a * a))
        U = (sol.U + self.flow.velocity(sol.centres)) * a
        Om = sol.Om + self.flow.angular_velocity
        centres, residual = sol.centres * a, sol.residual
        if not (np.all(np.isfinite(U)) and np.all(np.isfinite(Om))):
            raise StepError("hydrodynamic solve returned non-finite velocities")
        return RigidVelocities(U, Om, centres, gap, residual, F, pair)

    # -- the controller's interface ------------------------------------------
    def move(self, x: np.ndarray, start: RigidVelocities, U: np.ndarray, Om: np.ndarray, dt: float) -> np.ndarray:
        """Centres after moving each body rigidly by (U, Om) for dt about its centre at the step's start."""
        return move_rigid(x, self.bodies.inv, start.centres, U, Om, dt, self._backend)

    def lever(self, x: np.ndarray, start: RigidVelocities) -> np.ndarray:
        """(B,) lever arm of each body: its largest sphere-centre distance from the body centre, plus a."""
        ext = np.zeros(self.n_bodies)
        rel = x - start.centres[self.bodies.inv]
        np.maximum.at(ext, self.bodies.inv, np.linalg.norm(rel, axis=1))
        return ext + self.radius

    def admissible(self, x: np.ndarray, start: RigidVelocities, trial: np.ndarray) -> bool:
        """Gap guard: a predictor may close the smallest inter-body gap by at most gap_fraction of it."""
        if not np.isfinite(start.min_gap):
            return True
        return not (self.min_inter_gap(trial) < (1 - self.control.gap_fraction) * start.min_gap)

    # -- reading a YADE scene (engines.yade.engine) ---------------------------
    uses_orientations = False

    def observe(self, x: np.ndarray, orientations=None, last=None) -> np.ndarray:
        """The state of the scene: the sphere centres (orientations and the last step do not enter)."""
        return x
