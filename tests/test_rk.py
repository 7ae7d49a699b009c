"""Embedded Runge-Kutta on the rotation group (engines.dynamics.rk), the cached rigid-body SD
(engines.hydrodynamics.bodies) and the event scan of an encounter step (EncounterMonitor.scan)."""
from __future__ import annotations

from dataclasses import dataclass, field

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

from engines.dynamics import RigidStepper, StepControl, integrate, move_rigid
from engines.dynamics.rk import BS3, DP5, dexpinv, positions_at
from engines.encounter import END_REASONS, EncounterMonitor, EncounterSetup, StartPlacement, StopCriteria
from engines.flows import SimpleShear
from engines.hydrodynamics import HydroModel, mobility_solve
from engines.hydrodynamics.bodies import RigidBodyHydro, kabsch_rotations
from engines.hydrodynamics.resistance import OverlapError


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


# ----------------------------------------------------------------------------- dexp^-1
def test_dexpinv_is_the_rotation_vector_rate():
    """For Q(t) = exp([theta(t)]x) along a known curve, dexpinv(theta, omega) = d theta/dt with
    [omega]x = dQ/dt Q^T (spatial angular velocity), at small and large |theta| (up to ~3)."""
    def theta(t):
        return np.array([0.3 + 1.2 * t, -0.5 * t ** 2, 0.8 * np.sin(t)])

    def dtheta(t):
        return np.array([1.2, -t, 0.8 * np.cos(t)])

    for t in (1e-6, 0.2, 1.0, 1.7):
        h = 1e-6
        Q = expm(_skew(theta(t)))
        dQ = (expm(_skew(theta(t + h))) - expm(_skew(theta(t - h)))) / (2 * h)
        W = dQ @ Q.T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        got = dexpinv(theta(t)[None], w[None])[0]
        np.testing.assert_allclose(got, dtheta(t), atol=1e-7)


def test_dexpinv_small_angle_branch_is_continuous():
    w = np.array([[0.3, -1.0, 0.7]])
    d = np.array([0.6, 0.0, 0.8])
    a = dexpinv((0.99999e-4 * d)[None], w)
    b = dexpinv((1.00001e-4 * d)[None], w)
    np.testing.assert_allclose(a, b, atol=1e-9)


# ----------------------------------------------------------------------------- a toy rigid system
@dataclass(frozen=True)
class _Vel:
    U: np.ndarray
    Om: np.ndarray
    centres: np.ndarray
    min_gap: float = np.inf
    sphere_forces: np.ndarray = None
    sphere_torques: None = None


@dataclass(frozen=True)
class _Toy:
    """One rigid body (two points) with U = A X (linear: exact solution expm(A t) X0) and an
    orientation-dependent angular velocity Omega = w0 + c (Q e_z) x e_x (a smooth nonlinear ODE on
    SO(3)); radius 1, rate 1."""

    control: StepControl = field(default_factory=StepControl)
    radius: float = 1.0
    implicit: bool = False
    A: np.ndarray = field(default_factory=lambda: np.array([[0.0, 0.4, 0.0], [-0.4, 0.0, 0.0], [0.0, 0.1, 0.0]]))

    @property
    def dt_max(self):
        return self.control.max_step(1.0)

    def velocities(self, x, dt=0.0):
        c = x.mean(axis=0)
        axis = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
        Om = np.array([0.5, 0.0, 0.2]) + 0.7 * np.cross(axis, [1.0, 0.0, 0.0])
        return _Vel((self.A @ c)[None], Om[None], c[None])

    def move(self, x, start, U, Om, dt):
        return move_rigid(x, np.zeros(2, int), start.centres, U, Om, dt)

    def lever(self, x, start):
        return np.array([2.0])

    def admissible(self, x, start, trial):
        return True


X0 = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]) + np.array([1.0, 0.5, 0.0])


def _fixed(scheme, h, T=2.0):
    toy = _Toy(StepControl(scheme=scheme, dt=h, tol=1e6, max_strain_step=h))
    return integrate(toy, X0, T)


@pytest.mark.parametrize("scheme,order", [("rk3", 3), ("rk5", 5)])
def test_rk_converges_at_its_order_on_the_rotation_group(scheme, order):
    """Fixed steps (tol huge, dt_max = h): the global error of the translation (exact: expm(A t))
    and of the orientation (against a fine run) falls like h^order."""
    ref = _fixed(scheme, 1e-3).state
    errs = []
    for h in (0.1, 0.05):
        run = _fixed(scheme, h)
        errs.append(np.abs(run.state - ref).max())
    rate = np.log2(errs[0] / errs[1])
    assert order - 0.6 < rate < order + 0.8, (errs, rate)
    # translation against the exact solution
    toy = _Toy()
    c_exact = expm(toy.A * 2.0) @ X0.mean(axis=0)
    np.testing.assert_allclose(_fixed(scheme, 0.02).state.mean(axis=0), c_exact, atol=1e-6)


def test_rigid_motion_is_exact_and_fsal_saves_an_evaluation():
    """Steps are exact rigid motions (the body's two points stay 2 apart), and an accepted rk5 step
    without rejection costs 6 evaluations (7 stages, the first reused), rk3 3 (4 stages)."""
    for scheme, per_step in (("rk5", 6), ("rk3", 3)):
        run = _fixed(scheme, 0.1, T=1.0)
        assert abs(np.linalg.norm(run.state[1] - run.state[0]) - 2.0) < 1e-12
        assert run.evaluations == 1 + per_step * run.steps


def test_adaptive_rk_meets_its_tolerance():
    """The adaptive pair's global error is of the order of its tolerance (10 steps' worth at most)."""
    ref = _fixed("rk5", 1e-3).state
    for tol in (1e-5, 1e-7):
        run = integrate(_Toy(StepControl(scheme="rk5", tol=tol)), X0, 2.0)
        assert np.abs(run.state - ref).max() < 10 * tol * run.steps


@pytest.mark.parametrize("scheme,local_order", [("rk3", 4), ("rk5", 5)])
def test_dense_output_order(scheme, local_order):
    """Dense output inside one step against a fine integration: the error falls like h^4 (rk3's
    cubic Hermite, third order) and h^5 (rk5's continuous extension, fourth order)."""
    from engines.dynamics import advance
    errs = []
    for h in (0.4, 0.2, 0.1):
        toy = _Toy(StepControl(scheme=scheme, dt=h, tol=1e6, max_strain_step=h))
        step = advance(toy, X0, h)
        fine = integrate(_Toy(StepControl(scheme="rk5", dt=h / 200, tol=1e6, max_strain_step=h / 200)),
                         X0, 0.37 * h).state
        errs.append(np.abs(positions_at(step, toy, X0, 0.37 * h) - fine).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > local_order - 0.6), (errs, rates)
    if scheme == "rk5":   # the continuous extension, not the end points' Hermite cubic (30 x larger here)
        from engines.dynamics.rk import Dense
        herm = Dense(*(getattr(step.dense, k) for k in ("h", "dX", "th", "U0", "K0", "U1", "K1")))
        herm_step = dataclasses.replace(step, dense=herm)
        herm_err = np.abs(positions_at(herm_step, toy, X0, 0.37 * h) - fine).max()
        assert errs[-1] < 0.2 * herm_err, (errs[-1], herm_err)


def test_dp5_continuous_extension_ends_at_the_step_and_matches_scipy():
    """b_i(1) = b_i (the interpolant ends at the step's state), b_i(0) = 0, and the coefficients are
    scipy's RK45 ones (the same Dormand-Prince tableau)."""
    P = np.array(DP5.dense)
    np.testing.assert_allclose(P.sum(axis=1), DP5.b, atol=1e-15)
    rk45 = pytest.importorskip("scipy.integrate._ivp.rk").RK45
    np.testing.assert_allclose(P, rk45.P, rtol=1e-15, atol=1e-15)


def test_tableaux_are_consistent():
    for t in (BS3, DP5):
        assert abs(sum(t.b) - 1) < 1e-14 and abs(sum(t.b_low) - 1) < 1e-14
        assert np.allclose(t.a[-1], t.b[:-1])       # FSAL: the last stage is the new state


def test_rk_refused_for_implicit_systems():
    with pytest.raises(ValueError, match="flexible"):
        StepControl(scheme="rk5").resolved(implicit=True)
    assert StepControl().resolved(implicit=True) == "heun"
    assert StepControl().resolved(implicit=False) in ("rk3", "rk5")


# ----------------------------------------------------------------------------- rigid-body SD
def _two_bodies(rng, n1, n2, gap):
    def blob(n):
        x = [np.zeros(3)]
        while len(x) < n:
            d = rng.normal(size=3)
            cand = x[rng.integers(len(x))] + 2.0 * d / np.linalg.norm(d)
            if all(np.linalg.norm(cand - y) >= 2.0 - 1e-12 for y in x):
                x.append(cand)
        x = np.array(x)
        return x - x.mean(axis=0)
    a, b = blob(n1), blob(n2)
    ra = np.linalg.norm(a, axis=1).max() + 1
    rb = np.linalg.norm(b, axis=1).max() + 1
    b = b + np.array([0.3, 0.2, ra + rb + 5.0])
    # move b down until the smallest gap is `gap`
    d = np.linalg.norm(a[:, None] - b[None], axis=-1).min() - 2.0
    b = b - np.array([0.0, 0.0, d - gap])
    while np.linalg.norm(a[:, None] - b[None], axis=-1).min() - 2.0 < gap * 0.999:
        b = b + np.array([0.0, 0.0, 0.01 * gap])
    return np.vstack([a, b]), np.r_[np.zeros(n1, int), np.ones(n2, int)]


@pytest.mark.parametrize("n1,n2,gap", [(1, 1, 0.5), (2, 1, 0.05), (5, 4, 1.0), (6, 6, 0.01), (7, 3, 4.0)])
def test_rigid_body_hydro_equals_mobility_solve(n1, n2, gap):
    """Same body velocities as mobility_solve (the reference path) for rotated, displaced bodies."""
    rng = np.random.default_rng(n1 * 10 + n2)
    x, body = _two_bodies(rng, n1, n2, gap)
    hyd = RigidBodyHydro(x, body, HydroModel())
    flow = SimpleShear(1.0)
    # a rigid motion of the whole configuration: the intra-body data must rotate with it
    Q = expm(_skew(rng.normal(size=3)))
    y = x @ Q.T + rng.normal(size=3)
    F = rng.normal(size=y.shape)
    assert hyd.matches(y)
    sol = hyd.solve(y, flow.strain_rate, F)
    ref = mobility_solve(y, 1.0, 1.0, flow=flow, forces=F, bodies=body)
    U = ref.body_velocities - flow.velocity(ref.body_centres)
    Om = ref.body_angular_velocities - flow.angular_velocity
    scale = max(np.abs(U).max(), np.abs(Om).max())
    np.testing.assert_allclose(sol.U, U, atol=1e-8 * scale)
    np.testing.assert_allclose(sol.Om, Om, atol=1e-8 * scale)


def test_rigid_body_hydro_refuses_overlap_and_detects_a_changed_body():
    rng = np.random.default_rng(3)
    x, body = _two_bodies(rng, 3, 3, 0.2)
    hyd = RigidBodyHydro(x, body, HydroModel())
    bad = x.copy()
    bad[3:] -= np.array([0.0, 0.0, 0.3])           # 0.1 a overlap between the bodies
    with pytest.raises(OverlapError, match="overlap"):
        hyd.solve(bad, SimpleShear(1.0).strain_rate, np.zeros_like(x))
    bent = x.copy()
    bent[0] += 0.01                                 # body 0 is no longer the same shape
    assert not hyd.matches(bent)


def test_kabsch_recovers_rotations():
    rng = np.random.default_rng(5)
    ref = rng.normal(size=(8, 3))
    inv = np.r_[np.zeros(4, int), np.ones(4, int)]
    ref -= np.vstack([ref[:4].mean(0)] * 4 + [ref[4:].mean(0)] * 4)
    Qs = [expm(_skew(rng.normal(size=3) * 2)) for _ in range(2)]
    cur = np.vstack([ref[:4] @ Qs[0].T, ref[4:] @ Qs[1].T])
    Q = kabsch_rotations(ref, cur, inv, 2)
    for b in range(2):
        np.testing.assert_allclose(Q[b], Qs[b], atol=1e-12)


def test_rigid_stepper_uses_the_cached_solver_and_agrees():
    """A RigidStepper's velocities (cached body solver) equal mobility_solve's at level FTS."""
    rng = np.random.default_rng(11)
    x, body = _two_bodies(rng, 4, 4, 0.3)
    a, mu = 1e-6, 1e-3
    st = RigidStepper(a, mu, SimpleShear(10.0), body, None, HydroModel(), StepControl())
    v = st.velocities(x * a)
    ref = mobility_solve(x * a, a, mu, flow=SimpleShear(10.0), bodies=body)
    assert "rigid" in st._cache
    np.testing.assert_allclose(v.U, ref.body_velocities, atol=1e-8 * np.abs(ref.body_velocities).max())
    np.testing.assert_allclose(v.Om, ref.body_angular_velocities, atol=1e-8 * np.abs(ref.body_angular_velocities).max())


# ----------------------------------------------------------------------------- event scan
def _monitor(contact=0.25, miss=2.0):
    setup = EncounterSetup(StartPlacement(x0=0.0, y0=0.5, upstream=5.0),
                           StopCriteria(contact_gap=contact, miss_factor=miss, max_strain=1e6))
    return EncounterMonitor(setup, r_sum=1.0, radius=1.0, shear_rate=1.0)


def test_scan_locates_contact_inside_a_step():
    mon = _monitor()
    pose = lambda tau: (np.array([0.0, 0.5, -1.0]), 1.0 - tau)   # noqa: E731  gap 1 - tau
    tau = mon.scan(pose, 0.0, 1.0)
    assert tau is not None and 0.75 <= tau <= 0.75 + 1e-8
    assert pose(tau)[1] <= 0.25


def test_scan_locates_the_miss_plane_and_nothing_when_no_event():
    mon = _monitor()
    pose = lambda tau: (np.array([0.0, 0.5, 3.0 * tau]), 5.0)     # noqa: E731  z crosses 2 at 2/3
    tau = mon.scan(pose, 0.0, 1.0)
    assert abs(tau - 2.0 / 3.0) < 1e-8 and pose(tau)[0][2] > 2.0
    mon = _monitor()
    assert mon.scan(lambda tau: (np.array([0.0, 0.5, -3.0]), 5.0), 0.0, 1.0) is None


def test_scan_refines_an_interior_minimum_gap_and_max_y():
    """A grazing pass inside one step: the min gap between samples is found (golden section)."""
    mon = _monitor()
    pose = lambda tau: (np.array([0.0, 0.5 + tau, -1.0]), 0.5 + (tau - 0.37) ** 2)   # noqa: E731
    assert mon.scan(pose, 0.0, 1.0) is None
    assert abs(mon.min_gap - 0.5) < 1e-10
    assert abs(mon.max_y - 1.5) < 1e-12


def test_kabsch_of_a_collinear_body_is_canonical_and_smooth():
    """A rod's rotation about its own axis is not fixed by its centres: the returned rotation maps
    the axis correctly and changes by round-off only when the centres change by round-off."""
    rng = np.random.default_rng(8)
    ref = np.array([[0.0, 0.0, -2.0], [0.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    Qtrue = expm(_skew(rng.normal(size=3)))
    cur = ref @ Qtrue.T
    inv = np.zeros(3, int)
    Q = kabsch_rotations(ref, cur, inv, 1)[0]
    np.testing.assert_allclose(ref @ Q.T, cur, atol=1e-12)
    Q2 = kabsch_rotations(ref, cur + 1e-15 * rng.normal(size=cur.shape), inv, 1)[0]
    assert np.abs(Q2 - Q).max() < 1e-12
    one = kabsch_rotations(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1, int), 1)[0]
    np.testing.assert_array_equal(one, np.eye(3))


def test_scan_catches_a_contact_dip_between_samples():
    """The gap dips below the threshold between two samples and comes back: that is contact."""
    mon = _monitor(contact=0.25)
    pose = lambda tau: (np.array([0.0, 0.5, -1.0]), 0.2 + 40.0 * (tau - 0.3) ** 2)   # noqa: E731  min 0.2 at 0.3
    tau = mon.scan(pose, 0.0, 1.0)                    # samples at 0.25, 0.5, ... all above 0.25
    assert tau is not None and pose(tau)[1] <= 0.25 and tau < 0.3
    assert abs(pose(tau)[1] - 0.25) < 1e-6


def test_receding_j_is_a_miss_at_the_receding_plane_and_can_be_switched_off():
    """j drifting back upstream past -(upstream + recede_factor) R is 'missed' (end 'receded'), found
    inside a step by scan and at a step boundary by update; recede_factor=None keeps it running."""
    mon = _monitor()                         # upstream 5, R = 1, recede_factor 1: plane at z = -6
    pose = lambda tau: (np.array([0.0, -0.01, -5.5 - tau]), 30.0)   # noqa: E731  crosses -6 at tau 0.5
    tau = mon.scan(pose, 0.0, 1.0)
    assert tau is not None and abs(tau - 0.5) < 1e-8
    assert mon.update(tau, np.zeros(3), pose(tau)[0], 30.0) == "missed" and mon.end == "receded"
    assert _monitor().update(0.0, np.zeros(3), np.array([0.0, 0.0, -5.9]), 30.0) is None
    setup = EncounterSetup(StartPlacement(x0=0.0, y0=0.5, upstream=5.0),
                           StopCriteria(contact_gap=0.25, recede_factor=None, max_strain=1e6))
    off = EncounterMonitor(setup, r_sum=1.0, radius=1.0, shear_rate=1.0)
    assert off.scan(pose, 0.0, 1.0) is None
    assert off.update(1.0, np.zeros(3), np.array([0.0, 0.0, -60.0]), 30.0) is None
    with pytest.raises(ValueError, match="recede_factor"):
        StopCriteria(recede_factor=-1.0)


def test_end_reasons_name_every_criterion():
    mon = _monitor()
    assert mon.update(0.0, np.zeros(3), np.array([0.0, 0.5, -1.0]), 0.1) == "aggregated" and mon.end == "contact"
    mon = _monitor()
    assert mon.update(0.0, np.zeros(3), np.array([0.0, 0.5, 2.5]), 1.0) == "missed" and mon.end == "passed"
    mon = _monitor()
    assert mon.update(2e6, np.zeros(3), np.array([0.0, 0.5, -1.0]), 1.0) == "undetermined"
    assert mon.end == "strain limit" and set(END_REASONS) >= {"contact", "passed", "receded", "strain limit"}


def test_scan_finds_the_smallest_of_two_local_minima_in_one_step():
    """The smallest gap between aggregates is a minimum over sphere pairs: two local minima in one
    step.  4 samples put the golden section on the wrong one (0.6 instead of 0.5); the default
    StopCriteria.scan_samples = 8 finds the right one."""
    pose = lambda tau: (np.array([0.0, 0.5, -1.0]),                          # noqa: E731
                        min(0.6 + 30.0 * (tau - 0.3) ** 2, 0.5 + 300.0 * (tau - 0.62) ** 2))
    mon = _monitor(contact=0.01)
    assert mon.setup.stop.scan_samples == 8
    assert mon.scan(pose, 0.0, 1.0) is None and abs(mon.min_gap - 0.5) < 1e-9
    few = _monitor(contact=0.01)
    few.scan(pose, 0.0, 1.0, samples=4)
    assert abs(few.min_gap - 0.6) < 1e-9
    with pytest.raises(ValueError, match="scan_samples"):
        StopCriteria(scan_samples=1)


def test_tolerance_loosens_with_the_gap_as_documented():
    """tol_eff / tol = min(max_loosen, max(1, g / (gap_scale a))): 1 near contact, linear in between,
    capped far away (defaults x10 beyond 5 a); max_loosen = 1 keeps it fixed; a gap that is not
    finite (one body) does not loosen."""
    from engines.dynamics.rk import loosening
    a = 1e-6
    c = StepControl()
    assert (c.gap_scale, c.max_loosen) == (0.5, 10.0)
    assert loosening(c, 0.01 * a, a) == 1.0 and loosening(c, 0.5 * a, a) == 1.0
    assert loosening(c, 2.0 * a, a) == pytest.approx(4.0)
    assert loosening(c, 5.0 * a, a) == pytest.approx(10.0) and loosening(c, 50 * a, a) == 10.0
    assert loosening(StepControl(max_loosen=1.0), 50 * a, a) == 1.0
    assert loosening(c, np.inf, a) == 1.0
    with pytest.raises(ValueError, match="max_loosen must be >= 1"):
        StepControl(max_loosen=0.5)


def test_update_and_scan_evaluate_one_list_of_stop_events():
    """The monitor's events are the pose criteria of END_REASONS, in order of precedence; after a
    step j exactly on the miss plane has not passed (strict), inside a step the scan counts it."""
    mon = _monitor()
    assert tuple(ev.end for ev in mon.events) == END_REASONS[:4]
    on_plane = np.array([0.0, 0.5, 2.0])                      # miss plane at z = miss_factor R = 2
    assert mon.update(0.0, np.zeros(3), on_plane, 5.0) is None
    assert _monitor().scan(lambda tau: (on_plane, 5.0), 0.0, 1.0) is not None
    assert _monitor().update(0.0, np.zeros(3), on_plane + [0.0, 0.0, 1e-12], 5.0) == "missed"
    # the strain limit: gamma t >= limit after a step, its root inside a step
    setup = EncounterSetup(StartPlacement(x0=0.0, y0=0.5, upstream=5.0), StopCriteria(max_strain=3.0))
    lim = EncounterMonitor(setup, r_sum=1.0, radius=1.0, shear_rate=2.0)
    far = lambda tau: (np.array([0.0, 0.5, -1.0]), 5.0)       # noqa: E731
    tau = lim.scan(far, 1.0, 1.0)
    assert tau is not None and abs(1.0 + tau - 1.5) < 1e-8
    assert lim.update(1.5, np.zeros(3), far(0)[0], 5.0) == "undetermined" and lim.end == "strain limit"


def test_body_solver_kinds_follow_the_model():
    """solver_kind / body_solver: the one factory of the stepper's body solvers."""
    from engines.hydrodynamics.solve import GeneralBodySD
    from engines.hydrodynamics.solvers import body_solver, solver_kind
    from engines.hydrodynamics.body_far import BodyFarField
    assert solver_kind(HydroModel(), 5, 2) == "rigid"
    assert solver_kind(HydroModel(level="FT"), 5, 2) == "general"
    assert solver_kind(HydroModel(lubrication=False), 5, 2) == "general"
    assert solver_kind(HydroModel(), 2, 1) == "general"           # a doublet alone
    assert solver_kind(HydroModel(), 2, 2) == "rigid"             # two monomers: the closed form
    m = HydroModel(body_far_gap=8.0)
    assert solver_kind(m, 5, 2, gap=9.0) == "far" and solver_kind(m, 5, 2, gap=7.0) == "rigid"
    assert solver_kind(m, 5, 1, gap=np.inf) == "rigid"
    x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 12.0], [2.0, 0.0, 12.0]])
    body = np.array([4, 4, 9, 9])
    assert isinstance(body_solver(x, body, HydroModel()), RigidBodyHydro)
    assert isinstance(body_solver(x, body, HydroModel(level="FT")), GeneralBodySD)
    assert isinstance(body_solver(x, body, m, gap=9.0), BodyFarField)


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
@pytest.mark.parametrize("lub", [True, False])
def test_general_body_solver_gives_mobility_solves_numbers(level, lub):
    """GeneralBodySD.solve is mobility_solve's rigid-body path, bit for bit (a = mu = 1)."""
    from engines.hydrodynamics.solve import GeneralBodySD
    rng = np.random.default_rng(5)
    x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.8, 0.0], [0.5, 0.4, 2.2], [2.6, 0.9, 2.0]])
    body = np.array([3, 3, 3, 1, 1])
    F = rng.normal(size=(5, 3))
    flow = SimpleShear(2.0)
    model = HydroModel(level=level, lubrication=lub)
    ref = mobility_solve(x, 1.0, 1.0, flow=flow, forces=F, bodies=body, model=model)
    sol = GeneralBodySD(x, body, model).solve(x, flow.strain_rate, F)
    assert np.array_equal(sol.U + flow.velocity(sol.centres), ref.body_velocities)
    assert np.array_equal(sol.Om + flow.angular_velocity, ref.body_angular_velocities)
    assert np.array_equal(sol.centres, ref.body_centres) and sol.residual == ref.residual
