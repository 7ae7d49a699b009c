"""Physics of colloidal aggregates in shear flow (Frungieri & Vanni).

Pure kernels (numpy/scipy in, arrays out, no ``yade`` import) live in the
sub-packages; only the ``engines.yade`` adapters import ``yade``.  The layers
and the unit convention: ARCHITECTURE.md.
"""
__version__ = "0.3.0"
