"""OVITO's own readers on our files: a trajectory dump and extended XYZ (two frames, as ``--dump`` writes them)
and a LAMMPS data file (atom_style sphere): particle count, positions, radius and the aggregate column.

OVITO's Python module (``pip install ovito``) brings its own numpy and Qt, newer than Debian 12's, so it lives
in a virtual environment of its own: the check runs in the interpreter named by ``OVITO_PYTHON`` (e.g.
``/usr/bin/python3 -m venv --system-site-packages ovito-venv; ovito-venv/bin/pip install ovito;
OVITO_PYTHON=$PWD/ovito-venv/bin/python``), or in this one where ``ovito`` imports; skipped otherwise.
"""
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from engines.aggregates import builtin_aggregate, save_any
from engines.aggregates.formats import dump_frame_text, extxyz_frame_text

OVITO_SCRIPT = r"""
import json, sys
from ovito.io import import_file
out = {}
for path in sys.argv[1:]:
    pipe = import_file(path, **({"atom_style": "sphere"} if path.endswith(".data") else {}))
    frames = []
    for f in range(pipe.source.num_frames):
        d = pipe.compute(f)
        p = d.particles
        frames.append({"props": {k: p[k][...].tolist() for k in p.keys()},
                       "attrs": {k: v for k, v in d.attributes.items() if isinstance(v, (int, float, str))}})
    out[path] = frames
print("OVITO-JSON " + json.dumps(out))
"""


def ovito_python():
    exe = os.environ.get("OVITO_PYTHON")
    if exe:
        return exe
    if importlib.util.find_spec("ovito") is not None:
        return sys.executable
    pytest.skip("OVITO's Python module is not importable here and OVITO_PYTHON is not set (pip install ovito "
                "into a venv and set OVITO_PYTHON to its python; see this module's docstring)")


def read_with_ovito(paths):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}     # OVITO's numpy, not the project's
    res = subprocess.run([ovito_python(), "-c", OVITO_SCRIPT, *paths], capture_output=True, text=True, env=env,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("OVITO-JSON ")][-1]
    return json.loads(line[len("OVITO-JSON "):])


def test_ovito_reads_our_files(tmp_path):
    a = 5e-7
    agg = builtin_aggregate("tetrahedron", a)
    body = np.array([1, 1, 2, 2])
    x = [agg.centres, agg.centres + np.array([1e-7, -2e-7, 3.3e-7])]
    dump, xyz, data = (str(tmp_path / f"t.{e}") for e in ("dump", "xyz", "data"))
    with open(dump, "w") as fh:
        fh.write("".join(dump_frame_text(k, 0.5 * k, x[k], a, body) for k in (0, 1)))
    with open(xyz, "w") as fh:
        fh.write("".join(extxyz_frame_text(x[k], a, body, {"frame": k, "time_s": 0.5 * k}) for k in (0, 1)))
    save_any(data, agg)
    got = read_with_ovito([dump, xyz, data])
    for path, frames in got.items():
        assert len(frames) == (1 if path == data else 2), path
        for k, fr in enumerate(frames):
            p = fr["props"]
            assert np.allclose(np.array(p["Position"]), x[k], rtol=0, atol=1e-15 * a), path   # float64: round-off
            assert np.allclose(p["Radius"], a, rtol=1e-7, atol=0), path       # OVITO keeps radii in float32
    assert got[dump][1]["props"]["Molecule Identifier"] == body.tolist()
    assert got[dump][1]["attrs"]["Time"] == 0.5 and got[dump][1]["attrs"]["Timestep"] == 1
    assert got[xyz][1]["props"]["body"] == body.tolist() and got[xyz][1]["attrs"]["units"] == "m"
