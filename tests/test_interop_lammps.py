"""LAMMPS itself on our data file: ``read_data`` (units si, atom_style sphere) takes it, and what LAMMPS writes
back (``write_dump custom``, ``write_data``) reads as the same aggregate.  Needs the ``lmp`` program (Debian's
``lammps`` package, optional: not installed by make setup); skipped without it."""
import glob
import os
import shutil
import subprocess

import numpy as np
import pytest

from engines.aggregates import load_aggregate, load_any, save_any
from paths import ROOT

LMP = shutil.which("lmp") or shutil.which("lmp_serial")


@pytest.mark.skipif(LMP is None, reason="no LAMMPS program (lmp) on PATH: apt-get install lammps to run this check")
def test_lammps_reads_our_data_file(tmp_path):
    agg = load_aggregate(sorted(glob.glob(os.path.join(ROOT, "data", "aggregates", "agg_n010_*.csv")))[0])
    save_any(str(tmp_path / "agg.data"), agg, density=2500.0)
    (tmp_path / "in.check").write_text(
        "units si\natom_style sphere\nboundary f f f\nread_data agg.data\n"
        "write_dump all custom lmp.dump id type x y z radius mass modify format float %.17g\n"
        "write_data lmp.data\n")
    res = subprocess.run([LMP, "-in", "in.check", "-log", "none", "-screen", "none"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    dumped = load_any(str(tmp_path / "lmp.dump"))
    assert np.array_equal(dumped.centres, agg.centres) and dumped.radius == agg.radius
    mass = np.loadtxt(str(tmp_path / "lmp.dump"), skiprows=9)[:, -1]             # LAMMPS: density x volume
    assert np.allclose(mass, 2500.0 * 4 / 3 * np.pi * agg.radius ** 3, rtol=1e-14)
    written = load_any(str(tmp_path / "lmp.data"))        # LAMMPS's write_data keeps 16 digits, and image flags
    assert np.allclose(written.centres, agg.centres, rtol=0, atol=1e-15 * agg.radius)
    assert written.radius == pytest.approx(agg.radius, rel=1e-15)
