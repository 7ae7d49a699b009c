"""Inertialess dynamics of flexible aggregates: free spheres held by colloidal bonds (eqs 3-9).

Pure kernel (no ``yade`` import).  :class:`FlexibleStepper` is a system for
the step controller (:mod:`engines.dynamics.control`); its state is a
:class:`FlexibleState` (sphere centres, orientations and the contact table),
its moving units are the spheres.

Stiff bonds.  The JKR normal stiffness (tens of N/m) against the hydrodynamic
resistance gives relaxation times of ~1e-10 s (docs/colloids.md): no explicit
step survives that.  The normal bond force is therefore taken at the end of
the step, linearised: F(x + dt U) ~ F(x) - dt K U with K = k_n n n^T per
bonded pair (k_n = -dF/dh > 0), which enters the mobility problem as the extra
resistance dt K (``mobility_solve(..., pair_drag=...)``):
(R + dt K)(V - V_inf) = F + R_FE e_inf - dt K V_inf.  This is backward Euler for
the normal bond (L-stable) and leaves rigid motions of the aggregate untouched
(K V = 0 for them).  The velocities therefore depend on the step
(``implicit = True``).  The tangential, rolling and torsional springs are soft
(k_t = 1.85e-5 N/m) and explicit; the step is bounded by their Stokes
relaxation time (``spring_time``): dt_max = min(max_strain_step / rate,
1.5 spring_time) (Heun is stable up to 2 tau on a decaying mode).

Orientations: (N,3,3) body-to-world matrices, advanced as YADE does
(R <- exp(dt [Omega]x) R).  Units: SI.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import numpy as np
from scipy.spatial import cKDTree

from ..colloids import ColloidParams, ContactTable, ContactUpdate
from ..colloids.laws import interaction_reach
from ..flows import LinearFlow
from ..hydrodynamics import HydroModel, mobility_solve
from .control import StepControl, StepError
from .rigid import rotvec_matrix

__all__ = ["FlexibleStepper", "FlexibleState", "FlexibleVelocities", "aggregate_angular_velocity",
           "to_bond_equilibrium"]


@dataclass(frozen=True)
class FlexibleState:
    """Free spheres: centres x (N,3) m, orientations R (N,3,3) body-to-world, contact state."""

    x: np.ndarray
    R: np.ndarray
    table: ContactTable = field(default_factory=ContactTable)


@dataclass(frozen=True)
class FlexibleVelocities:
    """Sphere velocities at one configuration (SI) and the contact update that produced the forces.

    U (N,3) m/s, Om (N,3) rad/s; update: the ContactUpdate (forces, torques, bonds, gaps, the new
    contact table); residual of the SD solve.
    """

    U: np.ndarray
    Om: np.ndarray
    update: ContactUpdate
    residual: float

    @property
    def sphere_forces(self) -> np.ndarray:
        return self.update.forces

    @property
    def sphere_torques(self) -> np.ndarray:
        return self.update.torques


@dataclass(frozen=True)
class FlexibleStepper:
    """Free spheres with colloidal bonds (eqs 4-9) in Stokes flow (eq 3), linearly implicit in the bonds.

    params: ColloidParams (radius, viscosity, bond laws), flow: LinearFlow, hydro: HydroModel,
    control: StepControl.  See the module docstring.
    """

    params: ColloidParams
    flow: LinearFlow
    hydro: HydroModel = field(default_factory=HydroModel)
    control: StepControl = field(default_factory=StepControl)

    #: velocities depend on the step through the implicit bond term
    implicit = True
    uses_orientations = True

    def __post_init__(self) -> None:
        p = self.params
        a, mu = p.radius, p.viscosity
        # Stokes relaxation times of the soft springs (relative motion of two spheres)
        spring_time = min(3 * np.pi * mu * a / p.k_t, 4 * np.pi * mu * a ** 3 / (2 * a * a * p.k_t),
                          4 * np.pi * mu * a ** 3 / p.k_phi)
        object.__setattr__(self, "spring_time", spring_time)
        # Heun is stable up to 2 tau on a decaying mode; keep a margin
        object.__setattr__(self, "dt_max", min(self.control.max_step(self.flow.rate), 1.5 * spring_time))
        # neighbour search: the van der Waals range, and a broken bond's pull-off distance
        object.__setattr__(self, "reach", max(interaction_reach(p), 2 * abs(p.pulloff_gap)) + 1e-3 * a)

    @property
    def radius(self) -> float:
        return self.params.radius

    def velocities(self, state: FlexibleState, dt: float) -> FlexibleVelocities:
        """Sphere velocities at ``state`` with the bond stiffness implicit over a step dt (s)."""
        x = np.asarray(state.x, dtype=float)
        R = state.R
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(R))):
            raise StepError("sphere positions or orientations are not finite")
        a = self.radius
        cand = cKDTree(x / a).query_pairs(2.0 + self.reach / a, output_type="ndarray")
        up = state.table.update(x, R, cand, self.params)
        bonded = up.table.bonded
        k = up.central.stiffness
        stiff = bonded & (k > 0)
        drag = None
        if np.any(stiff):
            n = up.normal[stiff]
            C = (dt * k[stiff])[:, None, None] * n[:, :, None] * n[:, None, :]
            drag = (up.pairs[stiff], C)
        res = mobility_solve(x, a, self.params.viscosity, flow=self.flow, forces=up.forces,
                             torques=up.torques, model=self.hydro, pair_drag=drag)
        if not (np.all(np.isfinite(res.velocities)) and np.all(np.isfinite(res.angular_velocities))):
            raise StepError("hydrodynamic solve returned non-finite velocities")
        return FlexibleVelocities(res.velocities, res.angular_velocities, up, res.residual)

    # -- the controller's interface ------------------------------------------
    def move(self, state: FlexibleState, start: FlexibleVelocities, U: np.ndarray, Om: np.ndarray,
             dt: float) -> FlexibleState:
        """Spheres moved by (U, Om) for dt; the contact state becomes the one of the step's start update."""
        return FlexibleState(state.x + dt * U, rotvec_matrix(dt * Om) @ state.R, start.update.table)

    def lever(self, state: FlexibleState, start: FlexibleVelocities) -> np.ndarray:
        """(N,) lever arm of each sphere: its radius."""
        return np.full(len(state.x), self.radius)

    def admissible(self, state, start, trial) -> bool:
        return True

    # -- reading a YADE scene (engines.yade.engine) ---------------------------
    def observe(self, x: np.ndarray, R: np.ndarray, last=None) -> FlexibleState:
        """The state of a scene: centres and orientations read from it, contacts as left by ``last``
        (the previous accepted step; None: no contact yet)."""
        table = ContactTable() if last is None else last.start.update.table
        return FlexibleState(x, R, table)


def aggregate_angular_velocity(x: np.ndarray, U: np.ndarray, Om: np.ndarray, a: float) -> np.ndarray:
    """Rigid-body angular velocity of a set of equal spheres: I^-1 L about the centre of mass.

    L = sum m r x u + sum I_s omega_i with the spheres' own I_s = (2/5) m a^2 (eqs 12-13);
    exact for a rigid aggregate, the best rigid fit for a flexible one.
    """
    r = x - x.mean(axis=0)
    v = U - U.mean(axis=0)
    L = np.cross(r, v).sum(axis=0) + 0.4 * a * a * Om.sum(axis=0)
    I = (np.sum(r * r) * np.eye(3) - r.T @ r) + 0.4 * a * a * len(x) * np.eye(3)
    return np.linalg.solve(I, L)


def to_bond_equilibrium(x0: np.ndarray, params: ColloidParams) -> np.ndarray:
    """Scale touching-sphere geometry so that touching pairs sit at the JKR equilibrium distance.

    Aggregate files store touching spheres at distance 2a; a bonded pair rests
    at 2a + h_eq (h_eq < 0, a slight overlap: docs/colloids.md).  Scaling the
    whole aggregate by (2a + h_eq)/(2a) puts every touching pair there.
    """
    a = params.radius
    return x0 * (2 * a + params.equilibrium_gap) / (2 * a)
