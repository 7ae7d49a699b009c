"""Rotation in shear (the paper's Figs 7-8): period and aligned fraction on synthetic signals with known
answers, Jeffery's limits, the summary's format; the aggregate picks of engines.studies.rotation."""
import json
import os

import numpy as np
import pandas as pd
import pytest

from postproc import rotation as rot


def test_period_of_a_synthetic_signal_with_known_period():
    x = np.linspace(0.0, 50.0, 5001)
    T = 7.3
    est = rot.measure_period(x, np.cos(2 * np.pi * x / T + 0.4))
    assert est.period == pytest.approx(T, rel=1e-4)
    assert est.n_periods == 6 and "same-direction" in est.method
    assert est.window[1] - est.window[0] == pytest.approx(6 * T, rel=1e-4)


def test_period_ignores_jitter_about_zero():
    x = np.linspace(0.0, 40.0, 8001)
    T = 10.0
    s = np.cos(2 * np.pi * x / T) + 0.02 * np.sin(2 * np.pi * x * 37.0)     # small fast ripple
    where, _ = rot.zero_crossings(x, s)
    assert where.size == 8                                                 # one per half orbit
    assert rot.measure_period(x, s).period == pytest.approx(T, rel=2e-3)


def test_period_fallbacks_say_what_they_measured():
    T = 12.0
    x = np.linspace(0.0, 0.8 * T, 2000)              # one down and one up crossing of cos(2 pi x / T + 0.3)
    est = rot.measure_period(x, np.cos(2 * np.pi * x / T + 0.3))
    assert "twice the spacing" in est.method and est.period == pytest.approx(T, rel=1e-3)
    assert est.n_periods == 0 and est.window[1] - est.window[0] == pytest.approx(T / 2, rel=1e-3)
    # a half orbit holds one aligned phase: its fraction is the orbit's
    assert rot.fraction_within(x, np.cos(2 * np.pi * x / T + 0.3), est.window) == pytest.approx(80 / 360, abs=1e-3)
    x = np.linspace(0.0, 0.45 * T, 2000)             # n1_z never crosses; omega_x has period T/2
    est = rot.measure_period(x, 0.5 + 0.4 * np.cos(2 * np.pi * x / T),
                             omega=np.cos(4 * np.pi * x / T + 0.2))
    assert "omega_x" in est.method
    flat = rot.measure_period(x, np.ones_like(x))
    assert np.isnan(flat.period) and "no period" in flat.method


def test_fraction_on_a_synthetic_orbit():
    # the axis turning at a uniform rate: within 20 deg of the axis (either way) 4 x 20 / 360 of the time
    x = np.linspace(0.0, 3.0, 30001)
    assert rot.fraction_within(x, np.cos(2 * np.pi * x)) == pytest.approx(80 / 360, abs=1e-3)
    assert rot.fraction_within(x, np.cos(2 * np.pi * x), window=(0.0, 1.0)) == pytest.approx(80 / 360, abs=1e-3)


@pytest.mark.parametrize("r", [1.0, 1.6, 3.3, 8.0])
def test_jeffery_limit(r):
    """Jeffery's orbit sampled as a run would be: the measured period is 2 pi (r + 1/r), the measured
    fraction 2 atan(r tan 20 deg) / pi, the mean omega_x / (gamma/2) 2 r / (r^2 + 1); r = 1 is a sphere."""
    T = rot.jeffery_period(r)
    g = np.linspace(0.0, 3.4 * T, 40001)
    n1z, om = rot.jeffery_orbit(g, r, theta0=np.radians(80))
    table = pd.DataFrame({"t_s": g / 10.0, "omega_x": om * 5.0, "n1_z": n1z, "n1_x": 0.0 * g})
    res = rot.analyse_run(table, rate=10.0, aspect_ratio=r)
    assert res["jeffery_period_strain"] == pytest.approx(T, rel=1e-4)
    assert res["orbits_measured"] == 3 and res["orbits"] == pytest.approx(3.4, rel=1e-3)
    assert res["frac_within_20deg"] == pytest.approx(rot.jeffery_fraction(r), abs=2e-3)
    assert res["jeffery_theory_frac_within_20deg"] == pytest.approx(2 * np.arctan(r * np.tan(np.radians(20))) / np.pi)
    win = (g >= 0.0) & (g <= 3 * T)
    assert om[win].mean() == pytest.approx(2 * r / (r * r + 1), rel=1e-3)
    # per complete orbit, the paper's descriptors are Jeffery's (postproc.rotation.jeffery_omega), every orbit
    assert res["orbit_unit"] == "orbit" and res["omega_mean"]["n"] == 3
    for q in ("omega_mean", "omega_min", "omega_max", "slow_fraction"):
        assert res[q]["lo"] == pytest.approx(res[f"jeffery_theory_{q}"], abs=2e-3)
        assert res[q]["hi"] == pytest.approx(res[f"jeffery_theory_{q}"], abs=2e-3)
    assert res["n1z_max"]["lo"] == pytest.approx(1.0, abs=1e-4) and res["n1x_max"]["hi"] == 0.0
    if r == 1.0:
        assert T == pytest.approx(4 * np.pi) and rot.jeffery_fraction(r) == pytest.approx(20 / 90)
        assert np.allclose(om, 1.0)


def test_equivalent_aspect_ratio():
    assert rot.equivalent_aspect_ratio((3.0, 1.0, 1.0)) == pytest.approx(3.0)
    assert rot.equivalent_aspect_ratio((4.0, 2.0, 0.5)) == pytest.approx(4.0)
    with pytest.raises(ValueError):
        rot.jeffery_period(0.0)


def test_summary_format(tmp_path):
    """rotation_summary.json has the interface the report builder reads; the CSV one row per mode."""
    mode = {"jeffery_period_strain": 20.0, "frac_within_20deg": 0.5, "orbits": 3.2, "period_sd_strain": float("nan")}
    aggs = [{"label": "rod-like", "file": "data/aggregates/a.csv", "n": 12, "sa": 3.2,
             "modes": {"rigid": dict(mode), "flexible": dict(mode)}, "figures": ["fig7.png"]}]
    path = rot.write_summary(str(tmp_path), aggs, "quick", 12.5, {"script": "test"})
    data = json.loads(open(path).read())
    assert set(data) == {"aggregates", "scale", "wall_s"} and data["scale"] == "quick"
    a = data["aggregates"][0]
    assert {"label", "file", "n", "sa", "modes", "figures"} <= set(a)
    assert set(a["modes"]) == {"rigid", "flexible"}
    assert a["modes"]["rigid"]["period_sd_strain"] is None        # JSON has no NaN
    assert isinstance(a["modes"]["flexible"]["jeffery_period_strain"], float)
    assert os.path.exists(path + ".json")
    csv = pd.read_csv(tmp_path / "rotation_summary.csv")
    assert list(csv.columns) == list(rot.SUMMARY_COLUMNS) and list(csv["mode"]) == ["rigid", "flexible"]


# --------------------------------------------------------------------------- the study (picks, start, tasks)
from engines.aggregates import builtin_aggregate, place_aggregate, save_aggregate  # noqa: E402
from engines.aggregates.morphology import morphology  # noqa: E402
from engines.config import RunConfig  # noqa: E402
from engines.studies import rotation as study  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

A = 5e-7


def _library(folder, specs):
    """A library folder: the given builtins saved as CSVs and a summary.csv (file, n, sa)."""
    os.makedirs(folder, exist_ok=True)
    rows = []
    for k, spec in enumerate(specs):
        agg = builtin_aggregate(spec, A)
        name = f"agg_{k}.csv"
        save_aggregate(os.path.join(folder, name), agg)
        rows.append({"file": name, "n": agg.n, "sa": morphology(agg.centres, A).shape_anisotropy})
    pd.DataFrame(rows).to_csv(os.path.join(folder, "summary.csv"), index=False)
    return str(folder)


def test_pick_nearest_shape_anisotropy():
    df = pd.DataFrame({"file": ["a.csv", "b.csv", "c.csv", "d.csv"], "n": [12, 12, 6, 12], "sa": [2.1, 3.4, 1.6, 4.5]})
    got = study.pick_aggregate(df, "lib", study.TARGETS[0])
    assert got == {"label": "rod-like", "file": os.path.join("lib", "b.csv"), "n": 12, "sa": 3.4}
    assert study.pick_aggregate(df, "lib", study.TARGETS[1])["file"].endswith("c.csv")
    with pytest.raises(ValueError, match="no 12-sphere aggregate"):
        study.pick_aggregate(df[df["n"] == 6], "lib", study.TARGETS[0])


def test_start_orientation_puts_n1_in_the_shear_plane():
    rng = np.random.default_rng(3)
    x = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [4, 2, 0], [6, 2, 0.3]], dtype=float) * A
    x = Rotation.random(random_state=rng).apply(x)        # an arbitrary triaxial aggregate, arbitrarily turned
    m = morphology(x, A)
    q = study.start_quaternion(m.principal_axes, 70.0)
    m2 = morphology(place_aggregate(x, Rotation.from_quat(q)), A)
    t = np.radians(70.0)
    assert abs(m2.n1 @ np.array([0.0, -np.sin(t), np.cos(t)])) == pytest.approx(1.0, abs=1e-9)
    assert abs(m2.principal_axes[:, 0] @ np.array([1.0, 0.0, 0.0])) == pytest.approx(1.0, abs=1e-9)
    assert m2.shape_anisotropy == pytest.approx(m.shape_anisotropy)


def test_tasks_strain_and_reuse(tmp_path):
    cfg = RunConfig()
    agg = builtin_aggregate("rod:4", A)
    m = morphology(agg.centres, A)
    aggs = [{"label": "rod-like", "file": "x.csv", "morphology": m}]
    tasks = study.rotation_tasks(aggs, cfg, study.SCALES["quick"], str(tmp_path))
    r = study.equivalent_aspect_ratio(m.semi_axes)
    by_mode = {t.mode: t for t in tasks}
    assert by_mode["rigid"].strain == pytest.approx(3.0 * 1.15 * rot.jeffery_period(r), rel=1e-6)
    assert by_mode["flexible"].strain == pytest.approx(1.1 * 1.15 * rot.jeffery_period(r), rel=1e-6)
    assert by_mode["rigid"].cfg.control.max_strain_step == 0.1 and by_mode["flexible"].cfg == cfg
    t = by_mode["rigid"]
    assert not study.done(t)
    os.makedirs(os.path.dirname(t.out))
    pd.DataFrame({"t_s": [0.0]}).to_csv(t.out, index=False)
    from engines.outputs import write_sidecar
    write_sidecar(t.out, {"task": t.record()})
    assert study.done(t)
    write_sidecar(t.out, {"task": dict(t.record(), strain=1.0)})      # a table of another run is not reused
    assert not study.done(t)


def test_bad_scale():
    with pytest.raises(ValueError, match="flexible_orbits"):
        study.RotationScale("x", 1.0, 0.0)


def _bad_library(tmp):
    return ["yade_scripts/rotation.py", "--library", str(_library(tmp / "lib", ["rod:6"])), "--out", str(tmp / "o")]


BAD_INPUTS = [
    ("rotation.py: no library", ["yade_scripts/rotation.py", "--library", "{tmp}/none"], "no aggregate library at"),
    ("rotation.py: library without a 12-sphere aggregate", _bad_library, "has no 12-sphere aggregate"),
    ("rotation.py: --orbits not two numbers", ["yade_scripts/rotation.py", "--rod", "x.csv", "--round", "y.csv",
                                               "--orbits", "3"], "--orbits: give two numbers"),
    ("rotation.py: --jobs 0", ["yade_scripts/rotation.py", "--jobs", "0"], "--jobs must be >= 1"),
    ("rotation re-analysis of a folder without a study", ["-m", "postproc.rotation", "{tmp}"],
     "not a finished rotation study"),
    ("setup figure: bodies start in contact", ["-m", "postproc.setup_figure", "--x0", "0", "--y0", "0",
                                               "--upstream", "0.1", "--out", "{tmp}/f.png"],
     "the bodies start in contact or overlapping"),
]


def test_setup_figure(tmp_path):
    from postproc.setup_figure import main
    png = tmp_path / "fig2.png"
    assert main(["--i", "rod:3", "--j", "doublet", "--x0", "0.3", "--y0", "0.6", "--out", str(png)]) == 0
    meta = json.loads(open(str(png) + ".json").read())
    assert png.stat().st_size > 10_000 and meta["start"]["x0"] == 0.3 and meta["n_i"] == 3
    xj = np.array(meta["xj_m"])
    R = meta["r_out_i_m"] + meta["r_out_j_m"]
    assert np.allclose(xj.mean(axis=0), np.array([0.3, 0.6, -5.0]) * R)


def test_rotation_script_end_to_end(tmp_path):
    """yade_scripts/rotation.py on a tiny library, a fraction of an orbit: every output of the interface."""
    pytest.importorskip("yade")
    import importlib.util
    lib = _library(tmp_path / "lib", ["rod:12", "rod:6", "tetrahedron"])
    spec = importlib.util.spec_from_file_location("rotation_script", "yade_scripts/rotation.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "out"
    argv = ["--library", lib, "--out", str(out), "--orbits", "0.02,0.001", "--jobs", "1"]
    assert mod.main(argv) == 0
    data = json.loads((out / "rotation_summary.json").read_text())
    assert data["scale"] == "custom" and data["wall_s"] > 0
    labels = [a["label"] for a in data["aggregates"]]
    assert labels == ["rod-like", "round"]
    for a in data["aggregates"]:
        assert set(a["modes"]) == {"rigid", "flexible"} and a["n"] == (12 if a["label"] == "rod-like" else 6)
        for f in a["figures"]:
            assert (out / f).exists() and (out / (f + ".json")).exists()
        assert (out / a["modes"]["rigid"]["table"]).exists()
    runs = pd.read_csv(out / study.RUNS_NAME)                   # the campaign CSV: one row per run
    assert list(runs.columns) == list(study.RUN_COLUMNS) and len(runs) == 4
    assert list(runs["key"]) == sorted(f"{a}:{m}" for a in ("rod-like", "round") for m in ("rigid", "flexible"))
    assert set(runs["outcome"]) == {"ok"} and (runs["steps"] > 0).all()
    for row in runs.itertuples():
        assert (out / row.table).exists()
    side = json.loads((out / (study.RUNS_NAME + ".json")).read_text())
    from engines.outputs import file_sha256
    assert side["status"] == "complete" and side["n_rows"] == 4
    assert side["csv_sha256"] == file_sha256(str(out / study.RUNS_NAME)) and "blas_core" in side
    mtime = (out / "tables" / "round_rigid.csv").stat().st_mtime_ns
    assert mod.main(argv) == 0                                   # a rerun reuses the tables
    assert (out / "tables" / "round_rigid.csv").stat().st_mtime_ns == mtime
    assert json.loads((out / (study.RUNS_NAME + ".json")).read_text())["ran_this_session"] == 0
    os.unlink(out / "tables" / "round_flexible.csv")            # a table gone: that run (only) runs again
    assert mod.main(argv) == 0
    assert (out / "tables" / "round_flexible.csv").exists()
    assert (out / "tables" / "round_rigid.csv").stat().st_mtime_ns == mtime
    assert json.loads((out / (study.RUNS_NAME + ".json")).read_text())["ran_this_session"] == 1
    os.unlink(out / (study.RUNS_NAME + ".journal"))              # a finished CSV and its sidecar are proof enough
    mtime = (out / "tables" / "round_flexible.csv").stat().st_mtime_ns
    assert mod.main(argv) == 0
    assert (out / "tables" / "round_flexible.csv").stat().st_mtime_ns == mtime
    assert not (out / (study.RUNS_NAME + ".journal")).exists()
    for f in (study.RUNS_NAME, study.RUNS_NAME + ".json"):      # tables without a campaign record: adopted
        os.unlink(out / f)
    assert mod.main(argv) == 0
    assert (out / "tables" / "round_flexible.csv").stat().st_mtime_ns == mtime
    assert pd.read_csv(out / study.RUNS_NAME).drop(columns="wall_s").equals(runs.drop(columns="wall_s"))
