"""Which colloidal law acts on a pair, and the laws lifted from pairs to whole systems.

Pure kernel (no ``yade``); SI units; the conventions of ``engines.colloids.central``
(gap h = r - 2a, force positive = repulsive, acting on j along n = (x_j - x_i)/|x_j - x_i|,
stiffness = -dF/dh).

The laws themselves are small pure functions of the gap and the parameters
(``central.vdw_force``, eq 4; ``central.jkr_force``, eqs 5-6).  This module joins them:

Hysteresis (the two branches of :func:`central_force`)
------------------------------------------------------
* approaching, not bonded: van der Waals, eq 4, for 0 < h < vdw_cutoff; zero beyond.
* a contact forms when the surfaces touch (h <= 0); from then on the pair is
  bonded and follows JKR (jump-in from -4/3 F_adh to -0.88 F_adh at h = 0, both
  attractive, so the pair is drawn on to h_eq).
* a bonded pair follows JKR for all h <= h_po, in compression and in tension
  (tensile strength F_adh); beyond h_po it breaks and is back on the van der
  Waals branch (snap-off from -F_adh to -0.38 F_adh).
* for 0 < h <= h_po the force depends on the bonded flag: that is the hysteresis.
* van der Waals is **not** added on top of JKR for a bonded pair: gamma_s =
  A_H/(24 pi z0^2) already makes the JKR adhesion the van der Waals attraction
  (the vdW force at contact, A_H a/(12 z0^2) = 2 pi gamma_s a, is the DMT pull-off),
  so adding both would count the adhesion twice.  The bonded law is one
  continuous, monotone curve from compression to pull-off.

Between rigid bodies (:class:`UnbondedLaw`)
-------------------------------------------
Spheres of *different* rigid aggregates in an encounter are never bonded (the
encounter stops at the first contact, paper sec 2.3), so they interact by the
unbonded branch of :func:`central_force`: van der Waals (eq 4) for h > 0.  The law
acts within :func:`interaction_reach` of a sphere's surface: the van der Waals
cutoff (paper: 20 nm), or 20 a when the cutoff is switched off (the force there
is ~1e-4 of its value at 1 % of a).  :func:`pair_forces` lifts pair forces to
sphere forces (Newton's third law pair by pair).

Bonded spheres of flexible aggregates (tangential springs, eqs 7-9, and the
contact state) are ``engines.colloids.contacts.ContactTable``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .central import CentralForce, jkr_force, vdw_force
from .params import ColloidParams

__all__ = ["in_contact", "central_force", "UnbondedLaw", "interaction_reach",
           "pair_forces", "NO_CUTOFF_REACH"]

#: neighbour range (units of a) of the van der Waals law when its cutoff is switched off
NO_CUTOFF_REACH = 20.0


def in_contact(h, bonded, params: ColloidParams):
    """Whether each pair is on the JKR branch: touching (h <= 0), or bonded and h <= h_po."""
    h = np.asarray(h, dtype=float)
    bonded = np.broadcast_to(np.asarray(bonded, dtype=bool), h.shape)
    return (h <= 0.0) | (bonded & (h <= params.pulloff_gap))


def central_force(h, bonded, params: ColloidParams) -> CentralForce:
    """Joined central law (eqs 4-5) for P pairs: JKR where ``in_contact``, else van der Waals.

    h: gaps (P,), m; bonded: (P,) bool, whether the pair was bonded before this step.
    A pair with h <= 0 is in contact whatever the flag (a contact forms on touching);
    a bonded pair with h > h_po has broken.  Returns ``CentralForce(force, stiffness)``,
    force positive = repulsive (N), stiffness = -dF/dh (N/m).
    """
    h = np.asarray(h, dtype=float)
    contact = in_contact(h, bonded, params)
    jkr = jkr_force(h, params)
    vdw = vdw_force(h, params)
    return CentralForce(np.where(contact, jkr.force, vdw.force),
                        np.where(contact, jkr.stiffness, vdw.stiffness))


def interaction_reach(params: ColloidParams) -> float:
    """Gap (m) within which a colloidal force can act: the vdW cutoff, or 20 a without one."""
    return float(params.vdw_cutoff if params.vdw_cutoff is not None else NO_CUTOFF_REACH * params.radius)


@dataclass(frozen=True)
class UnbondedLaw:
    """The central law between spheres of different rigid aggregates in an encounter (module doc):
    ``force(h)`` (N, > 0 repulsive) for gaps h (P,) m, the unbonded branch of :func:`central_force`,
    acting for gaps below ``reach`` (m, :func:`interaction_reach`).  A pair law of
    ``engines.dynamics.RigidStepper``."""

    params: ColloidParams

    @property
    def reach(self) -> float:
        return interaction_reach(self.params)

    def force(self, h: np.ndarray) -> np.ndarray:
        return central_force(h, np.zeros(np.shape(h), dtype=bool), self.params).force


def pair_forces(F: np.ndarray, pairs: np.ndarray, f: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Add central pair forces to sphere forces F (N,3) in place and return F.

    pairs (P,2) sphere indices (i, j); f (P,) force, N, positive = repulsive (pushes j along +d);
    d (P,3) unit vectors from i to j.  Newton's third law holds pair by pair.
    """
    np.add.at(F, pairs[:, 1], f[:, None] * d)
    np.add.at(F, pairs[:, 0], -f[:, None] * d)
    return F
