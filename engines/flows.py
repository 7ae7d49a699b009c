"""Background (undisturbed) linear flows u_inf(r) = Omega_inf x r + E_inf . r.

The paper's eq 1: the simple shear u_inf = gamma * y * e_z decomposes into a
rigid rotation with Omega_inf = (gamma/2) e_x and a pure strain with
E_yz = E_zy = gamma/2.  Any linear flow is described by its constant
velocity-gradient tensor L_ij = d u_i / d x_j (SI, 1/s); E_inf is the
symmetric part of L and Omega_inf is half the vorticity.

Named flows.  A run selects its flow by name (``RunConfig.flow_name``, option
``--flow``) and rate (``--shear-rate``): every subclass of :class:`LinearFlow`
that sets ``name`` (and takes its rate as the one constructor argument) is
registered in :data:`FLOWS`.  Adding a flow is one such class here.

Units: SI (positions in m, velocities in m/s, rates in 1/s).  Valid for any
traceless L (incompressible flow); a trace is refused.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Dict, Optional

import numpy as np

__all__ = ["LinearFlow", "SimpleShear", "PureExtension", "Quiescent", "FLOWS", "named_flow"]

#: the named flows a run can select: name -> class (constructor argument: the rate, 1/s)
FLOWS: Dict[str, type] = {}


@dataclass(frozen=True)
class LinearFlow:
    """A linear flow given by its velocity gradient ``L[i, j] = du_i/dx_j`` (1/s)."""

    gradient: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    #: registry name of a named flow (None: not selectable by name)
    name: ClassVar[Optional[str]] = None
    #: one line for sidecars
    description: ClassVar[str] = "linear flow u = L x"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            FLOWS[cls.name] = cls

    def __post_init__(self) -> None:
        L = np.array(self.gradient, dtype=float)
        if L.shape != (3, 3):
            raise ValueError(f"flow gradient must be 3x3, got shape {L.shape}")
        if not np.all(np.isfinite(L)):
            raise ValueError("flow gradient contains NaN or inf")
        scale = max(np.abs(L).max(), 1e-300)
        if abs(np.trace(L)) > 1e-12 * scale:
            raise ValueError(f"flow gradient must be traceless (incompressible), trace = {np.trace(L)}")
        L.setflags(write=False)
        object.__setattr__(self, "gradient", L)

    @property
    def strain_rate(self) -> np.ndarray:
        """E_inf = (L + L^T)/2, 1/s."""
        return 0.5 * (self.gradient + self.gradient.T)

    @property
    def angular_velocity(self) -> np.ndarray:
        """Omega_inf = curl(u)/2, rad/s."""
        L = self.gradient
        return 0.5 * np.array([L[2, 1] - L[1, 2], L[0, 2] - L[2, 0], L[1, 0] - L[0, 1]])

    @property
    def rate(self) -> float:
        """A characteristic rate (1/s): the largest |L_ij|, used for time scaling."""
        return float(np.abs(self.gradient).max())

    def velocity(self, positions: np.ndarray) -> np.ndarray:
        """u_inf at positions (..., 3), m/s (eq 1)."""
        return np.asarray(positions, dtype=float) @ self.gradient.T


def _finite_rate(rate: float, what: str) -> float:
    if not np.isfinite(rate):
        raise ValueError(f"{what} must be finite")
    return float(rate)


class SimpleShear(LinearFlow):
    """The paper's flow u_inf = shear_rate * y * e_z (eq 1): L_zy = shear_rate."""

    name = "simple-shear"
    description = "simple shear u = gamma y e_z"

    def __init__(self, shear_rate: float):
        L = np.zeros((3, 3))
        L[2, 1] = _finite_rate(shear_rate, "shear_rate")
        super().__init__(L)


class PureExtension(LinearFlow):
    """Axisymmetric extension: stretching rate ``rate`` along ``axis`` (default z), -rate/2 across."""

    name = "extension"
    description = "axisymmetric extension u = rate (-x/2, -y/2, z)"   # the default axis, z

    def __init__(self, rate: float, axis: int = 2):
        L = -0.5 * _finite_rate(rate, "rate") * np.eye(3)
        L[axis, axis] = rate
        super().__init__(L)


class Quiescent(LinearFlow):
    """Fluid at rest."""

    description = "fluid at rest"

    def __init__(self):
        super().__init__(np.zeros((3, 3)))


def named_flow(name: str, rate: float) -> LinearFlow:
    """The registered flow ``name`` at ``rate`` (1/s); ValueError naming the known flows otherwise."""
    cls = FLOWS.get(name)
    if cls is None:
        raise ValueError(f"unknown flow {name!r}; known flows: {', '.join(sorted(FLOWS))}")
    return cls(rate)
