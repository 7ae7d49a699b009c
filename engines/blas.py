"""Which BLAS kernels this process runs: OpenBLAS chooses them from the CPU at load time.

The kernels set the round-off of every dense solve.  On a virtual machine whose CPUID names no CPU
model OpenBLAS falls back to its generic Prescott (SSE3) kernels, slower than the AVX-512 ones and
rounding differently, so a run that must repeat an earlier one bit for bit (the committed aggregate
library, whose Monte Carlo history a round-off difference can change) needs the same kernels.  The
make targets ask for SkylakeX where the CPU has AVX-512 (``OPENBLAS_CORETYPE``, Makefile); this
module only reports what was chosen.  No state is changed.
"""
from __future__ import annotations

import ctypes
import importlib
from typing import Optional

__all__ = ["openblas_core"]


def openblas_core() -> Optional[str]:
    """OpenBLAS's kernel name in this process (e.g. "SkylakeX", "Haswell", "Prescott"), or None
    where numpy's BLAS is not OpenBLAS (or cannot be asked)."""
    importlib.import_module("numpy")   # loads the BLAS numpy uses, so the library asked below is that one

    for name in ("libblas.so.3", "libopenblas.so.0"):
        try:
            f = ctypes.CDLL(name).openblas_get_corename
        except (OSError, AttributeError):
            continue
        f.restype = ctypes.c_char_p
        core = f()
        return core.decode() if core else None
    return None
