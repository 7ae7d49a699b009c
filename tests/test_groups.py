"""The dimensionless groups (engines/groups.py): their values, and that alpha depends on the parameters only
through them -- two parameter sets with the same groups give the same encounters, a set with other groups
does not."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from engines.config import RunConfig
from engines.groups import dimensionless_groups, equivalent_config

GAP = 2e-9


def test_table1_groups():
    g = dimensionless_groups(RunConfig(), GAP)
    # C_A = A_H / (36 pi mu gamma a^3) with Table 1: 0.97e-20 J, 1e-3 Pa s, 10 1/s, 0.5 um
    assert g.attraction == pytest.approx(0.97e-20 / (36 * math.pi * 1e-3 * 10 * 0.5e-6 ** 3), rel=1e-14)
    assert g.attraction == pytest.approx(0.0686, abs=1e-4)
    assert g.flow_number == pytest.approx(6 * math.pi * 1e-3 * 10 * 0.5e-6 ** 3 / 0.97e-20, rel=1e-14)
    assert g.cutoff_over_a == pytest.approx(0.04) and g.wavelength_over_a == pytest.approx(0.2)
    assert g.contact_gap_over_a == pytest.approx(0.004) and g.z0_over_a == pytest.approx(3.3e-4)
    assert dimensionless_groups(RunConfig(colloids=RunConfig().colloids.replace(vdw_cutoff=None)),
                                GAP).cutoff_over_a is None
    with pytest.raises(ValueError, match="contact_gap"):
        dimensionless_groups(RunConfig(), -1.0)


@pytest.mark.parametrize("change", [dict(shear_rate=40.0), dict(radius=1e-6), dict(viscosity=0.5e-3),
                                    dict(shear_rate=1.0, radius=2e-7, viscosity=2e-3)])
def test_equivalent_config_keeps_every_group(change):
    base = RunConfig()
    cfg, gap = equivalent_config(base, GAP, **change)
    assert dimensionless_groups(cfg, gap).differences(dimensionless_groups(base, GAP)) == []
    for k, v in change.items():
        assert math.isclose(getattr(cfg, k), v)
    # the same change alone (everything else at Table 1) changes C_A: alpha is not invariant under it
    alone = dataclasses.replace(base, shear_rate=cfg.shear_rate,
                                colloids=base.colloids.replace(radius=cfg.radius, viscosity=cfg.viscosity))
    assert "attraction" in dimensionless_groups(alone, GAP).differences(dimensionless_groups(base, GAP))


def _encounter(cfg, gap, y0):
    pytest.importorskip("engines.yade.runs", reason="the yade package is installed by `make setup`")
    from engines.aggregates.geometry import builtin_aggregate
    from engines.encounter import EncounterSetup, StartPlacement, StopCriteria
    from engines.yade.runs import run_encounter
    a = cfg.radius
    setup = EncounterSetup(StartPlacement(x0=0.1, y0=y0), StopCriteria(contact_gap=gap))
    run = run_encounter(builtin_aggregate("monomer", a), builtin_aggregate("doublet", a), setup, cfg, trajectory=True)
    t = run.trajectory
    scaled = np.column_stack([t["t_s"] * cfg.shear_rate, t[["x_m", "y_m", "z_m", "min_gap_m"]].to_numpy() / a])
    return run.outcome.outcome, scaled


@pytest.mark.parametrize("y0,cutoff", [(0.25, 20e-9), (0.45, None)], ids=["cutoff", "no-cutoff"])
def test_same_groups_same_encounter(y0, cutoff):
    """A monomer-doublet encounter at Table 1 and at (gamma x 4, a x 2, mu / 2) with the groups kept: the
    same outcome and the same trajectory in units of a and 1/gamma (powers of two: exact in binary
    floating point, so equal to round-off of the few non-power-of-two products); with C_A changed
    (the shear rate x 4 alone) the trajectory differs.  Both start points feel the van der Waals force
    (with the cutoff at y0 = 0.25, without it at 0.45): a start that never comes within the cutoff
    would not test C_A."""
    base = RunConfig(colloids=RunConfig().colloids.replace(vdw_cutoff=cutoff))
    out0, tr0 = _encounter(base, GAP, y0)
    cfg, gap = equivalent_config(base, GAP, shear_rate=40.0, radius=1e-6, viscosity=0.5e-3)
    out1, tr1 = _encounter(cfg, gap, y0)
    assert out1 == out0 and tr1.shape == tr0.shape
    np.testing.assert_allclose(tr1, tr0, rtol=1e-9, atol=1e-12)
    other = dataclasses.replace(base, shear_rate=40.0)
    _, tr2 = _encounter(other, GAP, y0)
    n = min(len(tr0), len(tr2))
    assert tr2.shape != tr0.shape or not np.allclose(tr2[:n], tr0[:n], rtol=1e-6, atol=1e-9)
