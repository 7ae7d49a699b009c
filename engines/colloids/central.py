"""Central (line-of-centres) colloidal forces: van der Waals (eq 4) and JKR (eqs 5-6).

Conventions (used everywhere in ``engines.colloids``)
-----------------------------------------------------
* ``h = |r_j - r_i| - 2a`` is the surface-to-surface **gap**, m: positive when the
  surfaces are apart, negative when the (elastically flattened) spheres overlap.
  The reduced gap is ``h~ = h a / b0^2``.
* ``force`` is the signed central force, N, **positive = repulsive**: sphere j
  receives ``+force * n`` and sphere i ``-force * n``, with ``n = (r_j - r_i)/|r_j - r_i|``.
* ``stiffness = -dF/dh``, N/m: positive where the law is restoring (a bonded
  pair near equilibrium), negative on the attractive van der Waals branch.

The paper writes eq 5 as F_adh[-1 + 1.1 (h~ - h~_po)^(5/3)] with h~ a "distance";
read literally (F growing with the gap) the bond would be repulsive in tension.
The consistent reading is that eq 5's h is the JKR *approach* delta = -h and
its h~_po is the (negative) approach at pull-off.  In terms of the gap h:

    F_JKR(h) = F_adh [ -1 + 1.1 (h~_po - h~)^(5/3) ],   h~ <= h~_po = 54^(-1/3) = 0.2646

which gives: F = -F_adh (the JKR pull-off force) at h~ = +h~_po, with zero
stiffness there (the load-controlled JKR instability); F = 0 at
h~_eq = h~_po - 1.1^(-3/5) = -0.680 (exact JKR: -2/3), a stable equilibrium
overlap; F > 0 (repulsive) for h~ < h~_eq; F(h=0) = -0.880 F_adh (exact JKR
-8/9 F_adh).

The hysteresis between the two laws (which acts on a pair, bonded or not) is in
``engines.colloids.laws``.

Retardation (eq 4's f(h); Vanni & Baldi 2002 use Schenkel & Kitchener 1960)
----------------------------------------------------------------------------
With p = 2 pi h / lambda, Schenkel & Kitchener's sphere-plate *energy* correction
is 1/(1 + 1.77 p) (small p) and 2.45/(5p) - 2.17/(15 p^2) + 0.59/(35 p^3) (large p).
The force factor of eq 4 follows from F = -dU/dh:

    f1(p) = (1 + 3.54 p) / (1 + 1.77 p)^2
    f2(p) = 0.98/p - 0.434/p^2 + 0.06743/p^3      (= 2*2.45/5, 3*2.17/15, 4*0.59/35)

The energy branches meet near p = 1.06 (0.3 % apart at p = 1), but the force
branches do **not** meet at p = 1: f1(1) = 0.5917, f2(1) = 0.6134, a 3.7 % jump.
They cross at p = 0.327, p* = 0.5709 and p = 1.873.  We switch at p* = 0.5709 (h* = 9.09 nm
for lambda = 100 nm), which makes the force continuous; the energy is defined as
the integral of that force, so F = -dU/dh holds exactly.  (The upper crossing,
1.873, lies beyond the 20 nm cutoff, p = 1.257, and would never use f2.)
Gregory (1981): f = 1/(1 + 5.32 h/lambda), the force factor of his
energy (A a/12h)[1 - (5.32 h/lambda) ln(1 + lambda/(5.32 h))].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .params import JKR_COEFF, JKR_EXPONENT, ColloidParams

__all__ = ["CentralForce", "retardation_factor", "vdw_force", "vdw_energy", "jkr_force",
           "stable_time_step", "SK_SWITCH"]

# Schenkel & Kitchener (1960) constants
_SK_B = 1.77                                            # small-p energy 1/(1 + 1.77 p)
_SK_C = (2 * 2.45 / 5, -3 * 2.17 / 15, 4 * 0.59 / 35)  # large-p force factor coefficients
_GREGORY_B = 5.32


def _sk_small(p):
    return (1.0 + 2.0 * _SK_B * p) / (1.0 + _SK_B * p) ** 2


def _sk_large(p):
    c1, c2, c3 = _SK_C
    return c1 / p + c2 / p ** 2 + c3 / p ** 3


#: p* where the two Schenkel-Kitchener force branches meet (the switch point).
SK_SWITCH = float(brentq(lambda p: _sk_small(p) - _sk_large(p), 0.45, 0.8, xtol=1e-15, rtol=1e-15))


@dataclass(frozen=True)
class CentralForce:
    """Central force per pair: ``force`` (N, positive = repulsive) and
    ``stiffness`` = -dF/dh (N/m), arrays of the shape of h."""

    force: np.ndarray
    stiffness: np.ndarray

    @property
    def dF_dh(self) -> np.ndarray:
        """dF/dh, N/m (= -stiffness)."""
        return -self.stiffness


def retardation_factor(h, params: ColloidParams):
    """Retardation factor f(h) of eq 4 and its derivative df/dh (1/m).

    h: gap, m (clipped at 0).  Models (``params.retardation``): ``"none"`` (f = 1),
    ``"schenkel-kitchener"`` (branches f1 for p < SK_SWITCH, f2 above; see module doc),
    ``"gregory"`` (1/(1 + 5.32 h/lambda)).  Returns (f, df_dh), arrays.
    """
    h = np.maximum(np.asarray(h, dtype=float), 0.0)
    lam = params.wavelength
    if params.retardation == "none":
        return np.ones_like(h), np.zeros_like(h)
    if params.retardation == "gregory":
        beta = _GREGORY_B / lam
        f = 1.0 / (1.0 + beta * h)
        return f, -beta * f ** 2
    k = 2.0 * np.pi / lam
    p = k * h
    small = p < SK_SWITCH
    ps = np.where(small, p, 1.0)          # placeholder values avoid 1/0 in unused branch
    pl = np.where(small, 1.0, p)
    b = _SK_B
    c1, c2, c3 = _SK_C
    f = np.where(small, _sk_small(ps), _sk_large(pl))
    dfdp = np.where(small, -2.0 * b ** 2 * ps / (1.0 + b * ps) ** 3,
                    -c1 / pl ** 2 - 2.0 * c2 / pl ** 3 - 3.0 * c3 / pl ** 4)
    return f, k * dfdp


def vdw_force(h, params: ColloidParams) -> CentralForce:
    """Van der Waals force of eq 4 between two equal spheres (always attractive).

    F = -A_H a / (12 (h + z0)^2) f(h) for 0 <= h < vdw_cutoff, 0 beyond (N, positive =
    repulsive, so F < 0).  Gaps h < 0 are evaluated at h = 0 (that region belongs to
    the JKR contact law).  Derjaguin form, valid for h << a.  The cutoff is a sharp
    switch as in the paper (force jump 0.55 pN = 5e-5 F_adh at 20 nm with Table 1);
    ``vdw_cutoff=None`` removes it.
    """
    h = np.maximum(np.asarray(h, dtype=float), 0.0)
    pre = params.hamaker * params.radius / 12.0
    f, dfdh = retardation_factor(h, params)
    s = h + params.z0
    on = h < params.vdw_cutoff if params.vdw_cutoff is not None else np.ones(h.shape, dtype=bool)
    force = np.where(on, -pre * f / s ** 2, 0.0)
    # stiffness = -dF/dh = d/dh [pre f / s^2] = pre (f'/s^2 - 2 f / s^3)
    stiffness = np.where(on, pre * (dfdh / s ** 2 - 2.0 * f / s ** 3), 0.0)
    return CentralForce(force, stiffness)


# ---------------------------------------------------------------- van der Waals energy
def _antiderivative(h, params: ColloidParams, model: str):
    """E(h) with dE/dh = f(h)/(h + z0)^2, closed form (partial fractions)."""
    z0 = params.z0
    s = h + z0
    if model == "none":
        return -1.0 / s
    if model == "gregory":
        beta = _GREGORY_B / params.wavelength
        c = 1.0 - beta * z0
        return -(beta / c ** 2) * np.log(s / (c + beta * s)) - 1.0 / (c * s)
    # Schenkel-Kitchener small-p branch, f1 = (1 + 2qh)/(1 + qh)^2 with q = 1.77 k
    q = _SK_B * 2.0 * np.pi / params.wavelength
    c = 1.0 - q * z0
    m = 1.0 - 2.0 * q * z0
    return (2.0 * q ** 2 * z0 / c ** 3) * np.log(s / (c + q * s)) - m / (c ** 2 * s) + q / (c ** 2 * (c + q * s))


_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)


def _quad_u(h_lo, h_hi, params: ColloidParams):
    """int_{h_lo}^{h_hi} f(h)/(h+z0)^2 dh by Gauss-Legendre in u = 1/(h+z0) (smooth)."""
    z0 = params.z0
    u_hi = 1.0 / (np.asarray(h_lo) + z0)
    u_lo = 1.0 / (np.asarray(h_hi) + z0)
    half = 0.5 * (u_hi - u_lo)
    u = (0.5 * (u_hi + u_lo))[..., None] + half[..., None] * _GL_X
    f, _ = retardation_factor(1.0 / u - z0, params)
    return half * (f * _GL_W).sum(axis=-1)


def _antiderivative_at_infinity(params: ColloidParams, model: str):
    if model == "gregory":
        beta = _GREGORY_B / params.wavelength
        c = 1.0 - beta * params.z0
        return -(beta / c ** 2) * np.log(1.0 / beta)
    return 0.0                                   # "none": -1/s -> 0


def vdw_energy(h, params: ColloidParams):
    """Van der Waals energy U(h) = -int_h^{h_c} |F_vdw| dh', J, with h_c = vdw_cutoff
    (h_c = infinity when the cutoff is None).

    U < 0 for 0 <= h < h_c and U = 0 beyond, so F = -dU/dh reproduces ``vdw_force``
    exactly on both sides of the retardation switch (closed forms for the f = 1,
    Gregory and small-p Schenkel-Kitchener branches; 48-point Gauss-Legendre in
    u = 1/(h + z0) for the large-p branch, exact to round-off).
    """
    hc = np.inf if params.vdw_cutoff is None else params.vdw_cutoff
    h = np.clip(np.asarray(h, dtype=float), 0.0, hc)
    pre = params.hamaker * params.radius / 12.0
    model = params.retardation
    if model != "schenkel-kitchener":
        top = (_antiderivative_at_infinity(params, model) if np.isinf(hc)
               else _antiderivative(np.asarray(hc), params, model))
        return np.where(np.isinf(h), 0.0, -pre * (top - _antiderivative(h, params, model)))
    h_sw = SK_SWITCH * params.wavelength / (2.0 * np.pi)
    if hc <= h_sw:
        return -pre * (_antiderivative(np.asarray(hc), params, model) - _antiderivative(h, params, model))
    tail = np.where(np.isinf(h), 0.0, _quad_u(np.maximum(h, h_sw), np.full_like(h, hc), params))
    head = np.where(h < h_sw, _antiderivative(np.asarray(h_sw), params, model)
                    - _antiderivative(np.minimum(h, h_sw), params, model), 0.0)
    return -pre * (head + tail)


# ---------------------------------------------------------------- JKR
def jkr_force(h, params: ColloidParams) -> CentralForce:
    """JKR bond force of eq 5 in gap form: F = F_adh [-1 + 1.1 (h~_po - h~)^(5/3)], N.

    h~ = h a / b0^2; valid for h~ <= h~_po (beyond, the bond has broken; there the
    argument is clipped at 0, giving -F_adh and zero stiffness).  Positive = repulsive.
    stiffness = -dF/dh = 1.1 (5/3) (h~_po - h~)^(2/3) F_adh a / b0^2 >= 0.
    The fit is meant for loads of order F_adh (|h~| of order 1).
    """
    h = np.asarray(h, dtype=float)
    L = params.jkr_length
    x = np.maximum(params.pulloff_gap_reduced - h / L, 0.0)
    fa = params.adhesion_force
    force = fa * (-1.0 + JKR_COEFF * x ** JKR_EXPONENT)
    stiffness = fa * JKR_COEFF * JKR_EXPONENT * x ** (JKR_EXPONENT - 1.0) / L
    return CentralForce(force, stiffness)


def stable_time_step(params: ColloidParams, drag, stiffness=None):
    """Relaxation time tau = zeta / k, s, of the stiffest colloidal mode.

    drag: resistance zeta (N s/m) of the relative coordinate of the mode (e.g. 3 pi eta a
    for two free spheres; the lubrication resistance 3 pi eta a^2/(2h) near contact);
    stiffness: k (N/m), default the JKR normal stiffness at equilibrium,
    ``params.normal_stiffness`` (36 N/m with Table 1; the tangential springs, k_t =
    1.85e-5 N/m, are six orders of magnitude softer).  Explicit Euler on
    zeta dx/dt = -k x is stable for dt < 2 tau and accurate for dt << tau; implicit
    stepping removes the stability bound.
    """
    k = params.normal_stiffness if stiffness is None else np.asarray(stiffness, dtype=float)
    drag = np.asarray(drag, dtype=float)
    if np.any(drag <= 0) or np.any(np.asarray(k) <= 0):
        raise ValueError("stable_time_step needs drag > 0 and stiffness > 0")
    tau = drag / k
    return float(tau) if np.ndim(tau) == 0 else tau
