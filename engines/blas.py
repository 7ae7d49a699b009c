"""Which floating-point kernels a process runs, and the environment that makes them the same everywhere.

OpenBLAS chooses its kernels from the CPU when it loads, and numpy dispatches some of its ufuncs
(exp, log, power, ... through Intel's SVML) to AVX-512 code where the CPU has it.  Both set the
round-off of every dense solve and of the colloidal laws, so a run that must repeat an earlier one
bit for bit (an aggregate library, whose Monte Carlo history a round-off difference changes as it
grows) needs the same kernels.  Measured on this project's machines: OpenBLAS's Haswell and Zen
kernels give bit-identical libraries on an AMD EPYC (AVX2, no AVX-512); SkylakeX differs from both
by ~1e-11 relative at the first encounter, growing through the merges (docs/reproducibility.md).

* :func:`openblas_core`: the OpenBLAS kernels this process runs (reported, never changed);
* :func:`numpy_avx512`: numpy's AVX-512 dispatch targets active in this process;
* :func:`numeric_stamps`: both, as a library records them (``numeric_environment``);
* :func:`cpu_flags`, :func:`environment_for`: the environment variables that select a kernel
  family on a CPU (the Makefile asks ``tools/numeric_env.py``, which calls them): the portable
  family :data:`PORTABLE` (OpenBLAS Haswell, numpy without AVX-512) runs on every x86-64 CPU with
  AVX2 and FMA, Intel or AMD; the family :data:`SKYLAKEX` (AVX-512 kernels) only on CPUs with
  AVX-512, and is what the committed libraries were made with.

No state is changed: the variables take effect only in a process started with them (OpenBLAS and
numpy read them when they load).
"""
from __future__ import annotations

import ctypes
import importlib
import os
from typing import Mapping, Optional

__all__ = ["openblas_core", "numpy_avx512", "numeric_stamps", "cpu_flags", "environment_for", "family_of",
           "PORTABLE", "SKYLAKEX", "FAMILIES", "NUMPY_AVX512_TARGETS"]

#: the portable family: every x86-64 CPU with AVX2 + FMA runs it (Intel Haswell and later, AMD Zen)
PORTABLE = "haswell-noavx512"
#: the AVX-512 family of the committed libraries (OpenBLAS SkylakeX, numpy's AVX-512 paths on)
SKYLAKEX = "skylakex-avx512"
#: family -> (OpenBLAS kernels, numpy's AVX-512 paths on?, CPU flags it needs)
FAMILIES = {PORTABLE: ("Haswell", False, ("avx2", "fma")),
            SKYLAKEX: ("SkylakeX", True, ("avx512f", "avx512bw", "avx512dq", "avx512vl"))}

#: numpy's AVX-512 dispatch targets and the /proc/cpuinfo flags each needs (numpy's own CPU detection,
#: numpy/core/src/common/npy_cpu_features.c); NPY_DISABLE_CPU_FEATURES may name only targets the CPU has
NUMPY_AVX512_TARGETS = {
    "AVX512F": ("avx512f",),
    "AVX512CD": ("avx512f", "avx512cd"),
    "AVX512_SKX": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"),
    "AVX512_CLX": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl", "avx512_vnni"),
    "AVX512_CNL": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl", "avx512ifma", "avx512vbmi"),
    "AVX512_ICL": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl", "avx512ifma", "avx512vbmi",
                   "avx512_vnni", "avx512_vbmi2", "avx512_bitalg", "avx512_vpopcntdq"),
}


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


def numpy_avx512() -> list:
    """numpy's AVX-512 dispatch targets active in this process (empty on a CPU without AVX-512, or
    with them disabled by NPY_DISABLE_CPU_FEATURES)."""
    features = importlib.import_module("numpy.core._multiarray_umath").__cpu_features__
    return sorted(k for k, on in features.items() if on and k.startswith("AVX512"))


def numeric_stamps() -> dict:
    """What a run records of its floating-point kernels: ``blas_core`` (OpenBLAS), ``numpy_avx512``
    (the active AVX-512 targets) and ``family`` (:func:`family_of` them, None if neither family)."""
    core, avx = openblas_core(), numpy_avx512()
    return {"blas_core": core, "numpy_avx512": avx, "family": family_of(core, bool(avx))}


def family_of(blas_core: Optional[str], numpy_avx512_on: bool) -> Optional[str]:
    """The family (:data:`FAMILIES`) of OpenBLAS kernels ``blas_core`` with numpy's AVX-512 paths on
    or off, or None where it is neither (e.g. Zen kernels: bit-identical to Haswell where measured,
    but not asked for)."""
    for name, (core, avx, _) in FAMILIES.items():
        if blas_core == core and numpy_avx512_on == avx:
            return name
    return None


def cpu_flags(cpuinfo: str) -> frozenset:
    """The CPU flags of a /proc/cpuinfo text (its first ``flags`` line)."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            return frozenset(value.split())
    return frozenset()


def environment_for(family: str, flags: frozenset, environ: Optional[Mapping[str, str]] = None) -> dict:
    """The environment variables that make a process started with them run ``family`` on a CPU with
    ``flags``; ValueError where the CPU cannot run it (naming what it lacks).  A variable already
    set in ``environ`` (default: os.environ) is the user's choice and is left out.

    OPENBLAS_CORETYPE selects OpenBLAS's kernels; NPY_DISABLE_CPU_FEATURES turns off numpy's AVX-512
    targets the CPU has (numpy refuses, with a message, to disable a target the CPU lacks, so only
    those are named)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown kernel family {family!r}; known: {', '.join(FAMILIES)}")
    core, avx_on, needs = FAMILIES[family]
    lacking = [f for f in needs if f not in flags]
    if lacking:
        raise ValueError(f"this CPU cannot run the {family} kernels (it lacks {', '.join(lacking)})")
    environ = os.environ if environ is None else environ
    env = {"OPENBLAS_CORETYPE": core}
    if not avx_on:
        targets = [t for t, need in NUMPY_AVX512_TARGETS.items() if all(f in flags for f in need)]
        if targets:
            env["NPY_DISABLE_CPU_FEATURES"] = ",".join(targets)
    return {k: v for k, v in env.items() if k not in environ}
