"""Rotation in shear (issue 12 section 3): period and aligned fraction on synthetic signals with known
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
    table = pd.DataFrame({"t_s": g / 10.0, "omega_x": om * 5.0, "n1_z": n1z})
    res = rot.analyse_run(table, rate=10.0, aspect_ratio=r)
    assert res["jeffery_period_strain"] == pytest.approx(T, rel=1e-4)
    assert res["orbits_measured"] == 3 and res["orbits"] == pytest.approx(3.4, rel=1e-3)
    assert res["frac_within_20deg"] == pytest.approx(rot.jeffery_fraction(r), abs=2e-3)
    assert res["jeffery_theory_frac_within_20deg"] == pytest.approx(2 * np.arctan(r * np.tan(np.radians(20))) / np.pi)
    win = (g >= 0.0) & (g <= 3 * T)
    assert om[win].mean() == pytest.approx(2 * r / (r * r + 1), rel=1e-3)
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
