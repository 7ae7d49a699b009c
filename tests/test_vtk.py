"""VTK output for ParaView: YADE's VTKRecorder frames and a .pvd time index of
encounter and shear runs; the files exist, parse, and hold one point per sphere."""
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from engines.aggregates import builtin_aggregate
from engines.config import RunConfig
from engines.encounter import EncounterSetup, StartPlacement, StopCriteria

yade_runs = pytest.importorskip("engines.yade.runs")
from engines.yade.vtk import VtkOptions  # noqa: E402

BAD_INPUTS = [
    ("--vtk-every without --vtk", ["yade_scripts/encounter.py", "--vtk-every", "5"], "--vtk-every needs --vtk DIR"),
    ("--vtk-every below 1", ["yade_scripts/shear_single.py", "--vtk", "{tmp}/v", "--vtk-every", "0"],
     "--vtk-every must be >= 1"),
    ("--vtk folder that cannot be written", ["yade_scripts/shear_single.py", "--vtk", "/proc/vtk"],
     "--vtk '/proc/vtk' cannot be written"),
]


def read_vtu(path):
    """A tiny reader of YADE's ASCII .vtu: points (N, 3) and the point-data arrays by name."""
    piece = ET.parse(path).getroot().find("UnstructuredGrid/Piece")
    n = int(piece.get("NumberOfPoints"))
    pts = np.array(piece.find("Points/DataArray").text.split(), dtype=float).reshape(-1, 3)
    data = {a.get("Name"): np.array(a.text.split(), dtype=float) for a in piece.find("PointData")}
    assert pts.shape[0] == n
    return pts, data


def read_pvd(path):
    """(time, file) of every DataSet of a .pvd, files relative to its folder."""
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), os.path.join(os.path.dirname(path), d.get("file")))
            for d in root.find("Collection")]


def check_frames(folder, n_spheres, radius):
    pvd = os.path.join(folder, "frame.pvd")
    assert os.path.exists(pvd + ".json")
    frames = read_pvd(pvd)
    times = [t for t, _ in frames]
    assert len(frames) >= 2 and times == sorted(times) and times[0] == 0.0
    for _, f in frames:
        pts, data = read_vtu(f)
        assert pts.shape == (n_spheres, 3)
        assert np.allclose(data["radii"], radius)
        assert len(set(data["id"])) == n_spheres
    return frames


def test_shear_run_vtk_frames(tmp_path):
    cfg = RunConfig()
    rod = builtin_aggregate("rod:3", cfg.radius)
    for mode in ("rigid", "flexible"):
        folder = str(tmp_path / mode)
        run = yade_runs.run_shear_single(rod, cfg, 0.05 if mode == "flexible" else 2.0, mode=mode,
                                         vtk=VtkOptions(folder, every=2, meta={"test": mode}))
        frames = check_frames(folder, 3, cfg.radius)
        assert len(frames) == run.steps // 2 + 1 + (run.steps % 2 != 0)      # the start, every 2nd step, the last
        pts, data = read_vtu(frames[-1][1])
        assert (data["clumpId"] >= 0).all() if mode == "rigid" else (data["clumpId"] == -1).all()
        # the last frame is the run's end state: the rod's centre stays at the origin, its length 4a
        assert np.allclose(pts.mean(axis=0), 0.0, atol=1e-3 * cfg.radius)
        assert np.linalg.norm(pts[0] - pts[-1]) == pytest.approx(4 * cfg.radius, rel=1e-3)


def test_encounter_vtk_frames(tmp_path):
    cfg = RunConfig()
    m = builtin_aggregate("monomer", cfg.radius)
    d = builtin_aggregate("doublet", cfg.radius)
    folder = str(tmp_path / "enc")
    setup = EncounterSetup(StartPlacement(x0=0.9, y0=0.9, upstream=2.0), StopCriteria(max_strain=2.0))
    run = yade_runs.run_encounter(m, d, setup, cfg, vtk=VtkOptions(folder, every=1))
    frames = check_frames(folder, 3, cfg.radius)
    assert len(frames) == run.outcome.steps + 1
    assert frames[-1][0] == pytest.approx(run.outcome.t_end_s)
