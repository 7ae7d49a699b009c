"""DEM realisation of a Monte Carlo aggregation event (paper sec 2.2): one encounter decides it.

:class:`DemRealiser` is the ``realise(agg_i, agg_j, rng) -> Aggregate | None`` callback of
:func:`engines.aggregates.growth.grow_aggregates`: random orientations of both aggregates, a
flux-weighted impact point (:func:`engines.aggregates.growth.sample_impact_point`), one
encounter (:func:`engines.yade.runs.run_encounter`), and on contact the merge with the contact
geometry the simulation produced (:func:`engines.aggregates.growth.close_contact_gap`).  The
method and why the impact points are flux-weighted: ``engines.aggregates.growth``.
Units: SI.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pandas as pd

from ..aggregates import Aggregate, AggregateError, merge_aggregates, random_quaternion
from ..aggregates.growth import EVENT_COLUMNS, DemRealisationOptions, close_contact_gap, sample_impact_point
from ..config import RunConfig
from ..encounter import OUTCOMES, EncounterSetup, StartPlacement, quaternion_columns
from .runs import run_encounter

__all__ = ["DemRealiser"]


@dataclass
class DemRealiser:
    """``realise(agg_i, agg_j, rng) -> Aggregate | None`` by one DEM encounter (see module doc).

    cfg: RunConfig (physics, hydrodynamics, time stepping; its radius is the primary radius a).
    options: DemRealisationOptions (start plane, stop criteria, impact sampling, gap closing).
    records: one dict per call (columns EVENT_COLUMNS), in the order of the Monte Carlo events
    (:attr:`table`: the same as a DataFrame).
    The rng draws per call: orientation of i, orientation of j, then (unless options.impact)
    the impact point, so a seeded Monte Carlo gives a reproducible library.
    """

    cfg: RunConfig
    options: DemRealisationOptions = field(default_factory=DemRealisationOptions)
    records: list = field(default_factory=list)

    def __post_init__(self) -> None:
        if not isinstance(self.cfg, RunConfig):
            raise TypeError("cfg must be a RunConfig")
        if not isinstance(self.options, DemRealisationOptions):
            raise TypeError("options must be a DemRealisationOptions")

    @property
    def table(self) -> pd.DataFrame:
        """The event records as a DataFrame (EVENT_COLUMNS)."""
        return pd.DataFrame(self.records, columns=list(EVENT_COLUMNS))

    def counts(self) -> dict:
        """Numbers of DEM outcomes so far: aggregated, missed, undetermined."""
        out = dict.fromkeys(OUTCOMES, 0)
        for r in self.records:
            out[r["dem_outcome"]] = out.get(r["dem_outcome"], 0) + 1
        return out

    def __call__(self, agg_i: Aggregate, agg_j: Aggregate, rng: np.random.Generator) -> Optional[Aggregate]:
        t0 = time.perf_counter()
        opt = self.options
        a = self.cfg.radius
        qi, qj = random_quaternion(rng), random_quaternion(rng)
        x0, y0 = opt.impact if opt.impact is not None else sample_impact_point(rng, opt.region)
        setup = EncounterSetup(StartPlacement(x0=x0, y0=y0, upstream=opt.upstream, quat_i=qi, quat_j=qj), opt.stop)
        run = run_encounter(agg_i, agg_j, setup, self.cfg, return_positions=True)
        res = run.outcome
        rec = {"size_i": agg_i.n, "size_j": agg_j.n, "x0": x0, "y0": y0, **quaternion_columns(qi, qj),
               "dem_outcome": res.outcome, "steps": res.steps, "strain_end": res.strain_end,
               "t_end_s": res.t_end_s, "min_gap_m": res.min_gap_m, "gap_closed_m": float("nan"),
               "r_out_i_m": run.r_out_i, "r_out_j_m": run.r_out_j, "wall_s": 0.0}
        merged = None
        if res.outcome == "aggregated":
            xi, xj = run.positions
            xj2, shift = close_contact_gap(xi, xj, a)
            if abs(shift) > opt.max_shift_fraction * a:
                raise AggregateError(
                    f"DEM contact geometry needs a shift of {shift:.3g} m (> {opt.max_shift_fraction} a) "
                    f"to touch exactly; final gap {res.min_gap_m:.3g} m")
            rec["gap_closed_m"] = -shift
            merged = merge_aggregates(Aggregate(xi, a), Aggregate(xj2, a))
        rec["wall_s"] = time.perf_counter() - t0
        self.records.append(rec)
        return merged
