"""--dump: a run's trajectory as a LAMMPS text dump and as extended XYZ (engines.yade.dump), read back by ASE:
frames at the fixed strain interval, rigid bodies rigid in every frame (the dense output placed inside the
steps), the last frame the run's end, the sidecar's frame record."""
import importlib.util
import json
import os

import numpy as np
import pytest

from engines.aggregates import builtin_aggregate
from engines.config import RunConfig
from engines.encounter import EncounterSetup, StartPlacement, StopCriteria
from paths import ROOT

yade_runs = pytest.importorskip("engines.yade.runs")
ase_io = pytest.importorskip("ase.io")
from engines.yade.dump import DumpOptions  # noqa: E402


def frames_of(path):
    """(positions (F, N, 3), radius column or None, body column, infos) of every frame, read by ASE."""
    if path.endswith(".xyz"):
        images = ase_io.read(path, index=":", format="extxyz")
        return (np.array([im.get_positions() for im in images]), images[0].arrays["radius"],
                images[0].arrays["body"], [im.info for im in images])
    images = ase_io.read(path, index=":", format="lammps-dump-text")
    return np.array([im.get_positions() for im in images]), None, None, None


def pair_distances(x, body):
    same = body[:, None] == body[None, :]
    d = np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=-1)
    return d[:, same]


@pytest.mark.parametrize("ext", ["dump", "xyz"])
def test_encounter_dump(tmp_path, ext):
    cfg = RunConfig()
    a = cfg.radius
    setup = EncounterSetup(StartPlacement(x0=0.1, y0=0.3, quat_i=(0, 0, 0, 1), quat_j=(0, 0.3, 0, 0.95393920141695)),
                           StopCriteria())
    path = str(tmp_path / f"enc.{ext}")
    every = 0.7
    run = yade_runs.run_encounter(builtin_aggregate("rod:3", a), builtin_aggregate("doublet", a), setup, cfg,
                                  return_positions=True, trajectory=True,
                                  dump=DumpOptions(path, every, {"script": "test"}))
    x, radius, body, infos = frames_of(path)
    side = json.load(open(path + ".json"))
    strain = np.array(side["frame_strain"])
    assert side["dump_frames"] == len(x) >= 5 and side["outcome"] == run.outcome.outcome
    grid = strain[:-1] / every
    assert np.allclose(grid, np.arange(len(grid)), rtol=0, atol=1e-9)      # a fixed strain interval ...
    assert strain[-1] == pytest.approx(run.outcome.strain_end, rel=1e-12)  # ... and the run's end
    assert x.shape[1] == 5
    assert np.array_equal(x[-1], np.vstack(run.positions))                 # 17 digits: the same floats
    labels = np.array([1, 1, 1, 2, 2])
    d = pair_distances(x, labels)                                           # rigid in every frame
    assert np.allclose(d, d[0], rtol=0, atol=1e-12 * a)
    com = np.array([f[labels == 2].mean(axis=0) - f[labels == 1].mean(axis=0) for f in x])
    assert com[0][2] < -5 * a and np.all(np.diff(com[:, 2]) > 0)           # j comes in from upstream
    # each frame inside its step, where the steps' own end points put it (t_s: the step boundaries)
    tr = run.trajectory
    t, rel = tr["t_s"].to_numpy(), tr[["x_m", "y_m", "z_m"]].to_numpy()
    for k, tk in enumerate(strain[1:-1] / cfg.shear_rate, start=1):
        m = min(np.searchsorted(t, tk) - 1, len(t) - 2)
        w = (tk - t[m]) / (t[m + 1] - t[m])
        step = np.linalg.norm(rel[m + 1] - rel[m])
        assert np.linalg.norm(com[k] - (rel[m] + w * (rel[m + 1] - rel[m]))) <= 0.05 * step + 1e-9 * a, k
    if ext == "xyz":
        assert np.array_equal(body, labels) and np.all(radius == a)
        assert [i["frame"] for i in infos] == list(range(len(x))) and infos[1]["strain"] == pytest.approx(every)
        assert infos[0]["units"] == "m" and infos[0]["script"] == "test"
    else:
        text = open(path).read()
        assert text.count("ITEM: UNITS\nsi\n") == len(x) and "ITEM: ATOMS id type mol x y z radius\n" in text


@pytest.mark.parametrize("mode", ["rigid", "flexible"])
def test_shear_dump(tmp_path, mode):
    cfg = RunConfig()
    path = str(tmp_path / "shear.dump")
    run = yade_runs.run_shear_single(builtin_aggregate("rod:3", cfg.radius), cfg, 1.0, mode=mode,
                                     orientation=(0, -0.7071067811865476, 0, 0.7071067811865476),
                                     dump=DumpOptions(path, 0.25))
    x = frames_of(path)[0]
    side = json.load(open(path + ".json"))
    assert len(x) == side["dump_frames"] >= 5 and side["mode"] == mode
    assert np.allclose(side["frame_strain"][:5], [0, 0.25, 0.5, 0.75, 1.0], rtol=0, atol=1e-9)
    d = np.linalg.norm(x[:, 0] - x[:, 1], axis=-1)
    if mode == "rigid":
        assert np.allclose(pair_distances(x, np.ones(3, int)), 0 + pair_distances(x, np.ones(3, int))[0],
                           rtol=0, atol=1e-12 * cfg.radius)
    else:
        assert np.allclose(d, 2 * cfg.radius, rtol=1e-2)                    # bonded: close to touching
    n1 = x[:, 2] - x[:, 0]
    assert not np.allclose(n1[0], n1[-1], rtol=0, atol=1e-3 * cfg.radius)   # it turned
    assert run.steps > 0


def test_dump_option_through_the_script(tmp_path):
    spec = importlib.util.spec_from_file_location("_dump_shear", os.path.join(ROOT, "yade_scripts", "shear_single.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    path = str(tmp_path / "s.xyz")
    assert mod.main(["--agg", "doublet", "--strain", "0.5", "--dump", path, "--dump-every-strain", "0.25"]) == 0
    x, radius, body, infos = frames_of(path)
    assert len(x) >= 3 and infos[2]["strain"] == pytest.approx(0.5) and infos[0]["script"] == "shear_single.py"
    assert infos[-1]["strain"] >= 0.5           # the run's last step may pass --strain: its end is the last frame
    assert json.load(open(path + ".json"))["config"]["shear_rate"] == 10.0
