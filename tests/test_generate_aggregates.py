"""Aggregate library generation (paper sec 2.2): engines.aggregates.growth, engines.yade.realise,
engines.studies.aggregate_library and yade_scripts/generate_aggregates.py.

Instant (ballistic) realisation end to end through the CLI; the DEM realisation
(engines.yade.realise, needs yade) for single events; pure helpers (flux-weighted
impact points, contact-gap closing, growth with a size sink).
"""
import json
import math
import os
import subprocess
import time

import numpy as np
import pytest

from engines.aggregates import Aggregate, builtin_aggregate, load_aggregate
from engines.aggregates.growth import DemRealisationOptions, close_contact_gap, grow_aggregates, sample_impact_point
from engines.aggregates.montecarlo import MonteCarloParams, instant_sticking
from engines.aggregates.morphology import morphology
from engines.encounter import StopCriteria

from paths import ENV, PY, ROOT
SCRIPT = os.path.join(ROOT, "yade_scripts", "generate_aggregates.py")
A = 500e-9
SUMMARY_FIRST = ["file", "n", "r_out_m", "sa", "rg_m"]


def run_cli(*args, timeout=120):
    r = subprocess.run([PY, SCRIPT, *args], env=ENV, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def read_summary(folder):
    import pandas as pd
    return pd.read_csv(os.path.join(folder, "summary.csv"))


def library_bytes(folder):
    names = sorted(f for f in os.listdir(folder) if f.startswith("agg_") or f == "summary.csv")
    out = {}
    for f in names:
        with open(os.path.join(folder, f), "rb") as fh:
            out[f] = fh.read()
    return out


def instant_libraries(tmp_path, n0: int, max_size: int, seeds) -> list:
    """Instant libraries of N0 monomers up to max_size, one per seed, in tmp_path/a, b, ...: their folders."""
    args = ["--realisation", "instant", "--n-particles", str(n0), "--max-size", str(max_size), "--figures", "false",
            "--quiet"]
    outs = [str(tmp_path / chr(ord("a") + k)) for k in range(len(seeds))]
    for out, seed in zip(outs, seeds):
        run_cli("--out", out, "--seed", str(seed), *args)
    return outs


def min_pair_distance(P):
    D = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=-1)
    np.fill_diagonal(D, np.inf)
    return D.min()


# ---------------------------------------------------------------------------
# pure helpers
# ---------------------------------------------------------------------------

def test_impact_points_are_flux_weighted():
    """Density ~ y on the quarter disc: E[r] = 3/4, E[x] = 3/8, E[y] = 3 pi / 16 (uniform: E[y] = 4/(3 pi))."""
    rng = np.random.default_rng(1)
    pts = np.array([sample_impact_point(rng) for _ in range(40000)])
    x, y = pts[:, 0], pts[:, 1]
    r = np.hypot(x, y)
    assert np.all(x >= 0) and np.all(y >= 0) and np.all(r <= 1.0 + 1e-15)
    assert abs(r.mean() - 0.75) < 0.005
    assert abs(x.mean() - 3 / 8) < 0.006
    assert abs(y.mean() - 3 * math.pi / 16) < 0.006
    half = np.array([sample_impact_point(rng, "half") for _ in range(20000)])
    assert np.all(half[:, 1] >= 0) and abs(half[:, 0].mean()) < 0.01 and (half[:, 0] < 0).mean() > 0.45


@pytest.mark.parametrize("h", [1.7e-9, -3e-9])
def test_close_contact_gap_touches_without_overlap(h):
    """i: a rod of 3 along x; j: a rod of 2 along a tilted direction e, its first sphere at gap h from i's middle."""
    xi = builtin_aggregate("rod:3", A).centres
    e = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    xj = np.array([(2 * A + h) * e, (4 * A + h) * e])
    xj2, s = close_contact_gap(xi, xj, A)
    d2 = np.linalg.norm(xj2[None] - xi[:, None], axis=-1)
    assert abs(d2[1, 0] - 2 * A) <= 1e-12 * 2 * A          # the closest pair touches at exactly 2a
    assert d2.min() >= 2 * A * (1 - 1e-15)                  # and nothing overlaps
    assert np.allclose(xj2 - xj, (xj2 - xj)[0], rtol=0, atol=1e-20)   # a rigid translation of j ...
    assert abs(s + h) < 1e-12 * A                           # ... by the gap, along the closest-pair line
    assert np.allclose(xj2, xj - h * e, rtol=0, atol=1e-20)


def test_grow_aggregates_history_and_sink():
    p = MonteCarloParams(n_particles=80, max_size=12)
    g = grow_aggregates(p, instant_sticking, seed=3)
    assert g.stop_reason == "covered" and g.missing_sizes == ()
    assert {f.aggregate.n for f in g.formed} >= set(range(2, 13))
    assert [f.id for f in g.formed] == list(range(80, 80 + len(g.formed)))
    assert len(g.final_ids) == 80 - g.n_merges
    for f in g.formed:
        assert f.aggregate.n == sum(f.parent_sizes)
        assert len(g.ancestry(f.id)) == f.aggregate.n - 1
    # the masses of the final population add up to N0
    final = set(g.final_ids)
    assert sum(f.aggregate.n for f in g.formed if f.id in final) + sum(1 for k in final if k < 80) == 80
    # without the sink the first round stops at max_size
    g1 = grow_aggregates(p, instant_sticking, seed=3, fill_sizes=False)
    assert g1.stop_reason == "max_size" and g1.rounds == 1
    assert max(f.aggregate.n for f in g1.formed) >= 12


def test_grow_aggregates_counts_misses():
    calls = {"n": 0}

    def flaky(ai, aj, rng):
        calls["n"] += 1
        return None if rng.random() < 0.75 else instant_sticking(ai, aj, rng)

    g = grow_aggregates(MonteCarloParams(n_particles=30, max_size=6), flaky, seed=0)
    assert g.n_events == calls["n"] == g.n_merges + g.n_misses
    assert g.miss_rate == g.n_misses / g.n_events and 0.6 < g.miss_rate < 0.9
    assert (g.events.loc[g.events["outcome"] == "miss", "new_id"] == -1).all()


def test_options_validation():
    with pytest.raises(ValueError):
        DemRealisationOptions(region="disc")
    with pytest.raises(ValueError):
        DemRealisationOptions(stop=StopCriteria(contact_gap=0.0))
    with pytest.raises(ValueError):
        DemRealisationOptions(upstream=-1.0)
    with pytest.raises(ValueError):
        DemRealisationOptions(impact=(0.1,))
    assert DemRealisationOptions(impact=[0.1, 0.2]).impact == (0.1, 0.2)


# ---------------------------------------------------------------------------
# instant realisation through the CLI
# ---------------------------------------------------------------------------

def test_cli_instant_library(tmp_path):
    out = str(tmp_path / "lib")
    run_cli("--out", out, "--realisation", "instant", "--n-particles", "80", "--max-size", "12", "--seed", "0")
    df = read_summary(out)
    assert list(df.columns)[:5] == SUMMARY_FIRST
    assert list(df.columns) == SUMMARY_FIRST + ["id", "formed_at_s", "parent_i", "parent_j", "round",
                                                "in_final_population"]
    assert set(range(2, 13)) <= set(df["n"])
    assert (df["n"] >= 2).all()
    files = sorted(f for f in os.listdir(out) if f.startswith("agg_") and f.endswith(".csv"))
    assert sorted(df["file"]) == files
    for row in df.itertuples():
        agg = load_aggregate(os.path.join(out, row.file))          # validates: connected, no overlap
        assert agg.n == row.n == agg.metadata["n"]
        m = morphology(agg.centres, agg.radius)
        assert math.isclose(m.outer_radius, row.r_out_m, rel_tol=1e-12)
        assert math.isclose(m.shape_anisotropy, row.sa, rel_tol=1e-12)
        assert math.isclose(m.radius_of_gyration, row.rg_m, rel_tol=1e-12)
        assert min_pair_distance(np.asarray(agg.centres)) >= 2 * A * (1 - 1e-12)
        meta = agg.metadata
        assert len(meta["history"]) == row.n - 1 and meta["id"] == row.id
        assert sum(meta["parent_sizes"]) == row.n and meta["seed"] == 0
    with open(os.path.join(out, "summary.csv.json")) as fh:
        side = json.load(fh)
    st = side["statistics"]
    assert side["seed"] == 0 and side["version"] and side["realisation"] == "instant"
    assert st["n_events"] == st["n_merges"] + st["n_misses"] and st["n_misses"] == 0 and st["miss_rate"] == 0
    assert side["monte_carlo"]["volume_fraction"] == 1e-4 and side["config"]["shear_rate"] == 10.0
    for f in ("sa_vs_n.png", "rg_vs_n.png", "aggregates.png"):
        assert os.path.getsize(os.path.join(out, "figures", f)) > 1000
        assert os.path.exists(os.path.join(out, "figures", f + ".json"))
    with open(os.path.join(out, "figures", "rg_vs_n.png.json")) as fh:
        assert 1.0 < json.load(fh)["fractal_fit"]["fractal_dimension"] < 3.0
    from engines.outputs import file_sha256                  # the sidecar's lifecycle, as a campaign's
    assert side["status"] == "complete" and side["n_rows"] == len(df)
    assert side["csv_sha256"] == file_sha256(os.path.join(out, "summary.csv"))
    assert "blas_core" in side and side["hydro_backend_resolved"] is None     # instant: no hydrodynamics


def test_cli_compare_only(tmp_path):
    """--compare-only (make aggregates-check) compares two libraries without generating."""
    a, b, c = instant_libraries(tmp_path, 30, 5, seeds=(1, 1, 2))
    before = sorted(os.listdir(a))
    r = run_cli("--out", a, "--compare", b, "--compare-only")
    assert r.stdout.strip() == f"{a} vs {b}: identical" and sorted(os.listdir(a)) == before
    r = subprocess.run([PY, SCRIPT, "--out", a, "--compare", c, "--compare-only"], env=ENV, capture_output=True,
                       text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 1 and r.stdout.startswith(f"{a} vs {c}: differs: ") and "parameters differ (seed" in r.stdout
    r = subprocess.run([PY, SCRIPT, "--out", a, "--compare-only"], env=ENV, capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert r.returncode == 2 and "--compare-only needs --compare DIR" in r.stderr


def test_cli_instant_reproducible(tmp_path):
    a, b, c = instant_libraries(tmp_path, 60, 10, seeds=(5, 5, 6))
    la, lb, lc = library_bytes(a), library_bytes(b), library_bytes(c)
    assert la == lb
    assert la["summary.csv"] != lc["summary.csv"]


def test_cli_reaches_100_instant(tmp_path):
    out = str(tmp_path / "big")
    r = run_cli("--out", out, "--realisation", "instant", "--n-particles", "1000", "--max-size", "100",
                "--seed", "1", "--figures", "false", "--quiet")
    df = read_summary(out)
    assert df["n"].max() >= 100 and set(range(2, 101)) <= set(df["n"]), r.stderr


# ---------------------------------------------------------------------------
# DEM realisation (needs yade)
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def dem():
    """(RunConfig(), dem_realise): ``dem_realise(cfg, **options)`` is an engines.yade.realise.DemRealiser
    with the keyword fields of DemRealisationOptions (upstream, stop, region, impact, max_shift_fraction)."""
    pytest.importorskip("engines.yade.runs", reason="the yade package is installed by `make setup`")
    from engines.config import RunConfig
    from engines.yade.realise import DemRealiser

    def dem_realise(cfg, **options):
        return DemRealiser(cfg, DemRealisationOptions(**options))
    return RunConfig(), dem_realise


def test_dem_monomer_monomer_doublet(dem):
    cfg, dem_realise = dem
    realise = dem_realise(cfg, impact=(0.1, 0.3))
    rng = np.random.default_rng(0)
    m = builtin_aggregate("monomer", cfg.radius)
    t = time.perf_counter()
    out = realise(m, m, rng)
    wall = time.perf_counter() - t
    print(f"DEM monomer + monomer: {wall:.2f} s")      # printed only: speed is make bench's, not a test's
    assert isinstance(out, Aggregate) and out.n == 2
    rec = realise.records[-1]
    assert rec["dem_outcome"] == "aggregated"
    assert 0 < rec["gap_closed_m"] <= 2e-9                     # the DEM stopped within the contact gap
    d = np.linalg.norm(out.centres[0] - out.centres[1])
    assert abs(d - 2 * cfg.radius) <= 1e-9 * 2 * cfg.radius and d >= 2 * cfg.radius * (1 - 1e-15)
    assert np.allclose(out.centre_of_mass, 0, atol=1e-20)
    # its speed is the machine's: make bench-encounter times the canonical monomer-monomer encounter


def test_dem_monomer_doublet_keeps_contact_geometry(dem):
    cfg, dem_realise = dem
    from engines.encounter import EncounterSetup, StartPlacement
    from engines.yade.runs import run_encounter

    a = cfg.radius
    realise = dem_realise(cfg, impact=(0.1, 0.25))
    rng = np.random.default_rng(2)
    m, d = builtin_aggregate("monomer", a), builtin_aggregate("doublet", a)
    t = time.perf_counter()
    out = realise(m, d, rng)
    wall = time.perf_counter() - t
    print(f"DEM monomer + doublet: {wall:.2f} s")      # printed only: speed is make bench's, not a test's
    assert out is not None and out.n == 3
    P = np.asarray(out.centres)
    assert np.isclose(np.linalg.norm(P[1] - P[2]), 2 * a, rtol=1e-9)   # the doublet stays rigid
    dm = np.linalg.norm(P[1:] - P[0], axis=1)                          # the monomer touches it
    assert abs(dm.min() - 2 * a) <= 1e-9 * 2 * a and dm.min() >= 2 * a * (1 - 1e-15)
    # the same encounter rerun directly: the merged geometry is the DEM's contact geometry
    rec = realise.records[-1]
    setup = EncounterSetup(StartPlacement(x0=0.1, y0=0.25,
                                          quat_i=tuple(rec[k] for k in ("qi_x", "qi_y", "qi_z", "qi_w")),
                                          quat_j=tuple(rec[k] for k in ("qj_x", "qj_y", "qj_z", "qj_w"))))
    run = run_encounter(m, d, setup, cfg, return_positions=True)
    assert run.outcome.outcome == "aggregated"
    xi, xj = run.positions
    assert xi.shape == (1, 3) and xj.shape == (2, 3)
    Q = np.vstack([xi, xj])
    Q = Q - Q.mean(axis=0)
    assert np.max(np.abs(Q - P)) < 5e-9                       # differs only by the closed nm gap
    assert np.max(np.abs(Q - P)) > 0


def test_dem_miss_returns_none(dem):
    cfg, dem_realise = dem
    realise = dem_realise(cfg, impact=(2.0, 2.0))   # far outside the cross-section (radius 1)
    m = builtin_aggregate("monomer", cfg.radius)
    assert realise(m, m, np.random.default_rng(0)) is None
    assert realise.records[-1]["dem_outcome"] == "missed"
    assert realise.counts() == {"aggregated": 0, "missed": 1, "undetermined": 0}


def test_run_encounter_positions_optional(dem):
    cfg, _ = dem
    from engines.encounter import EncounterSetup, StartPlacement
    from engines.yade.runs import run_encounter
    m = builtin_aggregate("monomer", cfg.radius)
    run = run_encounter(m, m, EncounterSetup(StartPlacement(x0=2.0, y0=2.0)), cfg)
    assert run.positions is None and run.outcome.outcome == "missed"


def test_cli_dem_two_monomers(tmp_path, dem):
    """Two monomers, max size 2: the DEM process until the doublet forms (a few encounters)."""
    out = str(tmp_path / "dem")
    t = time.perf_counter()
    run_cli("--out", out, "--n-particles", "2", "--max-size", "2", "--seed", "0", "--figures", "false")
    print(f"DEM library of one doublet: {time.perf_counter() - t:.1f} s")
    df = read_summary(out)
    assert list(df["n"]) == [2]
    agg = load_aggregate(os.path.join(out, df["file"][0]))
    assert math.isclose(np.linalg.norm(agg.centres[0] - agg.centres[1]), 2 * A, rel_tol=1e-9)
    with open(os.path.join(out, "summary.csv.json")) as fh:
        st = json.load(fh)["statistics"]
    assert st["dem_outcomes"]["aggregated"] == 1 == st["n_merges"]
    assert st["n_misses"] == st["dem_outcomes"]["missed"] + st["dem_outcomes"]["undetermined"]
    import pandas as pd
    ev = pd.read_csv(os.path.join(out, "events.csv"))
    assert len(ev) == st["n_events"] and list(ev["dem_outcome"])[-1] == "aggregated"
    assert ((ev["outcome"] == "merge") == (ev["dem_outcome"] == "aggregated")).all()
    again = str(tmp_path / "dem2")                    # the DEM library is reproducible too
    run_cli("--out", again, "--n-particles", "2", "--max-size", "2", "--seed", "0", "--figures", "false", "--quiet")
    assert library_bytes(again) == library_bytes(out)
