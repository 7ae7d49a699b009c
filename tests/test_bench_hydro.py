"""Smoke test of bench/bench_hydro.py in --quick mode (no timing assertions: speed is never a test)."""
import csv
import json
import os
import subprocess

from paths import PY, ROOT


def test_bench_hydro_quick(tmp_path):
    out = tmp_path / "bench" / "hydro.csv"
    env = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([PY, os.path.join(ROOT, "bench", "bench_hydro.py"), "--quick", "--out", str(out)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "time_s" in proc.stdout  # the printed table
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    need = {"n", "level", "lubrication", "path", "time_s", "lu_time_s", "ratio_to_lu", "err_vel",
            "err_angvel", "n_lubricated_pairs", "residual", "blas_threads"}
    assert need <= set(rows[0].keys())
    # one row per N x level x lubrication x path
    keys = {(r["n"], r["level"], r["lubrication"], r["path"]) for r in rows}
    assert len(keys) == len(rows) == 2 * 3 * 2 * 2
    # errors are against an independent reference (slices of the full grand resistance):
    # the FTS + lubrication rows measure the fast path against it, to round-off ...
    ref = [r for r in rows if r["level"] == "FTS" and r["lubrication"] == "1"]
    assert len(ref) == 2 * 2
    errs = [c for c in rows[0] if c.startswith("err_")]
    assert all(float(r[c]) < 1e-10 for r in ref for c in errs), [(r["n"], r["path"], r["err_vel"]) for r in ref]
    # ... and the lower levels / no lubrication measure something
    other = [r for r in rows if r not in ref]
    assert max(float(r["err_vel"]) for r in other) > 1e-3
    assert all(float(r["err_vel"]) > 1e-3 for r in other if r["level"] == "FTS")  # FTS without lubrication
    side = json.loads((tmp_path / "bench" / "hydro.csv.json").read_text())
    for k in ("parameters", "machine", "date_utc"):
        assert k in side
    for k in ("nproc", "numpy", "scipy", "OPENBLAS_NUM_THREADS"):
        assert k in side["machine"]
