"""Synthetic campaign files of exactly the shape ``engines.studies.collision_map`` writes (a test fixture module).

For the tests (``import synthetic``: pytest puts tests/ on sys.path; the ``synthetic_map`` fixture of
conftest.py), the notebook's demo fallback and trying the post-processing without a
campaign.  Nothing here is physics: hits are drawn from a prescribed hit
probability p(x, y) (default: 1 inside the circle x^2 + y^2 < r^2, units of
R_out,i + R_out,j), deflections from a prescribed power law.  Every file written
here says ``"synthetic": true`` in its sidecar.
"""
from __future__ import annotations

import os
from typing import Callable, Optional

import numpy as np
import pandas as pd

from engines.outputs import write_sidecar
from engines.encounter import TRAJECTORY_COLUMNS as _TRAJECTORY_COLUMNS
from engines.studies.map_format import COLUMNS, node_position

__all__ = ["CAMPAIGN_COLUMNS", "TRAJECTORY_COLUMNS", "synthetic_campaign", "write_campaign",
           "write_trajectories", "default_meta", "disk_map", "oriented_map"]

#: the columns collision_map writes (engines.studies.collision_map), as lists
CAMPAIGN_COLUMNS = list(COLUMNS)
TRAJECTORY_COLUMNS = list(_TRAJECTORY_COLUMNS)


def default_meta(grid_n: int, reps: int, upstream: float = 5.0, seed: int = 0,
                 vdw_cutoff: Optional[float] = 20e-9, retardation: str = "schenkel-kitchener",
                 radius: float = 500e-9, shear_rate: float = 10.0) -> dict:
    """A sidecar like the campaign's (config as ``RunConfig.to_dict``), marked synthetic."""
    return {
        "synthetic": True,
        "version": "synthetic",
        "grid_n": grid_n, "reps": reps, "upstream": upstream, "seed": seed,
        "config": {
            "shear_rate": shear_rate, "density": 1000.0,
            "flow": "simple shear u = gamma y e_z",
            "colloids": {"radius": radius, "hamaker": 0.97e-20, "vdw_cutoff": vdw_cutoff,
                         "retardation": retardation, "wavelength": 100e-9, "viscosity": 1e-3},
            "hydro": {"level": "FTS", "lubrication": True},
            "control": {"scheme": "euler"},
        },
    }


def _unit_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def disk_map(r: float):
    """Orientation-free disk: omega = 1 inside x^2 + y^2 < r^2 (r <= 1); exact alpha = r^3.
    Returns (p_hit, alpha)."""
    return (lambda x, y: (x * x + y * y < r * r).astype(float)), r ** 3


def oriented_map(r0: float, eps: float):
    """Orientation-dependent capture: radius r0 (1 + eps (n_z^2 - 1/3)), n_z the z component of a
    uniformly oriented unit vector (an elongated body whose cross section depends on its
    orientation).  omega(rho) = 1 - sqrt(t), t = (rho/r0 - 1)/eps + 1/3 (clipped to [0, 1]);
    exact alpha = E[r^3] = r0^3 (1 + 3 eps^2 E[w^2] + eps^3 E[w^3]), w = u^2 - 1/3, u uniform on
    [-1, 1] (valid while the largest radius r0 (1 + 2 eps/3) <= 1).  Returns (p_hit, alpha)."""
    ew2, ew3 = 1 / 5 - 1 / 9, 1 / 7 - 1 / 5 + 1 / 9 - 1 / 27

    def p_hit(x, y):
        t = (np.hypot(x, y) / r0 - 1) / eps + 1 / 3
        return np.where(t <= 1, 1 - np.sqrt(np.clip(t, 0, 1)), 0.0)
    return p_hit, r0 ** 3 * (1 + 3 * eps ** 2 * ew2 + eps ** 3 * ew3)


def synthetic_campaign(grid_n: int = 10, reps: int = 4, hit_radius: float = 0.8,
                       p_hit: Optional[Callable] = None, p_undetermined: float = 0.0,
                       i: str = "monomer", j: str = "monomer", upstream: float = 5.0,
                       radius: float = 500e-9, r_out_i: Optional[float] = None,
                       r_out_j: Optional[float] = None, deflection_prefactor: float = 0.05,
                       deflection_exponent: float = -2.7, seed: int = 0, extra_y0=()) -> pd.DataFrame:
    """A campaign DataFrame: hit with probability ``p_hit(x, y)`` (default: 1 inside
    x^2 + y^2 < hit_radius^2, else 0), undetermined with probability ``p_undetermined``;
    max_y_dev (units of a) = deflection_prefactor * y0^deflection_exponent for misses.
    ``extra_y0``: deflection runs at x0 = 0 after the grid, as ``collision_map.py --extra-y0``
    writes them (ix = -1, iy = index in the list, ``reps`` each, same outcome rule)."""
    rng = np.random.default_rng(seed)
    r_out_i = radius if r_out_i is None else r_out_i
    r_out_j = radius if r_out_j is None else r_out_j
    if p_hit is None:
        def p_hit(x, y):
            return (x * x + y * y < hit_radius ** 2).astype(float)
    ix, iy, rep = np.meshgrid(np.arange(grid_n), np.arange(grid_n), np.arange(reps), indexing="ij")
    ix, iy, rep = ix.ravel(), iy.ravel(), rep.ravel()
    x0 = node_position(ix, grid_n)
    y0 = node_position(iy, grid_n)
    ey = np.asarray(extra_y0, float)
    if ey.size:
        k, r = np.meshgrid(np.arange(ey.size), np.arange(reps), indexing="ij")
        ix = np.concatenate([ix, np.full(k.size, -1)])
        iy, rep = np.concatenate([iy, k.ravel()]), np.concatenate([rep, r.ravel()])
        x0, y0 = np.concatenate([x0, np.zeros(k.size)]), np.concatenate([y0, ey[k.ravel()]])
    m = len(ix)
    u = rng.random(m)
    hit = u < np.asarray(p_hit(x0, y0), float)
    und = (~hit) & (rng.random(m) < p_undetermined)
    outcome = np.where(hit, "aggregated", np.where(und, "undetermined", "missed"))
    qi, qj = _unit_quats(rng, m), _unit_quats(rng, m)
    strain = np.where(hit, 2 * upstream, np.where(und, 200.0, 2 * upstream + 2.0))
    df = pd.DataFrame({
        "pair_id": f"{i}__{j}", "i": i, "j": j, "grid_n": grid_n, "ix": ix, "iy": iy,
        "x0": x0, "y0": y0, "upstream": upstream, "rep": rep,
        "qi_x": qi[:, 0], "qi_y": qi[:, 1], "qi_z": qi[:, 2], "qi_w": qi[:, 3],
        "qj_x": qj[:, 0], "qj_y": qj[:, 1], "qj_z": qj[:, 2], "qj_w": qj[:, 3],
        "outcome": outcome, "steps": (1000 * strain).astype(int), "strain": strain,
        "t_end_s": strain / 10.0, "wall_s": 1.0 + rng.random(m),
        "min_gap_m": np.where(hit, 1e-9, 1e-8 * (1 + 10 * y0)),
        "max_y_dev": np.where(hit, np.nan, deflection_prefactor * y0 ** deflection_exponent),
        "r_out_i_m": r_out_i, "r_out_j_m": r_out_j,
        "end": np.where(hit, "contact", np.where(und, "strain limit", "passed")),
    })
    return df[CAMPAIGN_COLUMNS]


def write_campaign(path: str, df: pd.DataFrame, meta: Optional[dict] = None) -> str:
    """Write ``path`` and its sidecar ``path + '.json'`` (``status`` "complete" and ``n_rows``
    unless ``meta`` says otherwise); returns path."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    df.to_csv(path, index=False)
    if meta is None:
        meta = default_meta(int(df["grid_n"].iloc[0]), int(df["rep"].max()) + 1,
                            float(df["upstream"].iloc[0]))
    meta = {"status": "complete", "n_rows": len(df), **meta}
    write_sidecar(path, meta)
    return path


def write_trajectories(folder: str, y0s, radius: float = 500e-9, r_sum: float = 1e-6,
                       upstream: float = 5.0, prefactor: float = 0.05, exponent: float = -2.7,
                       n_t: int = 200, shear_rate: float = 10.0) -> list:
    """Missed-trajectory files ``ix0_iy{k}_rep0.csv`` (+ sidecars) in ``folder``: j moves
    along z with a bump in y of height prefactor * y0^exponent (units of a) at z = 0.
    y0s in units of R_out,i + R_out,j = r_sum (m)."""
    os.makedirs(folder, exist_ok=True)
    paths = []
    for k, y0 in enumerate(y0s):
        z = np.linspace(-upstream, 2.0, n_t) * r_sum
        y = y0 * r_sum + prefactor * y0 ** exponent * radius * np.exp(-(z / r_sum) ** 2)
        t = (z - z[0]) / (shear_rate * y0 * r_sum)
        df = pd.DataFrame({"t_s": t, "x_m": 0.0, "y_m": y, "z_m": z,
                           "min_gap_m": np.hypot(y, z) - 2 * radius})
        p = os.path.join(folder, f"ix0_iy{k}_rep0.csv")
        df[TRAJECTORY_COLUMNS].to_csv(p, index=False)
        write_sidecar(p, {"synthetic": True, "x0": 0.0, "y0": float(y0), "outcome": "missed",
                          "config": default_meta(1, 1)["config"]})
        paths.append(p)
    return paths
