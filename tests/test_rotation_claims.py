"""Figs 7-8 in the paper's own descriptors: per-orbit statistics, Jeffery's omega_x, the claims in like
quantities, the figures (7a-c, 8a-c) and the re-analysis of a finished study from its tables."""
import json
import os

import numpy as np
import pandas as pd
import pytest

from engines.aggregates import builtin_aggregate, save_aggregate
from engines.outputs import write_sidecar
from postproc import paper_claims as pc
from postproc import rotation as rot
from postproc.report import build_report, unlike, verdict

RATE = 10.0


def _table(r, orbits=3.4, drift=0.0, theta0=np.radians(80)):
    """A run's table for Jeffery's spheroid r; ``drift``: the omega amplitude shrinks by that fraction per
    orbit (a deterministic run whose descriptors vary from orbit to orbit)."""
    T = rot.jeffery_period(r)
    g = np.linspace(0.0, orbits * T, 40001)
    n1z, om = rot.jeffery_orbit(g, r, theta0)
    mean = 2 * r / (r * r + 1)
    om = mean + (om - mean) * (1 - drift * g / T)
    return pd.DataFrame({"t_s": g / RATE, "omega_x": om * RATE / 2, "n1_z": n1z, "n1_x": 0.0 * g})


def test_jeffery_omega_closed_forms():
    """Mean 2r/(r^2+1), min 2/(r^2+1), max 2r^2/(r^2+1); the time below k from tan(theta) = tan(psi)/r with
    psi uniform: sin^2 theta < S = (k (r^2+1)/2 - 1)/(r^2 - 1), fraction 2 atan(r sqrt(S/(1-S)))/pi."""
    for r in (2.0, 3.89, 6.0):
        j = rot.jeffery_omega(r)
        g = np.linspace(0.0, rot.jeffery_period(r), 400001)
        om = rot.jeffery_orbit(g, r)[1]
        assert j["omega_mean"] == pytest.approx(om.mean(), rel=1e-4)
        assert j["omega_min"] == pytest.approx(om.min(), rel=1e-6) and j["omega_max"] == pytest.approx(om.max(), rel=1e-6)
        S = (0.5 * (r * r + 1) / 2 - 1) / (r * r - 1)
        assert j["slow_fraction"] == pytest.approx(2 * np.arctan(r * np.sqrt(S / (1 - S))) / np.pi, abs=1e-4)
    assert rot.jeffery_omega(3.89)["omega_mean"] == pytest.approx(0.482, abs=1e-3)     # the rod's spheroid
    assert rot.jeffery_omega(1.0)["slow_fraction"] == 0.0


def test_orbit_windows_and_half_orbits():
    x = np.linspace(0.0, 3.2, 32001)
    wins, unit = rot.orbit_windows(x, np.cos(2 * np.pi * x + 0.3))
    assert unit == "orbit" and len(wins) == 2 and all(b - a == pytest.approx(1.0, abs=1e-3) for a, b in wins)
    wins, unit = rot.orbit_windows(x[x < 0.9], np.cos(2 * np.pi * x[x < 0.9] + 0.3))     # one crossing each way
    assert unit == "half orbit" and len(wins) == 1 and wins[0][1] - wins[0][0] == pytest.approx(0.5, abs=1e-3)
    wins, unit = rot.orbit_windows(x[x < 1.5], np.cos(2 * np.pi * x[x < 1.5] + 0.3))     # one complete orbit
    assert unit == "half orbit" and len(wins) == 2                 # its two halves: a spread
    assert rot.orbit_windows(x[:100], np.ones(100)) == ([], "none")


def test_descriptors_vary_orbit_to_orbit():
    """A deterministic run whose amplitude drifts: the range per orbit differs, so lo < hi (never a point)."""
    res = rot.analyse_run(_table(4.0, drift=0.1), RATE, 4.0)
    per = res["per_orbit"]["omega_range"]
    assert len(per) == 3 and per[0] > per[1] > per[2]
    assert res["omega_range"]["lo"] == min(per) < res["omega_range"]["hi"] == max(per)
    assert res["aligned_when_slow"]["lo"] > 0                      # slow when n1 lies along the flow
    assert rot.spread([]) == {"mean": pytest.approx(np.nan, nan_ok=True), "lo": pytest.approx(np.nan, nan_ok=True),
                              "hi": pytest.approx(np.nan, nan_ok=True), "n": 0}


def _summary(tmp_path, modes=("flexible", "rigid"), r_rod=4.0, r_round=1.2, orbits=3.4):
    aggs = []
    for label, n, sa, r in (("rod-like", 12, 3.3, r_rod), ("round", 6, 1.5, r_round)):
        ms = {m: rot.analyse_run(_table(r, orbits=orbits, drift=0.05), RATE, r) for m in modes}
        aggs.append({"label": label, "file": f"{label}.csv", "n": n, "sa": sa, "aspect_ratio": r, "modes": ms,
                     "figures": []})
    return json.loads(open(rot.write_summary(str(tmp_path), aggs, "quick", 1.0, {"t": 1})).read())


def test_claims_compare_like_quantities(tmp_path):
    """The paper's descriptors: the rod's larger omega range and long slow phase, slow when aligned, all
    agree for spheroids r = 4 vs 1.2; 'omega_x fluctuates around gamma/2' does not hold for the rod (Jeffery
    2r/(r^2+1) = 0.47), said so; the paper's mode (flexible) carries the plain keys; intervals span orbits."""
    claims = {c.key: c for c in pc.rotation_claims(_summary(tmp_path))}
    assert set(claims) == {f"{k}{s}" for k in ("fig7-8-omega-range", "fig7-8-slow-time", "fig7-aligned-when-slow",
                                               "fig7-8-mean-omega") for s in ("", "-rigid")}
    for key in ("fig7-8-omega-range", "fig7-8-slow-time", "fig7-aligned-when-slow"):
        c = claims[key]
        assert verdict(c) == "agree" and c.low < c.ours < c.high, key       # an interval, not a point
        assert "the paper's: bonded spheres" in c.statement and "per complete orbit" in c.reason
    m = claims["fig7-8-mean-omega"]
    assert m.paper_value == 1.0 and verdict(m) == "disagree"
    assert m.high < 1.0 and "2r/(r^2+1) = 0.471" in m.reason and "not for elongated ones" in m.reason
    for key, c in claims.items():       # like with like in the paper's mode; the rigid clump is another set-up
        assert (unlike(c.paper_basis, c.our_basis) == []) == (not key.endswith("-rigid")), key
    rigid = claims["fig7-8-omega-range-rigid"]
    assert "(a rigid clump)" in rigid.statement and rigid.verdict == "cannot tell" and "another set-up" in rigid.reason
    side = json.loads(open(build_report(str(tmp_path / "r.md"), "t", list(claims.values())) + ".json").read())
    got = {c["key"]: c["verdict"] for c in side["claims"]}          # the report builder takes them as they are
    assert got["fig7-8-omega-range"] == "agree" and got["fig7-8-mean-omega"] == "disagree"
    assert {v for k, v in got.items() if k.endswith("-rigid")} == {"cannot tell"}


def test_claims_without_the_data(tmp_path):
    assert all(verdict(c) == "cannot tell" and "not run" in c.reason for c in pc.rotation_claims(None))
    rigid_only = pc.rotation_claims(_summary(tmp_path, modes=("rigid",)))
    flex = [c for c in rigid_only if not c.key.endswith("-rigid")]
    assert all(verdict(c) == "cannot tell" and "flexible mode" in c.reason for c in flex)
    old = {"aggregates": [{"label": "rod-like", "modes": {"flexible": {"frac_within_20deg": 0.3}}},
                          {"label": "round", "modes": {"flexible": {"frac_within_20deg": 0.3}}}]}
    assert all(verdict(c) == "cannot tell" for c in pc.rotation_claims(old))   # a summary without per-orbit data
    half = pc.rotation_claims(_summary(tmp_path / "half", orbits=0.6))   # one half orbit (quick scale's flexible)
    assert all(c.low is None and verdict(c) == "cannot tell" and "no orbit-to-orbit spread" in c.reason for c in half)
    assert all(c.ours is not None and "half orbit" in c.reason for c in half)


def test_figures_named_after_the_paper(tmp_path):
    tables = {"rigid": _table(4.0), "flexible": _table(4.0)}
    agg = builtin_aggregate("rod:4", 5e-7)
    info = {"label": "rod-like", "n": 4, "sa": 3.0, "aspect_ratio": 4.0}
    pngs = rot.rotation_figures(info, tables, RATE, str(tmp_path), {"t": 1}, start=(agg.centres, agg.radius))
    assert [os.path.basename(p) for p in pngs] == ["fig7a_omega_x_rod-like.png", "fig7b_n1_z_rod-like.png",
                                                   "fig7c_rod-like.png"]
    for p in pngs:
        assert os.path.getsize(p) > 5000 and os.path.exists(p + ".json")
    side = json.loads(open(pngs[2] + ".json").read())
    assert np.allclose(np.abs(side["n1"]), [1, 0, 0], atol=1e-9) and len(side["centres_over_a"]) == 4
    pngs = rot.rotation_figures(dict(info, label="round"), tables, RATE, str(tmp_path), {})
    assert [os.path.basename(p)[:5] for p in pngs] == ["fig8a", "fig8b"]
    with pytest.raises(ValueError, match="no paper figure"):
        rot.rotation_figures(dict(info, label="other"), tables, RATE, str(tmp_path), {})


def test_reanalyse_a_finished_study(tmp_path):
    """python3 -m postproc.rotation OUT: the summary and figures again from the tables, nothing run; the
    figures of the former names removed."""
    out = tmp_path / "rot"
    (out / "tables").mkdir(parents=True)
    aggs = []
    for label, spec, r in (("rod-like", "rod:6", 4.0), ("round", "tetrahedron", 1.2)):
        f = str(tmp_path / f"{label}.csv")
        save_aggregate(f, builtin_aggregate(spec, 5e-7))
        modes = {}
        for mode in ("rigid", "flexible"):
            tab = out / "tables" / f"{label}_{mode}.csv"
            _table(r).to_csv(tab, index=False)
            write_sidecar(str(tab), {"task": {"quat": [0, 0, 0, 1], "config": {"shear_rate": RATE}}})
            modes[mode] = {"jeffery_period_strain": 1.0, "frac_within_20deg": 0.1, "steps": 5, "wall_s": 1.0,
                           "table": f"tables/{label}_{mode}.csv"}
        (out / f"fig7_omega_x_{label}.png").write_bytes(b"old")
        aggs.append({"label": label, "file": f, "n": 6, "sa": 2.0, "aspect_ratio": r, "modes": modes,
                     "figures": [f"fig7_omega_x_{label}.png"]})
    rot.write_summary(str(out), aggs, "full", 100.0, {"scale": {"name": "full", "tilt_deg": 70.0}})
    assert rot.main([str(out)]) == 0
    data = json.loads((out / "rotation_summary.json").read_text())
    assert data["wall_s"] == 100.0 and data["scale"] == "full"
    rod = data["aggregates"][0]
    assert rod["figures"] == ["fig7a_omega_x_rod-like.png", "fig7b_n1_z_rod-like.png", "fig7c_rod-like.png"]
    assert rod["modes"]["rigid"]["omega_mean"]["n"] == 3 and rod["modes"]["rigid"]["steps"] == 5
    assert not (out / "fig7_omega_x_rod-like.png").exists() and (out / "fig8c_round.png").exists()
    csv = pd.read_csv(out / "rotation_summary.csv")
    assert list(csv.columns) == list(rot.SUMMARY_COLUMNS) and (csv["orbits_analysed"] == 3).all()
