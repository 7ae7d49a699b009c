"""The limiting-trajectory alpha of two monomers (engines/studies/sphere_alpha.py, yade_scripts/sphere_alpha.py).

Synthetic capture regions with known alpha (the method: bound covers the truth, shrinks with the
tolerance), the symmetry of the simple shear on the velocities and on encounters, the YADE-free
encounter against run_encounter, and the boundary against the committed full-scale 20 x 20 demo map.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import quad

import bad_inputs as bi
from paths import ROOT
from engines.config import RunConfig
from engines.dynamics import encounter_system
from engines.encounter import EncounterSetup, StartPlacement
from engines.studies import sphere_alpha as sa

SCRIPT = "yade_scripts/sphere_alpha.py"
DEMO_MAP = os.path.join(ROOT, "results", "paper_full", "full", "demo", "monomer__monomer.csv")

BAD_INPUTS = [
    ("limiting-trajectory alpha with a zero tolerance", [SCRIPT, "--rel-tol", "0"], "rel_tol must be in [1e-6, 0.5]"),
    ("limiting-trajectory alpha with one azimuth", [SCRIPT, "--azimuths", "1"], "azimuths must be an integer in"),
    ("limiting-trajectory alpha allowed no refinement", [SCRIPT, "--azimuths", "8", "--max-azimuths", "8"],
     "max_azimuths must be >= 2 azimuths"),
    ("limiting-trajectory alpha with a negative shear rate", [SCRIPT, "--shear-rate", "-1"], "shear_rate must be > 0"),
    ("limiting-trajectory alpha with the start plane downstream", [SCRIPT, "--upstream", "-2"],
     "upstream must be > 0"),
    ("limiting-trajectory alpha into a folder", [SCRIPT, "--out", "{tmp}"], "is a folder, not a file"),
    ("limiting-trajectory alpha of a doublet", [SCRIPT, "--i", "doublet"], "needs two single spheres"),
]


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_input_is_one_line(desc, case, expected, tmp_path):
    bi.check(bi.run_case(case, tmp_path), expected)
    assert os.listdir(tmp_path) == [], f"bad input left files behind: {os.listdir(tmp_path)}"


# ---------------------------------------------------------------------------
# the method on capture regions of known alpha
# ---------------------------------------------------------------------------

def _region(rho_star):
    """(classifier, exact alpha over the grid's square) of the region rho < rho_star(phi)."""
    def cap(p):
        return min(rho_star(p), 1.0 / max(math.cos(p), math.sin(p)))
    true = quad(lambda p: cap(p) ** 3 * math.sin(p), 0, math.pi / 2, limit=400, points=[math.pi / 4])[0]
    return (lambda x, y: math.hypot(x, y) < rho_star(math.atan2(y, x))), true


REGIONS = {
    "circle": lambda p: 0.648,
    "smooth": lambda p: 0.84 + 0.09 * math.cos(p) ** 2,
    "edge-capped": lambda p: 0.84 + 0.2 * math.exp(-8 * p),       # reaches the square's edge at small phi
}


def test_quadrature_is_exact_for_its_interpolants():
    phi = np.array([0.3, 0.7, 1.1, math.pi / 2])
    assert sa.product_quadrature(phi, np.ones(4)) == pytest.approx(1.0, abs=1e-14)
    g = 0.2 + 0.5 * phi                           # linear on [phi_1, pi/2], constant g(phi_1) below
    exact = 0.2 * 0.0 + quad(lambda p: (0.2 + 0.5 * max(p, 0.3)) * math.sin(p), 0, math.pi / 2, points=[0.3])[0]
    assert sa.product_quadrature(phi, g) == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_bound_covers_alpha_and_meets_the_target(name):
    classify, true = _region(REGIONS[name])
    res = sa.limiting_alpha(classify, rel_tol=1e-3, max_azimuths=256)
    assert res.converged and res.err <= 1e-3 * res.alpha
    assert abs(res.alpha - true) <= res.err, (res.summary(), true)
    assert res.alpha_lo <= true + res.quad_err and true - res.quad_err <= res.alpha_hi


def test_bound_converges_with_the_tolerance():
    classify, true = _region(REGIONS["edge-capped"])
    errs = []
    for tol in (3e-2, 1e-2, 3e-3, 1e-3):
        res = sa.limiting_alpha(classify, rel_tol=tol, max_azimuths=256)
        assert abs(res.alpha - true) <= res.err <= tol * res.alpha
        errs.append(res.err)
    assert errs == sorted(errs, reverse=True) and errs[-1] < errs[0] / 5


def test_circle_is_cheap_and_nodes_are_bracketed():
    classify, true = _region(REGIONS["circle"])
    res = sa.limiting_alpha(classify, rel_tol=1e-3)
    assert res.azimuths == 8 and res.encounters <= 60          # a circle: one refinement round suffices
    for r in res.boundary:           # each bracket within its share of the bound (weight sin(phi) in alpha)
        width = sa.BRACKET_SHARE * 1e-3 * 0.648 / 1.5 / max(math.sin(r["phi"]), 1 / sa.SMALL_PHI_LOOSEN)
        assert r["rho_lo"] <= 0.648 <= r["rho_hi"] and r["rho_hi"] - r["rho_lo"] <= width * (1 + 1e-3)


def test_undecided_starts_keep_their_bracket():
    classify, true = _region(REGIONS["smooth"])
    res = sa.limiting_alpha(lambda x, y: None if 0.5 < math.atan2(y, x) < 0.9 else classify(x, y),
                            rel_tol=1e-3, max_azimuths=32)
    assert res.undecided > 0 and not res.converged
    assert res.alpha_lo - res.quad_err <= true <= res.alpha_hi + res.quad_err


# ---------------------------------------------------------------------------
# the physics: symmetry, the YADE-free driver, the grid
# ---------------------------------------------------------------------------

def _velocities(x, cfg=RunConfig()):
    v = encounter_system(cfg, np.array([0, 1])).velocities(np.asarray(x, dtype=float))
    return v.U, v.Om


@pytest.mark.parametrize("direction,sep", [((0.3, 0.4, -1.2), 2.1), ((0.1, 0.7, 0.3), 3.0), ((0.5, 0.2, -0.4), 8.0)])
def test_shear_symmetries_of_the_pair_velocities(direction, sep):
    """x -> -x (mirror) and (y, z) -> (-y, -z) (exchange of i and j) of u = gamma y e_z; j at sep a from i."""
    a = RunConfig().radius
    d = np.array(direction) / np.linalg.norm(direction)
    x = np.array([np.zeros(3), d * sep * a])
    U, Om = _velocities(x)
    M = np.diag([-1.0, 1.0, 1.0])                  # mirror: a polar vector flips x, an axial one y and z
    Um, Omm = _velocities(x @ M)
    np.testing.assert_allclose(Um, U @ M, rtol=1e-10, atol=1e-12 * np.abs(U).max())
    np.testing.assert_allclose(Omm, -(Om @ M), rtol=1e-10, atol=1e-12 * np.abs(Om).max())
    P = np.diag([1.0, -1.0, -1.0])                 # rotation by pi about x: the flow maps onto itself
    Up, Omp = _velocities(x @ P)
    np.testing.assert_allclose(Up, U @ P, rtol=1e-10, atol=1e-12 * np.abs(U).max())
    np.testing.assert_allclose(Omp, Om @ P, rtol=1e-10, atol=1e-12 * np.abs(Om).max())
    Ux, _ = _velocities(x[::-1])                   # i and j exchanged: the same motion
    np.testing.assert_allclose(Ux, U[::-1], rtol=1e-10, atol=1e-12 * np.abs(U).max())


def _encounter(x0, y0, cfg=RunConfig()):
    one = np.zeros((1, 3))
    return sa.pure_encounter(one, one, EncounterSetup(StartPlacement(x0=x0, y0=y0)), cfg)


def test_mirror_start_gives_the_same_encounter():
    a, b = _encounter(0.45, 0.45), _encounter(-0.45, 0.45)
    assert a.outcome == b.outcome == "aggregated" and a.steps == b.steps
    assert b.min_gap_m == pytest.approx(a.min_gap_m, rel=1e-9) and b.t_end_s == pytest.approx(a.t_end_s, rel=1e-9)


def test_yade_free_encounter_is_run_encounter():
    pytest.importorskip("yade")
    from engines.aggregates import builtin_aggregate
    from engines.yade.runs import run_encounter
    cfg = RunConfig()
    m = builtin_aggregate("monomer", cfg.radius)
    for x0, y0 in ((0.62, 0.2), (0.4, 0.55)):         # inside and outside the capture region
        setup = EncounterSetup(StartPlacement(x0=x0, y0=y0))
        y = run_encounter(m, m, setup, cfg).outcome
        p = _encounter(x0, y0)
        assert (p.outcome, p.end, p.steps, p.evaluations) == (y.outcome, y.end, y.steps, y.evaluations)
        assert p.min_gap_m == pytest.approx(y.min_gap_m, rel=1e-12)
        assert p.t_end_s == pytest.approx(y.t_end_s, rel=1e-12)


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    """The script at a coarse tolerance: (boundary frame, sidecar, stdout)."""
    import io
    from contextlib import redirect_stdout
    import importlib.util
    out = str(tmp_path_factory.mktemp("sphere") / "mm.csv")
    spec = importlib.util.spec_from_file_location("sphere_alpha_script", os.path.join(ROOT, SCRIPT))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    argv = ["--rel-tol", "1e-2", "--azimuths", "2", "--quiet", "--out", out, "--alpha-out", out + ".alpha.csv"]
    buf, again = io.StringIO(), io.StringIO()
    with redirect_stdout(buf):
        assert mod.main(argv) == 0
    with redirect_stdout(again):                 # finished with the same parameters: no encounter again
        assert mod.main(argv) == 0
    assert "finished before" in again.getvalue() and again.getvalue().split("  (")[0] == buf.getvalue().split("\n")[0]
    with open(out + ".json") as fh:
        side = json.load(fh)
    one = pd.read_csv(out + ".alpha.csv", float_precision="round_trip")
    assert list(one.columns) == list(sa.ALPHA_COLUMNS) and len(one) == 1
    assert one["alpha"].iloc[0] == side["alpha"] and one["err"].iloc[0] == side["err"]
    return pd.read_csv(out), side, buf.getvalue()


def test_script_prints_alpha_and_writes_the_boundary(coarse):
    frame, side, text = coarse
    assert list(frame.columns) == list(sa.BOUNDARY_COLUMNS) and len(frame) == side["azimuths"]
    assert f"alpha = {side['alpha']:.6f} +/- " in text.splitlines()[0]
    assert side["converged"] and side["err"] <= 1e-2 * side["alpha"]
    assert side["parameters"]["rel_tol"] == 1e-2 and side["config"]["colloids"]["vdw_cutoff"] == 2e-8
    assert (frame["rho_lo"] <= frame["rho"]).all() and (frame["rho"] <= frame["rho_hi"]).all()


def test_boundary_agrees_with_the_committed_grid_map(coarse):
    """Every node of the full-scale 20 x 20 demo map farther than the bound from the boundary has the
    outcome the boundary says, and eq 11 over the map's cells with that boundary is the map's alpha."""
    frame, side, _ = coarse
    grid = pd.read_csv(DEMO_MAP)
    grid = grid[grid["ix"] >= 0]
    phi = np.arctan2(grid["y0"], grid["x0"]).to_numpy()
    rho = np.hypot(grid["x0"], grid["y0"]).to_numpy()
    star = np.interp(phi, frame["phi"], frame["rho"])
    margin = 2 * side["err"] / 3 / side["alpha"] * star + (frame["rho_hi"] - frame["rho_lo"]).max()
    inside = grid["outcome"].to_numpy() == "aggregated"
    far = np.abs(rho - star) > margin
    assert far.sum() >= 380 and (inside[far] == (rho[far] < star[far])).all()
    n = int(grid["grid_n"].iloc[0])
    alpha_grid = 3 * float((grid["y0"] * inside).sum()) / n ** 2
    alpha_boundary = 3 * float((grid["y0"] * (rho < star)).sum()) / n ** 2
    assert alpha_boundary == pytest.approx(alpha_grid, abs=3 * 0.6 / n ** 2)   # at most a node either way


def test_setup_builds_the_cache_of_every_compiled_kernel():
    """tools/build_kernel_caches.py (make setup) names every kernel wrapped by engines.jit.lazy_njit."""
    import importlib.util
    import re
    spec = importlib.util.spec_from_file_location("build_kernel_caches", os.path.join(ROOT, "tools",
                                                                                      "build_kernel_caches.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    found = set()
    for dirpath, _, files in os.walk(os.path.join(ROOT, "engines")):
        for f in files:
            if f.endswith(".py") and f != "jit.py":
                path = os.path.join(dirpath, f)
                with open(path) as fh:
                    for name in re.findall(r"lazy_njit\((\w+)", fh.read()):
                        found.add((os.path.relpath(path, ROOT), name))
    assert found and found == set(mod.KERNELS)


def test_lubrication_table_kept_between_processes_is_the_computed_one(tmp_path, monkeypatch):
    """The spline coefficients read from the cache file are those computed, bit for bit; a file that cannot be
    read is computed again (and written again)."""
    from engines.hydrodynamics import lubrication as lub
    path = str(tmp_path / "t.npy")
    monkeypatch.setattr(lub, "_cache_path", lambda level: path)
    made = lub.CorrectionTable("FT")
    assert os.path.exists(path)
    read = lub.CorrectionTable("FT")
    assert np.array_equal(read.c, made._coefficients()) and read.c.flags["C_CONTIGUOUS"]
    with open(path, "wb") as fh:
        fh.write(b"not an array")
    again = lub.CorrectionTable("FT")
    assert np.array_equal(again.c, read.c) and np.array_equal(np.load(path), read.c)
    assert lub._cache_path("FT") == path
    monkeypatch.undo()
    assert lub._cache_path("FT") != lub._cache_path("FTS")
