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

__all__ = ["RunConfig", "dataclass_record", "dataclass_from_record", "model_record"]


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
        """Every parameter and model choice, JSON-ready (vdW cutoff in m or None): the
        :func:`dataclass_record` of each part, non-finite floats as None, the flow by its description."""
        rec = dataclass_record(self)
        return {
            "version": __version__,
            "shear_rate": rec["shear_rate"],
            "density": rec["density"],
            "flow": FLOWS[self.flow_name].description,
            "colloids": plain(rec["colloids"]),
            "hydro": plain(rec["hydro"]),
            "control": plain(rec["control"]),
        }


def model_record(config: dict, mode: str) -> dict:
    """The sidecars' short "model" block, read from a :meth:`RunConfig.to_dict` record: SD level,
    lubrication, vdW cutoff and retardation, step scheme, and ``mode`` (what a run simulates)."""
    col, hyd, ctl = config["colloids"], config["hydro"], config["control"]
    return {"sd_level": hyd.get("level"), "lubrication": hyd.get("lubrication"),
            "vdw_cutoff_m": col.get("vdw_cutoff"), "retardation": col.get("retardation"),
            "mode": mode, "step_scheme": ctl.get("scheme")}


def dataclass_record(obj) -> dict:
    """Every init field of a (nested) frozen dataclass as a JSON-ready dict, exactly: nested
    dataclasses as dicts, tuples as lists, floats unchanged (inf/NaN stay floats; the sidecar
    writer keeps them).  :func:`dataclass_from_record` rebuilds the object."""
    def value(v):
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return dataclass_record(v)
        if isinstance(v, (tuple, list)):
            return [value(x) for x in v]
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            return v.item()
        return v
    return {f.name: value(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}


def dataclass_from_record(cls, record: dict, where: str = "") -> tuple:
    """(instance of ``cls``, fields not in the record) from a :func:`dataclass_record` dict.

    Nested dataclass fields are rebuilt with the type of their default; lists become tuples.
    A recorded field that ``cls`` no longer has is refused (ValueError naming it); a field of
    ``cls`` that the record lacks (added after it was written) takes its default and is
    returned by its dotted name, so a caller can say which parameters were not recorded.
    """
    if not isinstance(record, dict):
        raise ValueError(f"parameter record {where or cls.__name__} is not a dict: {record!r}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(record) - set(fields))
    if unknown:
        raise ValueError(f"recorded parameter {where + '.' if where else ''}{unknown[0]} is not a field of "
                         f"{cls.__name__} any more")
    kwargs, missing = {}, []
    for name, f in fields.items():
        sub = f"{where}.{name}" if where else name
        if name not in record:
            missing.append(sub)
            continue
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        v = record[name]
        if dataclasses.is_dataclass(default) and not isinstance(default, type):
            v, more = dataclass_from_record(type(default), v, sub)
            missing += more
        elif isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        kwargs[name] = v
    return cls(**kwargs), missing
