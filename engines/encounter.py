"""Two-aggregate encounter: where it starts and when it ends (the paper's section 2.3).

Pure kernel (no ``yade``).  One definition of each concept, used by every run,
campaign, DEM realisation and command line (options are generated from these
dataclasses by :mod:`engines.cli`):

* :class:`StartPlacement`: where the bodies start.  In the paper's frame
  (u_inf = gamma y e_z) aggregate i has its centre of mass at the origin,
  aggregate j starts at (x0, y0, z0) with x0, y0 in units of
  R_out,i + R_out,j and z0 = -upstream (R_out,i + R_out,j) (paper: 5).
* :class:`StopCriteria`: when an encounter ends and how it is classified:
  - ``aggregated``: the surface gap between any primary particle of i and any
    of j falls below ``contact_gap`` (m).  Once the gap is a few nm the van der
    Waals well (~1e4 kT at contact for Table 1) captures the pair
    irreversibly, so the outcome does not depend on the exact threshold; the
    default, 2 nm, is checked against 1 nm and 5 nm in tests/test_yade_engine.py;
  - ``missed``: j has passed i (z_j - z_i > 0) and z_j - z_i exceeds
    ``miss_factor`` (R_out,i + R_out,j), default 2; or j has receded upstream:
    z_j - z_i < -(upstream + ``recede_factor``) (R_out,i + R_out,j), default 1.  An
    asymmetric rigid aggregate's centre of mass is not its centre of mobility, so it
    oscillates about its streamline as it tumbles (amplitude ~0.04 (R_out,i + R_out,j)
    for two 10-sphere aggregates); from a start within that of the plane y = 0 the pair's
    own drift can carry j back upstream, away from i for good (measured: z_j - z_i went
    from -5 to -6.5 R over 300 strain units, 50 a apart).  One R beyond the start is
    beyond what the oscillation alone moves j back (~0.4 R over half a tumbling period);
  - ``undetermined``: neither before the strain gamma t reaches the strain
    limit, or before ``max_steps`` steps.
* :class:`EncounterSetup`: one encounter = a start placement + stop criteria;
  :meth:`EncounterSetup.place` puts the bodies at their start and refuses
  (:class:`StartError`) a start in contact or overlap (smallest surface gap
  <= ``contact_gap``): such an encounter would be counted 'aggregated' at
  step 0.  :func:`check_starts` refuses it for every start of a campaign
  before any work (collision maps).
* :class:`EncounterMonitor` applies the criteria along a run;
  :class:`EncounterOutcome` is its result.

Units: SI (m, s) unless stated.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from .errors import StartError

__all__ = ["OUTCOMES", "END_REASONS", "TRAJECTORY_COLUMNS", "StartPlacement", "StopCriteria", "EncounterSetup", "EncounterOutcome",
           "EncounterMonitor", "StopEvent", "place_pair", "quaternion_columns", "StartError", "body_reach", "start_gap",
           "check_starts", "any_shape_upstream", "approach_strain", "unreachable_stop", "short_step_limit"]

#: the outcomes of one encounter (a campaign adds "error" for an encounter that failed to run)
OUTCOMES = ("aggregated", "missed", "undetermined")

#: what ended an encounter (EncounterMonitor.end): contact ('aggregated'), j passed i or receded
#: upstream ('missed'), the strain or step limit ('undetermined')
END_REASONS = ("contact", "passed", "receded", "strain limit", "step limit")

#: columns of an encounter's trajectory: time, j's centre of mass relative to i's (m), smallest gap (m)
TRAJECTORY_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "min_gap_m")

_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _finite(owner: str, name: str, v) -> float:
    if not np.isfinite(v):
        raise ValueError(f"{owner}.{name} must be finite, got {v}")
    return v


@dataclass(frozen=True)
class StartPlacement:
    """Where an encounter starts (paper sec 2.3, Fig 2).

    x0: start x of j's centre of mass, units of R_out,i + R_out,j (paper: a 20x20 grid in [0,1]^2).
    y0: start y of j's centre of mass, units of R_out,i + R_out,j.
    upstream: z0 = -upstream (R_out,i + R_out,j) (paper: 5).
    quat_i: orientation of i as a quaternion (x, y, z, w), applied about its centre of mass.
    quat_j: orientation of j as a quaternion (x, y, z, w), applied about its centre of mass.
    """

    x0: float = 0.25
    y0: float = 0.5
    upstream: float = 5.0
    quat_i: tuple = _IDENTITY
    quat_j: tuple = _IDENTITY

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "upstream"):
            _finite("StartPlacement", name, getattr(self, name))
        if self.upstream <= 0:
            raise ValueError(f"StartPlacement.upstream must be > 0, got {self.upstream}")
        for name in ("quat_i", "quat_j"):
            q = np.asarray(getattr(self, name), dtype=float)
            if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-12:
                raise ValueError(f"StartPlacement.{name} must be a non-zero quaternion (x, y, z, w), got {q}")


@dataclass(frozen=True)
class StopCriteria:
    """When an encounter ends (paper sec 2.3).

    contact_gap: surface gap (m) counted as contact: the encounter is 'aggregated'.
    miss_factor: 'missed' when z_j - z_i > miss_factor (R_out,i + R_out,j) (paper: 2).
    recede_factor: 'missed' when j has receded upstream, z_j - z_i < -(upstream + recede_factor)
        (R_out,i + R_out,j); None: never (such an encounter runs to the strain limit).
    max_strain: 'undetermined' beyond this strain gamma t.  None (default): per start point, three
        times the strain the undisturbed flow needs to carry j from its start to the miss plane,
        3 (upstream + miss_factor) / y0, bounded to [50, 20000].
    max_steps: 'undetermined' beyond this many time steps.
    scan_samples: dense-output samples per step at which the stop events and the smallest gap are
        looked for (EncounterMonitor.scan).  The smallest gap between two aggregates is the minimum
        over sphere pairs, with several local minima inside one long rk5 step: with 4 samples the
        search missed the right one by 1.06 % on one of 30 sampled 20-20 encounters, with 8 it is
        within 7e-5 (bench/bench_encounter.py; the same step, no extra evaluation).
    """

    contact_gap: float = 2e-9
    miss_factor: float = 2.0
    recede_factor: Optional[float] = field(default=1.0, metadata={"none_words": ("none", "off")})
    max_strain: Optional[float] = field(default=None, metadata={"none_words": ("none", "auto")})
    max_steps: int = 2_000_000
    scan_samples: int = 8

    def __post_init__(self) -> None:
        for name in ("contact_gap", "miss_factor", "recede_factor", "max_strain"):
            v = getattr(self, name)
            if v is None and name in ("max_strain", "recede_factor"):
                continue
            _finite("StopCriteria", name, v)
            if v <= 0:
                raise ValueError(f"StopCriteria.{name} must be > 0, got {v}")
        if not (isinstance(self.max_steps, (int, np.integer)) and not isinstance(self.max_steps, bool)
                and self.max_steps >= 1):
            raise ValueError(f"StopCriteria.max_steps must be an integer >= 1, got {self.max_steps!r}")
        if not (isinstance(self.scan_samples, (int, np.integer)) and not isinstance(self.scan_samples, bool)
                and self.scan_samples >= 2):
            raise ValueError(f"StopCriteria.scan_samples must be an integer >= 2, got {self.scan_samples!r}")

    def strain_limit(self, start: StartPlacement) -> float:
        """The strain gamma t at which an encounter from ``start`` is declared 'undetermined'."""
        if self.max_strain is not None:
            return float(self.max_strain)
        need = (start.upstream + self.miss_factor) / max(abs(start.y0), 1e-12)
        return float(min(max(3.0 * need, 50.0), 20000.0))


@dataclass(frozen=True)
class EncounterSetup:
    """One encounter: its start placement and its stop criteria."""

    start: StartPlacement = field(default_factory=StartPlacement)
    stop: StopCriteria = field(default_factory=StopCriteria)

    def __post_init__(self) -> None:
        if not isinstance(self.start, StartPlacement):
            raise TypeError(f"EncounterSetup.start must be a StartPlacement, got {type(self.start).__name__}")
        if not isinstance(self.stop, StopCriteria):
            raise TypeError(f"EncounterSetup.stop must be a StopCriteria, got {type(self.stop).__name__}")

    @property
    def strain_limit(self) -> float:
        """The strain at which this encounter is declared 'undetermined'."""
        return self.stop.strain_limit(self.start)

    def place(self, ci, cj, r_sum: float, radius: float):
        """(xi, xj): both bodies at their start (:func:`place_pair`); :class:`StartError` if they
        start in contact or overlapping (smallest surface gap <= ``stop.contact_gap``)."""
        xi, xj = place_pair(ci, cj, r_sum, self.start)
        gap = start_gap(xi, xj, radius)
        if gap <= self.stop.contact_gap:
            s = self.start
            need = (body_reach(ci, radius) + body_reach(cj, radius) + self.stop.contact_gap) / r_sum
            raise StartError(
                f"the bodies start in contact or overlapping at x0 = {s.x0:g}, y0 = {s.y0:g}, "
                f"upstream = {s.upstream:g}: smallest gap {gap:.3g} m <= contact gap {self.stop.contact_gap:g} m "
                f"(every start is separated for upstream > {need:.6g})")
        return xi, xj


def _golden_min(f: Callable, a: float, b: float, tol: float):
    """(min of f on [a, b], where) by golden-section search (f unimodal there): the best point seen."""
    r = 0.5 * (np.sqrt(5.0) - 1.0)
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    best = min((fc, c), (fd, d))
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
        best = min(best, (fc, c), (fd, d))
    return float(best[0]), float(best[1])


def quaternion_columns(quat_i, quat_j) -> dict:
    """The orientation columns of an encounter's record: qi_x, qi_y, qi_z, qi_w, qj_x, ..., qj_w."""
    return {f"q{b}_{c}": q[k] for b, q in (("i", quat_i), ("j", quat_j)) for k, c in enumerate("xyzw")}


def place_pair(ci: np.ndarray, cj: np.ndarray, r_sum: float, start: StartPlacement):
    """World positions of both aggregates (ci, cj relative to their centres of mass, m).

    Returns (xi, xj) with i's centre of mass at the origin and j's at
    (x0, y0, -upstream) * r_sum, each rotated by its quaternion about its centre of mass.
    """
    Ri = Rotation.from_quat(np.asarray(start.quat_i, dtype=float))
    Rj = Rotation.from_quat(np.asarray(start.quat_j, dtype=float))
    ci = np.asarray(ci, dtype=float)
    cj = np.asarray(cj, dtype=float)
    xi = Ri.apply(ci - ci.mean(axis=0))
    pos = np.array([start.x0, start.y0, -start.upstream]) * r_sum
    xj = Rj.apply(cj - cj.mean(axis=0)) + pos
    return xi, xj


def body_reach(centres, radius: float) -> float:
    """Largest distance (m) from a body's centre of mass to the surface of its spheres,
    max_k |c_k - c_com| + a (>= R_out: the enclosing sphere need not be centred on the centre of mass)."""
    c = np.asarray(centres, dtype=float)
    return float(np.linalg.norm(c - c.mean(axis=0), axis=1).max() + radius)


def start_gap(xi: np.ndarray, xj: np.ndarray, radius: float) -> float:
    """Smallest surface gap (m) between a sphere of body i and one of body j (negative: overlap)."""
    d, _ = cKDTree(np.asarray(xj, dtype=float)).query(np.asarray(xi, dtype=float), k=1)
    return float(np.min(d) - 2.0 * radius)


def any_shape_upstream(radius: float, contact_gap: float) -> float:
    """The upstream beyond which no two aggregates of spheres of ``radius``, of any shape and
    orientation, start in contact: a body's reach from its centre of mass is at most
    2 R_out - a, so upstream >= 2 leaves a gap of 2a at least (more for a larger contact gap)."""
    return 2.0 + max(0.0, contact_gap - 2.0 * radius) / (2.0 * radius)


def check_starts(ci, cj, radius: float, r_sum: float, setups) -> None:
    """Refuse (:class:`StartError`, before any work) a campaign whose encounters would start in
    contact or overlap: every setup of ``setups`` (EncounterSetup), with its own orientations.

    Starts whose centres of mass are farther apart than the two :func:`body_reach` plus the
    contact gap cannot touch in any orientation; only the others are placed and measured.
    """
    setups = list(setups)
    if not setups:
        return
    reach = body_reach(ci, radius) + body_reach(cj, radius)
    bad = []
    for k, su in enumerate(setups):
        s = su.start
        dist = float(np.linalg.norm([s.x0, s.y0, s.upstream])) * r_sum
        if dist - reach > su.stop.contact_gap:
            continue
        try:
            su.place(ci, cj, r_sum, radius)
        except StartError as exc:
            bad.append((k, str(exc).replace("the bodies start in contact or overlapping ", "")))
    if bad:
        k, exc = bad[0]
        ups = sorted({su.start.upstream for su in setups})
        up = f"{ups[0]:g}" if len(ups) == 1 else f"{ups[0]:g}..{ups[-1]:g}"
        raise StartError(f"upstream {up} cannot separate the bodies: {len(bad)} of {len(setups)} encounters would "
                         f"start in contact or overlapping (first: {exc})")


def approach_strain(start: StartPlacement) -> float:
    """The strain gamma t the undisturbed shear flow (u = gamma y e_z, eq 1) needs to carry j's centre
    from its start plane to within 2 (R_out,i + R_out,j) of i's, where contact first becomes possible
    (two bodies reach at most 2 R_out each): (upstream - 2) / |y0|; 0 for a start that close already,
    inf on the plane y0 = 0 (no flow there).  A lower bound of the strain an encounter needs to end
    otherwise than 'undetermined' (the pair's own hydrodynamics only slows the approach)."""
    dist = start.upstream - 2.0
    if dist <= 0:
        return 0.0
    return float("inf") if start.y0 == 0 else float(dist / abs(start.y0))


def unreachable_stop(setup: EncounterSetup) -> Optional[str]:
    """Why the strain limit of ``setup`` ends it before j can reach i (below :func:`approach_strain`),
    so that it can only end 'undetermined'; None where it can end otherwise."""
    need = approach_strain(setup.start)
    s = setup.start
    if need > setup.strain_limit:
        return (f"the strain limit {setup.strain_limit:g} ends the encounter before j can reach i (from y0 = "
                f"{s.y0:g}, upstream = {s.upstream:g} the flow needs a strain of at least {need:g}): lower "
                f"--upstream, start off the plane y0 = 0, or raise --max-strain")
    return None


def short_step_limit(setup: EncounterSetup, max_strain_step: float) -> Optional[str]:
    """Why ``max_steps`` steps of at most ``max_strain_step`` strain each (the step controller's dt_max)
    cannot carry j to i (:func:`approach_strain`); None where they can.  A warning, not a refusal:
    a step limit is also a deliberate cap on the work."""
    steps = approach_strain(setup.start) / max_strain_step
    if steps > setup.stop.max_steps:
        s = setup.start
        return (f"--max-steps {setup.stop.max_steps} ends the encounter before j can reach i (from y0 = {s.y0:g}, "
                f"upstream = {s.upstream:g} it needs at least {steps:.3g} steps of at most {max_strain_step:g} "
                f"strain): it can only end 'undetermined'")
    return None


@dataclass(frozen=True)
class EncounterOutcome:
    """Result of one encounter (SI; max_y_dev in units of a)."""

    outcome: str
    steps: int
    t_end_s: float
    strain_end: float
    min_gap_m: float
    max_y_dev: float
    wall_s: float = 0.0
    evaluations: int = 0
    end: str = ""   # which criterion ended it: one of END_REASONS

    def as_row(self) -> dict:
        return {k: getattr(self, k) for k in
                ("outcome", "end", "steps", "t_end_s", "strain_end", "min_gap_m", "max_y_dev", "wall_s")}


@dataclass(frozen=True)
class StopEvent:
    """One stop criterion of :class:`EncounterMonitor`: the outcome and end reason it gives, and its
    event function ``value(rel, gap, t)``, <= 0 where it holds (the step scan brackets its root).

    strict: after a step, the event holds only where value < 0 (j strictly beyond the miss plane);
    reached: after a step, the event's own test of the time instead of value <= 0 (the strain
    limit: gamma t >= the limit, where the scan's function is t_lim - t).
    """

    outcome: str
    end: str
    value: Callable
    strict: bool = False
    reached: Optional[Callable] = None

    def holds(self, rel, gap: float, t: float) -> bool:
        """Whether the event holds at the state after a step."""
        if self.reached is not None:
            return bool(self.reached(t))
        v = self.value(rel, gap, t)
        return bool(v < 0) if self.strict else bool(v <= 0)


class EncounterMonitor:
    """Applies the stop criteria (:attr:`events`, then the step limit); call :meth:`update` after
    every step, :meth:`scan` to find an event inside a step."""

    def __init__(self, setup: EncounterSetup, r_sum: float, radius: float, shear_rate: float):
        self.setup = setup
        self.r_sum = float(r_sum)
        self.radius = float(radius)
        self.shear_rate = float(shear_rate)
        self.y0 = setup.start.y0 * r_sum
        self.strain_limit = setup.strain_limit
        self.min_gap = np.inf
        self.max_y = -np.inf
        self.outcome: Optional[str] = None
        self.end = ""
        rf = setup.stop.recede_factor
        self.z_recede = -np.inf if rf is None else -(setup.start.upstream + rf) * self.r_sum
        self.events = self._events()

    def _events(self) -> tuple:
        """The stop events in order of precedence, each a function of the pose (j's centre relative to
        i's, rel (m); the smallest gap (m); the time t (s)) that is <= 0 where the event holds."""
        stop = self.setup.stop
        t_lim = self.strain_limit / self.shear_rate if self.shear_rate > 0 else np.inf
        return (
            StopEvent("aggregated", "contact", lambda rel, gap, t: gap - stop.contact_gap),
            StopEvent("missed", "passed", lambda rel, gap, t: stop.miss_factor * self.r_sum - rel[2], strict=True),
            StopEvent("missed", "receded", lambda rel, gap, t: rel[2] - self.z_recede),
            StopEvent("undetermined", "strain limit", lambda rel, gap, t: t_lim - t,
                      reached=lambda t: self.shear_rate * t >= self.strain_limit),
        )

    def update(self, t: float, ci: np.ndarray, cj: np.ndarray, gap: float, steps: int = 0) -> Optional[str]:
        """ci, cj: centres of mass (m); gap: smallest surface gap between i and j (m); steps taken.

        The first of :attr:`events` that holds ends the encounter; after them, the step limit."""
        rel = np.asarray(cj) - np.asarray(ci)
        self.min_gap = min(self.min_gap, gap)
        self.max_y = max(self.max_y, rel[1])
        for ev in self.events:
            if ev.holds(rel, gap, t):
                self.outcome, self.end = ev.outcome, ev.end
                return self.outcome
        if steps >= self.setup.stop.max_steps:
            self.outcome, self.end = "undetermined", "step limit"
        return self.outcome

    def scan(self, pose: Callable, t0: float, dt: float, samples: Optional[int] = None) -> Optional[float]:
        """Look inside one step [t0, t0 + dt] (s) for the first stop event; returns its tau or None.

        ``pose(tau) -> (rel, gap)``: j's centre relative to i's (m) and the smallest gap (m) at
        t0 + tau, from the step's dense output.  The step is sampled at ``samples`` interior
        points (default ``stop.scan_samples``); the min gap and max y seen there update the running extremes (an interior
        minimum of the gap is refined by golden-section search).  An event (contact, the miss
        plane, the receding plane, the strain limit) between two samples is bracketed by bisection; the returned
        tau is the bracket's end where the criterion holds, so a step cut there ends exactly
        at the event (to ~1e-9 of the step).
        """
        stop = self.setup.stop
        samples = stop.scan_samples if samples is None else samples

        def g(tau):   # the most negative of the event functions, and the pose
            rel, gap = pose(tau)
            t = t0 + tau
            return min(ev.value(rel, gap, t) for ev in self.events), rel, gap

        taus = dt * np.arange(1, samples + 1) / samples
        rel0, gap0 = pose(0.0)
        seen = [(0.0, gap0, rel0)]                          # (tau, gap, rel)
        lo, hit = 0.0, None
        for tau in taus:
            val, rel, gap = g(tau)
            seen.append((tau, gap, rel))
            if val <= 0:
                hit = tau
                break
            lo = tau
        if hit is None:
            # a dip of the gap between two samples (a grazing pass): refine the interior minimum;
            # below the contact threshold it is the event
            gaps = [p[1] for p in seen]
            k = int(np.argmin(gaps))
            if 0 < k < len(seen) - 1:
                a, b = seen[k - 1][0], seen[k + 1][0]
                gmin, tmin = _golden_min(lambda tau: pose(tau)[1], a, b, 1e-6 * dt)
                rel, gap = pose(tmin)
                seen.append((tmin, gap, rel))
                if gmin <= stop.contact_gap:
                    lo, hit = a, tmin
        if hit is not None:
            hi = hit
            for _ in range(60):
                if hi - lo <= 1e-9 * dt:
                    break
                mid = 0.5 * (lo + hi)
                val, rel, gap = g(mid)
                seen.append((mid, gap, rel))
                if val <= 0:
                    hi = mid
                else:
                    lo = mid
            seen = [p for p in seen if p[0] <= hi]
        self.min_gap = min(self.min_gap, min(float(p[1]) for p in seen))
        self.max_y = max(self.max_y, max(float(p[2][1]) for p in seen))
        return None if hit is None else hi

    def max_y_dev(self) -> float:
        """max(y_j - y_i) - y0, units of a."""
        return float((self.max_y - self.y0) / self.radius)
