"""YADE scenes of DOF-blocked bodies whose velocities the Stokesian engine imposes.

One scene type for both modes.  A scene is a list of *moving units*, each one
YADE body with all six DOFs blocked (``state.blockedDOFs = 'xyzXYZ'``), so that
NewtonIntegrator ignores forces on it and keeps the ``vel``/``angVel`` the
engine sets, then moves it by ``pos += vel dt``, ``ori = q(|w| dt) ori``
(docs/yade.md: error ~1e-14 after 1000 steps):

* a rigid aggregate of several spheres is a clump (spheres appended one by one,
  then ``O.bodies.clump``: the leak-free path; clump ``pos`` is the centre of
  mass, setting its velocities moves the members exactly);
* a single sphere (a monomer, or every sphere of a flexible aggregate) is its
  own moving unit.

``build_scene`` calls ``O.reset()`` first, so several scenes run one after
another in one process.  Units: SI.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation
from yade import O, Vector3, utils

__all__ = ["Scene", "build_scene", "build_rigid_scene", "build_free_scene"]


class Scene:
    """Moving units of a fresh YADE scene.

    movers[k]: YADE id of moving unit k (a clump, or a lone sphere); members[k]: its sphere ids.
    sphere_ids: every sphere, in unit order; body_of_sphere (N,): the unit of each sphere.
    """

    def __init__(self, movers: list, members: list, radius: float):
        self.movers = movers
        self.members = members
        self.radius = radius
        self.sphere_ids = [i for m in members for i in m]
        self.body_of_sphere = np.concatenate([[b] * len(m) for b, m in enumerate(members)])

    def positions(self) -> np.ndarray:
        """(N,3) sphere centres in unit order, m."""
        bodies = O.bodies
        return np.array([tuple(bodies[i].state.pos) for i in self.sphere_ids], dtype=float)

    def orientations(self) -> np.ndarray:
        """(N,3,3) body-to-world rotation matrices of the spheres (YADE quaternions are (x, y, z, w))."""
        bodies = O.bodies
        q = np.array([tuple(bodies[i].state.ori) for i in self.sphere_ids], dtype=float)
        return Rotation.from_quat(q).as_matrix()

    def centres(self) -> np.ndarray:
        """(K,3) positions of the moving units (centres of mass of clumps), m."""
        bodies = O.bodies
        return np.array([tuple(bodies[c].state.pos) for c in self.movers], dtype=float)

    def set_velocities(self, U: np.ndarray, Om: np.ndarray) -> None:
        """Impose velocity U[k] (m/s) and angular velocity Om[k] (rad/s, global frame) on unit k."""
        bodies = O.bodies
        for k, c in enumerate(self.movers):
            st = bodies[c].state
            st.vel = Vector3(*U[k])
            st.angVel = Vector3(*Om[k])

    def push(self, F: np.ndarray, T=None) -> None:
        """Add the colloidal forces F (N,3) and torques T (N,3 or None) on the spheres to O.forces.

        For output only (Newton ignores forces on blocked bodies); zero rows are skipped.
        Call from inside the engine sequence (forces added outside O.step() carry over).
        """
        for k, i in enumerate(self.sphere_ids):
            f = F[k]
            if f[0] or f[1] or f[2]:
                O.forces.addF(i, Vector3(*f))
            if T is not None:
                t = T[k]
                if t[0] or t[1] or t[2]:
                    O.forces.addT(i, Vector3(*t))


def build_scene(units: list, radius: float) -> Scene:
    """``O.reset()`` and one moving unit per entry of ``units`` ((n,3) world centres, m): a clump
    for n > 1, a lone sphere for n = 1; every unit DOF-blocked."""
    O.reset()
    movers, members = [], []
    for centres in units:
        ids = [O.bodies.append(utils.sphere(tuple(map(float, c)), radius)) for c in np.asarray(centres)]
        mover = ids[0] if len(ids) == 1 else O.bodies.clump(ids)
        O.bodies[mover].state.blockedDOFs = "xyzXYZ"
        movers.append(mover)
        members.append(ids)
    return Scene(movers, members, radius)


def build_rigid_scene(aggregates: list, radius: float) -> Scene:
    """One rigid unit (clump, or lone sphere) per aggregate ((n,3) world centres, m)."""
    return build_scene(aggregates, radius)


def build_free_scene(centres, radius: float) -> Scene:
    """One free (DOF-blocked) sphere per centre (m): the flexible mode's scene."""
    return build_scene([[c] for c in np.asarray(centres, dtype=float)], radius)
