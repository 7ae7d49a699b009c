"""The monomer-monomer alpha over flow conditions: limiting trajectories (engines.studies.sphere_alpha)
at many shear rates, with and without the vdW cutoff, for each retardation model -- alpha against the
attraction number C_A = A_H / (36 pi mu gamma a^3) (engines/groups.py, docs/dimensionless.md).

One task per (shear rate, cutoff, retardation); one row each (:data:`SWEEP_COLUMNS`): the condition, its
dimensionless groups, alpha +/- its bound, and ``edge_nodes``, the azimuth nodes where the capture region
reaches the edge of the start square [0, 1]^2 (there alpha is the paper's eq 11 over the square, which
cuts the capture region off: the true capture cross-section is larger).  A campaign of the runner
(engines.campaign): journalled, resumable, ``jobs`` processes.  Pure at import (no yade).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional, Sequence

from .. import __version__
from ..campaign import Study
from ..config import dataclass_record
from ..groups import dimensionless_groups
from .sphere_alpha import SphereAlphaParams, sphere_alpha

__all__ = ["SweepTask", "SweepJob", "SphereSweepStudy", "sweep_tasks", "SWEEP_COLUMNS", "DEFAULT_SHEAR_RATES"]

#: shear rates (1/s) of the default sweep: C_A from 6.9 to 6.9e-4 at Table 1's material (four decades)
DEFAULT_SHEAR_RATES = (0.1, 0.316, 1.0, 3.16, 10.0, 31.6, 100.0, 316.0, 1000.0)

SWEEP_COLUMNS = ("key", "shear_rate", "vdw_cutoff_m", "retardation", "attraction", "flow_number", "cutoff_over_a",
                 "wavelength_over_a", "alpha", "err", "alpha_lo", "alpha_hi", "converged", "edge_nodes", "azimuths",
                 "encounters", "undecided", "cpu_s", "wall_s", "outcome", "error")


@dataclass(frozen=True)
class SweepTask:
    """One condition: shear rate (1/s), vdW cutoff (m; None: none), retardation model."""

    key: str
    shear_rate: float
    vdw_cutoff: Optional[float]
    retardation: str


def sweep_tasks(shear_rates: Sequence[float], cutoffs: Sequence[Optional[float]],
                retardations: Sequence[str]) -> tuple:
    """Every combination, cheapest first is not known: in the given order (keys name the condition)."""
    out = []
    for ret in retardations:
        for cut in cutoffs:
            for g in shear_rates:
                if not (math.isfinite(g) and g > 0):
                    raise ValueError(f"shear rates must be > 0 (1/s), got {g}")
                cut_s = "none" if cut is None else f"{cut:g}"
                out.append(SweepTask(f"g{g:g}_cut{cut_s}_{ret}", float(g), cut, ret))
    keys = [t.key for t in out]
    if len(set(keys)) != len(keys):
        raise ValueError("the sweep names a condition twice")
    return tuple(out)


def _params(base: SphereAlphaParams, t: SweepTask) -> SphereAlphaParams:
    cfg = base.config
    colloids = cfg.colloids.replace(vdw_cutoff=t.vdw_cutoff, retardation=t.retardation)
    return dataclasses.replace(base, config=dataclasses.replace(cfg, shear_rate=t.shear_rate, colloids=colloids))


def _row(t: SweepTask, p: SphereAlphaParams, outcome: str, res=None, error: str = "") -> dict:
    g = dimensionless_groups(p.config, p.stop.contact_gap)
    row = {"key": t.key, "shear_rate": t.shear_rate, "vdw_cutoff_m": t.vdw_cutoff, "retardation": t.retardation,
           "attraction": g.attraction, "flow_number": g.flow_number, "cutoff_over_a": g.cutoff_over_a,
           "wavelength_over_a": g.wavelength_over_a, "outcome": outcome, "error": error}
    if res is not None:
        edge = sum(1 for b in res.boundary if b["rho_lo"] >= b["rho_edge"] * (1 - 1e-9))
        row.update(alpha=res.alpha, err=res.err, alpha_lo=res.alpha_lo, alpha_hi=res.alpha_hi,
                   converged=bool(res.converged), edge_nodes=edge, azimuths=res.azimuths, encounters=res.encounters,
                   undecided=res.undecided, cpu_s=res.cpu_s, wall_s=res.wall_s)
    return row


@dataclass(frozen=True)
class SweepJob:
    """The task function (picklable): the limiting-trajectory alpha at the task's condition."""

    base: SphereAlphaParams

    def __call__(self, t: SweepTask) -> dict:
        p = _params(self.base, t)
        return _row(t, p, "ok", sphere_alpha(p))


@dataclass(frozen=True)
class SphereSweepStudy(Study):
    """The sweep as a campaign (engines.campaign.Study)."""

    tasks: tuple
    out_csv: str
    base: SphereAlphaParams
    label: str = "sphere-sweep"
    columns: tuple = SWEEP_COLUMNS

    @property
    def job(self):
        return SweepJob(self.base)

    @property
    def backend(self):
        return self.base.config.hydro.backend

    @property
    def record(self) -> dict:
        return {"what": "sphere-sweep", "version": __version__, "base": dataclass_record(self.base),
                "tasks": [dataclasses.asdict(t) for t in self.tasks]}

    @property
    def sidecar(self) -> dict:
        return {"script": "sphere_sweep.py", "columns": list(SWEEP_COLUMNS),
                "what": "the monomer-monomer alpha by limiting trajectories over shear rate, vdW cutoff and "
                        "retardation (engines/studies/sphere_sweep.py)",
                "groups": "attraction C_A = A_H/(36 pi mu gamma a^3), flow_number = 1/(6 C_A); docs/dimensionless.md",
                "edge_nodes": "azimuth nodes whose capture reaches the edge of the start square [0,1]^2: alpha "
                              "there is eq 11 over the square (a lower bound of the capture cross-section)",
                "base_config": self.base.config.to_dict()}

    def error_row(self, task: SweepTask, message: str) -> dict:
        return _row(task, _params(self.base, task), "error", error=message)

    def task_columns(self, task: SweepTask) -> dict:
        return {"key": task.key}
