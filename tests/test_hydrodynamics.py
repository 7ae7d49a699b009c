"""System-level Stokesian Dynamics checks of engines.hydrodynamics.mobility_solve.

Analytic limits (Stokes drag, free sphere in shear), the exact two-sphere
solution (N = 2 must reproduce R2B_exact), matrix properties, frame
invariance, rigid-body projection and the Jeffery orbit of a doublet.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from engines.flows import LinearFlow, PureExtension, SimpleShear
from engines.hydrodynamics import HydroModel, OverlapError, grand_resistance, mobility_solve
from engines.hydrodynamics import two_sphere
from engines.hydrodynamics.levels import global_indices

MU = 1e-3
A = 5e-7
GAMMA = 10.0


def random_cluster(n, rng, gap=0.05):
    """Random non-overlapping cluster (units of a) grown by random sequential addition."""
    x = [np.zeros(3)]
    while len(x) < n:
        base = x[rng.integers(len(x))]
        v = rng.normal(size=3)
        cand = base + (2 + gap * rng.uniform(0.2, 2.0)) * v / np.linalg.norm(v)
        if np.min(np.linalg.norm(np.array(x) - cand, axis=1)) > 2 + 0.2 * gap:
            x.append(cand)
    return np.array(x)


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_single_sphere_stokes_drag(level):
    F = np.array([[1e-12, -2e-12, 3e-12]])
    T = np.array([[2e-19, 1e-19, -1e-19]]) if level != "F" else None
    r = mobility_solve(np.array([[1e-6, 2e-6, -3e-6]]), A, MU, forces=F, torques=T, level=level)
    np.testing.assert_allclose(r.velocities, F / (6 * np.pi * MU * A), rtol=1e-12)
    if level != "F":
        np.testing.assert_allclose(r.angular_velocities, T / (8 * np.pi * MU * A ** 3), rtol=1e-12)


def test_single_sphere_in_shear():
    flow = SimpleShear(GAMMA)
    c = np.array([[0.3e-6, 1.7e-6, -0.4e-6]])
    r = mobility_solve(c, A, MU, flow=flow)
    np.testing.assert_allclose(r.velocities[0], flow.velocity(c[0]), rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(r.angular_velocities[0], [GAMMA / 2, 0, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.stresslets[0], 20 / 3 * np.pi * MU * A ** 3 * flow.strain_rate,
                               rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize("s", [2.0 + 1e-6, 2.01, 2.5, 3.5, 6.0])
def test_two_spheres_equal_exact_resistance(s):
    """For N = 2, M_inf^-1 + (R2B_exact - R2B_inf) must be R2B_exact (DBB eq 2.17)."""
    rng = np.random.default_rng(1)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    x = np.array([np.zeros(3), s * d])
    model = HydroModel(lubrication_cutoff=10.0)
    R = grand_resistance(x, model).matrix
    exact = two_sphere.pair_resistance(np.array([s]), d[None, :])[0]
    gi = global_indices(2, "FTS")
    loc = np.r_[0:6, 12:17, 6:12, 17:22]  # 22-layout positions of sphere 1's then sphere 2's unknowns
    R_pair = R[np.ix_(gi.ravel(), gi.ravel())]
    np.testing.assert_allclose(R_pair, exact[np.ix_(loc, loc)], rtol=1e-9, atol=1e-9 * np.abs(exact).max())


def test_resistance_symmetric_positive_definite():
    rng = np.random.default_rng(2)
    for level in ("F", "FT", "FTS"):
        x = random_cluster(12, rng, gap=0.01)
        R = grand_resistance(x, HydroModel(level=level)).matrix
        np.testing.assert_allclose(R, R.T, rtol=0, atol=1e-10 * np.abs(R).max())
        assert np.linalg.eigvalsh(R).min() > 0


def test_lubrication_newton_third_law():
    """Equal and opposite velocities along the line of centres give equal and opposite forces."""
    x = np.array([[0.0, 0.0, 0.0], [2.01, 0.3, -0.2]])
    R = grand_resistance(x, HydroModel(level="FT")).matrix
    d = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    for u in (d, np.cross(d, [0, 0, 1.0])):
        V = np.concatenate([u, np.zeros(3), -u, np.zeros(3)])
        f = R @ V
        np.testing.assert_allclose(f[0:3], -f[6:9], atol=1e-9 * np.abs(f).max())


def test_frame_invariance():
    rng = np.random.default_rng(3)
    x = random_cluster(8, rng) * A
    F = rng.normal(size=(8, 3)) * 1e-13
    T = rng.normal(size=(8, 3)) * 1e-20
    flow = SimpleShear(GAMMA)
    r0 = mobility_solve(x, A, MU, flow=flow, forces=F, torques=T)
    Q = Rotation.random(random_state=4).as_matrix()
    flow_r = LinearFlow(Q @ flow.gradient @ Q.T)
    r1 = mobility_solve(x @ Q.T, A, MU, flow=flow_r, forces=F @ Q.T, torques=T @ Q.T)
    np.testing.assert_allclose(r1.velocities, r0.velocities @ Q.T, rtol=1e-8, atol=1e-8 * np.abs(r0.velocities).max())
    np.testing.assert_allclose(r1.angular_velocities, r0.angular_velocities @ Q.T, rtol=1e-8, atol=1e-8 * GAMMA)
    np.testing.assert_allclose(r1.stresslets, Q @ r0.stresslets @ Q.T, rtol=1e-8,
                               atol=1e-8 * np.abs(r0.stresslets).max())


def test_extension_pair_separates_slower_than_fluid():
    """Force-free spheres on the stretching axis: relative velocity (1 - A(s)) E.r, 0 < A < 1."""
    rate = 1.0
    flow = PureExtension(rate, axis=2)
    for s in (2.05, 2.5, 4.0):
        x = np.array([[0, 0, -s / 2], [0, 0, s / 2]]) * A
        r = mobility_solve(x, A, MU, flow=flow)
        rel = r.velocities[1, 2] - r.velocities[0, 2]
        fluid = rate * s * A
        assert 0 < rel < fluid
        A_s = 1 - rel / fluid
        assert 0 < A_s < 1


def test_rigid_body_translation_of_doublet_matches_free_spheres_moving_together():
    """A rigid doublet pushed along its axis equals two free spheres each carrying half the force."""
    x = np.array([[0, 0, 0], [0, 0, 2.3]]) * A
    F = np.array([[0, 0, 1e-12], [0, 0, 1e-12]])
    free = mobility_solve(x, A, MU, forces=F, level="FTS")
    rig = mobility_solve(x, A, MU, forces=F, bodies=[0, 0], level="FTS")
    np.testing.assert_allclose(rig.body_velocities[0], free.velocities.mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(rig.velocities, free.velocities, rtol=1e-9)


def test_overlap_is_refused():
    x = np.array([[0, 0, 0], [0, 0, 1.98]]) * A
    with pytest.raises(OverlapError, match="overlap"):
        mobility_solve(x, A, MU)
    # within tolerance: accepted and reported as regularised
    x = np.array([[0, 0, 0], [0, 0, 1.995]]) * A
    r = mobility_solve(x, A, MU)
    assert r.n_regularised == 1 and r.min_gap < 0


@pytest.mark.parametrize("bad", [dict(radius=-1.0), dict(viscosity=0.0)])
def test_bad_parameters(bad):
    kw = dict(radius=A, viscosity=MU)
    kw.update(bad)
    with pytest.raises(ValueError):
        mobility_solve(np.zeros((1, 3)), **kw)


def test_nan_positions_refused():
    with pytest.raises(ValueError, match="NaN"):
        mobility_solve(np.array([[0, 0, np.nan]]), A, MU)


def test_level_table():
    """levels.py, the one table of F, FT, FTS: unknown names refused with the valid ones named;
    3/6/11 unknowns per sphere; pair_local consistent with global_indices for n = 2."""
    from engines.hydrodynamics import farfield, levels
    from engines.hydrodynamics.lubrication import pair_correction_blocks

    for bad in ("X", "fts", "", None, 3):
        with pytest.raises(ValueError, match=r"level must be one of \('F', 'FT', 'FTS'\)"):
            levels.level(bad)
    with pytest.raises(ValueError, match=r"level must be one of \('F', 'FT', 'FTS'\), got 'FTSx'"):
        HydroModel(level="FTSx")
    assert {n: (lv.unknowns, lv.ft_unknowns) for n, lv in levels.LEVELS.items()} == {
        "F": (3, 3), "FT": (6, 6), "FTS": (11, 6)}
    fts = levels.LEVELS["FTS"]
    for a in (0, 1):  # at FTS the N = 2 global layout is the 22 x 22 two-sphere layout itself
        np.testing.assert_array_equal(fts.pair_local[a], global_indices(2, "FTS")[a])
    families = {}
    for name, lv in levels.LEVELS.items():
        assert levels.level(name) is lv and lv.name == name
        assert lv.has_rotation == (lv.ft_unknowns == 6) and lv.has_stresslet == (lv.unknowns == 11)
        gi = global_indices(2, name)
        assert gi.shape == (2, lv.unknowns) and sorted(gi.ravel()) == list(range(2 * lv.unknowns))
        assert farfield.pair_mobility(3.0, name).shape == (1, 2 * lv.unknowns, 2 * lv.unknowns)
        for a in (0, 1):
            # a lower level keeps each sphere's leading unknowns (U, then Omega) ...
            np.testing.assert_array_equal(lv.pair_local[a], fts.pair_local[a][:lv.unknowns])
            # ... and pair_sel maps its N = 2 global layout into the 22 x 22 layout
            np.testing.assert_array_equal(lv.pair_sel[gi[a]], lv.pair_local[a])
        # the pair corrections of a level live on its unknowns only
        bl = pair_correction_blocks(np.array([2.1]), np.array([[0.3, -0.4, 0.866]]), name)[0]
        out = np.setdiff1d(np.arange(22), np.concatenate(lv.pair_local))
        assert np.all(bl[out] == 0.0) and np.all(bl[:, out] == 0.0)
        families[name] = {n[:2] for n, m in zip(two_sphere.SCALAR_NAMES, lv.scalar_mask) if m}
    assert families["F"] == {"XA", "YA"}
    assert families["FT"] == {"XA", "YA", "YB", "XC", "YC"}
    assert families["FTS"] == {n[:2] for n in two_sphere.SCALAR_NAMES}


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
@pytest.mark.parametrize("s", [2.0 + 1e-7, 2.001, 2.3, 3.9, 4.1, 7.0, 20.0])
def test_two_sphere_fast_path_equals_general_assembly(level, s):
    """grand_resistance's N = 2 path (no inversion) equals M_inf^-1 + direct pair corrections."""
    from engines.hydrodynamics import farfield
    from engines.hydrodynamics.lubrication import pair_correction_blocks
    from engines.hydrodynamics.resistance import _scatter_pairs

    rng = np.random.default_rng(int(s * 1000))
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    x = np.array([np.zeros(3), s * d])
    m = HydroModel(level=level)
    fast = grand_resistance(x, m).matrix
    R = np.linalg.inv(farfield.grand_mobility(x, level))
    if s - 2 < m.lubrication_cutoff:
        from engines.hydrodynamics.resistance import correction_weight
        bl = pair_correction_blocks(np.array([max(s, 2 + m.min_gap)]), d[None], level, direct=True)
        bl = bl * correction_weight(s - 2.0, m)
        _scatter_pairs(R, bl, np.array([[0, 1]]), 2, level)
    np.testing.assert_allclose(fast, R, rtol=0, atol=1e-8 * np.abs(R).max())


@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
def test_correction_table_matches_direct_evaluation(level):
    """The log-gap spline of the pair corrections agrees with the direct evaluation."""
    from engines.hydrodynamics.lubrication import pair_correction_blocks

    rng = np.random.default_rng(7)
    xi = np.exp(rng.uniform(np.log(1e-9), np.log(12.0), 400))
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    a = pair_correction_blocks(2 + xi, d, level)
    b = pair_correction_blocks(2 + xi, d, level, direct=True)
    err = np.abs(a - b).max(axis=(1, 2)) / np.abs(b).max(axis=(1, 2))
    assert err.max() < 1e-6


def test_level_F_single_sphere_bodies_are_defined():
    """Level F with one-sphere bodies: no NaN; a torque turns the sphere at T/(8 pi mu a^3)."""
    x = np.array([[0, 0, 0], [0, 0, 3.0]]) * A
    T = np.array([[0, 0, 1e-19], [0, 0, 0]])
    r = mobility_solve(x, A, MU, torques=T, bodies=[0, 1], level="F")
    assert np.all(np.isfinite(r.body_velocities)) and np.all(np.isfinite(r.body_angular_velocities))
    np.testing.assert_allclose(r.body_angular_velocities[0], T[0] / (8 * np.pi * MU * A ** 3), rtol=1e-12)


# --------------------------------------------------------------------------- fast FT system
def _rel(a, b):
    """max |a - b| / max |b| (0 when both vanish)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a).max())


@pytest.mark.parametrize("n", [1, 3, 5, 12, 40])
@pytest.mark.parametrize("lub", [True, False])
@pytest.mark.parametrize("rigid", [False, True])
def test_ft_system_equals_grand_resistance_blocks(n, lub, rigid):
    """ft_system (no full inverse of M_inf) gives R_FF and the R_FE, R_SE, R_SU products of
    grand_resistance (DBB eq 2.17) to round-off, lubrication and body-dependent gaps included."""
    from engines.hydrodynamics.ftsystem import FactoredFTSystem
    from engines.hydrodynamics.resistance import ft_system

    rng = np.random.default_rng(100 + n)
    x = random_cluster(n, rng, gap=0.01) if n > 1 else np.zeros((1, 3))
    bodies = (np.arange(n) * 3 // n) if rigid else None
    m = HydroModel(level="FTS", lubrication=lub)
    sysf = ft_system(x, m, bodies=bodies)
    assert isinstance(sysf, FactoredFTSystem)  # the fast path is the one tested
    gr = grand_resistance(x, m, bodies=bodies)
    R = gr.matrix
    n6 = 6 * n
    np.testing.assert_array_equal(sysf.pairs, gr.pairs)
    np.testing.assert_array_equal(sysf.gaps, gr.gaps)
    assert sysf.n_regularised == gr.n_regularised
    assert np.abs(sysf.rff - R[:n6, :n6]).max() <= 1e-12 * np.abs(R[:n6, :n6]).max()
    assert np.abs(sysf.rff - sysf.rff.T).max() <= 1e-13 * np.abs(sysf.rff).max()
    e = rng.normal(size=5 * n)
    v = rng.normal(size=n6)
    w = rng.normal(size=11 * n)
    assert _rel(sysf.apply(w), R @ w) < 1e-12
    # n = 1: R_FE = R_SU = 0 (one sphere in a strain feels no force); _rel then bounds |a| itself
    assert _rel(sysf.apply_fe(e), R[:n6, n6:] @ e) < 1e-12
    assert _rel(sysf.apply_se(e), R[n6:, n6:] @ e) < 1e-12
    assert _rel(sysf.apply_su(v), R[n6:, :n6] @ v) < 1e-12
    assert _rel(sysf.stresslet(e, v), R[n6:, n6:] @ e - R[n6:, :n6] @ v) < 1e-12


def test_ft_system_levels_without_stresslet_use_grand_resistance():
    from engines.hydrodynamics.resistance import ft_system

    x = random_cluster(6, np.random.default_rng(5))
    for level, k in (("F", 3), ("FT", 6)):
        s = ft_system(x, HydroModel(level=level))
        np.testing.assert_array_equal(s.rff, grand_resistance(x, HydroModel(level=level)).matrix[:6 * k, :6 * k])
        with pytest.raises(ValueError, match="no stresslet"):
            s.apply_fe(np.zeros(30))
    with pytest.raises(ValueError, match="method"):
        ft_system(x, HydroModel(), method="inverse")


def _solve_both(monkeypatch, *args, **kw):
    fast = mobility_solve(*args, **kw)
    full = mobility_solve(*args, **kw, ft_method="full")
    return fast, full


@pytest.mark.parametrize("n", [3, 7, 16, 40])
@pytest.mark.parametrize("level", ["F", "FT", "FTS"])
@pytest.mark.parametrize("lub", [True, False])
@pytest.mark.parametrize("rigid", [False, True])
def test_mobility_solve_fast_path_equals_full_matrix_path(monkeypatch, n, level, lub, rigid):
    """mobility_solve through ft_system equals the reference that slices the full grand
    resistance: velocities, angular velocities, stresslets, body motions (shear + loads)."""
    rng = np.random.default_rng(1000 * n + 10 * len(level) + lub + 2 * rigid)
    x = random_cluster(n, rng, gap=0.02) * A
    F = rng.normal(size=(n, 3)) * 1e-13
    T = rng.normal(size=(n, 3)) * 1e-20
    if level == "F" and not rigid:
        T = None
    bodies = rng.permutation(np.arange(n) * 3 // n) if rigid else None
    kw = dict(flow=SimpleShear(GAMMA), forces=F, torques=T, bodies=bodies, level=level, lubrication=lub)
    if rigid:
        kw.update(body_forces=rng.normal(size=(3, 3)) * 1e-13, body_torques=rng.normal(size=(3, 3)) * 1e-20)
    fast, full = _solve_both(monkeypatch, x, A, MU, **kw)
    tol = 1e-10
    assert _rel(fast.velocities, full.velocities) < tol
    assert _rel(fast.angular_velocities, full.angular_velocities) < tol
    if level == "FTS":
        assert _rel(fast.stresslets, full.stresslets) < tol
    else:
        assert fast.stresslets is None and full.stresslets is None
    if rigid:
        assert _rel(fast.body_velocities, full.body_velocities) < tol
        assert _rel(fast.body_angular_velocities, full.body_angular_velocities) < tol
        np.testing.assert_array_equal(fast.body_centres, full.body_centres)
    assert (fast.n_lubricated_pairs, fast.n_regularised, fast.min_gap) == \
        (full.n_lubricated_pairs, full.n_regularised, full.min_gap)
    assert fast.factorisation == full.factorisation and fast.residual < 1e-10


def test_mobility_solve_fast_path_pair_drag_and_touching(monkeypatch):
    """Implicit bond drag (free spheres) and regularised near-contact gaps on the fast path."""
    rng = np.random.default_rng(11)
    x = random_cluster(20, rng, gap=0.01)
    x[1] = x[0] + (x[1] - x[0]) * (2.0 + 1e-9) / np.linalg.norm(x[1] - x[0])  # below min_gap
    if np.min(np.linalg.norm(x[1] - np.delete(x, 1, axis=0), axis=1)) < 2.0 - 0.005:
        pytest.skip("moved sphere overlaps a third one")
    x = x * A
    F = rng.normal(size=(20, 3)) * 1e-13
    pairs = np.array([[0, 1], [2, 3], [4, 7]])
    C = np.einsum("pa,pb->pab", *(2 * [rng.normal(size=(3, 3))])) * 1e-9 + np.eye(3) * 1e-9
    fast, full = _solve_both(monkeypatch, x, A, MU, flow=SimpleShear(GAMMA), forces=F,
                             pair_drag=(pairs, C))
    assert fast.n_regularised >= 1
    # The pair at min_gap = 1e-8 puts 1/h ~ 1e8 entries into R_FU: adding [M_inf^-1]_FF (O(1))
    # to them rounds at ~1e8 eps ~ 1e-8 absolute in either path, so the two paths agree to
    # ~1e-9 here (the inherent accuracy of this system, cf. HydroModel.rigid_min_gap), not 1e-10.
    assert _rel(fast.velocities, full.velocities) < 1e-8
    assert _rel(fast.angular_velocities, full.angular_velocities) < 1e-8
    assert _rel(fast.stresslets, full.stresslets) < 1e-8


def test_pair_drag_adds_relative_resistance():
    """pair_drag C n n^T between two far-apart spheres: relative speed 2F / (zeta + 2c), zero net force."""
    s = 1e5
    x = np.array([[0, 0, 0], [0, 0, s]]) * A
    F = 1e-13
    zeta = 6 * np.pi * MU * A
    c = 3.0 * zeta
    C = c * np.diag([0.0, 0.0, 1.0])[None]
    r = mobility_solve(x, A, MU, forces=np.array([[0, 0, -F], [0, 0, F]]), level="FT",
                       pair_drag=(np.array([[0, 1]]), C))
    rel = r.velocities[1, 2] - r.velocities[0, 2]
    np.testing.assert_allclose(rel, 2 * F / (zeta + 2 * c), rtol=1e-4)
    np.testing.assert_allclose(r.velocities[0, 2] + r.velocities[1, 2], 0, atol=1e-9 * abs(rel))
    # the drag resists only relative motion: a shear flow across the pair is still followed
    r2 = mobility_solve(x, A, MU, flow=SimpleShear(GAMMA), level="FT", pair_drag=(np.array([[0, 1]]), C))
    np.testing.assert_allclose(r2.velocities, SimpleShear(GAMMA).velocity(x), atol=1e-12)


def _relative_mobilities(gap, model):
    """G, H: relative mobility of two spheres along / across their line of centres (a = mu = 1)."""
    from engines.hydrodynamics.resistance import _two_sphere_resistance
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.0 + gap]])
    M = np.linalg.inv(_two_sphere_resistance(x, model, None).matrix[:12, :12])
    out = []
    for d in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        F = np.zeros(12)
        F[6:9], F[0:3] = d, -d
        v = M @ F
        out.append((v[6:9] - v[0:3]) @ d)
    return np.array(out)


def test_two_sphere_mobilities_continuous_and_close_to_exact_at_every_separation():
    """Default model: G and H within 1e-4 (relative) of the exact two-sphere values (the corrections
    applied at every gap) from contact to far away, and no jump anywhere (the taper)."""
    exact_model = HydroModel(lubrication_cutoff=1e3, lubrication_taper=0.0)
    model = HydroModel()
    gaps = np.r_[np.geomspace(1e-3, 1.0, 10), np.linspace(1.0, 14.0, 261)]
    got = np.array([_relative_mobilities(h, model) for h in gaps])
    exact = np.array([_relative_mobilities(h, exact_model) for h in gaps])
    assert np.abs(got / exact - 1).max() < 1e-4
    # continuity: over a step of 1e-6 a the mobilities change by ~1e-6 relative at most
    for h in (model.lubrication_cutoff - model.lubrication_taper, model.lubrication_cutoff, 2.0):
        a, b = _relative_mobilities(h - 1e-6, model), _relative_mobilities(h + 1e-6, model)
        assert np.abs(b / a - 1).max() < 1e-5
    # the old hard cut at gap 2 jumps by ~0.26 % in G: the test above would catch it
    hard = HydroModel(lubrication_cutoff=2.0, lubrication_taper=0.0)
    jump = _relative_mobilities(2.0 + 1e-9, hard) / _relative_mobilities(2.0 - 1e-9, hard) - 1
    assert abs(jump[0]) > 1e-3


def test_correction_weight_is_a_c2_smoothstep():
    from engines.hydrodynamics.resistance import correction_weight
    m = HydroModel(lubrication_cutoff=7.0, lubrication_taper=2.0)
    assert correction_weight(np.array([0.0, 5.0]), m).tolist() == [1.0, 1.0]
    assert correction_weight(np.array([7.0, 9.0]), m).tolist() == [0.0, 0.0]
    assert abs(correction_weight(np.array([6.0]), m)[0] - 0.5) < 1e-15
    h = np.array([5.0, 7.0])
    d1 = (correction_weight(h + 1e-6, m) - correction_weight(h - 1e-6, m)) / 2e-6
    assert np.abs(d1).max() < 1e-5
    with pytest.raises(ValueError, match="taper"):
        HydroModel(lubrication_cutoff=2.0, lubrication_taper=3.0)
