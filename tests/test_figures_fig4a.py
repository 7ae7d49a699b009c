"""Fig 4a (postproc/figures.py): the monomer's trajectories released at x0 = 0 (the --extra-y0 runs, files
ix-1_iy*_rep*.csv), missed ones only, y/a against z/a; the grid's off-axis runs are left out."""
from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd

from postproc import figures as figs

A = 5e-7


def _traj(folder, name, x0, y0, outcome):
    z = np.linspace(-10, 4, 12) * A
    y = (y0 + 0.1 * np.exp(-(z / A) ** 2 / 8)) * A
    pd.DataFrame({"t_s": np.arange(12.0), "x_m": x0 * A, "y_m": y, "z_m": z, "min_gap_m": 1e-7}).to_csv(
        os.path.join(folder, name), index=False)
    with open(os.path.join(folder, name + ".json"), "w") as fh:
        json.dump({"outcome": outcome, "config": {"colloids": {"radius": A}}}, fh)


def test_fig4a_draws_the_x0_zero_misses_only(tmp_path):
    d = tmp_path / "mm.csv.traj"
    d.mkdir()
    _traj(str(d), "ix-1_iy0_rep0.csv", 0.0, 3.0, "missed")
    _traj(str(d), "ix-1_iy1_rep0.csv", 0.0, 6.0, "missed")
    _traj(str(d), "ix-1_iy2_rep0.csv", 0.0, 1.0, "aggregated")
    _traj(str(d), "ix2_iy3_rep0.csv", 0.5, 0.8, "missed")
    trs = figs.load_trajectories(str(d))
    o = figs.trajectories_figure(trs, str(tmp_path / "f4a.png"), x0_zero_only=True)
    side = json.load(open(o.sidecar))
    assert sorted(os.path.basename(f) for f in side["files"]) == ["ix-1_iy0_rep0.csv", "ix-1_iy1_rep0.csv"]
    assert side["choices"]["x0_zero_only"] and side["choices"]["units"] == "primary radius a"
    every = json.load(open(figs.trajectories_figure(trs, str(tmp_path / "all.png")).sidecar))
    assert len(every["files"]) == 3                                  # without the choice: every missed run
