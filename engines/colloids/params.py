"""Parameters of the colloidal interaction laws (Frungieri & Vanni, section 2.1, Table 1).

All values are SI (m, J, N, Pa, N/m, N m/rad, rad, Pa s).  ``ColloidParams`` is a
frozen, validated dataclass; use ``dataclasses.replace(p, hamaker=...)`` or
``p.replace(...)`` to vary one value (validation runs again), and
``ColloidParams.from_dict`` to build one from a mapping (unknown names are refused).

Derived quantities (properties), with the Table 1 defaults:

=====================  ==========================================  ===========================
quantity               formula                                      Table 1 value
=====================  ==========================================  ===========================
gamma_s                A_H / (24 pi z0^2)                 (sec 2.1) 4.73e-3 J/m^2
F_adh                  (3/2) pi gamma_s a                  (eq 5)   1.11e-8 N  (11.1 nN)
b0                     (9 pi gamma_s a^2 (1-nu^2) / (2E))^(1/3)     1.65e-8 m  (16.5 nm)
jkr_length  b0^2/a     unit of the reduced gap h~ = h a / b0^2      5.43e-10 m
h~_po                  eq 6; identically 54^(-1/3) = 0.26457        0.26457 (gap +0.144 nm)
h~_eq                  h~_po - 1.1^(-3/5)   (F_JKR = 0)             -0.67984 (overlap 0.369 nm)
k_n                    -dF/dh at h_eq = 1.1 (5/3) 1.1^(-2/5) F_adh a/b0^2   36.2 N/m
=====================  ==========================================  ===========================
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

__all__ = ["ColloidParams", "RETARDATION_MODELS", "JKR_COEFF", "JKR_EXPONENT"]

#: Retardation factors f(h) for eq 4 (see ``central.retardation_factor``).
RETARDATION_MODELS = ("none", "schenkel-kitchener", "gregory")

#: The constants of the paper's approximate JKR law, eq 5: F = F_adh [-1 + 1.1 x^(5/3)].
JKR_COEFF = 1.1
JKR_EXPONENT = 5.0 / 3.0


@dataclass(frozen=True)
class ColloidParams:
    """Inputs of the colloidal laws, SI units, defaults from Table 1 of the paper.

    Attributes
    ----------
    hamaker : Hamaker constant A_H, J (Table 1: 0.97e-20 J, polystyrene in water).
    radius : primary-particle radius a, m (500 nm).
    z0 : minimum approach distance z0, m (0.165 nm), regularises eq 4 at contact.
    young : elastic modulus E, Pa (3.4 GPa).
    poisson : Poisson ratio nu (0.3); -1 < nu <= 0.5.
    vdw_cutoff : gap beyond which eq 4 is switched off, m (paper: 20 nm).  The
        collision efficiency depends strongly on it, hence a parameter; ``None`` means
        no cutoff (eq 4 at every gap).
    retardation : ``"schenkel-kitchener"`` (default, as Vanni & Baldi 2002),
        ``"gregory"`` (Gregory 1981, f = 1/(1 + 5.32 h/lambda)) or ``"none"`` (f = 1).
    wavelength : characteristic wavelength lambda of the retardation, m (100 nm).
    k_t : tangential (sliding/rolling) spring stiffness, N/m (1.85e-5 N/m).
    k_phi : torsional spring stiffness, N m/rad.  Table 1 prints 9.2e-9 nN m/rad;
        1 nN m = 1e-9 N m, so 9.2e-18 N m/rad.  This equals 2 a^2 k_t = 9.25e-18 N m/rad,
        the rolling stiffness of the Becker-Briesen springs, so the conversion is
        consistent with k_t.
    xi_max : yield elongation of each tangential spring, m (50 nm = 0.1 a).
    phi_max : yield torsion angle, rad (0.10 rad).
    viscosity : medium viscosity eta, Pa s (1e-3), only for the time-scale estimate.
    """

    hamaker: float = 0.97e-20
    radius: float = 500e-9
    z0: float = 0.165e-9
    young: float = 3.4e9
    poisson: float = 0.3
    vdw_cutoff: Optional[float] = 20e-9
    retardation: str = field(default="schenkel-kitchener", metadata={"choices": RETARDATION_MODELS})
    wavelength: float = 100e-9
    k_t: float = 1.85e-5
    k_phi: float = 9.2e-18
    xi_max: float = 50e-9
    phi_max: float = 0.10
    viscosity: float = 1e-3

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        strictly_positive = ("hamaker", "radius", "z0", "young",
                             "wavelength", "xi_max", "phi_max", "viscosity")
        if self.vdw_cutoff is not None:
            strictly_positive = strictly_positive + ("vdw_cutoff",)
        non_negative = ("k_t", "k_phi")
        for name in strictly_positive + non_negative + ("poisson",):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"ColloidParams.{name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"ColloidParams.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in strictly_positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"ColloidParams.{name} must be > 0 (SI units), got {getattr(self, name)!r}")
        for name in non_negative:
            if getattr(self, name) < 0.0:
                raise ValueError(f"ColloidParams.{name} (a stiffness) must be >= 0, got {getattr(self, name)!r}")
        if not (-1.0 < self.poisson <= 0.5):
            raise ValueError(f"ColloidParams.poisson must lie in (-1, 0.5], got {self.poisson!r}")
        if self.retardation not in RETARDATION_MODELS:
            raise ValueError(f"ColloidParams.retardation must be one of {RETARDATION_MODELS}, "
                             f"got {self.retardation!r}")
        if self.xi_max >= self.radius:
            raise ValueError("ColloidParams.xi_max must be smaller than the radius "
                             f"(got xi_max={self.xi_max!r}, radius={self.radius!r})")
        if self.phi_max >= math.pi / 2:
            raise ValueError(f"ColloidParams.phi_max must be < pi/2 rad, got {self.phi_max!r}")
        if self.vdw_cutoff is not None and self.vdw_cutoff <= self.pulloff_gap:
            raise ValueError("ColloidParams.vdw_cutoff must exceed the JKR pull-off gap "
                             f"{self.pulloff_gap:.3e} m, got {self.vdw_cutoff!r}")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "ColloidParams":
        """Build from a mapping of field names to SI values; unknown names raise ``KeyError``."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise KeyError(f"unknown ColloidParams name(s) {unknown}; known names: {sorted(known)}")
        return cls(**dict(values))

    def replace(self, **changes: Any) -> "ColloidParams":
        """A copy with some fields changed (validated; unknown names raise ``KeyError``)."""
        return self.from_dict({**self.to_dict(), **changes})

    def to_dict(self) -> dict:
        """The fields as a plain dict (JSON-serialisable)."""
        return dataclasses.asdict(self)

    def derived(self) -> dict:
        """All derived quantities as a plain dict (SI), for sidecars and reports."""
        names = ("surface_energy", "adhesion_force", "contact_radius", "jkr_length",
                 "pulloff_gap_reduced", "pulloff_gap", "equilibrium_gap_reduced",
                 "equilibrium_gap", "normal_stiffness", "vdw_contact_force",
                 "stokes_pair_drag", "stiff_time_scale")
        return {n: float(getattr(self, n)) for n in names}

    # ------------------------------------------------------------------ derived (JKR)
    @property
    def surface_energy(self) -> float:
        """gamma_s = A_H / (24 pi z0^2), J/m^2 (section 2.1)."""
        return self.hamaker / (24.0 * math.pi * self.z0 ** 2)

    @property
    def adhesion_force(self) -> float:
        """F_adh = (3/2) pi gamma_s a, N: the JKR pull-off force of two equal spheres (eq 5)."""
        return 1.5 * math.pi * self.surface_energy * self.radius

    @property
    def contact_radius(self) -> float:
        """b0 = (9 pi gamma_s a^2 (1 - nu^2) / (2E))^(1/3), m: JKR zero-load contact radius."""
        return (9.0 * math.pi * self.surface_energy * self.radius ** 2
                * (1.0 - self.poisson ** 2) / (2.0 * self.young)) ** (1.0 / 3.0)

    @property
    def jkr_length(self) -> float:
        """b0^2 / a, m: the length that makes the gap dimensionless, h~ = h / (b0^2/a) (eq 5)."""
        return self.contact_radius ** 2 / self.radius

    @property
    def pulloff_gap_reduced(self) -> float:
        """h~_po of eq 6 (dimensionless).

        Substituting b0 into eq 6 gives h~_po = 54^(-1/3) = 0.26457 for any material:
        it is the JKR (load-controlled) pull-off point, where the approach of the two
        centres is -0.2646 b0^2/a, i.e. the neck is stretched to a positive gap.
        """
        g, a, nu, E = self.surface_energy, self.radius, self.poisson, self.young
        inner = 3.0 * math.pi ** 2 * g ** 2 * a * (1.0 - nu ** 2) ** 2 / (8.0 * E ** 2)
        return a / self.contact_radius ** 2 * inner ** (1.0 / 3.0)

    @property
    def pulloff_gap(self) -> float:
        """h_po = h~_po b0^2/a, m (> 0): the gap at which a bond breaks."""
        return self.pulloff_gap_reduced * self.jkr_length

    @property
    def equilibrium_gap_reduced(self) -> float:
        """h~_eq where F_JKR = 0: h~_po - (1/1.1)^(3/5) = -0.6798 (an overlap).

        Exact JKR gives an approach of 2/3 b0^2/a at zero load; eq 5 gives 0.680.
        """
        return self.pulloff_gap_reduced - (1.0 / JKR_COEFF) ** (1.0 / JKR_EXPONENT)

    @property
    def equilibrium_gap(self) -> float:
        """h_eq, m (negative: the bonded spheres overlap by |h_eq|)."""
        return self.equilibrium_gap_reduced * self.jkr_length

    @property
    def normal_stiffness(self) -> float:
        """k_n = -dF_JKR/dh at h_eq, N/m: 1.1 (5/3) 1.1^(-2/5) F_adh a / b0^2."""
        x = self.pulloff_gap_reduced - self.equilibrium_gap_reduced
        return (JKR_COEFF * JKR_EXPONENT * x ** (JKR_EXPONENT - 1.0)
                * self.adhesion_force / self.jkr_length)

    @property
    def vdw_contact_force(self) -> float:
        """|F_vdw(h=0)| = A_H a / (12 z0^2) = 2 pi gamma_s a = (4/3) F_adh, N (eq 4)."""
        return self.hamaker * self.radius / (12.0 * self.z0 ** 2)

    # ------------------------------------------------------------------ time scales
    @property
    def stokes_pair_drag(self) -> float:
        """3 pi eta a, N s/m: Stokes resistance of the relative coordinate of two free spheres.

        Each sphere has 6 pi eta a; the separation vector r_j - r_i relaxes with the
        reduced resistance 3 pi eta a.  Lubrication makes the true resistance larger
        (about 3 pi eta a^2 / (2 h) at gap h), so this is a lower bound on the resistance
        and the time scale below is the *shortest* one.
        """
        return 3.0 * math.pi * self.viscosity * self.radius

    @property
    def stiff_time_scale(self) -> float:
        """tau = zeta / k_n with zeta = 3 pi eta a, s: the stiffest mode (JKR normal)."""
        return self.stokes_pair_drag / self.normal_stiffness
