"""Smoke test of bench/bench_alpha.py on the synthetic maps (a few seeds, no real encounters; no timing assertions:
speed is never a test), and of its variance-rate fit on a map's own prefixes."""
import json
import os
import subprocess

import numpy as np
import pandas as pd

from paths import PY, ROOT


def test_bench_alpha_synthetic_smoke(tmp_path):
    out = tmp_path / "alpha.csv"
    env = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([PY, os.path.join(ROOT, "bench", "bench_alpha.py"), "--seeds", "3", "--real-budget", "0",
                           "--out", str(out)], env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    df = pd.read_csv(out)
    syn = df[df["kind"] == "synthetic"]
    assert set(syn["design"]) == {"grid", "adaptive", "qmc", "qmc@grid-width"} and len(set(syn["map"])) == 3
    assert set(df.loc[df["kind"] == "real", "design"]) == {"grid (committed)"}       # the committed grids, at no cost
    side = json.load(open(str(out) + ".json"))
    # 3 seeds cannot meet a coverage target over >= 200 seeds: said so, not passed
    assert any(v.startswith("NOT MET: qmc coverage") for v in side["verdicts"])
    assert any(v.startswith("NOT RUN: small") for v in side["verdicts"])
    bad = subprocess.run([PY, os.path.join(ROOT, "bench", "bench_alpha.py"), "--pairs", "nosuch", "--out",
                          str(tmp_path / "x.csv")], env=env, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "pairs must be among" in bad.stderr


def test_prefix_rate_of_a_map_with_a_known_rate(tmp_path):
    """The rate fitted from one qmc map's prefixes: a disk in 2 dimensions falls faster than Monte Carlo's N^-1."""
    import sys
    sys.path.insert(0, os.path.join(ROOT, "bench"))
    import bench_alpha
    from engines.studies import qmc
    run = lambda b: np.where(b.x0 ** 2 + b.y0 ** 2 < 0.36, "aggregated", "missed")  # noqa: E731
    rows = []
    r = qmc.run_qmc(lambda b: rows.extend(zip(b.replicate, b.point, run(b))) or run(b),
                    qmc.QmcParams(replicates=8, first_points=64, max_encounters=8 * 1024), False, False)
    df = pd.DataFrame(rows, columns=["replicate", "point", "outcome"])
    df.to_csv(tmp_path / "m.csv", index=False)
    b = bench_alpha.prefix_rate(str(tmp_path / "m.csv"), 8)
    assert r.n_encounters == 8 * 1024 and 1.0 < b < 2.5        # a disk in 2 dimensions: ~N^-1.5, not Monte Carlo's 1
