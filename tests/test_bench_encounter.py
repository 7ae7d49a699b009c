"""Smoke test of bench/bench_encounter.py --quick (no timing assertions: speed is never a test).

It checks the benchmark's contract: every setting is run on the canonical encounter and on the
sampled points against the reference, and the summary compares outcomes, min gaps and max(y) - y0.
"""
import json
import os
import subprocess

import pandas as pd
import pytest

from paths import PY, ROOT, YADEPY


@pytest.mark.yade
@pytest.mark.slow
def test_bench_encounter_quick(tmp_path):
    pytest.importorskip("engines.yade.runs", reason="the yade package is installed by `make setup`")
    out = tmp_path / "bench" / "encounter.csv"
    env = dict(os.environ, PYTHONPATH=f"{ROOT}:{YADEPY}", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([PY, os.path.join(ROOT, "bench", "bench_encounter.py"), "--quick", "--out", str(out)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = pd.read_csv(out)
    canon = rows[rows.kind == "canonical"]
    assert set(canon.setting) == {"reference", "default", "heun"}
    sampled = rows[rows.kind == "sampled"]
    assert set(sampled.setting) == {"default", "heun"} and sampled.point.nunique() == 2
    assert (sampled.outcome_ref.notna()).all()
    summary = pd.read_csv(tmp_path / "bench" / "encounter_summary.csv")
    assert {"agree", "max_rel_min_gap_err", "max_ydev_err_a", "median_evaluations"} <= set(summary.columns)
    targets = pd.read_csv(tmp_path / "bench" / "encounter_targets.csv")
    assert list(targets.case) == ["mono-mono"]
    side = json.loads((tmp_path / "bench" / "encounter.csv.json").read_text())
    assert side["reference"]["tol"] == 1e-9 and side["seeds"]["aggregate_i"] == 1
    assert "MET" in proc.stdout
