"""Collision efficiency of two equal spheres by limiting trajectories (no Monte Carlo).

For two monomers the outcome of an encounter depends on the start point (x0, y0) alone (a sphere's
orientation does not enter), so the capture region in the start plane z0 = -upstream R
(R = R_out,i + R_out,j = 2a) is a set bounded by the limiting trajectories (Batchelor & Green 1972;
van de Ven & Mason 1976, 1977; Zeichner & Schowalter 1977; docs/model_choices.md, "Limiting
trajectories").  With (x0, y0) = rho (cos phi, sin phi), phi in (0, pi/2], and the region
star-shaped from the origin (captured for rho < rho*(phi), as the grid maps show), eq 11 becomes

    alpha = 3 int int_{quadrant} y omega dx dy / 1 = int_0^{pi/2} rho*(phi)^3 sin(phi) dphi,

over the same square [0, 1]^2 as the grid (rho* is capped at the square's edge along the ray).

Method (:func:`limiting_alpha`, any classifier; :func:`sphere_alpha`, the physics):

* at each azimuth node phi_k = k pi / (2N), k = 1..N, rho* is bracketed by encounters started
  from a prediction (the neighbouring nodes) and bisected to a bracket of width
  ``rel_tol rho / 3`` (its share of alpha's error: at most rel_tol / 2);
* the quadrature interpolates g = rho*^3 linearly between the nodes (constant on [0, phi_1]) and
  integrates it against sin(phi) exactly (a circular boundary, as the cutoff law gives, is
  integrated exactly);
* N doubles (the old nodes reused) until the error bound
  err = (alpha(rho_hi) - alpha(rho_lo)) / 2 + |Q_N - Q_{N/2}| is at most ``rel_tol`` alpha,
  alpha the quadrature of the bracket midpoints: the bracket term is exact at the nodes, the
  second is the quadrature error estimated by refinement (conservative for this O(h^2) rule).

Symmetry of the simple shear u = gamma y e_z used: two equal spheres are invariant under the
reflection x -> -x (so the half-plane x0 < 0 mirrors x0 > 0) and under the point reflection
(y, z) -> (-y, -z), which exchanges i and j (starts with y0 < 0 approach from downstream and mirror
those with y0 > 0); hence the quadrant, as the grid's eq 11 (tests/test_sphere_alpha.py checks both
on the velocities and on encounters).

The physics is the grid maps' (engines.studies.collision_map's encounters): the same
StartPlacement, StopCriteria, RunConfig, the same rigid system (engines.dynamics.encounter_system),
step controller and event location (EncounterMonitor.scan) and outcome classification, driven
here without YADE (:func:`pure_encounter`: YADE's NewtonIntegrator moves a lone sphere by
pos += v dt, exactly the system's own move; tested equal to run_encounter).  Pure module.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional

import numpy as np

from .. import __version__
from ..aggregates.morphology import outer_radius
from ..config import RunConfig, dataclass_record, model_record
from ..outputs import json_default
from ..dynamics import advance, encounter_system
from ..dynamics.rk import positions_at, truncated
from ..encounter import EncounterMonitor, EncounterOutcome, EncounterSetup, StartPlacement, StopCriteria

__all__ = ["SphereAlphaParams", "SphereAlphaResult", "BOUNDARY_COLUMNS", "pure_encounter", "limiting_alpha",
           "sphere_alpha", "product_quadrature", "segment_weights", "METHOD", "ALPHA_COLUMNS", "record",
           "alpha_row", "finished", "sidecar"]

#: columns of the boundary CSV: one row per azimuth node
BOUNDARY_COLUMNS = ("k", "phi", "rho_lo", "rho_hi", "rho", "x0", "y0", "rho_edge", "level", "encounters",
                    "undecided")

METHOD = ("limiting trajectories: rho*(phi) bracketed by bisection at phi_k = k pi/(2N), alpha = "
          "int rho*^3 sin(phi) dphi with g = rho*^3 linear between nodes (constant on [0, phi_1]) "
          "integrated exactly against sin(phi); err = bracket half-width + |Q_N - Q_N/2|")

ENCOUNTER_MODE = "two monomers, inertialess (force- and torque-free), stop at first contact; YADE-free driver"


@dataclass(frozen=True)
class SphereAlphaParams:
    """What the limiting-trajectory alpha of two monomers is and how finely it is resolved.

    rel_tol: target relative error bound of alpha (bracket half-width + quadrature estimate).
    azimuths: azimuth nodes of the first level (N; every level doubles it), >= 2.
    max_azimuths: the most azimuth nodes (the refinement stops there, converged or not).
    upstream: the start plane z0 = -upstream (R_out,i + R_out,j) (engines.encounter.StartPlacement).
    stop: the encounters' stop criteria (engines.encounter.StopCriteria).
    config: physics and numerics (engines.config.RunConfig; the simple shear only).
    """

    rel_tol: float = 1e-3
    azimuths: int = 4
    max_azimuths: int = 64
    upstream: float = StartPlacement.upstream
    stop: StopCriteria = field(default_factory=StopCriteria)
    config: RunConfig = field(default_factory=RunConfig)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rel_tol) and 1e-6 <= self.rel_tol <= 0.5):
            raise ValueError(f"rel_tol must be in [1e-6, 0.5], got {self.rel_tol}")
        for name, low in (("azimuths", 2), ("max_azimuths", 2)):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and low <= v <= 4096):
                raise ValueError(f"{name} must be an integer in [{low}, 4096], got {v!r}")
        if self.max_azimuths < 2 * self.azimuths:
            raise ValueError(f"max_azimuths must be >= 2 azimuths = {2 * self.azimuths} (one refinement estimates "
                             f"the quadrature error), got {self.max_azimuths}")
        StartPlacement(upstream=self.upstream)          # its own checks
        if not isinstance(self.stop, StopCriteria):
            raise TypeError(f"stop must be a StopCriteria, got {type(self.stop).__name__}")
        if not isinstance(self.config, RunConfig):
            raise TypeError(f"config must be a RunConfig, got {type(self.config).__name__}")
        self.config.require_simple_shear("the limiting-trajectory alpha")


@dataclass(frozen=True)
class SphereAlphaResult:
    """alpha +/- err (err: bracket half-width + quadrature estimate), the bracket alphas, the
    boundary (rows of BOUNDARY_COLUMNS), the cost, and whether err <= rel_tol alpha."""

    alpha: float
    err: float
    alpha_lo: float
    alpha_hi: float
    quad_err: float
    boundary: List[dict] = field(default_factory=list)
    encounters: int = 0
    undecided: int = 0
    converged: bool = False
    azimuths: int = 0
    wall_s: float = field(default=0.0, metadata={"unit": "s"})
    cpu_s: float = field(default=0.0, metadata={"unit": "s"})

    def summary(self) -> str:
        return (f"alpha = {self.alpha:.6f} +/- {self.err:.2g} (relative {self.err / max(self.alpha, 1e-300):.2g}; "
                f"bracket [{self.alpha_lo:.6f}, {self.alpha_hi:.6f}], quadrature {self.quad_err:.2g}; "
                f"{self.azimuths} azimuths, {self.encounters} encounters, {self.wall_s:.1f} s wall, "
                f"{self.cpu_s:.1f} s CPU"
                + ("" if self.converged else "; NOT converged to the target") + ")")


# ---------------------------------------------------------------------------
# one encounter without YADE
# ---------------------------------------------------------------------------

def pure_encounter(ci, cj, setup: EncounterSetup, cfg: RunConfig, system: Callable = encounter_system
                   ) -> EncounterOutcome:
    """One encounter of rigid bodies i (centres ci relative to anything, m) and j, as
    engines.yade.runs.run_encounter runs it, without YADE: the same placement and start check,
    system, step controller (first proposal ``cfg.control.dt``, then each step's ``dt_next``, the
    last step handed back), event location inside each rk step and stop criteria; each body moved
    by the system's ``move`` (what NewtonIntegrator does to a DOF-blocked unit)."""
    t_wall = time.perf_counter()
    cfg.require_simple_shear("an encounter")
    a = cfg.radius
    ci, cj = np.asarray(ci, dtype=float), np.asarray(cj, dtype=float)
    r_sum = outer_radius(ci, a) + outer_radius(cj, a)
    xi, xj = setup.place(ci, cj, r_sum, a)
    x = np.vstack([xi, xj])
    body = np.repeat([0, 1], [len(xi), len(xj)])
    st = system(cfg, body)
    mon = EncounterMonitor(setup, r_sum, a, cfg.shear_rate)
    si, sj = np.flatnonzero(body == 0), np.flatnonzero(body == 1)
    ni, nj = float(si.size), float(sj.size)

    def centre(y, sel, n):     # as run_encounter and a YADE clump or lone sphere (a monomer: its centre)
        return y[sel[0]].copy() if sel.size == 1 else y[sel].sum(axis=0) / n

    def rel_of(y):
        return centre(y, sj, nj) - centre(y, si, ni)

    t, steps, evals, last = 0.0, 0, 0, None
    out = mon.update(0.0, centre(x, si, ni), centre(x, sj, nj), st.min_inter_gap(x), 0)
    while out is None:
        step = advance(st, x, cfg.control.dt if last is None else last.dt_next, last)
        if step.dense is not None:
            s0, x0 = step, x

            def pose(tau):
                y = positions_at(s0, st, x0, tau)
                return rel_of(y), st.min_inter_gap(y)
            tau = mon.scan(pose, t, step.dt)
            if tau is not None:
                step = truncated(step, tau)
        x = st.move(x, step.start, step.U, step.Om, step.dt)
        t += step.dt
        steps += 1
        evals += step.evaluations
        last = step
        out = mon.update(t, centre(x, si, ni), centre(x, sj, nj), st.min_inter_gap(x), steps)
    return EncounterOutcome(outcome=out, steps=steps, t_end_s=t, strain_end=t * cfg.shear_rate,
                            min_gap_m=float(mon.min_gap), max_y_dev=mon.max_y_dev(),
                            wall_s=time.perf_counter() - t_wall, evaluations=evals, end=mon.end)


# ---------------------------------------------------------------------------
# the quadrature and the boundary search (any classifier)
# ---------------------------------------------------------------------------

def segment_weights(a: float, b: float) -> tuple:
    """(w_a, w_b): int_a^b g(phi) sin(phi) dphi = w_a g(a) + w_b g(b) for g linear on [a, b] (exact)."""
    h = b - a
    s0 = math.cos(a) - math.cos(b)                              # int sin
    s1 = -h * math.cos(b) + math.sin(b) - math.sin(a)           # int (phi - a) sin
    return s0 - s1 / h, s1 / h


def product_quadrature(phi, g) -> float:
    """int_0^{pi/2} g sin(phi) dphi for g given at sorted nodes phi (0 < phi_1 < ... <= pi/2): g linear
    between the nodes, g(phi_1) on [0, phi_1] (exact for such a g; a constant g gives g (1 - cos phi_n))."""
    phi, g = np.asarray(phi, dtype=float), np.asarray(g, dtype=float)
    total = g[0] * (1.0 - math.cos(phi[0]))
    for k in range(1, len(phi)):
        wa, wb = segment_weights(phi[k - 1], phi[k])
        total += wa * g[k - 1] + wb * g[k]
    return float(total)


def _cell_error(a: float, m: float, b: float, ga: Optional[float], gm: float, gb: float) -> float:
    """|coarse - fine| of one cell [a, b] split at m (a = 0: the constant extension of the first node)."""
    if a == 0.0:
        coarse = gb * (1.0 - math.cos(b))
        fine = gm * (1.0 - math.cos(m))
    else:
        wa, wb = segment_weights(a, b)
        coarse = wa * ga + wb * gb
        wa, wm = segment_weights(a, m)
        fine = wa * ga + wm * gm
    wm, wb = segment_weights(m, b)
    return abs(coarse - fine - wm * gm - wb * gb)


#: the half-width (units of R_out,i + R_out,j) of a bracket guessed from one neighbour only (widened by
#: doubling where the guess is off)
FIRST_DELTA = 0.002
#: a predicted bracket's half-width in units of the quadratic prediction's distance from the linear one
DELTA_FACTOR = 0.5
#: the share of the error bound given to the brackets (each node's bracket: BRACKET_SHARE rel_tol rho / 1.5 wide,
#: i.e. alpha's bracket half-width ~ BRACKET_SHARE rel_tol alpha); the rest is the quadrature's
BRACKET_SHARE = 0.3
#: a node's bracket may be wider by 1 / sin(phi), at most this factor (its weight in alpha is ~ sin(phi))
SMALL_PHI_LOOSEN = 4.0
#: a refinement round splits the cells of largest error until the others sum to SPLIT_TARGET of the allowance
SPLIT_TARGET = 0.8


def _edge(phi: float) -> float:
    """Distance from the origin to the edge of the grid's square [0, 1]^2 along azimuth phi."""
    return 1.0 / max(math.cos(phi), math.sin(phi))


class _Node:
    """One azimuth: its bracket of rho* (lo captured or 0, hi missed or the edge) and its probes."""

    def __init__(self, phi: float, level: int):
        self.phi, self.level = phi, level
        self.edge = _edge(self.phi)
        self.lo, self.hi = 0.0, self.edge
        self.probes = 0
        self.undecided = 0
        self.done = False

    @property
    def mid(self) -> float:
        return 0.5 * (self.lo + self.hi)

    def row(self) -> dict:
        return {"k": 0, "phi": self.phi, "rho_lo": self.lo, "rho_hi": self.hi,
                "rho": self.mid, "x0": self.mid * math.cos(self.phi), "y0": self.mid * math.sin(self.phi),
                "rho_edge": self.edge, "level": self.level, "encounters": self.probes, "undecided": self.undecided}


def _resolve(node: _Node, classify: Callable, guess: float, delta: float, tol: float) -> None:
    """Bracket rho* of ``node`` from a guess +/- delta (widening by doubling), then bisect to width <= tol.
    classify(x0, y0) -> True (captured), False (missed) or None (undecided: the node keeps its bracket)."""
    def probe(rho):
        node.probes += 1
        c = classify(rho * math.cos(node.phi), rho * math.sin(node.phi))
        if c is None:
            node.undecided += 1
            node.done = True
        elif c:
            node.lo = rho
        else:
            node.hi = rho
        return c

    delta = max(delta, tol)
    guess = min(max(guess, 0.0), node.edge)
    c = probe(min(guess + delta, node.edge))            # the upper side first: is it outside?
    while c and node.lo < node.edge:
        delta *= 2.0
        c = probe(min(node.lo + delta, node.edge))
    if node.done or node.lo >= node.edge:
        node.done = True
        return
    while node.hi - node.lo > tol and not node.done:        # the lower side: inside?
        low = max(node.hi - 2.0 * delta, 0.0)
        if low <= node.lo:
            break
        c = probe(low)
        if c is False:
            delta *= 2.0
        else:
            break
    while node.hi - node.lo > tol and not node.done:
        probe(0.5 * (node.lo + node.hi))
    node.done = True


def _predict(nodes: dict, phi: float):
    """(guess, delta) of rho* at phi: the quadratic through the three nearest resolved nodes, delta twice
    its distance from the line through the two nearest (or None with fewer than two nodes)."""
    near = sorted(nodes.values(), key=lambda nd: abs(nd.phi - phi))[:3]
    if len(near) < 2:
        return (near[0].mid if near else 0.5), None
    (p0, r0), (p1, r1) = [(nd.phi, nd.mid) for nd in near[:2]]
    lin = r0 + (r1 - r0) * (phi - p0) / (p1 - p0)
    if len(near) < 3:
        return lin, abs(r1 - r0)
    p2, r2 = near[2].phi, near[2].mid
    quad = (r0 * (phi - p1) * (phi - p2) / ((p0 - p1) * (p0 - p2)) + r1 * (phi - p0) * (phi - p2) / ((p1 - p0) * (p1 - p2))
            + r2 * (phi - p0) * (phi - p1) / ((p2 - p0) * (p2 - p1)))
    return quad, DELTA_FACTOR * abs(quad - lin)


def limiting_alpha(classify: Callable, rel_tol: float = 1e-3, azimuths: int = 4, max_azimuths: int = 64,
                   progress: Optional[Callable] = None) -> SphereAlphaResult:
    """alpha = int_0^{pi/2} rho*(phi)^3 sin(phi) dphi for the capture region of ``classify(x0, y0)`` (True:
    captured, False: missed, None: undecided; x0, y0 in units of R_out,i + R_out,j), to ``rel_tol`` relative
    (module doc).  progress(message): a line per refinement round.

    Round 0 resolves ``azimuths`` equally spaced nodes; every later round adds the midpoint of each cell
    still to refine (at first all), and a cell's quadrature error is |coarse - fine| for its midpoint; the
    cells with the largest errors are split until their sum is within the target (local refinement: a
    kink of the boundary, e.g. where it reaches the square's edge, refines only its neighbourhood)."""
    t0, c0 = time.perf_counter(), time.process_time()
    tol_rel = BRACKET_SHARE * rel_tol / 1.5
    nodes: dict = {}
    n0 = int(azimuths)

    def resolve(phi: float, guess: float, delta: Optional[float], level: int) -> None:
        nd = _Node(phi, level)
        tol = tol_rel * max(guess, 1e-3) / max(math.sin(phi), 1.0 / SMALL_PHI_LOOSEN)   # weight sin(phi) in alpha
        _resolve(nd, classify, guess, FIRST_DELTA if delta is None else max(delta, 0.5 * tol), tol)
        nodes[phi] = nd

    last = change = None
    for k in range(n0, 0, -1):               # from phi = pi/2 down: each node predicted by the last
        phi = 0.5 * math.pi * k / n0
        if last is None:
            resolve(phi, 0.5 * _edge(phi), 0.5 * _edge(phi), 0)
        else:
            resolve(phi, last.mid + (change or 0.0), None if change is None else 2.0 * abs(change), 0)
            change = nodes[phi].mid - last.mid
        last = nodes[phi]
    phis = sorted(nodes)
    pending = list(zip([0.0] + phis[:-1], phis))
    leaves: dict = {}
    level = 0
    while True:
        level += 1
        for a, b in pending:
            m = 0.5 * (a + b)
            guess, delta = _predict(nodes, m)
            resolve(m, guess, delta, level)
            g = {p: nodes[p].mid ** 3 for p in (a, m, b) if p in nodes}
            leaves[(a, b)] = _cell_error(a, m, b, g.get(a), g[m], g[b])
        phis = sorted(nodes)
        q = product_quadrature(phis, [nodes[p].mid ** 3 for p in phis])
        q_lo = product_quadrature(phis, [nodes[p].lo ** 3 for p in phis])
        q_hi = product_quadrature(phis, [nodes[p].hi ** 3 for p in phis])
        quad_err = float(sum(leaves.values()))
        err = 0.5 * (q_hi - q_lo) + quad_err
        enc = sum(nd.probes for nd in nodes.values())
        if progress is not None:
            progress(f"round {level}: {len(nodes)} azimuths, alpha = {q:.6f} +/- {err:.2g}, {enc} encounters, "
                     f"{time.perf_counter() - t0:.1f} s")
        converged = err <= rel_tol * q
        if converged or len(nodes) >= max_azimuths:
            break
        allowed = max(rel_tol * q - 0.5 * (q_hi - q_lo), 0.0)
        pending, rest = [], quad_err
        for cell, e in sorted(leaves.items(), key=lambda kv: -kv[1]):
            if rest <= SPLIT_TARGET * allowed or len(nodes) + 2 * len(pending) + 2 > max_azimuths:
                break
            a, b = cell
            m = 0.5 * (a + b)
            pending += [(a, m), (m, b)]
            rest -= e
            del leaves[cell]
        if not pending:
            break
    rows = [dict(nodes[p].row(), k=i + 1) for i, p in enumerate(phis)]
    return SphereAlphaResult(alpha=q, err=err, alpha_lo=q_lo, alpha_hi=q_hi, quad_err=quad_err, boundary=rows,
                             encounters=enc, undecided=sum(nd.undecided for nd in nodes.values()),
                             wall_s=time.perf_counter() - t0, converged=bool(converged), azimuths=len(nodes),
                             cpu_s=time.process_time() - c0)


# ---------------------------------------------------------------------------
# the physics: two monomers
# ---------------------------------------------------------------------------

def _classifier(p: SphereAlphaParams) -> Callable:
    one = np.zeros((1, 3))

    def classify(x0: float, y0: float):
        setup = EncounterSetup(StartPlacement(x0=x0, y0=y0, upstream=p.upstream), p.stop)
        o = pure_encounter(one, one, setup, p.config)
        return {"aggregated": True, "missed": False}.get(o.outcome)
    return classify


def sphere_alpha(p: SphereAlphaParams, progress: Optional[Callable] = None,
                 classify: Optional[Callable] = None) -> SphereAlphaResult:
    """The limiting-trajectory alpha of two monomers under ``p`` (module doc); classify: another
    classifier of start points (tests), default the encounters of ``p``'s physics."""
    return limiting_alpha(classify or _classifier(p), p.rel_tol, p.azimuths, p.max_azimuths, progress)


#: columns of the one-row alpha CSV (what the paper's report reads)
ALPHA_COLUMNS = ("pair_id", "i", "j", "alpha", "err", "alpha_lo", "alpha_hi", "quad_err", "rel_err", "rel_tol",
                 "converged", "azimuths", "encounters", "undecided", "wall_s", "cpu_s", "vdw_cutoff_m", "method")


def record(p: SphereAlphaParams, i: str = "monomer", j: str = "monomer") -> dict:
    """Every parameter that determines the result (exact record): a rerun with an equal record is a no-op."""
    return {"version": __version__, "i": i, "j": j,
            "parameters": {k: v for k, v in dataclass_record(p).items() if k != "config"},
            "config": p.config.to_dict()}


def alpha_row(p: SphereAlphaParams, res: SphereAlphaResult, pair_id: str, i: str = "monomer",
              j: str = "monomer") -> dict:
    """The one row of the alpha CSV (:data:`ALPHA_COLUMNS`)."""
    return {"pair_id": pair_id, "i": i, "j": j, "alpha": res.alpha, "err": res.err, "alpha_lo": res.alpha_lo,
            "alpha_hi": res.alpha_hi, "quad_err": res.quad_err,
            "rel_err": res.err / res.alpha if res.alpha > 0 else math.inf, "rel_tol": p.rel_tol,
            "converged": bool(res.converged), "azimuths": res.azimuths, "encounters": res.encounters,
            "undecided": res.undecided, "wall_s": res.wall_s, "cpu_s": res.cpu_s, "vdw_cutoff_m": p.config.colloids.vdw_cutoff,
            "method": "limiting trajectories"}


def finished(path: Optional[str], rec: dict) -> Optional[dict]:
    """The sidecar of ``path`` where it holds a finished result of the same record (else None)."""
    import json
    import os
    if not path or not (os.path.exists(path) and os.path.exists(path + ".json")):
        return None
    try:
        with open(path + ".json") as fh:
            side = json.load(fh)
    except (OSError, ValueError):
        return None
    same = side.get("record") == json.loads(json.dumps(rec, default=json_default))
    return side if same and side.get("status") == "complete" else None


def sidecar(p: SphereAlphaParams, res: SphereAlphaResult, pair_id: str = "monomer__monomer", i: str = "monomer",
            j: str = "monomer") -> dict:
    """The sidecar of the boundary and alpha CSVs: the record (every parameter, exactly), the model, the
    method and the result."""
    rec = record(p, i, j)
    cfg = rec["config"]
    return {"what": "limiting-trajectory alpha of two monomers (engines/studies/sphere_alpha.py)",
            "version": __version__, "script": "sphere_alpha.py", "status": "complete", "pair_id": pair_id,
            "i": i, "j": j, "record": rec, "parameters": rec["parameters"], "config": cfg,
            "model": model_record(cfg, ENCOUNTER_MODE), "method": METHOD,
            "symmetry": "x0 -> -x0 (mirror) and (y, z) -> (-y, -z) (exchange of i and j): the quadrant",
            "alpha": res.alpha, "err": res.err, "alpha_lo": res.alpha_lo, "alpha_hi": res.alpha_hi,
            "quad_err": res.quad_err, "rel_err": res.err / res.alpha if res.alpha > 0 else None,
            "converged": res.converged, "azimuths": res.azimuths, "encounters": res.encounters,
            "undecided": res.undecided, "wall_s": res.wall_s, "cpu_s": res.cpu_s,
            "boundary_columns": list(BOUNDARY_COLUMNS), "alpha_columns": list(ALPHA_COLUMNS),
            "units": "x0, y0, rho in units of R_out,i + R_out,j (= 2a); phi in rad from the x axis"}
