"""VTK output for ParaView: YADE's VTKRecorder frames and a .pvd time index of
encounter and shear runs; the files exist, parse, and hold one point per sphere."""
import json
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
    ("--vtk-every-strain without --vtk", ["yade_scripts/shear_single.py", "--vtk-every-strain", "0.05"],
     "--vtk-every-strain needs --vtk DIR"),
    ("--vtk-every-strain not positive", ["yade_scripts/shear_single.py", "--vtk", "{tmp}/v", "--vtk-every-strain",
                                         "0"], "--vtk-every-strain must be finite and > 0"),
    ("--vtk-every-strain with --vtk-every", ["yade_scripts/shear_single.py", "--vtk", "{tmp}/v", "--vtk-every", "5",
                                             "--vtk-every-strain", "0.05"], "not both"),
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


def _axis_angle(pts):
    """The angle of a straight rod's axis (first to last sphere) from the flow z towards -y, radians."""
    d = pts[-1] - pts[0]
    return float(np.arctan2(-d[1], d[2]))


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


def test_shear_frames_at_a_strain_interval(tmp_path):
    """--vtk-every-strain: a frame at every k * 0.05 of strain up to the run's strain, from the steps' dense
    output: the count and spacing exact, and the rod where a run with steps 40 x smaller (a frame at every
    step, YADE's recorder) puts it at that time."""
    import dataclasses
    cfg = RunConfig()
    rate = cfg.shear_rate
    rod = builtin_aggregate("rod:3", cfg.radius)
    quat = (0.0, 0.0, 0.7071067811865476, 0.7071067811865476)       # the rod along the gradient y: turning fast
    folder = str(tmp_path / "strain")
    run = yade_runs.run_shear_single(rod, cfg, 2.0, orientation=quat,
                                     vtk=VtkOptions(folder, interval_s=0.05 / rate, meta={"test": "strain"}))
    assert run.steps < 41                                            # fewer steps than frames: interpolated
    frames = check_frames(folder, 3, cfg.radius)
    times = np.array([t for t, _ in frames])
    assert len(frames) == 41 and np.allclose(times * rate, 0.05 * np.arange(41), rtol=0, atol=1e-12)
    meta = json.loads(open(os.path.join(folder, "frame.pvd.json")).read())
    assert meta["vtk_frames"] == 41 and meta["vtk_interval_s"] == pytest.approx(0.05 / rate)
    angles = np.unwrap([_axis_angle(read_vtu(f)[0]) for _, f in frames])
    for _, f in frames:                                              # rigid: the rod keeps its length and centre
        pts = read_vtu(f)[0]
        assert np.linalg.norm(pts[-1] - pts[0]) == pytest.approx(4 * cfg.radius, rel=1e-6)
        assert np.allclose(pts.mean(axis=0), 0.0, atol=1e-6 * cfg.radius)
    fine_cfg = dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, max_strain_step=0.01))
    fine = str(tmp_path / "fine")
    yade_runs.run_shear_single(rod, fine_cfg, 2.0, orientation=quat, vtk=VtkOptions(fine, every=1))
    ref = read_pvd(os.path.join(fine, "frame.pvd"))
    ref_t = np.array([t for t, _ in ref])
    ref_angle = np.unwrap([_axis_angle(read_vtu(f)[0]) for _, f in ref])
    # dense output: 1e-5 rad here; the steps' constant velocities instead (what YADE moves by) are 7e-3 off
    assert np.abs(angles - np.interp(times, ref_t, ref_angle)).max() < 1e-4


def test_flexible_frames_at_a_strain_interval(tmp_path):
    cfg = RunConfig()
    folder = str(tmp_path / "flex")
    yade_runs.run_shear_single(builtin_aggregate("rod:3", cfg.radius), cfg, 0.02, mode="flexible",
                               vtk=VtkOptions(folder, interval_s=0.005 / cfg.shear_rate))
    frames = check_frames(folder, 3, cfg.radius)
    assert len(frames) == 5
    assert (read_vtu(frames[-1][1])[1]["clumpId"] == -1).all()      # free spheres: no clump


def test_interval_options_refused():
    with pytest.raises(ValueError, match="interval_s must be finite and > 0"):
        VtkOptions("x", interval_s=0.0)
    with pytest.raises(ValueError, match="not both"):
        VtkOptions("x", every=5, interval_s=1.0)
