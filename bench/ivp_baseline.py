"""The library baseline: one encounter of rigid aggregates by scipy.integrate.solve_ivp.

Same physics and the same velocity function as the project's stepper (``RigidStepper.velocities``:
SD + colloidal forces, the cached rigid-body solver), no YADE.  State: each body's centre X_b and
orientation quaternion q_b (scalar last, normalised when the sphere centres are rebuilt, so every
evaluation sees an exactly rigid shape); dX/dt = U_b, dq/dt = (1/2) (omega_b, 0) * q_b.  Stop
events (terminal): contact (smallest gap = contact gap), the miss plane, j receding upstream;
the strain limit is the end time.  solve_ivp has no gap guard: a stage that overlaps returns NaN
derivatives, which makes it reject the step and shrink it (counted: ``nan_stages``).  The min gap and max(y) are read from the dense output
(20 points per step, plus the event).  Used by bench/bench_encounter.py ``--solve-ivp``.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from engines.aggregates.morphology import outer_radius
from engines.colloids import UnbondedLaw
from engines.dynamics import RigidStepper, StepError
from engines.hydrodynamics.resistance import OverlapError
from engines.encounter import EncounterSetup

__all__ = ["run_solve_ivp"]


def _qmul_omega(w: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(1/2) (w, 0) * q for quaternions (x, y, z, w), rows."""
    v, s = q[:, :3], q[:, 3:]
    return 0.5 * np.hstack([s * w + np.cross(w, v), -np.sum(w * v, axis=1, keepdims=True)])


def run_solve_ivp(agg_i, agg_j, start, cfg, method: str = "DOP853", rtol: float = 1e-6,
                  atol_a: float = 3e-5) -> dict:
    """One encounter (start: StartPlacement) integrated by solve_ivp; atol in units of a on the
    centres, atol_a on the quaternion components too (a rotation error x lever arm)."""
    c0, t0 = time.process_time(), time.perf_counter()
    a = cfg.radius
    setup = EncounterSetup(start)
    stop = setup.stop
    r_sum = outer_radius(agg_i.centres, a) + outer_radius(agg_j.centres, a)
    xi, xj = setup.place(agg_i.centres, agg_j.centres, r_sum, a)
    x0 = np.vstack([xi, xj])
    body = np.r_[np.zeros(len(xi), int), np.ones(len(xj), int)]
    st = RigidStepper(a, cfg.viscosity, cfg.flow, body, UnbondedLaw(cfg.colloids), cfg.hydro, cfg.control)
    X0 = np.array([xi.mean(axis=0), xj.mean(axis=0)])
    ref = x0 - X0[body]
    y0 = np.concatenate([X0.ravel() / a, np.tile([0.0, 0.0, 0.0, 1.0], 2)])
    nfev, nans = [0], [0]

    def positions(y):
        X = y[:6].reshape(2, 3) * a
        q = y[6:].reshape(2, 4)
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        out = np.empty_like(ref)
        for b in range(2):
            m = body == b
            out[m] = Rotation.from_quat(q[b]).apply(ref[m]) + X[b]
        return out

    def rhs(t, y):
        nfev[0] += 1
        if not np.all(np.isfinite(y)):
            return np.full_like(y, np.nan)
        try:
            v = st.velocities(positions(y))
        except (np.linalg.LinAlgError, OverlapError, StepError):
            # a stage that overlaps (solve_ivp has no gap guard): NaN makes it reject the step and shrink
            nans[0] += 1
            return np.full_like(y, np.nan)
        q = y[6:].reshape(2, 4)
        return np.concatenate([(v.U / a).ravel(), _qmul_omega(v.Om, q).ravel()])

    def rel(y):
        x = positions(y)
        return x[body == 1].mean(axis=0) - x[body == 0].mean(axis=0), st.min_inter_gap(x)

    def contact(t, y):
        return rel(y)[1] - stop.contact_gap

    def miss(t, y):
        return stop.miss_factor * r_sum - rel(y)[0][2]

    def recede(t, y):
        return rel(y)[0][2] + (start.upstream + stop.recede_factor) * r_sum

    events = [contact, miss] + ([recede] if stop.recede_factor is not None else [])
    for e in events:
        e.terminal = True
    t_end = setup.strain_limit / cfg.shear_rate
    sol = solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol_a, events=events,
                    dense_output=True)
    ts = sol.t
    fine = np.unique(np.concatenate([np.linspace(ts[k], ts[k + 1], 21) for k in range(len(ts) - 1)] + [ts]))
    gaps, ys = [], []
    for t in fine:
        r, g = rel(sol.sol(t))
        gaps.append(g)
        ys.append(r[1])
    fired = [k for k, te in enumerate(sol.t_events) if len(te)]
    outcome = "undetermined"
    if fired:
        outcome = "aggregated" if fired[0] == 0 else "missed"
    y0_m = start.y0 * r_sum
    return dict(outcome=outcome, steps=len(ts) - 1, evaluations=nfev[0], wall_s=time.perf_counter() - t0,
                cpu_s=time.process_time() - c0, min_gap_m=float(min(gaps)),
                max_y_dev=float((max(ys) - y0_m) / a), strain_end=float(sol.t[-1] * cfg.shear_rate),
                nan_stages=nans[0], status=int(sol.status))
