"""The compiled (numba) kernels against their numpy references (engines.jit).

The physics of each kernel is tested elsewhere against exact results (tests/test_farfield.py,
test_dynamics.py run the default backend, the compiled one where numba is importable); here:
same numbers as the numpy path, same refusals, and the backend switch itself.
"""
import numpy as np
import pytest

from engines import jit
from engines.dynamics.rigid import RigidStepper, move_rigid, rotvec_matrix
from engines.flows import SimpleShear
from engines.hydrodynamics import compiled, farfield

needs_numba = pytest.mark.skipif(not jit.AVAILABLE, reason="numba is not importable here")


def _cluster(n, seed, spacing=2.3):
    rng = np.random.default_rng(seed)
    x = np.zeros((n, 3))
    for k in range(1, n):                      # a random chain of non-overlapping spheres
        while True:
            d = rng.normal(size=3)
            cand = x[rng.integers(k)] + spacing * d / np.linalg.norm(d)
            if np.all(np.linalg.norm(x[:k] - cand, axis=1) >= 2.0):
                x[k] = cand
                break
    return x


@needs_numba
@pytest.mark.parametrize("n", [2, 3, 8, 9, 20, 41])      # both numpy builders (pairwise <= 8, chunked)
def test_fts_mobility_equals_numpy(n):
    x = _cluster(n, n)
    ref = farfield.grand_mobility(x, "FTS", backend="numpy")
    got = farfield.fts_mobility(x, backend="numba")
    assert np.abs(got - ref).max() <= 1e-14 * np.abs(ref).max()
    # the [S | FT] order is the permutation P = [S; FT] of the same matrix
    P = farfield.fts_mobility(x, stresslet_first=True, backend="numba")
    perm = np.r_[6 * n + np.arange(5 * n), np.arange(6 * n)]
    assert np.abs(P - ref[np.ix_(perm, perm)]).max() <= 1e-14 * np.abs(ref).max()
    assert np.array_equal(P, farfield.fts_mobility(x, stresslet_first=True, backend="numpy")) or \
        np.abs(P - farfield.fts_mobility(x, stresslet_first=True, backend="numpy")).max() <= 1e-14 * np.abs(ref).max()


@needs_numba
@pytest.mark.parametrize("n", [2, 6, 12])
def test_default_backend_is_the_compiled_one_at_every_level(n):
    x = _cluster(n, 3)
    assert np.array_equal(farfield.grand_mobility(x), farfield.fts_mobility(x, backend="numba"))
    for level in ("F", "FT", "FTS"):
        ref = farfield.grand_mobility(x, level, backend="numpy")
        assert np.abs(farfield.grand_mobility(x, level) - ref).max() <= 1e-14 * np.abs(ref).max()


@needs_numba
def test_compiled_refuses_what_numpy_refuses():
    x = _cluster(4, 1)
    x[3] = x[1]
    with pytest.raises(ValueError, match="coincide"):
        farfield.fts_mobility(x, backend="numba")
    x[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        farfield.fts_mobility(x, backend="numba")
    with pytest.raises(ValueError, match="shape"):
        farfield.fts_mobility(np.zeros((3, 2)), backend="numba")


def test_backend_switch(monkeypatch):
    with pytest.raises(ValueError, match="backend must be one of"):
        jit.resolve_backend("fortran")
    monkeypatch.setattr(jit, "AVAILABLE", False)
    assert jit.resolve_backend("auto") == "numpy"
    with pytest.raises(ImportError, match="python3-numba"):
        jit.resolve_backend("numba")
    x = _cluster(5, 2)      # the numpy path still works without numba
    assert farfield.grand_mobility(x).shape == (55, 55)


@needs_numba
def test_move_rigid_equals_numpy():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(13, 3))
    body = np.r_[np.zeros(6, int), np.ones(4, int), np.full(3, 2)]
    centres = rng.normal(size=(3, 3))
    U, Om = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    Om[2] = 0.0                                   # a body that does not turn
    for dt in (1e-6, 0.3, 2.0):
        a = move_rigid(x, body, centres, U, Om, dt, backend="numba")
        b = move_rigid(x, body, centres, U, Om, dt, backend="numpy")
        assert np.abs(a - b).max() <= 1e-14 * (1 + np.abs(b).max())
    # the rotation is a rotation: distances to the body centre are kept
    a = move_rigid(x, body, centres, np.zeros((3, 3)), Om, 1.7, backend="numba")
    assert np.allclose(np.linalg.norm(a - centres[body], axis=1), np.linalg.norm(x - centres[body], axis=1),
                       rtol=1e-14)
    assert np.allclose(rotvec_matrix(Om * 1.7)[2], np.eye(3))


@needs_numba
@pytest.mark.parametrize("n", [2, 7, 30, 70])          # 70: the numpy path uses trees beyond 64
def test_closest_pair_equals_numpy(n):
    rng = np.random.default_rng(n)
    x = rng.normal(size=(n, 3)) * 5e-6
    body = rng.integers(0, 3, n)
    body[:2] = [0, 1]
    st = RigidStepper(1e-6, 1e-3, SimpleShear(1.0), body)
    got = st.closest_pair(x)
    object.__setattr__(st, "_backend", "numpy")
    ref = st.closest_pair(x)
    assert got[0] == pytest.approx(ref[0], rel=1e-12, abs=1e-20)
    assert sorted(got[1]) == sorted(ref[1])


def test_hydro_model_backend_is_validated_and_not_part_of_the_model_hash():
    from engines.hydrodynamics import HydroModel
    from postproc.alpha_table import model_hash
    with pytest.raises(ValueError, match="backend must be one of"):
        HydroModel(backend="gpu")
    side = {"config": {"hydro": {"level": "FTS", "backend": "numba"}}, "upstream": 5.0}
    other = {"config": {"hydro": {"level": "FTS", "backend": "numpy"}}, "upstream": 5.0}
    assert model_hash(side) == model_hash(other)
    assert model_hash(side) != model_hash({"config": {"hydro": {"level": "FT", "backend": "numba"}}, "upstream": 5.0})


def test_numpy_backend_runs_the_numpy_kernels(monkeypatch):
    """HydroModel(backend="numpy") never calls a compiled kernel (a legacy library record regenerates
    bit for bit with it: tests/test_library_journal.py::test_committed_library_prefix_regenerates)."""
    from engines.dynamics import rigid
    from engines.hydrodynamics import HydroModel, mobility_solve

    def boom(*a):
        raise AssertionError("compiled kernel called")
    monkeypatch.setattr(compiled, "_fill_compiled", boom)
    monkeypatch.setattr(rigid, "_move_compiled", boom)
    monkeypatch.setattr(rigid, "_closest_compiled", boom)
    x = _cluster(6, 5) * 1e-6
    body = np.r_[np.zeros(3, int), np.ones(3, int)]
    st = RigidStepper(1e-6, 1e-3, SimpleShear(1.0), body, hydro=HydroModel(backend="numpy"))
    v = st.velocities(x)
    st.move(x, v, v.U, v.Om, 0.1)
    mobility_solve(x, 1e-6, 1e-3, flow=SimpleShear(1.0), model=HydroModel(backend="numpy"))
    if jit.AVAILABLE:   # and the default does call them
        with pytest.raises(AssertionError, match="compiled kernel called"):
            RigidStepper(1e-6, 1e-3, SimpleShear(1.0), body).velocities(x)


@needs_numba
@pytest.mark.parametrize("shift", [0.05, 1.0, 4.0])    # gaps from near contact into the taper
def test_inter_body_pair_terms_equal_numpy(shift):
    """The compiled projection of the inter-body pair corrections (rotating the rigid maps into each
    pair's frame) equals the numpy one (rotating the 22x22 blocks into the world frame)."""
    from engines.hydrodynamics import HydroModel
    from engines.hydrodynamics import bodies as bh
    from engines.hydrodynamics.basis import BASIS
    xa, xb = _cluster(7, 1), _cluster(6, 2)
    d = np.array([1.0, 0.3, -0.2]) / np.linalg.norm([1.0, 0.3, -0.2])
    t = 0.0
    while np.min(np.linalg.norm(xa[:, None] - (xb + t * d)[None], axis=2)) < 2.0 + shift:
        t += 0.01
    x = np.vstack([xa, xb + t * d])
    x[-1] = x[0] - np.array([0.0, 0.0, 2.0 + shift])          # one pair exactly antiparallel to e_z
    inv = np.r_[np.zeros(7, int), np.ones(6, int)]
    iu, ju = np.triu_indices(13, 1)
    s = np.linalg.norm(x[iu] - x[ju], axis=1)
    keep = (inv[iu] != inv[ju]) & (s - 2 < 7)
    pairs = np.stack([iu[keep], ju[keep]], 1)
    r = x - np.array([x[inv == 0].mean(0), x[inv == 1].mean(0)])[inv]
    E = np.zeros((3, 3))
    E[1, 2] = E[2, 1] = 0.5
    E[0, 0], E[2, 2] = 0.3, -0.3
    e5 = np.einsum("mij,ij->m", BASIS, E)
    K0, r0 = bh._inter_pair_terms(x, pairs, r, inv, E, e5, 2, HydroModel(backend="numpy"))
    K1, r1 = bh._inter_pair_terms(x, pairs, r, inv, E, e5, 2, HydroModel(backend="numba"))
    assert np.abs(K1 - K0).max() <= 1e-13 * np.abs(K0).max()
    assert np.abs(r1 - r0).max() <= 1e-13 * np.abs(r0).max()


@needs_numba
def test_body_pose_equals_numpy():
    """Compiled centres / Kabsch rotations / shape deviation of RigidFrames equal the numpy ones, for a
    compact body, a collinear rod (rotation about its axis not fixed: the canonical choice), a
    doublet, a monomer and a planar triangle, rotated by random and by half-turn rotations."""
    from scipy.spatial.transform import Rotation
    from engines.hydrodynamics.bodies import RigidFrames
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    rod = 2.0 * np.arange(4)[:, None] * axis
    tri = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, np.sqrt(3.0), 0.0]])   # planar: S_3 = 0
    parts = [_cluster(6, 8), rod, rod[:2], rod[:1], tri]
    x_ref = np.vstack([p + 10.0 * k for k, p in enumerate(parts)])
    body = np.concatenate([np.full(len(p), k) for k, p in enumerate(parts)])
    fr = {b: RigidFrames(x_ref, body, backend=b) for b in ("numpy", "numba")}
    rng = np.random.default_rng(3)
    perp = np.cross(axis, [1.0, 0.0, 0.0])
    rots = list(Rotation.random(4, random_state=rng)) + [Rotation.from_rotvec(np.pi * perp / np.linalg.norm(perp)),
                                                         Rotation.from_rotvec([0, 0, np.pi])]
    for R in rots:
        x = x_ref.copy()
        for k in range(len(parts)):
            m = body == k
            c = x_ref[m].mean(0)
            x[m] = R.apply(x_ref[m] - c) + c + rng.normal(size=3)
        x[body == 0] += 1e-6 * rng.normal(size=(6, 3))        # a small shape change: dev ~1e-6
        a, b = fr["numba"]._pose(x), fr["numpy"]._pose(x)
        for u, v in zip(a[:3], b[:3]):
            assert np.abs(u - v).max() <= 1e-12
        assert a[3] == pytest.approx(b[3], rel=1e-9)


@needs_numba
@pytest.mark.parametrize("gap", [1e-6, 0.01, 0.5, 5.5, 9.0])     # lubricated, taper, far field only
def test_two_sphere_solve_equals_numpy(gap):
    from engines.hydrodynamics import HydroModel
    from engines.hydrodynamics.bodies import RigidBodyHydro
    rng = np.random.default_rng(int(gap * 1e6) % 1000)
    E = rng.normal(size=(3, 3))
    E = 0.5 * (E + E.T) - np.trace(E) / 3 * np.eye(3)
    forces = rng.normal(size=(2, 3))
    for d in (rng.normal(size=3), np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0])):
        d = d / np.linalg.norm(d)
        x = np.array([[0.3, -0.2, 0.1], [0.3, -0.2, 0.1] + (2.0 + gap) * d])
        sols = [RigidBodyHydro(x, [0, 1], HydroModel(backend=b)).solve(x, E, forces) for b in ("numpy", "numba")]
        # LU here, Cholesky there: round-off times the condition number of K, which grows like 1/gap
        tol = 1e-14 * max(1.0, 1.0 / gap)
        for u, v in ((sols[0].U, sols[1].U), (sols[0].Om, sols[1].Om)):
            assert np.abs(u - v).max() <= tol * np.abs(sols[0].U).max()
        assert np.array_equal(sols[0].centres, sols[1].centres) and sols[1].residual < 1e-10
