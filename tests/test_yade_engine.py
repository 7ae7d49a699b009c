"""The YADE engines on the hard cases (overlapping starts, near contact, stiff bonds, long runs): each
ends in a pass, never a hang or NaN.

Real YADE scenes (plain /usr/bin/python3 + import yade), several per process.
"""
import dataclasses
import os

import numpy as np
import pytest

from engines.aggregates import AggregateError, builtin_aggregate, resolve_aggregate
from engines.config import RunConfig
from engines.dynamics import RigidStepper, StepControl
from engines.encounter import EncounterSetup, StartPlacement, StopCriteria
from engines.flows import Quiescent, SimpleShear
from engines.hydrodynamics import HydroModel, mobility_solve, two_sphere

yade_scene = pytest.importorskip("engines.yade.scene", reason="the yade package is installed by `make setup`")
from engines.yade import engine as yade_engine  # noqa: E402
from engines.yade import runs as yade_runs  # noqa: E402
from yade import O  # noqa: E402

CFG = RunConfig()
A = CFG.radius
MU = CFG.viscosity
GAMMA = CFG.shear_rate


def test_near_contact_closing_speed_matches_exact_mobility():
    """Hard case 1: constant force pushes two spheres to gap 1e-6 a; closing speed = G(s) F/(3 pi mu a)."""
    F = 1e-13  # N, attractive (pair law < 0)
    x0 = np.array([[0, 0, 0], [0, 0, 2.2]]) * A
    scene = yade_scene.build_rigid_scene([x0[:1], x0[1:]], A)

    class ConstantAttraction:          # a pair law: force(h) (N, > 0 repulsive) within reach (m)
        reach = 10 * A

        def force(self, h):
            return np.full(h.shape, -F)

    stepper = RigidStepper(A, MU, Quiescent(), scene.body_of_sphere, ConstantAttraction(), HydroModel(),
                           StepControl(dt=1e-4, tol=1e-4, gap_fraction=0.5))
    engine = yade_engine.StokesianEngine(scene, stepper)
    yade_engine.install_engine(engine)
    target = 1e-6 * A
    for _ in range(20000):
        O.step()
        x = scene.positions()
        gap = np.linalg.norm(x[1] - x[0]) - 2 * A
        if gap <= target:
            break
    assert 0 < gap <= target and gap > 0.2 * target
    v = stepper.velocities(x)
    d = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    closing = -(v.U[1] - v.U[0]) @ d
    s = np.linalg.norm(x[1] - x[0]) / A
    sc = two_sphere.resistance_scalars(np.array([s]))
    G = 1.0 / (sc.XA11[0] - sc.XA12[0])
    assert abs(G / (2 * (s - 2)) - 1) < 0.01  # G ~ 2 xi near contact
    np.testing.assert_allclose(closing, G * F / (3 * np.pi * MU * A), rtol=1e-3)
    assert np.isfinite(O.forces.f(scene.sphere_ids[0])[2])


@pytest.mark.slow
@pytest.mark.parametrize("agg,euler_steps,strain", [
    ("doublet", 2000, 3.0),                                                  # make test
    pytest.param("doublet", 10000, 10.0, marks=pytest.mark.long),          # make check-long
    pytest.param("rod:12", 10000, 10.0, marks=pytest.mark.long)])
def test_stiff_bonds_flexible_fixed_and_adaptive(agg, euler_steps, strain):
    """Hard case 2: a bonded doublet (and, make check-long, a 12-rod) in shear: euler_steps steps
    at the paper's dt = 1e-7 s, then ``strain`` adaptive; bonds stay at equilibrium, none breaks."""
    ag = builtin_aggregate(agg, A)
    from scipy.spatial.transform import Rotation
    ag = dataclasses.replace(ag, centres=Rotation.from_rotvec([0, -np.pi / 2 + 0.3, 0]).apply(ag.centres))
    h_eq = CFG.colloids.equilibrium_gap
    adaptive_strain = strain
    for control, strain in ((StepControl(scheme="euler", dt=1e-7), euler_steps * 1e-7 * GAMMA),
                            (StepControl(scheme="heun", dt=1e-4, tol=1e-4), adaptive_strain)):
        cfg = dataclasses.replace(CFG, control=control)  # FTS: near-contact strain coupling matters
        run = yade_runs.run_shear_single(ag, cfg, strain, mode="flexible")
        t = run.table
        for k in ("omega_x", "bond_min_m", "bond_max_m"):
            assert np.all(np.isfinite(t[k])), k
        eq = 2 * A + h_eq
        assert np.all(np.abs(t["bond_min_m"] - eq) < 0.01 * eq)
        assert np.all(np.abs(t["bond_max_m"] - eq) < 0.01 * eq)
        assert np.all(t["n_bonds"] == ag.n - 1)  # no bond breaks
        if control.scheme == "euler":
            assert run.steps >= euler_steps
        else:
            assert t["t_s"].iloc[-1] * GAMMA > 0.99 * adaptive_strain


@pytest.mark.slow
def test_rigid_rod_jeffery_period_does_not_drift():
    """Hard case 3a: a rigid 12-rod tumbles for 3 Jeffery periods; period drift < 0.5 %."""
    from scipy.spatial.transform import Rotation
    ag = builtin_aggregate("rod:12", A)
    ag = dataclasses.replace(ag, centres=Rotation.from_rotvec([0, -np.pi / 2, 0]).apply(ag.centres))
    cfg = dataclasses.replace(CFG, control=StepControl(dt=1e-3, tol=1e-4, max_strain_step=1.0))
    run = yade_runs.run_shear_single(ag, cfg, strain=170.0)
    t, nz = run.table["t_s"].to_numpy(), run.table["n1_z"].to_numpy()
    # flips: n1 (sign kept continuous) crosses the flow axis direction; use zero crossings of n1_z
    zc = t[1:][np.sign(nz[1:]) != np.sign(nz[:-1])]
    assert len(zc) >= 6, f"only {len(zc)} crossings"
    periods = zc[2:] - zc[:-2]  # a full orbit spans two crossings of n1_z = 0
    drift = abs(periods[-1] - periods[0]) / periods[0]
    assert drift < 5e-3, (periods, drift)


@pytest.mark.parametrize("mode,scheme", [("rigid", "heun"), ("rigid", "rk5"), ("flexible", "auto")])
def test_yade_moves_bodies_as_the_pure_driver(mode, scheme):
    """The adapter adds no physics: 25 YADE steps of the engine (NewtonIntegrator moving DOF-blocked
    clumps or spheres) and 25 steps of the pure driver (the system's own move) give the same
    sphere centres (to 1e-10 a: round-off of the quaternion vs matrix rotation) and the same steps
    (heun: to 1e-9; rk5: to 1e-6, its steps are set by error ratios ~1e-6 at the strain-step cap,
    whose round-off enters the PI controller's power law).

    Rigid: a monomer passing a tumbling doublet with every inter-body gap well inside the
    lubrication cutoff (0.3-0.8 a), so that no pair crosses the cutoff, where the mobilities jump
    and a round-off difference in the positions could change a step.  Flexible: a bonded rod of 3
    tumbling in the shear plane.  The tolerance is pinned at 1e-4 a (the default when the round-off
    bound was set; at the rk default 3e-5 the 25 steps are shorter and the quaternion-vs-matrix
    round-off reaches 1.3e-10 a on one coordinate)."""
    from scipy.spatial.transform import Rotation
    from engines.dynamics import FlexibleState, FlexibleStepper, integrate
    from engines.colloids import UnbondedLaw
    n_steps = 25
    tilt = Rotation.from_rotvec([0.0, -1.2, 0.3])         # off the vorticity axis x: the bodies turn
    if mode == "rigid":
        xi = tilt.apply(builtin_aggregate("doublet", A).centres)
        d = tilt.apply([1.0, 0.0, 0.0])
        n = np.cross(d, [0.0, 0.0, 1.0])
        xj = 2.35 * A * (n / np.linalg.norm(n))[None] * np.sign(n[1])     # gaps 0.55 a to both spheres
        scene = yade_scene.build_rigid_scene([xi, xj], A)
        system = RigidStepper(A, MU, SimpleShear(GAMMA), scene.body_of_sphere, UnbondedLaw(CFG.colloids),
                              HydroModel(), dataclasses.replace(CFG.control, scheme=scheme, tol=1e-4))
        state0 = np.vstack([xi, xj])
    else:
        x0 = tilt.apply(builtin_aggregate("rod:3", A).centres) * (2 * A + CFG.colloids.equilibrium_gap) / (2 * A)
        scene = yade_scene.build_free_scene(x0, A)
        system = FlexibleStepper(CFG.colloids, SimpleShear(GAMMA), HydroModel(), CFG.control)
        state0 = FlexibleState(x0, np.tile(np.eye(3), (3, 1, 1)))
    engine = yade_engine.StokesianEngine(scene, system)
    yade_engine.install_engine(engine)
    dts = []
    for _ in range(n_steps):
        O.step()
        dts.append(engine.last.dt)
    pure_dts = []
    run = integrate(system, state0, t_end=np.inf, max_steps=n_steps,
                    callback=lambda t, state, step: pure_dts.append(step.dt))
    x_pure = run.state if mode == "rigid" else run.state.x
    np.testing.assert_allclose(dts, pure_dts, rtol=1e-6 if scheme == "rk5" else 1e-9)
    np.testing.assert_allclose(scene.positions(), x_pure, rtol=0, atol=1e-10 * A)
    assert abs(O.time - run.t) <= 1e-12 * run.t


def test_free_sphere_spins_at_half_shear_rate_in_yade():
    """Hard case 3b: a free sphere spins at gamma/2 to 1e-9."""
    run = yade_runs.run_shear_single(builtin_aggregate("monomer", A), CFG, strain=2.0)
    np.testing.assert_allclose(run.table["omega_x"], GAMMA / 2, rtol=1e-9)
    np.testing.assert_allclose(run.table["omega_y"], 0, atol=1e-9 * GAMMA)
    assert np.isfinite(O.bodies[0].state.pos[0])


def test_crowded_aggregate_solve_is_accurate():
    """Hard case 4: 40 spheres, many near contacts: residual reported and tiny; LU agrees."""
    rng = np.random.default_rng(5)
    x = [np.zeros(3)]
    while len(x) < 40:
        base = x[rng.integers(len(x))]
        v = rng.normal(size=3)
        c = base + (2 + 10 ** rng.uniform(-6, -2)) * v / np.linalg.norm(v)
        if np.min(np.linalg.norm(np.array(x) - c, axis=1)) >= 2 + 1e-7:
            x.append(c)
    x = np.array(x) * A
    F = rng.normal(size=(40, 3)) * 1e-13
    r = mobility_solve(x, A, MU, flow=SimpleShear(GAMMA), forces=F)
    assert r.n_lubricated_pairs > 60
    assert r.residual < 1e-10
    from engines.hydrodynamics import grand_resistance
    import scipy.linalg as sla
    gr = grand_resistance(x / A, HydroModel())
    R = gr.matrix
    n = 40
    b = np.hstack([F / (MU * A * A), np.zeros((n, 3))]).ravel() + R[:6 * n, 6 * n:] @ np.tile(
        __import__("engines.hydrodynamics.basis", fromlist=["to_5"]).to_5(SimpleShear(GAMMA).strain_rate), n)
    y = sla.lu_solve(sla.lu_factor(R[:6 * n, :6 * n]), b).reshape(n, 6)
    U_lu = (y[:, :3] + SimpleShear(GAMMA).velocity(x / A)) * A
    np.testing.assert_allclose(r.velocities, U_lu, rtol=1e-7, atol=1e-9 * np.abs(U_lu).max())


def test_encounter_near_stagnation_line_terminates():
    """Hard case 5: y0 = 1e-3 (R_i + R_j), next to the stagnation line, is decided within its strain limit.

    The start (x0, y0) = (0.25, 0.001) lies inside the monomer pair's capture cross-section
    (alpha = 0.28 ~ r_c^3: r_c ~ 0.65 > 0.25), so the slow approach must end in contact, before
    the strain limit, with the contact gap reached and nothing non-finite on the way.
    """
    setup = EncounterSetup(StartPlacement(x0=0.25, y0=1e-3), StopCriteria(max_strain=300.0))
    run = yade_runs.run_encounter(builtin_aggregate("monomer", A), builtin_aggregate("monomer", A), setup, CFG)
    o = run.outcome
    assert o.outcome == "aggregated"
    assert o.strain_end < 300.0
    assert 0 < o.min_gap_m <= setup.stop.contact_gap


def test_encounter_outcome_insensitive_to_contact_threshold():
    """The contact threshold (2 nm) does not decide the outcome: 1 nm and 5 nm agree."""
    outs = []
    for cg in (1e-9, 2e-9, 5e-9):
        setup = EncounterSetup(StartPlacement(x0=0.25, y0=0.5), StopCriteria(contact_gap=cg))
        outs.append(yade_runs.run_encounter(builtin_aggregate("monomer", A), builtin_aggregate("monomer", A),
                                            setup, CFG).outcome)
    assert {o.outcome for o in outs} == {"aggregated"}
    t = [o.t_end_s for o in outs]
    assert max(t) - min(t) < 0.01 * max(t)


@pytest.mark.parametrize("scheme", ["rk5", "rk3"])
def test_encounter_ends_at_its_event_not_at_a_step_boundary(scheme):
    """rk schemes locate the stop event inside the step (dense output): an aggregated encounter ends
    with the gap at the contact threshold, a missed one with j on the miss plane (to 1e-6)."""
    cfg = dataclasses.replace(CFG, control=dataclasses.replace(CFG.control, scheme=scheme))
    m = builtin_aggregate("monomer", A)
    hit = EncounterSetup(StartPlacement(x0=0.25, y0=0.5))
    run = yade_runs.run_encounter(m, m, hit, cfg, trajectory=True)
    assert run.outcome.outcome == "aggregated"
    gap_end = run.trajectory["min_gap_m"].to_numpy()[-1]
    assert abs(gap_end - hit.stop.contact_gap) <= 1e-6 * hit.stop.contact_gap
    miss = EncounterSetup(StartPlacement(x0=0.6, y0=0.9))
    run = yade_runs.run_encounter(m, m, miss, cfg, trajectory=True)
    assert run.outcome.outcome == "missed"
    plane = miss.stop.miss_factor * (run.r_out_i + run.r_out_j)
    z_end = run.trajectory["z_m"].to_numpy()[-1]
    assert 0 <= z_end - plane <= 1e-6 * plane
    # with heun the outcome is decided at the step boundary: it overshoots the plane
    heun = dataclasses.replace(CFG, control=dataclasses.replace(CFG.control, scheme="heun"))
    run = yade_runs.run_encounter(m, m, miss, heun, trajectory=True)
    assert run.trajectory["z_m"].to_numpy()[-1] - plane > 1e-4 * plane


def test_several_scenes_in_one_process():
    for y0 in (0.3, 0.9):
        run = yade_runs.run_encounter(builtin_aggregate("monomer", A), builtin_aggregate("monomer", A),
                                      EncounterSetup(StartPlacement(x0=0.25, y0=y0)), CFG)
        assert run.outcome.outcome in ("aggregated", "missed")
        assert len(O.bodies) == 2


def test_bad_input_gives_clear_errors(tmp_path):
    """Hard case 6: overlapping spheres, NaN in a file, a negative radius."""
    p = tmp_path / "overlap.csv"
    p.write_text("x,y,z,radius\n0,0,0,5e-7\n9e-7,0,0,5e-7\n")
    with pytest.raises(AggregateError, match="overlap"):
        resolve_aggregate(str(p), A)
    p = tmp_path / "nan.csv"
    p.write_text("x,y,z,radius\n0,0,0,5e-7\nnan,0,0,5e-7\n")
    with pytest.raises(AggregateError, match="NaN"):
        resolve_aggregate(str(p), A)
    from engines.colloids import ColloidParams
    with pytest.raises(ValueError, match="radius"):
        ColloidParams(radius=-5e-7)
    import sys
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "yade_scripts"))
    import encounter
    assert encounter.main(["--i", str(tmp_path / "overlap.csv")]) == 2       # one line, exit status 2


def _main_namespace():
    import __main__
    return {k: v for k, v in vars(__main__).items() if k != "__builtins__"}


@pytest.mark.parametrize("run", ["encounter", "shear"])
def test_runs_leave_the_callers_namespace_alone(run):
    """A run leaves __main__ alone (YADE's PyRunner once copied run_encounter's locals (out, steps, ...) into it)."""
    import __main__
    precious = {"out": "precious", "c": "caller's c", "steps": "caller's steps", "engine": "mine", "rows": [1]}
    added = [k for k in precious if k not in vars(__main__)]
    saved = {k: vars(__main__)[k] for k in precious if k in vars(__main__)}
    vars(__main__).update(precious)
    try:
        before = _main_namespace()
        m = builtin_aggregate("monomer", A)
        if run == "encounter":
            setup = EncounterSetup(StartPlacement(x0=0.25, y0=0.5), StopCriteria(max_steps=3))
            yade_runs.run_encounter(m, m, setup, CFG, trajectory=True)
        else:
            yade_runs.run_shear_single(builtin_aggregate("rod:3", A), CFG, strain=0.05, max_steps=3)
        after = _main_namespace()
        assert after.keys() == before.keys(), sorted(after.keys() ^ before.keys())
        assert all(after[k] is before[k] for k in before), [k for k in before if after[k] is not before[k]]
    finally:
        for k in added:
            vars(__main__).pop(k, None)
        vars(__main__).update(saved)


def test_overlapping_start_is_refused_before_any_step():
    """Upstream 0.5 puts two monomers into each other: refused before any step (not 'aggregated' at step 0)."""
    from engines.encounter import StartError
    m = builtin_aggregate("monomer", A)
    O.reset()
    with pytest.raises(StartError, match="start in contact or overlapping"):
        yade_runs.run_encounter(m, m, EncounterSetup(StartPlacement(x0=0.1, y0=0.1, upstream=0.5)), CFG)
    assert len(O.bodies) == 0                   # refused before the scene was built
    # a gap below the contact gap is contact too: x0 = y0 = 0, centres 2a + 1 nm apart
    r_sum = 2 * A
    up = (2 * A + 1e-9) / r_sum
    with pytest.raises(StartError):
        yade_runs.run_encounter(m, m, EncounterSetup(StartPlacement(x0=0.0, y0=0.0, upstream=up)), CFG)


def test_engine_failure_keeps_its_own_exception():
    """An exception inside the engine reaches the caller as itself, not as YADE's 'PyRunner error.'."""
    scene = yade_scene.build_rigid_scene([np.zeros((1, 3))], A)

    class Failing:
        uses_orientations = False
        control = StepControl()

        def observe(self, x, R, last):
            raise ZeroDivisionError("the system failed")

    yade_engine.install_engine(yade_engine.StokesianEngine(scene, Failing()))
    with pytest.raises(ZeroDivisionError, match="the system failed"):
        yade_engine.step()
