"""Tests of the colloidal laws (engines.colloids): eqs 4-9 and Table 1 of Frungieri & Vanni."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from engines.colloids import (SK_SWITCH, ColloidParams, ContactTable, central_force, in_contact,
                              jkr_force, retardation_factor, spring_forces, spring_state,
                              stable_time_step, torsion_angle, vdw_energy, vdw_force)

P0 = ColloidParams()
A = P0.radius
NM = 1e-9


def rot(v):
    return Rotation.from_rotvec(v).as_matrix()


def eye(n):
    return np.stack([np.eye(3)] * n)


def bonded_pair(params=P0, gap=None):
    """Two spheres on the x axis at the equilibrium gap, bonded, identity orientations."""
    gap = params.equilibrium_gap if gap is None else gap
    x = np.array([[0.0, 0.0, 0.0], [2 * params.radius + gap, 0.0, 0.0]])
    up = ContactTable().update(x, eye(2), [[0, 1]], params)
    assert up.formed.all() and up.table.bonded.all()
    return x, up.table


# ---------------------------------------------------------------- Table 1 numbers
def test_table1_derived_numbers():
    p = P0
    assert p.surface_energy == pytest.approx(4.7e-3, rel=0.01)               # 4.725e-3 J/m^2
    assert p.surface_energy == pytest.approx(0.97e-20 / (24 * math.pi * (0.165e-9) ** 2), rel=1e-12)
    assert p.adhesion_force == pytest.approx(11.13e-9, rel=0.002)            # 11.1 nN
    assert 16e-9 <= p.contact_radius <= 17e-9                                # 16.47 nm
    assert p.contact_radius == pytest.approx(16.47e-9, rel=1e-3)
    # eq 6 reduces to the pure number 54^(-1/3): JKR load-controlled pull-off approach
    assert p.pulloff_gap_reduced == pytest.approx(54 ** (-1 / 3), rel=1e-12)
    assert p.pulloff_gap_reduced == pytest.approx(0.26457, abs=1e-5)
    assert p.pulloff_gap == pytest.approx(0.1436e-9, rel=1e-3)
    assert p.equilibrium_gap_reduced == pytest.approx(0.26457 - 1.1 ** (-0.6), abs=1e-5)
    assert p.equilibrium_gap_reduced == pytest.approx(-0.67985, abs=1e-5)
    assert p.equilibrium_gap == pytest.approx(-0.3690e-9, rel=1e-3)
    assert p.normal_stiffness == pytest.approx(36.2, rel=1e-3)              # N/m
    assert p.vdw_contact_force == pytest.approx(4 / 3 * p.adhesion_force, rel=1e-12)
    assert p.stiff_time_scale == pytest.approx(3 * math.pi * 1e-3 * A / 36.205, rel=1e-3)


def test_pulloff_and_equilibrium_against_exact_jkr():
    # exact JKR, two equal spheres: approach d~ = 2 s^2 - (4/3) s^(1/2), load 4 (s^3 - s^1.5) F_adh,
    # s = contact radius / b0.  Pull-off (min load) at s = 4^(-1/3); zero load at s = 1.
    s = 4 ** (-1 / 3)
    assert -(2 * s ** 2 - 4 / 3 * s ** 0.5) == pytest.approx(P0.pulloff_gap_reduced, rel=1e-12)
    assert P0.equilibrium_gap_reduced == pytest.approx(-2 / 3, rel=0.025)     # eq 5 fit: -0.680


def test_k_phi_conversion_consistent():
    # Table 1: 9.2e-9 nN m/rad = 9.2e-9 * 1e-9 N m/rad
    assert P0.k_phi == pytest.approx(9.2e-9 * 1e-9, rel=1e-12)
    # ... and it equals the rolling stiffness 2 a^2 k_t of the springs to 0.6 %
    assert P0.k_phi == pytest.approx(2 * A ** 2 * P0.k_t, rel=0.01)


# ---------------------------------------------------------------- parameters
@pytest.mark.parametrize("name", ["radius", "hamaker", "k_t", "k_phi", "young", "z0", "xi_max"])
def test_negative_parameters_rejected(name):
    with pytest.raises(ValueError, match=name):
        ColloidParams(**{name: -1.0})


def test_parameter_validation_and_construction():
    with pytest.raises(KeyError, match="hamaker_constant"):
        ColloidParams.from_dict({"hamaker_constant": 1e-20})
    with pytest.raises(KeyError):
        P0.replace(radus=1e-6)
    with pytest.raises(ValueError, match="retardation"):
        ColloidParams(retardation="casimir")
    with pytest.raises(ValueError, match="poisson"):
        ColloidParams(poisson=0.7)
    with pytest.raises(TypeError):
        ColloidParams(radius="big")
    with pytest.raises(ValueError):
        ColloidParams(radius=float("nan"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        P0.radius = 1.0
    q = dataclasses.replace(P0, radius=1e-6)
    assert q.radius == 1e-6 and q.adhesion_force == pytest.approx(2 * P0.adhesion_force)
    assert ColloidParams.from_dict(P0.to_dict()) == P0
    assert P0.replace(vdw_cutoff=10e-9).vdw_cutoff == 10e-9
    with pytest.raises(ValueError):
        dataclasses.replace(P0, k_t=-1.0)


# ---------------------------------------------------------------- retardation
def test_retardation_branches_as_quoted_and_continuous():
    lam = P0.wavelength
    k = 2 * math.pi / lam
    p = np.array([0.05, 0.3, 0.5, 0.56])
    f, _ = retardation_factor(p / k, P0)
    np.testing.assert_allclose(f, (1 + 3.54 * p) / (1 + 1.77 * p) ** 2, rtol=1e-14)
    p = np.array([0.6, 1.0, 1.2])
    f, _ = retardation_factor(p / k, P0)
    np.testing.assert_allclose(f, 0.98 / p - 0.434 / p ** 2 + 0.0674 / p ** 3, rtol=2e-4)
    # the switch is where the two force branches meet: continuous to round-off
    hs = SK_SWITCH / k
    lo, _ = retardation_factor(hs * (1 - 1e-12), P0)
    hi, _ = retardation_factor(hs * (1 + 1e-12), P0)
    assert abs(lo - hi) < 1e-10
    # at p = 1 (the switch of the published fit) the branches differ by 3.7 %
    f1 = (1 + 3.54) / 2.77 ** 2
    f2 = 0.98 - 0.434 + 0.0674286
    assert (f2 - f1) / f1 == pytest.approx(0.0367, abs=5e-4)
    assert SK_SWITCH == pytest.approx(0.5709, abs=1e-4)


@pytest.mark.parametrize("model", ["none", "schenkel-kitchener", "gregory"])
def test_retardation_factor_properties(model):
    p = P0.replace(retardation=model)
    h = np.linspace(0, 30 * NM, 3001)
    f, df = retardation_factor(h, p)
    assert f[0] == pytest.approx(1.0)
    assert np.all(f <= 1.0 + 1e-15) and np.all(np.diff(f) <= 1e-15)
    assert np.max(np.abs(np.diff(f))) < 2e-3                      # no jumps on a 10 pm grid
    e = 1e-13
    hh = h[1:]
    fd = (retardation_factor(hh + e, p)[0] - retardation_factor(hh - e, p)[0]) / (2 * e)
    np.testing.assert_allclose(df[1:], fd, rtol=1e-5, atol=1e-3)


def test_gregory_form():
    p = P0.replace(retardation="gregory")
    h = np.array([1, 5, 15]) * NM
    np.testing.assert_allclose(retardation_factor(h, p)[0], 1 / (1 + 5.32 * h / 100e-9), rtol=1e-14)


# ---------------------------------------------------------------- van der Waals
@pytest.mark.parametrize("model", ["none", "schenkel-kitchener", "gregory"])
def test_vdw_force_is_minus_energy_gradient(model):
    p = P0.replace(retardation=model)
    h = np.concatenate([np.linspace(0.01, 19.9, 400) * NM,
                        [SK_SWITCH * p.wavelength / (2 * math.pi) * (1 + s) for s in (-1e-3, 1e-3)]])
    e = 1e-13
    fd = -(vdw_energy(h + e, p) - vdw_energy(h - e, p)) / (2 * e)
    F = vdw_force(h, p).force
    np.testing.assert_allclose(fd, F, rtol=2e-6)
    # energy continuous and zero at/after the cutoff
    assert vdw_energy(np.array([p.vdw_cutoff, 25 * NM]), p) == pytest.approx([0, 0], abs=1e-35)
    # stiffness = -dF/dh
    fd_k = -(vdw_force(h + e, p).force - vdw_force(h - e, p).force) / (2 * e)
    np.testing.assert_allclose(vdw_force(h, p).stiffness, fd_k, rtol=1e-5)


@pytest.mark.parametrize("model", ["none", "schenkel-kitchener", "gregory"])
def test_vdw_energy_is_work_of_the_force(model):
    from scipy.integrate import quad
    p = P0.replace(retardation=model)
    hs = SK_SWITCH * p.wavelength / (2 * math.pi)
    for h in (0.0, 0.3 * NM, 5 * NM, 12 * NM, 19 * NM):
        pts = [hs] if h < hs else None
        W = quad(lambda s: float(vdw_force(s, p).force), h, p.vdw_cutoff, points=pts,
                 epsabs=0, epsrel=1e-13, limit=200)[0]
        assert float(vdw_energy(h, p)) == pytest.approx(W, rel=1e-10)


def test_vdw_values_and_cutoff():
    F0 = vdw_force(0.0, P0).force
    assert F0 == pytest.approx(-P0.hamaker * A / (12 * P0.z0 ** 2))
    assert F0 == pytest.approx(-4 / 3 * P0.adhesion_force)
    h = np.array([19.99, 20.0, 20.01]) * NM
    F = vdw_force(h, P0).force
    assert F[0] < 0 and F[1] == 0 and F[2] == 0
    q = P0.replace(vdw_cutoff=40 * NM)
    assert vdw_force(30 * NM, q).force < 0 and vdw_force(30 * NM, P0).force == 0
    # no cutoff: eq 4 everywhere, energy measured from infinity
    from scipy.integrate import quad
    for model in ("none", "schenkel-kitchener", "gregory"):
        u = P0.replace(vdw_cutoff=None, retardation=model)
        assert vdw_force(1e-6, u).force < 0
        h0 = 5 * NM
        g = lambda s: float(vdw_force(s, u).force)  # noqa: E731
        W = sum(quad(g, lo, hi, epsabs=0, epsrel=1e-11, limit=400)[0]
                for lo, hi in ((h0, 1e-7), (1e-7, 1e-5), (1e-5, np.inf)))
        assert float(vdw_energy(h0, u)) == pytest.approx(W, rel=1e-8)
        e = 1e-13
        assert -(vdw_energy(h0 + e, u) - vdw_energy(h0 - e, u)) / (2 * e) == pytest.approx(
            float(vdw_force(h0, u).force), rel=1e-6)
    # no retardation: the bare Derjaguin law
    n = P0.replace(retardation="none")
    assert vdw_force(5 * NM, n).force == pytest.approx(-P0.hamaker * A / (12 * (5 * NM + P0.z0) ** 2))
    assert vdw_force(5 * NM, P0).force > vdw_force(5 * NM, n).force            # retardation weakens


# ---------------------------------------------------------------- JKR
def test_jkr_equilibrium_pulloff_compression():
    p = P0
    F = jkr_force(np.array([p.equilibrium_gap, p.pulloff_gap]), p)
    assert abs(F.force[0]) < 1e-12 * p.adhesion_force
    assert F.stiffness[0] == pytest.approx(p.normal_stiffness, rel=1e-12)
    assert F.stiffness[0] > 0
    assert F.force[1] == pytest.approx(-p.adhesion_force, rel=1e-12)
    assert F.stiffness[1] == pytest.approx(0.0, abs=1e-12)
    h = np.linspace(-2, p.pulloff_gap / NM, 2001) * NM
    Fh = jkr_force(h, p).force
    assert np.all(np.diff(Fh) < 0)                       # monotone: restoring everywhere
    assert np.all(Fh >= -p.adhesion_force * (1 + 1e-12))  # tensile strength is F_adh
    assert np.all(Fh[h < p.equilibrium_gap] > 0)          # compression is repulsive
    assert np.all(Fh[h > p.equilibrium_gap] < 0)          # tension is resisted
    e = 1e-15
    hh = h[:-5]
    fd = -(jkr_force(hh + e, p).force - jkr_force(hh - e, p).force) / (2 * e)
    np.testing.assert_allclose(jkr_force(hh, p).stiffness, fd, rtol=1e-5)
    # JKR at touching (h = 0): fit -0.880 F_adh, exact JKR -8/9
    assert jkr_force(0.0, p).force / p.adhesion_force == pytest.approx(-8 / 9, rel=0.015)


def test_central_force_hysteresis():
    p = P0
    h = np.array([-0.2, 0.0, 0.05, 0.1, 0.14, 0.15, 1.0]) * NM
    app = central_force(h, np.zeros(len(h), bool), p).force
    sep = central_force(h, np.ones(len(h), bool), p).force
    jkr = jkr_force(h, p).force
    vdw = vdw_force(h, p).force
    inside = (h > 0) & (h <= p.pulloff_gap)
    np.testing.assert_allclose(sep[h <= p.pulloff_gap], jkr[h <= p.pulloff_gap])
    np.testing.assert_allclose(app[h <= 0], jkr[h <= 0])           # touching forms a contact
    np.testing.assert_allclose(app[h > 0], vdw[h > 0])
    np.testing.assert_allclose(sep[h > p.pulloff_gap], vdw[h > p.pulloff_gap])  # broken
    assert np.all(np.abs(sep[inside] - app[inside]) > 0.1 * p.adhesion_force)  # two curves
    assert list(in_contact(h, False, p)) == [True, True, False, False, False, False, False]


def test_contact_table_forms_holds_and_breaks():
    p = P0
    seq = [0.1, -0.1, p.equilibrium_gap / NM, 0.1, 0.14, 0.15, 0.1]    # nm
    expect_bonded = [False, True, True, True, True, False, False]
    t = ContactTable()
    forces = []
    for g, eb in zip(seq, expect_bonded):
        x = np.array([[0, 0, 0], [2 * A + g * NM, 0, 0]])
        up = t.update(x, eye(2), [[0, 1]], p)
        t = up.table
        assert bool(t.bonded[0]) is eb, (g, eb)
        forces.append(up.forces[1, 0])
    assert forces[0] == pytest.approx(vdw_force(0.1 * NM, p).force)
    assert forces[3] == pytest.approx(jkr_force(0.1 * NM, p).force)    # separating: bonded
    assert forces[6] == pytest.approx(vdw_force(0.1 * NM, p).force)    # after snap-off
    assert forces[3] != pytest.approx(forces[6], rel=0.1)
    assert abs(forces[2]) < 1e-12 * p.adhesion_force


def test_joined_bonded_law_is_continuous():
    p = P0
    # bonded: one curve from deep compression to pull-off, continuous with bounded slope
    h = np.linspace(-3 * NM, p.pulloff_gap, 200001)
    cf = central_force(h, np.ones_like(h, dtype=bool), p)
    dh = h[1] - h[0]
    assert np.max(np.abs(np.diff(cf.force))) <= 1.01 * np.max(np.abs(cf.stiffness)) * dh
    # the compressive side (h < 0) and the stretched neck (0 < h <= h_po) join at h = 0
    assert central_force(-1e-18, True, p).force == pytest.approx(central_force(1e-18, True, p).force, rel=1e-6)
    # unbonded branch: continuous from contact to the cutoff (across the retardation switch)
    h = np.linspace(1e-12, p.vdw_cutoff * (1 - 1e-9), 200001)
    cf = central_force(h, np.zeros_like(h, dtype=bool), p)
    dh = h[1] - h[0]
    assert np.max(np.abs(np.diff(cf.force))) <= 1.01 * np.max(np.abs(cf.stiffness)) * dh


# ---------------------------------------------------------------- springs: conservation
def random_bonded_cluster(seed, n=5, jitter=0.02):
    """A chain of n bonded spheres, then random rotations and small displacements."""
    rng = np.random.default_rng(seed)
    x = np.zeros((n, 3))
    for k in range(1, n):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        x[k] = x[k - 1] + (2 * A + P0.equilibrium_gap) * d
    R = Rotation.random(n, random_state=seed).as_matrix()
    pairs = np.array([[k, k + 1] for k in range(n - 1)])
    t = ContactTable().update(x, R, pairs, P0).table
    assert t.bonded.all()
    x2 = x + rng.normal(scale=0.05 * NM, size=x.shape)
    R2 = np.einsum("pij,pjk->pik", Rotation.from_rotvec(rng.normal(scale=jitter, size=(n, 3))).as_matrix(), R)
    return x2, R2, pairs, t


def _law_totals(up, law, N):
    """Per-sphere force and torque of one pair law, assembled from the per-pair outputs."""
    i, j = up.pairs[:, 0], up.pairs[:, 1]
    F = np.zeros((N, 3)); T = np.zeros((N, 3))
    if law == "all":
        return up.forces, up.torques
    if law == "central":
        Fj = up.central.force[:, None] * up.normal
        np.add.at(F, j, Fj); np.add.at(F, i, -Fj)
        return F, T
    np.add.at(F, i, up.spring_force_i); np.add.at(F, j, -up.spring_force_i)
    np.add.at(T, i, up.spring_torque_i); np.add.at(T, j, up.spring_torque_j)
    return F, T


@pytest.mark.parametrize("law", ["central", "tangential", "torsion", "all"])
def test_newton_third_law_and_zero_net_torque(law):
    kw = {"central": {}, "tangential": dict(k_phi=0.0), "torsion": dict(k_t=0.0), "all": {}}[law]
    p = P0.replace(**kw)
    for seed in range(4):
        x, R, pairs, t = random_bonded_cluster(seed)
        up = t.update(x, R, pairs, p)
        assert up.table.bonded.all()
        F, T = _law_totals(up, law, len(x))
        assert np.abs(F).max() + np.abs(T).max() > 0
        if law != "torsion":
            assert np.abs(F.sum(axis=0)).max() <= 1e-12 * np.abs(F).max()
        else:
            assert np.abs(F).max() == 0                      # eq 9 is a pure couple
        if law == "central":
            assert np.abs(T).max() == 0
        for origin in (np.zeros(3), np.array([3e-6, -1e-6, 2e-6]), x[2]):
            L = np.cross(x - origin, F).sum(axis=0) + T.sum(axis=0)
            scale = np.abs(np.cross(x - origin, F)).max() + np.abs(T).max()
            assert np.abs(L).max() <= 1e-10 * scale


def test_spring_kernel_conserves_momentum_for_arbitrary_anchors():
    rng = np.random.default_rng(7)
    P = 50
    n = rng.normal(size=(P, 3)); n /= np.linalg.norm(n, axis=1, keepdims=True)
    r = 2 * A * (1 + rng.uniform(-0.01, 0.01, P))
    p_i = n + 0.1 * rng.normal(size=(P, 3)); p_i /= np.linalg.norm(p_i, axis=1, keepdims=True)
    p_j = -n + 0.1 * rng.normal(size=(P, 3)); p_j /= np.linalg.norm(p_j, axis=1, keepdims=True)
    xi_i, xi_j = spring_state(p_i, p_j, n, A)
    F_i, T_i, T_j = spring_forces(p_i, p_j, xi_i, xi_j, n, r, P0)
    x_i = rng.normal(size=(P, 3)) * 1e-6
    x_j = x_i + r[:, None] * n
    L = np.cross(x_i, F_i) + np.cross(x_j, -F_i) + T_i + T_j
    scale = np.abs(np.cross(x_i, F_i)).max() + np.abs(T_i).max()
    assert np.abs(L).max() <= 1e-12 * scale


def test_spring_forces_are_energy_gradients():
    # F = -dU/dx and T = -dU/dtheta for U = k_t(|xi_ij|^2 + |xi_ji|^2) (eqs 7-8, exact form)
    x, R, pairs, t = random_bonded_cluster(3, n=2, jitter=0.05)
    p = P0.replace(xi_max=0.4 * A, k_phi=0.0)       # stay elastic; tangential springs only
    up = t.update(x, R, pairs, p)
    F_c = up.central.force[0] * up.normal[0]
    e = 1e-13
    for k in range(3):
        dx = np.zeros((2, 3)); dx[1, k] = e
        Up = t.update(x + dx, R, pairs, p).spring_energy[0]
        Um = t.update(x - dx, R, pairs, p).spring_energy[0]
        assert -(Up - Um) / (2 * e) == pytest.approx((up.forces[1] - F_c)[k], rel=1e-5, abs=1e-9 * p.k_t * A)
    e = 1e-7
    for k in range(3):
        w = np.zeros(3); w[k] = e
        Rp = R.copy(); Rp[0] = rot(w) @ R[0]
        Rm = R.copy(); Rm[0] = rot(-w) @ R[0]
        dU = t.update(x, Rp, pairs, p).spring_energy[0] - t.update(x, Rm, pairs, p).spring_energy[0]
        assert -dU / (2 * e) == pytest.approx(up.torques[0, k], rel=1e-5, abs=1e-8 * p.k_t * A ** 2)


# ---------------------------------------------------------------- springs: kinematics
def test_rigid_motion_gives_no_spring_force():
    x, t = bonded_pair()
    for seed in range(5):
        Q = Rotation.random(random_state=seed).as_matrix()
        shift = np.random.default_rng(seed).normal(size=3) * 1e-5
        x2 = x @ Q.T + shift
        R2 = np.stack([Q, Q])
        up = t.update(x2, R2, [[0, 1]], P0)
        assert up.table.bonded.all()
        tiny_F = 1e-12 * P0.k_t * A
        assert np.abs(up.spring_force_i).max() < tiny_F
        assert np.abs(up.spring_torque_i).max() < 1e-12 * P0.k_t * A ** 2
        assert np.abs(up.table.xi_i).max() < 1e-12 * A and np.abs(up.table.xi_j).max() < 1e-12 * A
        assert abs(up.table.phi[0]) < 1e-12
        # the central force is unchanged, just rotated
        assert np.abs(up.forces[1] - up.central.force[0] * (x2[1] - x2[0]) / np.linalg.norm(x2[1] - x2[0])).max() < 1e-25


def test_new_bond_with_arbitrary_orientations_is_unstrained():
    rng = np.random.default_rng(5)
    x0 = np.zeros((5, 3))
    for k in range(1, 5):
        d = rng.normal(size=3)
        x0[k] = x0[k - 1] + (2 * A + P0.equilibrium_gap) * d / np.linalg.norm(d)
    R = Rotation.random(5, random_state=4).as_matrix()
    pairs = np.array([[k, k + 1] for k in range(4)])
    t = ContactTable().update(x0, R, pairs, P0).table
    assert t.bonded.all()
    Q = Rotation.random(random_state=9).as_matrix()
    for xx, RR in ((x0, R), (x0 @ Q.T + rng.normal(size=3) * 1e-6, np.einsum("ij,pjk->pik", Q, R))):
        up = t.update(xx, RR, pairs, P0)
        assert np.abs(up.table.xi_i).max() < 1e-12 * A and np.abs(up.table.xi_j).max() < 1e-12 * A
        assert np.abs(up.table.phi).max() < 1e-12


def test_pure_rolling():
    x, t = bonded_pair()
    r = np.linalg.norm(x[1] - x[0])
    th = 0.02
    e = np.array([0.0, 0.0, 1.0])                     # rolling axis, perpendicular to n = e_x
    x2 = x.copy(); x2[1] = r * (rot(th * e) @ np.array([1.0, 0, 0]))
    R2 = np.stack([np.eye(3), rot(2 * th * e)])      # j rolls on i without slip
    up = t.update(x2, R2, [[0, 1]], P0)
    xi_i, xi_j = up.table.xi_i[0], up.table.xi_j[0]
    np.testing.assert_allclose(xi_i, xi_j, atol=1e-12 * A)              # rolling: xi_ij = xi_ji
    assert np.linalg.norm(xi_i) == pytest.approx(A * math.sin(th), rel=1e-3)
    assert np.abs(up.spring_force_i).max() < 1e-10 * P0.k_t * np.linalg.norm(xi_i)  # no sliding force
    np.testing.assert_allclose(up.spring_torque_i[0], -up.spring_torque_j[0], rtol=1e-10)
    Tmag = np.linalg.norm(up.spring_torque_i[0])
    assert Tmag == pytest.approx(2 * A * P0.k_t * np.linalg.norm(xi_i), rel=1e-3)
    n = (x2[1] - x2[0]) / r
    assert abs(np.dot(up.spring_torque_i[0], n)) < 1e-10 * Tmag      # no torsion
    assert abs(up.table.phi[0]) < 1e-12
    # restoring: torque on j opposes its rolling (about +e)
    assert np.dot(up.spring_torque_j[0], e) < 0


def test_pure_sliding():
    x, t = bonded_pair()
    r = np.linalg.norm(x[1] - x[0])
    th = 0.01
    e = np.array([0.0, 0.0, 1.0])
    R2 = np.stack([rot(th * e), rot(th * e)])        # same-sense rotation: surfaces slide
    up = t.update(x, R2, [[0, 1]], P0)
    xi_i, xi_j = up.table.xi_i[0], up.table.xi_j[0]
    np.testing.assert_allclose(xi_i, -xi_j, atol=1e-12 * A)             # sliding: xi_ij = -xi_ji
    d = 2 * A * math.sin(th)                          # relative displacement of the surfaces
    F = up.spring_force_i[0]
    assert np.linalg.norm(F) == pytest.approx(P0.k_t * d, rel=2e-3)     # eq 7: k_t (xi_ij - xi_ji)
    assert F[1] < 0     # i's contact point moved along +y, j's along -y: i is pulled back
    np.testing.assert_allclose(up.spring_torque_i[0], up.spring_torque_j[0], rtol=1e-10)
    n = np.array([1.0, 0, 0])
    np.testing.assert_allclose(up.spring_torque_i[0], 0.5 * r * np.cross(n, F), rtol=1e-10)
    assert abs(up.table.phi[0]) < 1e-12
    assert abs(np.dot(up.spring_torque_i[0], n)) < 1e-10 * np.linalg.norm(up.spring_torque_i[0])


def test_pure_sliding_by_translation():
    x, t = bonded_pair()
    d = 1 * NM
    x2 = x.copy(); x2[1, 1] += d
    up = t.update(x2, eye(2), [[0, 1]], P0)
    np.testing.assert_allclose(up.table.xi_i[0], -up.table.xi_j[0], atol=1e-12 * A)
    F_i = up.spring_force_i[0]
    assert F_i[1] == pytest.approx(P0.k_t * d, rel=2e-3)               # i is pulled after j
    assert abs(up.table.phi[0]) < 1e-12


def test_pure_twisting():
    x, t = bonded_pair()
    th = 0.03
    n = np.array([1.0, 0, 0])
    R2 = np.stack([rot(th * n), np.eye(3)])
    up = t.update(x, R2, [[0, 1]], P0)
    assert np.abs(up.table.xi_i).max() < 1e-15 and np.abs(up.table.xi_j).max() < 1e-15
    assert np.abs(up.spring_force_i).max() == 0
    assert up.table.phi[0] == pytest.approx(-th, rel=1e-10)
    np.testing.assert_allclose(up.spring_torque_i[0], -P0.k_phi * th * n, rtol=1e-10, atol=1e-40)
    np.testing.assert_allclose(up.spring_torque_j[0], P0.k_phi * th * n, rtol=1e-10, atol=1e-40)
    np.testing.assert_allclose(up.forces[0], -up.forces[1], rtol=1e-14)
    # the torsion torque is -dU/dtheta for U = k_phi phi^2 / 2
    e = 1e-7
    Up = t.update(x, np.stack([rot((th + e) * n), np.eye(3)]), [[0, 1]], P0).spring_energy[0]
    Um = t.update(x, np.stack([rot((th - e) * n), np.eye(3)]), [[0, 1]], P0).spring_energy[0]
    assert -(Up - Um) / (2 * e) == pytest.approx(np.dot(up.spring_torque_i[0], n), rel=1e-6)


def test_yield_at_xi_max_is_plastic():
    x, t = bonded_pair()
    e = np.array([0.0, 0.0, 1.0])
    for th in (0.05, 0.09):                          # elastic: a sin(th) < xi_max = 0.1 a
        up = t.update(x, np.stack([rot(th * e), np.eye(3)]), [[0, 1]], P0)
        assert not up.yielded_tangential[0]
    th = 0.15
    up = t.update(x, np.stack([rot(th * e), np.eye(3)]), [[0, 1]], P0)
    assert up.yielded_tangential[0] and up.table.bonded[0]
    assert np.linalg.norm(up.table.xi_i[0]) == pytest.approx(P0.xi_max, rel=1e-12)
    # the torque saturates at its yield value
    T_yield = 2 * A * P0.k_t * P0.xi_max
    assert np.linalg.norm(up.spring_torque_i[0]) == pytest.approx(T_yield, rel=0.01)
    # permanent set: rotating back leaves the anchor displaced by (a sin(th) - xi_max)
    back = up.table.update(x, eye(2), [[0, 1]], P0)
    assert not back.yielded_tangential[0] and back.table.bonded[0]
    assert np.linalg.norm(back.table.xi_i[0]) == pytest.approx(A * math.sin(th) - P0.xi_max, rel=0.02)


def test_yield_at_phi_max_is_plastic():
    x, t = bonded_pair()
    n = np.array([1.0, 0, 0])
    up = t.update(x, np.stack([rot(0.09 * n), np.eye(3)]), [[0, 1]], P0)
    assert not up.yielded_torsion[0]
    th = 0.15
    up = t.update(x, np.stack([rot(th * n), np.eye(3)]), [[0, 1]], P0)
    assert up.yielded_torsion[0] and up.table.bonded[0]
    assert up.table.phi[0] == pytest.approx(-P0.phi_max, rel=1e-12)
    np.testing.assert_allclose(up.spring_torque_i[0], -P0.k_phi * P0.phi_max * n, rtol=1e-10, atol=1e-40)
    back = up.table.update(x, eye(2), [[0, 1]], P0)
    assert back.table.phi[0] == pytest.approx(th - P0.phi_max, rel=1e-10)


# ---------------------------------------------------------------- table mechanics
def test_quaternions_equal_matrices_and_bonds_persist():
    x, R, pairs, t = random_bonded_cluster(11)
    q = Rotation.from_matrix(R).as_quat()           # scipy (x, y, z, w)
    a = t.update(x, R, pairs, P0)
    b = t.update(x, q, pairs, P0)
    np.testing.assert_allclose(a.forces, b.forces, rtol=1e-9, atol=1e-25)
    np.testing.assert_allclose(a.torques, b.torques, rtol=1e-9, atol=1e-30)
    # a bonded pair missing from the neighbour list is still evaluated
    c = t.update(x, R, pairs[:1], P0)
    assert c.table.n_bonds == len(pairs)
    np.testing.assert_allclose(c.forces, a.forces, rtol=1e-12, atol=1e-25)
    assert (t.lookup(pairs[:, ::-1]) >= 0).all() and t.lookup([[0, 4]])[0] == -1
    # the update is pure
    before = t.anchor_i.copy()
    t.update(x, R, pairs, P0)
    np.testing.assert_array_equal(before, t.anchor_i)
    with pytest.raises(ValueError):
        t.update(x, R[:, :2], pairs, P0)
    # neighbour lists straight from cKDTree (a set of tuples) and empty lists are accepted
    near = {(int(b), int(a_)) for a_, b in pairs}          # reversed order, as a set
    np.testing.assert_allclose(t.update(x, R, near, P0).forces, a.forces, rtol=1e-12, atol=1e-25)
    empty = ContactTable().update(x, R, [], P0)
    assert len(empty.table) == 0 and np.abs(empty.forces).max() == 0
    with pytest.raises(IndexError):
        t.update(x, R, [[0, 99]], P0)


def test_stiffness_reports_and_time_step():
    x, t = bonded_pair()
    up = t.update(x, eye(2), [[0, 1]], P0)
    assert up.central.stiffness[0] == pytest.approx(P0.normal_stiffness, rel=1e-9)
    assert up.tangential_stiffness[0] == pytest.approx(P0.k_t, rel=1e-3)
    assert up.rolling_stiffness[0] == pytest.approx(2 * A ** 2 * P0.k_t)
    assert up.torsional_stiffness[0] == P0.k_phi
    # the reported sliding stiffness matches a finite-difference of the spring force
    d = 1e-12
    x2 = x.copy(); x2[1, 1] += d
    Fy = t.update(x2, eye(2), [[0, 1]], P0).spring_force_i[0, 1]
    assert Fy / d == pytest.approx(up.tangential_stiffness[0], rel=1e-6)
    zeta = 3 * math.pi * 1e-3 * A
    assert stable_time_step(P0, zeta) == pytest.approx(zeta / P0.normal_stiffness)
    assert stable_time_step(P0, zeta) == pytest.approx(P0.stiff_time_scale)
    np.testing.assert_allclose(stable_time_step(P0, [1.0, 2.0], stiffness=[4.0, 4.0]), [0.25, 0.5])
    with pytest.raises(ValueError):
        stable_time_step(P0, -1.0)


def test_torsion_angle_known_angles_sign_and_frame_invariance():
    """torsion_angle: the signed angle about n from e_i to e_j after projecting both on the plane
    normal to n (components along n must not matter); swapping e_i, e_j flips the sign; a rotation
    of the whole frame leaves it unchanged."""
    theta = np.array([0.0, 0.3, -1.2, 2.9, -3.0])
    m = len(theta)
    n = np.tile([0.0, 0.0, 1.0], (m, 1))
    e_i = np.tile([1.0, 0.0, 0.0], (m, 1)) + np.c_[np.zeros((m, 2)), np.linspace(-2, 2, m)]
    e_j = np.c_[2.0 * np.cos(theta), 2.0 * np.sin(theta), np.linspace(3, -1, m)]
    ang, ei, ej = torsion_angle(e_i, e_j, n)
    assert np.allclose(ang, theta, atol=1e-14)
    assert np.allclose(np.linalg.norm(ei, axis=1), 1.0) and np.allclose(ej[:, 2], 0.0)
    back, _, _ = torsion_angle(e_j, e_i, n)
    assert np.allclose(back, -theta, atol=1e-14)
    R = Rotation.from_rotvec([0.4, -1.1, 0.7]).as_matrix()
    rot, _, _ = torsion_angle(e_i @ R.T, e_j @ R.T, n @ R.T)
    assert np.allclose(rot, theta, atol=1e-12)
