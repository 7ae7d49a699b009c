"""One bundle of every physical parameter and model choice of a run.

Defaults are the paper's Table 1 (through ``ColloidParams``) and its shear
rate; ``to_dict`` is what every JSON sidecar records (and what a campaign's
journal fingerprint hashes).  Pure module.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .colloids import ColloidParams
from .dynamics import StepControl
from .flows import FLOWS, LinearFlow, SimpleShear, named_flow
from .hydrodynamics import HydroModel
from .outputs import plain

__all__ = ["RunConfig"]


@dataclass(frozen=True)
class RunConfig:
    """Physics and numerics of one simulation (SI).

    shear_rate: rate of the background flow, 1/s: gamma of u_inf = gamma y e_z (Table 1: 10).
    density: particle and medium density, kg/m^3 (Table 1: 1000; inertialess model, recorded only).
    colloids: ColloidParams (A_H, a, z0, E, nu, k_t, k_phi, xi_max, phi_max, vdW cutoff and retardation, mu).
    hydro: HydroModel (SD level, lubrication, cutoffs, minimum gap).
    control: StepControl (scheme, dt, tolerance).
    flow_name: the background flow by name (engines.flows.FLOWS): simple-shear (the paper's eq 1) or extension.
    """

    shear_rate: float = 10.0
    density: float = 1000.0
    colloids: ColloidParams = field(default_factory=ColloidParams)
    hydro: HydroModel = field(default_factory=HydroModel)
    control: StepControl = field(default_factory=StepControl)
    flow_name: str = field(default="simple-shear", metadata={"choices": tuple(FLOWS), "option": "flow"})

    def __post_init__(self) -> None:
        if not (np.isfinite(self.shear_rate) and self.shear_rate > 0):
            raise ValueError(f"shear_rate must be > 0 (1/s), got {self.shear_rate}")
        if not (np.isfinite(self.density) and self.density > 0):
            raise ValueError(f"density must be > 0 (kg/m^3), got {self.density}")
        if self.flow_name not in FLOWS:
            raise ValueError(f"flow must be one of {sorted(FLOWS)}, got {self.flow_name!r}")

    @property
    def radius(self) -> float:
        return self.colloids.radius

    @property
    def viscosity(self) -> float:
        return self.colloids.viscosity

    @property
    def flow(self) -> LinearFlow:
        """The background flow u_inf (eq 1 for simple shear) at this run's rate."""
        return named_flow(self.flow_name, self.shear_rate)

    def require_simple_shear(self, what: str) -> None:
        """ValueError unless the flow is the paper's simple shear (``what`` needs its geometry)."""
        if self.flow_name != SimpleShear.name:
            raise ValueError(f"{what} is defined in the simple shear u = gamma y e_z (paper sec 2.3), "
                             f"not in flow {self.flow_name!r}")

    def to_dict(self) -> dict:
        """Every parameter and model choice, JSON-ready (vdW cutoff in m or None)."""
        return {
            "version": __version__,
            "shear_rate": self.shear_rate,
            "density": self.density,
            "flow": FLOWS[self.flow_name].description,
            "colloids": plain(dataclasses.asdict(self.colloids)),
            "hydro": plain(dataclasses.asdict(self.hydro)),
            "control": plain(dataclasses.asdict(self.control)),
        }
