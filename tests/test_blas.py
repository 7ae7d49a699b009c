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


def test_make_asks_for_the_portable_kernels_on_every_avx2_cpu():
    """make's targets run OpenBLAS Haswell (and numpy without AVX-512 where the CPU has it) on any CPU
    with AVX2 + FMA, Intel or AMD (engines/blas.py); a CORETYPE the user set is left alone."""
    from engines.blas import PORTABLE, cpu_flags, environment_for
    flags = cpu_flags(open("/proc/cpuinfo").read()) if os.path.exists("/proc/cpuinfo") else frozenset()
    clean = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}

    def test_line(env):
        r = subprocess.run(["make", "-s", "-n", "test"], cwd=ROOT, capture_output=True, text=True, timeout=60, env=env)
        return [ln for ln in r.stdout.splitlines() if "pytest" in ln][-1]
    line = test_line(clean)
    if {"avx2", "fma"} <= flags:
        for k, v in environment_for(PORTABLE, flags, environ={}).items():
            assert f"{k}={v}" in line.split(), line
    else:
        assert "OPENBLAS_CORETYPE" not in line
    assert "OPENBLAS_CORETYPE" not in test_line(dict(clean, OPENBLAS_CORETYPE="Prescott"))
