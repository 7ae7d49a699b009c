"""Fig 4b done right (postproc/figures.py): the deflection of missed runs released at x0 = 0 (the
collision map's --extra-y0 rows, ix = -1), a stated fit window, the local slope, and a campaign
without such runs reported as such instead of a fit of the grid's off-axis runs.  Synthetic
campaigns (tests/synthetic.py): deflection = prefactor * y0^exponent exactly."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from postproc import efficiency as eff
from postproc import figures as figs
import synthetic as syn

EXTRA = (1.2, 1.5, 2.0, 3.0, 4.0, 6.0)


def _campaign(tmp_path, name="mono", extra_y0=EXTRA, exponent=-2.7, **kw):
    df = syn.synthetic_campaign(grid_n=6, reps=1, hit_radius=0.6, deflection_exponent=exponent,
                                extra_y0=extra_y0, **kw)
    return eff.load_campaign(syn.write_campaign(str(tmp_path / f"{name}.csv"), df))


def test_fit_uses_only_the_x0_zero_runs(tmp_path):
    # grid runs (x0 > 0) follow another law than the x0 = 0 runs: only the latter may be fitted
    c = _campaign(tmp_path, exponent=-2.7)
    grid = c.df["outcome"] == "missed"
    c.df.loc[grid, "max_y_dev"] = 0.3 * c.df.loc[grid, "y0"] ** -0.6
    tab = figs.deflection_table(c, on_axis_only=False)
    an = figs.analyse_deflection(tab)
    assert an.status == "fitted" and an.n_off_axis == int(grid.sum()) > 0
    assert sorted(an.table["y0"]) == pytest.approx(EXTRA) and np.all(an.table["x0"] == 0)
    assert an.fit.exponent == pytest.approx(-2.7, abs=1e-9) and an.fit.n_points == len(EXTRA)
    assert (an.fit.y0_min, an.fit.y0_max) == (figs.FIG4B_Y0_MIN, 6.0) and "beyond the grid" in an.fit.how
    o = figs.deflection_figure(tab, str(tmp_path / "defl.png"), analysis=an, meta=c.meta)
    side = json.load(open(o.sidecar))
    assert side["status"] == "fitted" and side["fit"]["exponent"] == pytest.approx(-2.7, abs=1e-9)
    assert side["fit_window"]["y0_min"] == 1.0 and side["fit_window"]["y0_max"] == 6.0
    assert side["n_points"] == len(EXTRA) and side["n_off_axis_not_used"] == int(grid.sum())
    # a stated window is the window used
    an2 = figs.analyse_deflection(tab, y0_min=1.4, y0_max=4.0)
    assert an2.fit.n_points == 4 and (an2.fit.y0_min, an2.fit.y0_max) == (1.4, 4.0) and an2.fit.how == "given range"


def test_local_slope_of_an_exact_power_law_is_its_exponent(tmp_path):
    y0 = np.repeat([0.8, 1.2, 2.0, 3.5, 7.0], 3)              # repetitions at each y0
    s = figs.local_slope(y0, 0.05 * y0 ** -1.9)
    assert len(s) == 4 and s["slope"].to_numpy() == pytest.approx(-1.9, abs=1e-12)
    assert s["y0"].to_numpy() == pytest.approx(np.sqrt([0.8 * 1.2, 1.2 * 2.0, 2.0 * 3.5, 3.5 * 7.0]))
    # a broken power law shows in the local slope
    d = np.where(y0 < 1.5, 0.05 * y0 ** -1.0, 0.05 * 1.5 ** 1.0 * y0 ** -3.0)
    assert figs.local_slope(y0, d)["slope"].iloc[-1] == pytest.approx(-3.0)
    c = _campaign(tmp_path, exponent=-2.3)
    an = figs.analyse_deflection(figs.deflection_table(c))
    assert an.slope["slope"].to_numpy() == pytest.approx(-2.3, abs=1e-9)
    side = json.load(open(figs.deflection_figure(an.table, str(tmp_path / "d.png"), analysis=an).sidecar))
    assert [r["slope"] for r in side["local_slope"]] == pytest.approx([-2.3] * (len(EXTRA) - 1))


def test_no_x0_zero_runs_is_reported_not_fitted(tmp_path, capsys):
    c = _campaign(tmp_path, extra_y0=())
    tab = figs.deflection_table(c, on_axis_only=False)
    assert len(tab) > 0 and not tab["on_axis"].any()            # grid misses exist, none at x0 = 0
    an = figs.analyse_deflection(tab)
    assert an.status == "no x0 = 0 runs" and an.fit is None and "--extra-y0" in an.note
    o = figs.deflection_figure(tab, str(tmp_path / "none.png"), analysis=an)
    side = json.load(open(o.sidecar))
    assert side["fit"] is None and side["status"] == "no x0 = 0 runs" and "--extra-y0" in side["note"]
    assert os.path.exists(o.png)
    # the command line writes the figure and says why there is no fit
    assert figs.main([c.path, "--out", str(tmp_path / "out"), "--n-boot", "20"]) == 0
    assert "no x0 = 0 runs" in capsys.readouterr().out
    assert json.load(open(tmp_path / "out" / "mono_deflection.png.json"))["fit"] is None


def test_extra_rows_never_enter_alpha(tmp_path):
    a = eff.collision_efficiency(_campaign(tmp_path, "a", extra_y0=()), n_boot=20).alpha
    b = eff.collision_efficiency(_campaign(tmp_path, "b"), n_boot=20).alpha
    assert a == b
