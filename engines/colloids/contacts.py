"""Bonded contacts: Becker & Briesen (2008) sliding/rolling/torsional springs (eqs 7-9)
and the per-contact state, with the joined central law (eqs 4-5) in one update step.

Conventions
-----------
* Pairs are ``(i, j)`` with ``i < j``; ``n = (r_j - r_i)/|r_j - r_i|`` points from i to j;
  gap ``h = |r_j - r_i| - 2a`` (positive apart); central force positive = repulsive.
* Orientations: rotation matrices ``R`` (N,3,3) mapping body to world, ``v_world = R v_body``,
  or scipy quaternions (N,4) in scalar-last order (x, y, z, w), which are converted.
* SI units throughout; returned per-sphere forces (N) and torques (N m) are (N,3).

Spring model (eqs 7-9)
----------------------
When a contact forms each sphere gets a spring anchor at its point of contact,
stored in that sphere's **body frame** as the unit vector ``u_i = R_i^T n`` (and
``u_j = R_j^T (-n)``), and a twist reference tangent ``t = R^T e`` (e perpendicular to n, same
e for both).  At a later time the anchor direction is ``p_i = R_i u_i`` and the
spring elongation of eq 7 is the tangential offset of the contact point from the anchor,

    xi_ij = -a (p_i - (p_i . n) n),        xi_ji = -a (p_j - (p_j . n) n).

Forces and torques are the exact generalised forces of the spring energy
U_t = k_t (|xi_ij|^2 + |xi_ji|^2) (two springs of stiffness 2 k_t, i.e. eq 7 per unit
relative displacement):

    F_i = -F_j = (2 a / r) k_t [ (p_i.n) xi_ij + (p_j.n) xi_ji ]   ~ k_t (xi_ij - xi_ji)   (eq 7)
    T_i = 2 a k_t p_i x xi_ij,   T_j = 2 a k_t p_j x xi_ji         ~ 2 a k_t n_ij x xi_ij  (eq 8)

which reduce to eqs 7-8 to first order in xi/a and (r - 2a)/a.  Because U_t is
invariant under rigid translations and rotations of the pair, the total force and
the total torque about any point vanish identically, and a rigidly moving bonded pair
has xi = 0 to round-off (anchors are carried by the bodies).  Note the paper's
eq 8 prints T_beta = -2 a k_t r_beta,alpha x xi_beta,alpha; with r_beta,alpha = -r_alpha,beta
that sign breaks the alpha <-> beta symmetry and angular-momentum balance in
sliding; the label-symmetric form above is the consistent one.  Decomposition:
xi_ij = xi_roll + xi_slide, xi_ji = xi_roll - xi_slide.  Pure sliding (xi_roll = 0) gives
F_i = 2 k_t xi_slide (= k_t d for a relative displacement d of the surfaces) and the
equal torques (r/2) n x F_i of that force acting at the contact point; pure rolling
(xi_slide = 0) gives no force and equal and opposite torques (stiffness 2 a^2 k_t per
radian of one sphere); neither produces torsion.

Torsion (eq 9): phi is the angle, about n, from sphere i's projected reference tangent
to sphere j's.  T_i = -T_j = k_phi phi n: restoring, zero net torque, no force.

Yield rule (xi_max, phi_max): perfectly plastic, the bond survives
---------------------------------------------------------------------
If a spring is stretched beyond ``xi_max`` its anchor slips over the surface (the
anchor is moved, in the body frame, so that |xi| = xi_max along the same direction);
beyond ``phi_max`` both twist references are turned by half the excess so that
|phi| = phi_max.  The force stays at its yield value k_t xi_max (torque k_phi phi_max)
while the deformation continues, and unloading starts from the new anchors (permanent
set).  The bond is *not* broken: cohesion is the JKR normal bond (it breaks only past
pull-off, h > h_po), while the tangential springs represent the resistance to
rolling/sliding that Pantina & Furst (2005) measured, which yields plastically
(irreversible restructuring of the contact) rather than parting the particles;
Frungieri & Vanni state that touching aggregates stay together ("deep potential
well"), so a tangential yield must not break them.  We read xi_max and phi_max as
the onset of that irreversible rearrangement (the text of Becker & Briesen's rule was
not available to check).  Capping, rather than resetting the spring to zero, keeps
the forces continuous in time (no stick-slip jumps), which suits implicit stepping.
The torsion torque (eq 9) is a pure couple along n; it is the exact gradient of
k_phi phi^2/2 for rotations about n, and differs from it only at second order in the
tilt of the twist references (xi/a <= 0.1), so momentum is conserved exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .central import CentralForce
from .laws import central_force, in_contact
from .params import ColloidParams

__all__ = ["ContactTable", "ContactUpdate", "as_rotation_matrices", "spring_state",
           "spring_forces", "torsion_angle"]


def as_rotation_matrices(orientations) -> np.ndarray:
    """(N,3,3) body-to-world rotation matrices from (N,3,3) matrices or (N,4) scipy quaternions (x,y,z,w)."""
    o = np.asarray(orientations, dtype=float)
    if o.ndim == 2 and o.shape[1] == 4:
        return Rotation.from_quat(o).as_matrix().reshape(-1, 3, 3)
    if o.ndim == 3 and o.shape[1:] == (3, 3):
        return o
    raise ValueError(f"orientations must be (N,3,3) rotation matrices or (N,4) quaternions (x,y,z,w), got {o.shape}")


def _dot(a, b):
    return np.einsum("...k,...k->...", a, b)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _tangent(n):
    """A unit vector perpendicular to each n (P,3), deterministic."""
    ref = np.where((np.abs(n[:, 0]) < 0.9)[:, None], np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    return _unit(np.cross(n, ref))


def _to_body(R, v):
    return np.einsum("pji,pj->pi", R, v)


def _to_world(R, v):
    return np.einsum("pij,pj->pi", R, v)


def spring_state(p_i, p_j, n, a):
    """Spring elongations of eq 7: xi_ij = -a P(n) p_i, xi_ji = -a P(n) p_j, m (P,3) each.

    p_i, p_j: world anchor directions (unit, (P,3)); n: unit line of centres i -> j.
    """
    xi_i = -a * (p_i - _dot(p_i, n)[:, None] * n)
    xi_j = -a * (p_j - _dot(p_j, n)[:, None] * n)
    return xi_i, xi_j


def spring_forces(p_i, p_j, xi_i, xi_j, n, r, params: ColloidParams):
    """Forces and torques of the tangential springs (eqs 7-8, conservative form).

    Returns (F_i, T_i, T_j), with F_j = -F_i; N and N m, (P,3) each.
    """
    a, kt = params.radius, params.k_t
    w = _dot(p_i, n)[:, None] * xi_i + _dot(p_j, n)[:, None] * xi_j
    F_i = (2.0 * a * kt / r)[:, None] * w
    T_i = 2.0 * a * kt * np.cross(p_i, xi_i)
    T_j = 2.0 * a * kt * np.cross(p_j, xi_j)
    return F_i, T_i, T_j


def torsion_angle(e_i, e_j, n):
    """Signed angle (rad) about n from e_i to e_j, after projecting both on the plane normal to n."""
    ei = _unit(e_i - _dot(e_i, n)[:, None] * n)
    ej = _unit(e_j - _dot(e_j, n)[:, None] * n)
    return np.arctan2(_dot(n, np.cross(ei, ej)), _dot(ei, ej)), ei, ej


def _rotate_about(v, n, angle):
    """Rodrigues rotation of v (perpendicular to unit n) by angle about n."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(n, v) * s + n * _dot(n, v)[:, None] * (1.0 - c)


def _empty(shape, dtype=float):
    return np.zeros(shape, dtype=dtype)


@dataclass(frozen=True)
class ContactTable:
    """Per-contact state keyed by pair ids (i < j), immutable; ``update`` returns a new one.

    Attributes (M rows)
    -------------------
    pairs : (M,2) int, sorted, i < j.
    bonded : (M,) bool.
    anchor_i, anchor_j : (M,3) spring anchor directions in the body frames of i and j.
    twist_i, twist_j : (M,3) torsion reference tangents in the body frames of i and j.
    xi_i, xi_j : (M,3) spring elongations xi_ij, xi_ji (world, m) after the last update.
    phi : (M,) torsion angle (rad) after the last update.
    Rows of unbonded pairs carry zeros.
    """

    pairs: np.ndarray = field(default_factory=lambda: _empty((0, 2), np.int64))
    bonded: np.ndarray = field(default_factory=lambda: _empty(0, bool))
    anchor_i: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    anchor_j: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    twist_i: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    twist_j: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    xi_i: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    xi_j: np.ndarray = field(default_factory=lambda: _empty((0, 3)))
    phi: np.ndarray = field(default_factory=lambda: _empty(0))

    def __post_init__(self) -> None:
        m = len(self.pairs)
        for name in ("bonded", "anchor_i", "anchor_j", "twist_i", "twist_j", "xi_i", "xi_j", "phi"):
            if len(getattr(self, name)) != m:
                raise ValueError(f"ContactTable.{name} has {len(getattr(self, name))} rows, pairs has {m}")
        for name in self.__dataclass_fields__:
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def n_bonds(self) -> int:
        return int(self.bonded.sum())

    def bonded_pairs(self) -> np.ndarray:
        """(B,2) pairs currently bonded."""
        return self.pairs[self.bonded]

    def lookup(self, pairs) -> np.ndarray:
        """Row index in this table of each (i, j) (order within a pair ignored), -1 if absent."""
        q = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
        if len(self) == 0:
            return np.full(len(q), -1, dtype=np.int64)
        big = int(max(q.max(initial=0), self.pairs.max()) + 1)
        keys = self.pairs[:, 0] * big + self.pairs[:, 1]
        order = np.argsort(keys)
        qk = q[:, 0] * big + q[:, 1]
        pos = np.searchsorted(keys[order], qk)
        pos = np.minimum(pos, len(keys) - 1)
        found = keys[order][pos] == qk
        return np.where(found, order[pos], -1)

    # ------------------------------------------------------------------ the step
    def update(self, positions, orientations, candidate_pairs, params: ColloidParams) -> "ContactUpdate":
        """One interaction step for the neighbour pairs; pure (self is not modified).

        positions: (N,3) centres, m; orientations: (N,3,3) body-to-world matrices or (N,4)
        quaternions (x,y,z,w); candidate_pairs: (P,2) neighbour pairs (e.g. from cKDTree
        with radius 2a + vdw_cutoff); pairs already bonded are always included.

        Per pair, in order: gap h; contact if touching (h <= 0) or bonded and h <= h_po
        (so a new bond forms on touching, an old one breaks past pull-off); for new
        bonds the anchors are set (zero spring force); spring elongations from the
        body-frame anchors; plastic yield at xi_max / phi_max; central force (JKR or
        vdW), spring forces (eqs 7-8) and torsion torque (eq 9); summed per sphere.
        """
        x = np.asarray(positions, dtype=float)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"positions must be (N,3), got {x.shape}")
        N = len(x)
        R = as_rotation_matrices(orientations)
        if len(R) != N:
            raise ValueError(f"{len(R)} orientations for {N} positions")
        if isinstance(candidate_pairs, (set, frozenset)):      # cKDTree.query_pairs default output
            candidate_pairs = sorted(candidate_pairs)
        cand = np.sort(np.asarray(candidate_pairs, dtype=np.int64).reshape(-1, 2), axis=1)
        old_bonded = self.pairs[self.bonded]
        allp = np.concatenate([cand, old_bonded], axis=0)
        allp = allp[allp[:, 0] != allp[:, 1]]
        if len(allp) and (allp.min() < 0 or allp.max() >= N):
            raise IndexError(f"pair index out of range for {N} spheres")
        allp = np.unique(allp, axis=0) if len(allp) else _empty((0, 2), np.int64)
        i, j = allp[:, 0], allp[:, 1]
        P = len(allp)

        a = params.radius
        d = x[j] - x[i]
        r = np.linalg.norm(d, axis=1)
        if np.any(r <= 0):
            raise ValueError("coincident sphere centres")
        n = d / r[:, None]
        h = r - 2.0 * a

        row = self.lookup(allp)
        has = row >= 0
        was = np.zeros(P, dtype=bool)
        was[has] = self.bonded[row[has]]
        contact = in_contact(h, was, params)
        formed = contact & ~was
        broken = was & ~contact
        keep = contact & was

        anchor_i = _empty((P, 3)); anchor_j = _empty((P, 3))
        twist_i = _empty((P, 3)); twist_j = _empty((P, 3))
        if keep.any():
            rk = row[keep]
            anchor_i[keep] = self.anchor_i[rk]; anchor_j[keep] = self.anchor_j[rk]
            twist_i[keep] = self.twist_i[rk]; twist_j[keep] = self.twist_j[rk]
        if formed.any():
            Ri, Rj, nf = R[i[formed]], R[j[formed]], n[formed]
            e = _tangent(nf)
            anchor_i[formed] = _to_body(Ri, nf); anchor_j[formed] = _to_body(Rj, -nf)
            twist_i[formed] = _to_body(Ri, e); twist_j[formed] = _to_body(Rj, e)

        xi_i = _empty((P, 3)); xi_j = _empty((P, 3)); phi = _empty(P)
        F_t = _empty((P, 3)); T_i = _empty((P, 3)); T_j = _empty((P, 3))
        yield_t = np.zeros(P, dtype=bool); yield_phi = np.zeros(P, dtype=bool)
        b = contact
        if b.any():
            Ri, Rj, nb, rb = R[i[b]], R[j[b]], n[b], r[b]
            p_i = _unit(_to_world(Ri, anchor_i[b])); p_j = _unit(_to_world(Rj, anchor_j[b]))
            # ---- tangential springs, plastic cap at xi_max
            xs = []
            ys = []
            for p in (p_i, p_j):
                xi = -a * (p - _dot(p, nb)[:, None] * nb)
                mag = np.linalg.norm(xi, axis=1)
                over = mag > params.xi_max
                if over.any():
                    xi[over] *= (params.xi_max / mag[over])[:, None]
                    side = np.sign(_dot(p[over], nb[over]))
                    side[side == 0] = 1.0
                    s2 = np.sqrt(1.0 - _dot(xi[over], xi[over]) / a ** 2)
                    p[over] = -xi[over] / a + (side * s2)[:, None] * nb[over]
                xs.append(xi); ys.append(over)
            xib_i, xib_j = xs
            yield_t[b] = ys[0] | ys[1]
            anchor_i[b] = _to_body(Ri, p_i); anchor_j[b] = _to_body(Rj, p_j)
            Fi, Ti, Tj = spring_forces(p_i, p_j, xib_i, xib_j, nb, rb, params)
            # ---- torsion, plastic cap at phi_max
            ang, ei, ej = torsion_angle(_to_world(Ri, twist_i[b]), _to_world(Rj, twist_j[b]), nb)
            over = np.abs(ang) > params.phi_max
            if over.any():
                excess = ang[over] - np.sign(ang[over]) * params.phi_max
                ei[over] = _rotate_about(ei[over], nb[over], 0.5 * excess)
                ej[over] = _rotate_about(ej[over], nb[over], -0.5 * excess)
                ang = ang.copy(); ang[over] = np.sign(ang[over]) * params.phi_max
            yield_phi[b] = over
            twist_i[b] = _to_body(Ri, ei); twist_j[b] = _to_body(Rj, ej)
            Tphi = params.k_phi * ang[:, None] * nb
            xi_i[b], xi_j[b], phi[b] = xib_i, xib_j, ang
            F_t[b] = Fi
            T_i[b] = Ti + Tphi
            T_j[b] = Tj - Tphi

        cf = central_force(h, was, params)
        F_pair_j = cf.force[:, None] * n - F_t          # total force on j
        forces = np.zeros((N, 3)); torques = np.zeros((N, 3))
        np.add.at(forces, j, F_pair_j)
        np.add.at(forces, i, -F_pair_j)
        np.add.at(torques, i, T_i)
        np.add.at(torques, j, T_j)

        on = contact.astype(float)
        new = ContactTable(pairs=allp, bonded=contact, anchor_i=anchor_i, anchor_j=anchor_j,
                           twist_i=twist_i, twist_j=twist_j, xi_i=xi_i, xi_j=xi_j, phi=phi)
        return ContactUpdate(
            table=new, forces=forces, torques=torques, pairs=allp, gap=h, normal=n, central=cf,
            spring_force_i=F_t, spring_torque_i=T_i, spring_torque_j=T_j,
            tangential_stiffness=on * params.k_t * (2.0 * a / r) ** 2,
            rolling_stiffness=on * 2.0 * a ** 2 * params.k_t,
            torsional_stiffness=on * params.k_phi,
            spring_energy=params.k_t * (_dot(xi_i, xi_i) + _dot(xi_j, xi_j)) + 0.5 * params.k_phi * phi ** 2,
            formed=formed, broken=broken, yielded_tangential=yield_t, yielded_torsion=yield_phi)


@dataclass(frozen=True)
class ContactUpdate:
    """Result of ``ContactTable.update`` (P = pairs evaluated, N = spheres).

    table : the new ContactTable.
    forces, torques : (N,3) total colloidal force (N) and torque (N m) on each sphere;
        Newton's third law holds pair by pair.
    pairs, gap, normal : (P,2), (P,) m, (P,3) the evaluated pairs, gaps h, unit n (i -> j).
    central : CentralForce (P,): force (positive = repulsive) and stiffness = -dF/dh (N/m).
    spring_force_i : (P,3) tangential spring force on i (on j it is the opposite), N.
    spring_torque_i, spring_torque_j : (P,3) spring + torsion torques, N m.
    tangential_stiffness : (P,) k_t (2a/r)^2 ~ k_t, N/m: d|F|/d(relative tangential
        displacement of the centres) for sliding; 0 if not bonded.
    rolling_stiffness : (P,) 2 a^2 k_t, N m/rad, torque per rolling angle of one sphere.
    torsional_stiffness : (P,) k_phi, N m/rad.
    spring_energy : (P,) k_t(|xi_ij|^2 + |xi_ji|^2) + k_phi phi^2 / 2, J.
    formed, broken, yielded_tangential, yielded_torsion : (P,) bool events of this step.
    """

    table: ContactTable
    forces: np.ndarray
    torques: np.ndarray
    pairs: np.ndarray
    gap: np.ndarray
    normal: np.ndarray
    central: CentralForce
    spring_force_i: np.ndarray
    spring_torque_i: np.ndarray
    spring_torque_j: np.ndarray
    tangential_stiffness: np.ndarray
    rolling_stiffness: np.ndarray
    torsional_stiffness: np.ndarray
    spring_energy: np.ndarray
    formed: np.ndarray
    broken: np.ndarray
    yielded_tangential: np.ndarray
    yielded_torsion: np.ndarray
