"""Rigid-body dynamics in shear (pure kernels, no YADE): free sphere, Jeffery orbit of a doublet,
step control and refusal of impossible steps."""
import numpy as np
import pytest

from engines.dynamics import RigidStepper, StepControl, StepError, advance, integrate, move_rigid, rotvec_matrix
from engines.flows import SimpleShear
from engines.hydrodynamics import HydroModel, two_sphere

A, MU, GAMMA = 5e-7, 1e-3, 10.0


def jeffery_bretherton_B(s: float) -> float:
    """Bretherton constant of a rigid doublet (centre distance s a) from the exact two-sphere resistance.

    Torque- and force-free doublet along p in the paper's shear: project the exact 22x22
    pair resistance (two_sphere.pair_resistance) onto rigid motions, solve for Omega and
    read B from  p_dot = Omega_inf x p + B (E p - (p.E.p) p)  (Jeffery 1922, Bretherton 1962).
    """
    flow = SimpleShear(1.0)
    E, Om_inf = flow.strain_rate, flow.angular_velocity
    p = np.array([0.0, 0.0, 1.0])  # along the flow: E p is normal to p there
    Rp = two_sphere.pair_resistance(np.array([s]), p[None])[0]
    Rff, Rfe = Rp[:12, :12], Rp[:12, 12:]
    r = np.array([-0.5 * s * p, 0.5 * s * p])
    J = np.zeros((12, 6))
    for i in range(2):
        J[6 * i:6 * i + 3, :3] = np.eye(3)
        X = np.array([[0, -r[i, 2], r[i, 1]], [r[i, 2], 0, -r[i, 0]], [-r[i, 1], r[i, 0], 0]])
        J[6 * i:6 * i + 3, 3:] = -X
        J[6 * i + 3:6 * i + 6, 3:] = np.eye(3)
    Vp = np.zeros(12)
    Vp[0:3], Vp[6:9] = E @ r[0], E @ r[1]
    e5 = np.tile(two_sphere_basis_to5(E), 2)
    W = np.linalg.solve(J.T @ Rff @ J, J.T @ (Rff @ Vp + Rfe @ e5))
    Om = W[3:] + Om_inf
    pdot = np.cross(Om, p) - np.cross(Om_inf, p)
    q = E @ p - (p @ E @ p) * p
    return float(pdot @ q / (q @ q))


def two_sphere_basis_to5(E):
    from engines.hydrodynamics.basis import to_5
    return to_5(E)


def stepper(body, tol=1e-6, hydro=None):
    return RigidStepper(A, MU, SimpleShear(GAMMA), np.asarray(body), None,
                        hydro or HydroModel(), StepControl(dt=1e-3, tol=tol, max_strain_step=0.05))


def test_free_sphere_spins_at_half_shear_rate():
    st = stepper([0])
    v = st.velocities(np.array([[0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(v.Om[0], [GAMMA / 2, 0, 0], rtol=0, atol=1e-9 * GAMMA / 2)
    run = integrate(st, np.array([[0.0, 3e-7, 0.0]]), t_end=2.0)
    # it is carried by the flow at u = gamma y e_z
    np.testing.assert_allclose(run.state[0], [0, 3e-7, GAMMA * 3e-7 * run.t], rtol=1e-9)


def test_doublet_jeffery_period():
    hyd = HydroModel()
    s = 2.0 + hyd.rigid_min_gap
    B = jeffery_bretherton_B(s)
    assert 0.3 < B < 0.9
    re = np.sqrt((1 + B) / (1 - B))
    T_exact = 2 * np.pi / GAMMA * (re + 1 / re)
    x0 = np.array([[0, 0, -0.5 * s], [0, 0, 0.5 * s]]) * A
    st = stepper([0, 0], tol=1e-5, hydro=hyd)
    angles, times = [], []

    def cb(t, x, res):
        p = x[1] - x[0]
        angles.append(np.arctan2(p[1], p[2]))
        times.append(t)
        return t > 1.2 * T_exact

    integrate(st, x0, t_end=2 * T_exact, callback=cb)
    phi = np.unwrap(np.array(angles))
    times = np.array(times)
    # orientation angle decreases (rotation about +x takes z to -y... sign-agnostic): half period = pi turn
    k = np.argmax(np.abs(phi) >= np.pi)
    t_half = np.interp(np.pi, np.abs(phi[k - 1:k + 1]), times[k - 1:k + 1])
    assert abs(2 * t_half - T_exact) / T_exact < 1e-3


def test_move_rigid_matches_rotation_exactly():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(1, 3))
    R = rotvec_matrix(w)[0]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    x = rng.normal(size=(4, 3))
    c = x.mean(axis=0, keepdims=True)
    y = move_rigid(x, np.zeros(4, int), c, np.zeros((1, 3)), w, 1.0)
    np.testing.assert_allclose(y - c, (x - c) @ R.T, atol=1e-14)


def test_step_below_dt_min_is_refused():
    st = RigidStepper(A, MU, SimpleShear(GAMMA), np.array([0, 1]), None, HydroModel(),
                      StepControl(dt=1e-3, tol=1e-30, dt_min=1e-6))
    x = np.array([[0, 0, 0], [0, 2.5, 0.5]]) * A
    with pytest.raises(StepError, match="dt_min"):
        advance(st, x, st.control.dt)


@pytest.mark.parametrize("bad", [dict(tol=-1), dict(dt=0.0), dict(scheme="rk9"), dict(gap_fraction=1.5)])
def test_step_control_validation(bad):
    with pytest.raises(ValueError):
        StepControl(**bad)


def _bonded_doublet():
    from engines.colloids import ColloidParams
    p = ColloidParams()
    s = 2.0 + p.equilibrium_gap / p.radius            # touching at the JKR equilibrium (a slight overlap)
    return p, s, np.array([[0.0, 0.0, -0.5 * s], [0.0, 0.0, 0.5 * s]]) * p.radius


def test_flexible_doublet_without_yade_keeps_its_bond_and_lags_the_rigid_one_elastically():
    """The flexible system through the pure driver (no YADE): a JKR-bonded doublet in shear.

    * The normal bond (k_n = 36 N/m) is stiff against the flow's forces, so the centre distance
      stays at 2a + h_eq (within 2.5 % of the 0.37 nm equilibrium overlap h_eq, as documented
      for the engine) and the bond holds.
    * The tangential springs (k_t = 1.85e-5 N/m) are soft: against the rigid doublet of the same
      geometry (RigidStepper, same fixed steps, same times) the bonded pair lags by an elastic
      angle below the compliance scale 6 pi mu gamma a / k_t (5e-3 rad), and the lag is linear in
      1/k_t (springs 4x softer: 4x the lag), i.e. the flexible doublet tends to the rigid one as
      the springs stiffen.
    """
    import dataclasses
    from engines.dynamics import FlexibleState, FlexibleStepper
    p, s, x0 = _bonded_doublet()
    a, t_end = p.radius, 0.05
    ctl = StepControl(scheme="euler", dt=2e-4)
    rigid = integrate(RigidStepper(a, p.viscosity, SimpleShear(GAMMA), np.array([0, 0]), None, HydroModel(), ctl),
                      x0, t_end=t_end).state
    d_rigid = (rigid[1] - rigid[0]) / np.linalg.norm(rigid[1] - rigid[0])
    assert np.arccos(d_rigid[2]) > 0.1                    # the doublet turned
    lag = {}
    for soft in (1.0, 4.0):
        q = dataclasses.replace(p, k_t=p.k_t / soft, k_phi=p.k_phi / soft)
        run = integrate(FlexibleStepper(q, SimpleShear(GAMMA), HydroModel(), ctl),
                        FlexibleState(x0, np.tile(np.eye(3), (2, 1, 1))), t_end=t_end)
        x = run.state.x
        assert run.state.table.n_bonds == 1 and run.t == pytest.approx(t_end)
        assert abs(np.linalg.norm(x[1] - x[0]) - s * a) < 0.025 * abs(p.equilibrium_gap)
        d = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
        lag[soft] = np.arccos(np.clip(d @ d_rigid, -1.0, 1.0))
    assert 0 < lag[1.0] < 6 * np.pi * p.viscosity * GAMMA * a / p.k_t
    assert 3.5 < lag[4.0] / lag[1.0] < 4.5
