"""Fig 4b's start-distance study (postproc/start_distance.py): the far-field two-sphere relative motion
against its first-order solution and its asymptote (5/3) a^3 / y0^2, and the local slope steepening as
the start comes closer (the paper's 5 (R_i + R_j): about -2.8 at y0 = 5; far upstream: -2)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from postproc import start_distance as sd


def test_velocity_is_the_shear_far_away_and_keeps_x_zero():
    v = sd.relative_velocity(np.array([[0.0, 3.0, -1e4], [0.0, 2.0, 5.0]]))
    assert v[0] == pytest.approx([0.0, 0.0, 3.0], abs=1e-9) and np.all(v[:, 0] == 0.0)


def test_first_order_solution_and_asymptote():
    # small deflections: the full far-field motion follows the first-order rise in A = 5/s^3
    lead = dict(a_fn=lambda s: 5.0 / s ** 3, b_fn=lambda s: 0.0 * s)
    for y0, L in ((10.0, 10.0), (20.0, 10.0), (12.0, 200.0)):
        assert sd.deflection(y0, L, **lead) == pytest.approx(float(sd.first_order_deflection(y0, L)), rel=2e-3)
    # far upstream and far off the axis: (5/3) a^3 / y0^2
    assert sd.deflection(30.0, 3e4) * 30.0 ** 2 == pytest.approx(5.0 / 3.0, rel=1e-2)
    assert float(sd.first_order_deflection(30.0, 1e7)) == pytest.approx(float(sd.asymptote(30.0)), rel=1e-9)


def test_local_slope_steepens_as_the_start_comes_closer(tmp_path):
    st = sd.start_distance_study(window=(4.0, 6.0))
    end = {k: v["slope_at_window_end"] for k, v in st["per_start"].items()}
    assert end["5"] < end["20"] < end["100"]                    # a closer start: a steeper decay
    assert -3.0 < end["5"] < -2.6                               # the paper's -2.7 is a 5 R start's slope
    assert end["100"] == pytest.approx(-2.0, abs=0.05)          # the physical exponent
    o = sd.start_distance_figure(str(tmp_path / "f.png"), study=st)
    side = json.load(open(o.sidecar))
    assert side["starts_R"] == [5.0, 20.0, 100.0] and side["asymptote"] == "(5/3) a^3 / y0^2"
    with pytest.raises(ValueError, match="must be > 0"):
        sd.deflection(0.0, 10.0)
