"""Body-level far field (engines.hydrodynamics.body_far): exact limits, convergence to full SD,
the switch in the rigid stepper."""
import dataclasses

import numpy as np
import pytest

from engines.aggregates import builtin_aggregate
from engines.aggregates.montecarlo import instant_sticking
from engines.dynamics import StepControl
from engines.dynamics.rigid import RigidStepper
from engines.flows import SimpleShear
from engines.hydrodynamics.bodies import RigidBodyHydro
from engines.hydrodynamics.body_far import BodyFarField
from engines.hydrodynamics.resistance import HydroModel

MODEL = HydroModel()
E = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [0.0, 0.5, 0.0]])    # u = y e_z


def _ballistic(n, seed):
    rng = np.random.default_rng(seed)
    mono = agg = builtin_aggregate("monomer", 1.0)
    for _ in range(n - 1):
        agg = instant_sticking(agg, mono, rng)
    return agg.centres - agg.centres.mean(axis=0)


def _pair(ni, nj, dist):
    d = np.array([0.1, 0.3, -1.0]) / np.linalg.norm([0.1, 0.3, -1.0])
    x = np.vstack([_ballistic(ni, 1), _ballistic(nj, 2) + dist * d])
    return x, np.r_[np.zeros(ni, int), np.ones(nj, int)]


def test_one_body_alone_is_exactly_the_full_rigid_solve():
    x = _ballistic(6, 3)
    f = np.random.default_rng(0).normal(size=x.shape)
    body = np.zeros(len(x), int)
    a, b = BodyFarField(x, body, MODEL).solve(x, E, f), RigidBodyHydro(x, body, MODEL).solve(x, E, f)
    np.testing.assert_allclose(a.U, b.U, atol=1e-9 * np.abs(b.U).max())
    np.testing.assert_allclose(a.Om, b.Om, atol=1e-9 * np.abs(b.Om).max())


@pytest.mark.parametrize("gap", [8.0, 15.0])
def test_two_monomers_beyond_the_lubrication_range_are_exactly_far_field_sd(gap):
    x = np.array([[0.0, 0.0, 0.0], [0.3, 0.5, 1.0]])
    x[1] *= (2.0 + gap) / np.linalg.norm(x[1])
    f = np.array([[0.1, -0.2, 0.3], [-0.1, 0.05, -0.3]])
    a, b = BodyFarField(x, [0, 1], MODEL).solve(x, E, f), RigidBodyHydro(x, [0, 1], MODEL).solve(x, E, f)
    np.testing.assert_allclose(a.U, b.U, atol=1e-12)
    np.testing.assert_allclose(a.Om, b.Om, atol=1e-12)


def test_aggregates_converge_to_full_sd_like_the_dropped_multipoles():
    """10-10 aggregates: the relative-velocity error falls at least like d^-2.5 (the first dropped
    moments give d^-3), and is 1e-3 of the relative velocity at five outer diameters."""
    errs = []
    for dist in (20.0, 40.0, 80.0):
        x, body = _pair(10, 10, dist)
        z = np.zeros_like(x)
        a, b = BodyFarField(x, body, MODEL).solve(x, E, z), RigidBodyHydro(x, body, MODEL).solve(x, E, z)
        errs.append(np.linalg.norm((a.U[1] - a.U[0]) - (b.U[1] - b.U[0])) / (0.5 * dist))
    slopes = -np.diff(np.log(errs)) / np.log(2.0)
    assert np.all(slopes > 2.5), (errs, slopes)
    assert errs[0] < 1e-3


def test_the_stepper_switches_at_body_far_gap_and_rebuilds_on_a_new_shape():
    a, mu = 1e-6, 1e-3
    x, body = _pair(4, 3, 25.0)
    base = RigidStepper(a, mu, SimpleShear(1.0), body, None, MODEL, StepControl())
    near = RigidStepper(a, mu, SimpleShear(1.0), body, None, dataclasses.replace(MODEL, body_far_gap=40.0),
                        StepControl())
    far = RigidStepper(a, mu, SimpleShear(1.0), body, None, dataclasses.replace(MODEL, body_far_gap=7.0),
                       StepControl())
    v0, v_near, v_far = base.velocities(x * a), near.velocities(x * a), far.velocities(x * a)
    assert "far" in far._cache and "far" not in near._cache
    np.testing.assert_array_equal(v_near.U, v0.U)
    assert 0 < np.abs(v_far.U - v0.U).max() < 1e-2 * np.abs(v0.U).max()
    x2, _ = _pair(4, 3, 30.0)
    x2[:4] = x2[:4] @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).T * 1.01   # not rigid
    old = far._cache["far"]
    far.velocities(x2 * a)                                   # a new shape: rebuilt, not refused
    assert far._cache["far"] is not old


def test_body_far_gap_below_the_lubrication_cutoff_is_refused():
    with pytest.raises(ValueError, match="body_far_gap"):
        HydroModel(body_far_gap=3.0)
    with pytest.raises(ValueError, match="body_far_gap"):
        HydroModel(body_far_gap=float("nan"))
