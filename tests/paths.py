"""Where things are, for the tests and their subprocesses (imported as ``paths``: pytest puts tests/ on sys.path).

ROOT: the repository root.  TESTS: this folder.  YADEPY: where Debian's yade package keeps its Python modules.
PY: the interpreter YADE is built for (Debian's /usr/bin/python3; the running one where that is missing).
ENV: the environment of a subprocess that runs a script or ``-c`` code of this project: the root, tests/ (the
fakes and fixtures) and yade on PYTHONPATH, one thread per BLAS/OpenMP pool (the tests run side by side).
"""
from __future__ import annotations

import os
import sys

__all__ = ["ROOT", "TESTS", "YADEPY", "PY", "ENV", "subprocess_env"]

TESTS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TESTS)
YADEPY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
PY = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable


def subprocess_env(**extra: str) -> dict:
    """os.environ with the project (root, tests/, yade) on PYTHONPATH, single-threaded BLAS, and ``extra``."""
    return dict(os.environ, PYTHONPATH=f"{ROOT}:{TESTS}:{YADEPY}", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                **extra)


ENV = subprocess_env()
