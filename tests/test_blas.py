"""engines/blas.py reports the OpenBLAS kernels a process runs (the Makefile chooses them on AVX-512)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from engines.blas import openblas_core

from paths import ROOT


def _core_in_child(coretype):
    env = dict(os.environ, PYTHONPATH=ROOT)
    env.pop("OPENBLAS_CORETYPE", None)
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
    r = subprocess.run([sys.executable, "-c", "from engines.blas import openblas_core; print(openblas_core())"],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_openblas_core_names_the_kernels_asked_for():
    if openblas_core() is None:
        pytest.skip("numpy's BLAS is not OpenBLAS")
    assert _core_in_child("Prescott") == "Prescott"          # generic SSE3 kernels run on every x86-64


def test_make_asks_for_skylakex_kernels_on_avx512():
    flags = open("/proc/cpuinfo").read() if os.path.exists("/proc/cpuinfo") else ""
    avx512 = all(f" {f} " in flags.replace("\n", " ") for f in ("avx512f", "avx512bw", "avx512dq", "avx512vl"))
    r = subprocess.run(["make", "-s", "-n", "test"], cwd=ROOT, capture_output=True, text=True, timeout=60,
                       env={k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"})
    line = [ln for ln in r.stdout.splitlines() if "pytest" in ln][-1]
    assert ("OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-SkylakeX}" in line) == avx512
