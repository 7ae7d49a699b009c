"""The dimensionless groups of the model: what a collision efficiency depends on (docs/dimensionless.md).

The equations (paper eqs 2-9) are written inside the hydrodynamics in lengths of a, times of 1/gamma and
forces of mu gamma a^2 (the Stokes scale 6 pi mu gamma a^2 up to the constant).  Made dimensionless so, the
inertialess motion (eq 2-3: M F = U - u_inf) depends on the parameters only through

* ``attraction`` C_A = A_H / (36 pi mu gamma a^3): van der Waals (eq 4) against viscous forces -- the
  attraction number of van de Ven & Mason (1976); the flow number of Zeichner & Schowalter (1977),
  N_F = 6 pi mu gamma a^3 / A_H, is 1 / (6 C_A);
* ``wavelength_over_a`` lambda / a and the retardation model (eq 4's f(h / lambda));
* ``cutoff_over_a`` h_c / a (the gap beyond which eq 4 is off; None: no cutoff) and ``z0_over_a`` z0 / a
  (eq 4's regularisation at contact);
* ``contact_gap_over_a``: the contact rule (an encounter is 'aggregated' once a gap falls below it);
* the JKR law (eqs 5-6) through ``adhesion`` F_adh / (6 pi mu gamma a^2) and ``jkr_length_over_a``
  b0 / a (with nu): they act only at gaps below h_po ~ 0.14 nm, inside the contact rule of an encounter;
* the bonds (eqs 7-9, flexible aggregates) through ``k_t_scaled`` k_t / (6 pi mu gamma a),
  ``k_phi_scaled`` k_phi / (6 pi mu gamma a^3), ``xi_max_over_a``, ``phi_max``;
* the hydrodynamic model (HydroModel: every length already in a), the start and stop rules (in
  R_out,i + R_out,j and strain) and the step control (tolerance in a; ``gamma_dt``, ``gamma_dt_min``:
  the steps in strain).

So (gamma, a, A_H, mu) may change without changing alpha only together: alpha is unchanged when C_A
and every length ratio are; e.g. gamma -> k gamma with A_H -> k A_H (or mu -> mu / k) at the same a,
or a -> s a with every absolute length (z0, h_c, lambda, the contact gap, xi_max) -> s times,
A_H -> s^3 A_H and the JKR and bond constants as :func:`equivalent_config` sets them.  At one material
(A_H, z0, h_c, lambda fixed) a larger particle or a faster shear lowers C_A and the length ratios
together: alpha then changes.  Density does not enter (inertialess model).

Pure (floor 2: reads a RunConfig); SI in, numbers out.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

from .config import RunConfig

__all__ = ["DimensionlessGroups", "dimensionless_groups", "equivalent_config"]


@dataclass(frozen=True)
class DimensionlessGroups:
    """The groups of one run configuration and contact rule (module doc; every field dimensionless)."""

    attraction: float
    flow_number: float
    z0_over_a: float
    cutoff_over_a: Optional[float]
    wavelength_over_a: float
    retardation: str
    contact_gap_over_a: float
    adhesion: float
    jkr_length_over_a: float
    poisson: float
    k_t_scaled: float
    k_phi_scaled: float
    xi_max_over_a: float
    phi_max: float
    gamma_dt: float
    gamma_dt_min: float
    hydro: tuple
    control: tuple

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def differences(self, other: "DimensionlessGroups", rtol: float = 1e-12) -> list:
        """The groups that differ from ``other`` beyond ``rtol`` relative (names), empty if none."""
        out = []
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, float) and isinstance(b, float):
                if not math.isclose(a, b, rel_tol=rtol, abs_tol=0.0):
                    out.append(f.name)
            elif a != b:
                out.append(f.name)
        return out


def dimensionless_groups(cfg: RunConfig, contact_gap: float) -> DimensionlessGroups:
    """The groups of ``cfg`` with the contact rule ``contact_gap`` (m) (module doc).

    Valid for the inertialess model of this code (any flow of engines.flows, gamma its rate)."""
    if not (math.isfinite(contact_gap) and contact_gap > 0):
        raise ValueError(f"contact_gap must be > 0 (m), got {contact_gap}")
    c, a, g = cfg.colloids, cfg.radius, cfg.shear_rate
    mu = c.viscosity
    stokes = 6 * math.pi * mu * g
    attraction = c.hamaker / (36 * math.pi * mu * g * a ** 3)
    hydro = tuple(sorted((k, v) for k, v in dataclasses.asdict(cfg.hydro).items() if k != "backend"))
    control = tuple(sorted((k, v) for k, v in dataclasses.asdict(cfg.control).items() if k not in ("dt", "dt_min")))
    return DimensionlessGroups(
        attraction=attraction, flow_number=1.0 / (6 * attraction), z0_over_a=c.z0 / a,
        cutoff_over_a=None if c.vdw_cutoff is None else c.vdw_cutoff / a, wavelength_over_a=c.wavelength / a,
        retardation=c.retardation, contact_gap_over_a=contact_gap / a, adhesion=c.adhesion_force / (stokes * a * a),
        jkr_length_over_a=c.contact_radius / a, poisson=c.poisson, k_t_scaled=c.k_t / (stokes * a),
        k_phi_scaled=c.k_phi / (stokes * a ** 3), xi_max_over_a=c.xi_max / a, phi_max=c.phi_max,
        gamma_dt=g * cfg.control.dt, gamma_dt_min=g * cfg.control.dt_min, hydro=hydro, control=control)


def equivalent_config(cfg: RunConfig, contact_gap: float, shear_rate: Optional[float] = None,
                      radius: Optional[float] = None, viscosity: Optional[float] = None):
    """(RunConfig, contact_gap) at the new shear rate, radius and/or viscosity with every group of
    :func:`dimensionless_groups` unchanged: A_H, z0, the cutoff, lambda, the contact gap, xi_max, E,
    k_t, k_phi and the time steps are set to keep them (module doc).  A run with it gives the same
    alpha (and the same trajectories in units of a and 1/gamma) -- tests/test_groups.py."""
    c = cfg.colloids
    g1 = cfg.shear_rate if shear_rate is None else float(shear_rate)
    a1 = cfg.radius if radius is None else float(radius)
    mu1 = c.viscosity if viscosity is None else float(viscosity)
    s, force = a1 / cfg.radius, (mu1 * g1 * a1 ** 2) / (c.viscosity * cfg.shear_rate * cfg.radius ** 2)
    # A_H: C_A; z0 scales with a, so gamma_s = A_H / (24 pi z0^2) scales with force / a and F_adh with force;
    # b0^3 ~ gamma_s a^2 / E scales with s^3 when E scales with gamma_s / a = force / a^2
    colloids = c.replace(hamaker=c.hamaker * force * s, radius=a1, z0=c.z0 * s,
                         vdw_cutoff=None if c.vdw_cutoff is None else c.vdw_cutoff * s,
                         wavelength=c.wavelength * s, xi_max=c.xi_max * s, young=c.young * force / s ** 2,
                         k_t=c.k_t * force / s, k_phi=c.k_phi * force * s, viscosity=mu1)
    t = cfg.shear_rate / g1
    control = dataclasses.replace(cfg.control, dt=cfg.control.dt * t, dt_min=cfg.control.dt_min * t)
    return dataclasses.replace(cfg, shear_rate=g1, colloids=colloids, control=control), contact_gap * s
