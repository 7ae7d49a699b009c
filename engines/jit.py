"""Optional compilation of small hot kernels with numba; numpy stays the reference.

A kernel written as a plain Python function over numpy arrays (loops allowed) is wrapped by
:func:`lazy_njit`: where numba (Debian's ``python3-numba``, installed by ``make setup``) is
importable it is compiled on its first call and its machine code cached beside its module
(``cache=True``: a later process loads it in ~0.1-0.2 s instead of compiling, ~0.5-2 s per
kernel); numba itself (~0.5 s to import) is imported only then.  Where numba is missing, the
caller uses its numpy path (same numbers; each compiled kernel has a test against it).

Backends: "auto" (numba where importable), "numba", "numpy" (:func:`resolve_backend`).  No
global switch: a caller that wants the numpy path passes ``backend="numpy"``.
"""
from __future__ import annotations

import importlib.util
from typing import Callable, Tuple

__all__ = ["AVAILABLE", "BACKENDS", "resolve_backend", "lazy_njit"]

BACKENDS = ("auto", "numba", "numpy")

#: whether numba is importable on this machine (found without importing it)
AVAILABLE = importlib.util.find_spec("numba") is not None


def resolve_backend(backend: str) -> str:
    """"auto" -> "numba" where numba is importable, else "numpy"; "numba" without numba is refused."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "numba" if AVAILABLE else "numpy"
    if backend == "numba" and not AVAILABLE:
        raise ImportError("backend 'numba' asked for, but numba is not importable (make setup installs "
                          "python3-numba)")
    return backend


def lazy_njit(fn: Callable, helpers: Tuple[Callable, ...] = ()) -> Callable:
    """``fn`` compiled by ``numba.njit(cache=True, nogil=True)`` on its first call (module docstring).

    helpers: plain functions (numba's subset of Python) that ``fn`` calls; they are made callable from
    compiled code (``numba.extending.register_jitable``) before ``fn`` is compiled, and stay plain
    Python functions when called from Python.  Keep a helper in the module of the kernels that call
    it: numba keys a kernel's cache on its own file only, so a helper edited in another file would
    leave a stale cached kernel.
    """
    compiled = []

    def call(*args):
        if not compiled:
            import numba
            if helpers:
                from numba.extending import register_jitable
                for h in helpers:
                    if h not in _JITABLE:
                        register_jitable(h)
                        _JITABLE.add(h)
            compiled.append(numba.njit(cache=True, nogil=True)(fn))
        return compiled[0](*args)

    call.__name__ = fn.__name__
    call.__doc__ = fn.__doc__
    call.py_func = fn
    return call


_JITABLE: set = set()     # helpers already registered with numba (lazy_njit)
