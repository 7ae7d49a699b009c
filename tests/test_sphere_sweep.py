"""The monomer-monomer alpha over flow conditions (engines/studies/sphere_sweep.py, yade_scripts/sphere_sweep.py,
postproc/sphere_sweep.py): tasks, a tiny real sweep end to end with its resume, the figure's slopes."""
from __future__ import annotations

import json
import math
import os
import subprocess

import pandas as pd
import pytest

from engines.studies.sphere_sweep import sweep_tasks
from postproc.sphere_sweep import local_slopes, read_sweep, sweep_figure

from paths import ENV, PY, ROOT

SCRIPT = os.path.join(ROOT, "yade_scripts", "sphere_sweep.py")


def test_tasks_name_every_condition():
    t = sweep_tasks([1.0, 10.0], [2e-8, None], ["none"])
    assert [x.key for x in t] == ["g1_cut2e-08_none", "g10_cut2e-08_none", "g1_cutnone_none", "g10_cutnone_none"]
    with pytest.raises(ValueError, match="twice"):
        sweep_tasks([1.0, 1.0], [None], ["none"])
    with pytest.raises(ValueError, match="> 0"):
        sweep_tasks([-1.0], [None], ["none"])


def test_a_tiny_sweep_end_to_end_and_its_resume(tmp_path):
    out = str(tmp_path / "sw.csv")
    cmd = [PY, SCRIPT, "--shear-rates", "10,1000", "--cutoffs", "2e-8", "--retardations", "schenkel-kitchener",
           "--rel-tol", "0.05", "--out", out, "--jobs", "1", "--quiet"]
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    df = read_sweep(out)
    assert len(df) == 2 and set(df["shear_rate"]) == {10.0, 1000.0}
    ca = dict(zip(df["shear_rate"], df["attraction"]))
    assert ca[10.0] == pytest.approx(0.97e-20 / (36 * math.pi * 1e-3 * 10 * 0.5e-6 ** 3), rel=1e-12)
    assert ca[1000.0] == pytest.approx(ca[10.0] / 100, rel=1e-12)
    row = df[df["shear_rate"] == 10.0].iloc[0]
    assert abs(row["alpha"] - 0.2721) < 0.05 * 0.2721 + row["err"]     # the rel-tol 1e-3 value, at this tolerance
    side = json.load(open(out + ".json"))
    assert side["status"] == "complete" and "attraction" in side["groups"]
    before = open(out, "rb").read()
    r2 = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0, r2.stderr[-2000:]
    assert open(out, "rb").read() == before                                 # finished: the same rows ...
    assert json.load(open(out + ".json")).get("ran_this_session", 0) == 0   # ... and nothing rerun
    png = sweep_figure(df, str(tmp_path / "f.png"), {"source_csv": out})
    assert os.path.getsize(png) > 1000 and "local_slopes" in json.load(open(png + ".json"))


def test_bad_lists_one_line_each(tmp_path):
    for args, msg in ((["--shear-rates", "ten"], "not a number"), (["--retardations", "bogus"], "retardation"),
                      (["--cutoffs", "x"], "not a number or none")):
        r = subprocess.run([PY, SCRIPT, *args, "--out", str(tmp_path / "x.csv")], env=ENV, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_local_slopes_of_a_power_law():
    df = pd.DataFrame({"attraction": [1e-4, 1e-3, 1e-2], "alpha": [0.1 * 1e-4 ** 0.18, 0.1 * 1e-3 ** 0.18,
                                                                     0.1 * 1e-2 ** 0.18],
                       "cutoff": "no cutoff", "retardation": "none"})
    (curve, slopes), = local_slopes(df).items()
    assert [s for _, s in slopes] == pytest.approx([0.18, 0.18], rel=1e-12)
