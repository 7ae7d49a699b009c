"""Direct-simulation Monte Carlo of shear-induced aggregation (paper sec 2.2).

Pure kernel (numpy/scipy, no ``yade``); SI units (m, s, m^3).

Model
-----
A closed simulation volume V holds initially N0 monomers of radius a at solid
volume fraction phi (paper: 1e-4), so ``n0 = phi / (4/3 pi a^3)`` (m^-3) and
``V = N0 / n0``.  Binary aggregation events are sampled from the kernel
k_ij (m^3/s) with the exact stochastic simulation algorithm (Gillespie; for
coagulation this is the Marcus-Lushnikov process used by Liffman 1992):

* pair (i, j), i != j, meets at rate ``k_ij / V`` (events per second in V);
* the waiting time to the next event is exponential with total rate
  ``W = sum_{i<j} k_ij / V``;
* the pair is chosen with probability ``k_ij / sum_{i<j} k_ij``.

Default kernel: eq 10 with the outer radii (sec 2.2),
``k_ij = (4/3) gamma (R_out,i + R_out,j)^3``.

Kernel/number convention (so that the Smoluchowski equation reads
``dn_k/dt = 1/2 sum_{i+j=k} k_ij n_i n_j - n_k sum_j k_kj n_j``): k_ij is
the collision frequency per unit volume per unit number density of each
species; for a constant kernel K the total count obeys, for N0 -> infinity,
``N(t)/N0 = 1 / (1 + K n0 t / 2) = 1 / (1 + K N0 t / (2 V))``; the
monomer-monomer event rate per unit volume at t = 0 is
``(1/2) k_11 n0^2 (1 - 1/N0)`` (the 1 - 1/N0 is the finite-system
N0 (N0 - 1) pair count), with k_11 = (4/3) gamma (2a)^3 for the shear kernel.

Realisation of an event
-----------------------
Each sampled encounter is realised by a callback
``realise(agg_i, agg_j, rng) -> Aggregate | None`` (in the project: a DEM
encounter simulation; here :func:`instant_sticking` for tests).  ``None`` is
a *miss*: the encounter happened (time advances by its waiting time, so the
observed aggregation rate is alpha_ij k_ij with alpha the collision
efficiency), nothing merges, the miss is recorded and the next event is drawn.

Constant volume vs constant number
----------------------------------
Constant volume is implemented: V is fixed, N decreases by one per merge.  It
is the exact finite-system process (no approximation beyond finite N0),
every aggregate is a genuine product of the simulated history (Liffman's
constant-number variant duplicates random aggregates to keep N fixed and
rescales V; the clones are identical copies, which would bias a library of
"distinct" aggregates, the purpose of sec 2.2).  The paper stops at
aggregates of ~20 primaries; starting from a few hundred to a few thousand
monomers the population is still large when that size is reached, so
constant number is not needed.

Cost: O(M) numpy work per event (incremental row updates of the M x M rate
matrix), O(M^2) memory; fine for N0 up to a few thousand.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .geometry import Aggregate, builtin_aggregate, merge_aggregates, random_rotation
from .morphology import enclosing_sphere

__all__ = [
    "MonteCarloParams",
    "ShearKernel",
    "Event",
    "MonteCarloResult",
    "MonteCarloProcess",
    "Proposal",
    "number_density",
    "run_monte_carlo",
    "instant_sticking",
]


def number_density(volume_fraction: float, radius: float) -> float:
    """n0 = phi / (4/3 pi a^3), m^-3."""
    return float(volume_fraction) / (4.0 / 3.0 * math.pi * float(radius) ** 3)


@dataclass(frozen=True)
class MonteCarloParams:
    """Parameters of the Monte Carlo aggregation (SI).

    n_particles : N0, number of primary particles in V (>= 2).
    radius : primary radius a, m (Table 1: 500 nm).
    shear_rate : gamma, 1/s (Table 1: 10 1/s); used by the default kernel.
    volume_fraction : phi, solid volume fraction of the monomer suspension
        (paper: 1e-4; dilute-suspension kernel valid for phi << 1, 0 < phi < 0.1 accepted).
    max_size : stop once the largest aggregate has >= max_size primaries.
    min_aggregates : stop once the number of aggregates is <= this floor (>= 1).
    max_events : stop after this many sampled encounters (merges + misses), None = no limit.
    t_max : stop when the next event would occur after t_max, s (inf = no limit).
    max_consecutive_misses : safety stop when realise keeps missing.
    """

    n_particles: int = 1000
    radius: float = 500e-9
    shear_rate: float = 10.0
    volume_fraction: float = 1e-4
    max_size: int = 20
    min_aggregates: int = 1
    max_events: Optional[int] = None
    t_max: float = math.inf
    max_consecutive_misses: int = 10_000

    def __post_init__(self) -> None:
        if not (isinstance(self.n_particles, (int, np.integer)) and self.n_particles >= 2):
            raise ValueError(f"n_particles must be an integer >= 2, got {self.n_particles!r}")
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be finite and > 0 (m), got {self.radius!r}")
        if not (np.isfinite(self.shear_rate) and self.shear_rate >= 0):
            raise ValueError(f"shear_rate must be finite and >= 0 (1/s), got {self.shear_rate!r}")
        if not (np.isfinite(self.volume_fraction) and 0 < self.volume_fraction < 0.1):
            raise ValueError(f"volume_fraction must be in (0, 0.1) (dilute), got {self.volume_fraction!r}")
        if not (isinstance(self.max_size, (int, np.integer)) and self.max_size >= 2):
            raise ValueError(f"max_size must be an integer >= 2, got {self.max_size!r}")
        if not (isinstance(self.min_aggregates, (int, np.integer)) and self.min_aggregates >= 1):
            raise ValueError(f"min_aggregates must be an integer >= 1, got {self.min_aggregates!r}")
        if self.max_events is not None and not (isinstance(self.max_events, (int, np.integer))
                                                and self.max_events >= 0):
            raise ValueError(f"max_events must be None or an integer >= 0, got {self.max_events!r}")
        if not (self.t_max > 0):
            raise ValueError(f"t_max must be > 0 (s), got {self.t_max!r}")
        if not (isinstance(self.max_consecutive_misses, (int, np.integer))
                and self.max_consecutive_misses >= 1):
            raise ValueError("max_consecutive_misses must be an integer >= 1")

    @property
    def number_density(self) -> float:
        """n0 = phi / (4/3 pi a^3), m^-3."""
        return number_density(self.volume_fraction, self.radius)

    @property
    def volume(self) -> float:
        """Simulation volume V = N0 / n0, m^3."""
        return self.n_particles / self.number_density


@dataclass(frozen=True)
class ShearKernel:
    """Eq 10 with outer radii: k_ij = (4/3) gamma (R_out,i + R_out,j)^3, m^3/s.

    Smoluchowski's rectilinear-streamline kernel for dilute suspensions
    (no hydrodynamic interaction; the DEM realisation supplies the efficiency).
    """

    shear_rate: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.shear_rate) and self.shear_rate >= 0):
            raise ValueError(f"shear_rate must be finite and >= 0, got {self.shear_rate!r}")

    def __call__(self, r_i, r_j, n_i, n_j):
        return (4.0 / 3.0) * self.shear_rate * (np.asarray(r_i) + np.asarray(r_j)) ** 3


#: kernel(r_out_i, r_out_j, n_i, n_j) -> k_ij (m^3/s), numpy-broadcasting.
Kernel = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
#: realise(agg_i, agg_j, rng) -> merged Aggregate, or None for a miss.
Realise = Callable[[Aggregate, Aggregate, np.random.Generator], Optional[Aggregate]]


@dataclass(frozen=True)
class Event:
    """One sampled encounter.

    time : s, since the start.
    i, j : ids of the two aggregates (monomers have ids 0..N0-1, each merge
        product gets the next id N0, N0+1, ...; ids of an initial population
        are 0..M-1).
    size_i, size_j : their numbers of primaries.
    outcome : "merge" or "miss".
    new_id : id of the product (merge) or -1 (miss).
    n_aggregates : number of aggregates after the event.
    """

    time: float
    i: int
    j: int
    size_i: int
    size_j: int
    outcome: str
    new_id: int
    n_aggregates: int


@dataclass(frozen=True)
class MonteCarloResult:
    """Event history and final population of one Monte Carlo run."""

    params: MonteCarloParams
    events: tuple
    aggregates: tuple          # final population (Aggregate objects)
    ids: tuple                 # their ids
    final_time: float          # s, time of the last event (0 if none)
    stop_reason: str           # "max_size" | "min_aggregates" | "max_events" | "t_max" | "misses" | "no_rate"
    initial_count: int

    @property
    def n_merges(self) -> int:
        return sum(1 for e in self.events if e.outcome == "merge")

    @property
    def n_misses(self) -> int:
        return sum(1 for e in self.events if e.outcome == "miss")

    @property
    def miss_rate(self) -> float:
        """Fraction of sampled encounters that missed (NaN if none sampled)."""
        n = len(self.events)
        return self.n_misses / n if n else float("nan")

    @property
    def sizes(self) -> np.ndarray:
        """Numbers of primaries of the final aggregates."""
        return np.array([a.n for a in self.aggregates], dtype=int)

    def count_at(self, times) -> np.ndarray:
        """Number of aggregates N(t) at the given times (s) from the history.

        Valid for t <= the time the run stopped (later times return the final count).
        """
        t = np.asarray(times, dtype=float)
        et = np.array([e.time for e in self.events if e.outcome == "merge"])
        return self.initial_count - np.searchsorted(et, t, side="right")


def _outer_radius(agg: Aggregate) -> float:
    return enclosing_sphere(agg.centres, agg.radius).radius


@dataclass(frozen=True)
class Proposal:
    """The next sampled encounter of a :class:`MonteCarloProcess` (not yet realised).

    index: event number in this run (0, 1, ...).  time: s.  i, j: slots in the population
    (i < j).  agg_i, agg_j: the aggregates; id_i, id_j: their ids.  depth: 0 for the next
    event of the state when it was sampled, d > 0 for a speculative event that assumes the d
    uncommitted events before it miss.  rng_state: the generator's bit-generator state right after this event's
    draws (a speculation whose precondition fails rewinds the stream to the last committed
    event's ``rng_state``).
    """

    index: int
    time: float
    i: int
    j: int
    id_i: int
    id_j: int
    agg_i: Aggregate
    agg_j: Aggregate
    depth: int
    rng_state: dict


class MonteCarloProcess:
    """The state of one Monte Carlo run, advanced one event at a time (the core of
    :func:`run_monte_carlo`; see it for the parameters).

    ``propose(rng, after)`` samples the next event (the waiting time, then the pair), or returns
    the stop reason; ``after`` = the last of a chain of proposals assumed to miss: a miss changes
    neither the population nor the rates, so the event after a miss is sampled from the same
    state with the clock of the miss, exactly as the serial process samples it.  ``commit(p, out)``
    records the realised outcome of the next event (``out`` None = miss) and updates the
    population and the rate matrix.  Stop rules are checked before each draw, in the order of the
    serial loop (consecutive misses, max_size, min_aggregates, max_events, no_rate, t_max).
    """

    def __init__(self, params: MonteCarloParams, kernel: Kernel | None = None,
                 initial: Sequence[Aggregate] | None = None, check_consistency: bool = False):
        if not isinstance(params, MonteCarloParams):
            raise TypeError("params must be a MonteCarloParams")
        self.params = params
        self.kernel = kernel if kernel is not None else ShearKernel(params.shear_rate)
        self.check_consistency = check_consistency
        self.V = params.volume
        if initial is None:
            mono = builtin_aggregate("monomer", params.radius)
            aggs = [mono] * params.n_particles
        else:
            aggs = list(initial)
            if len(aggs) < 1 or not all(isinstance(x, Aggregate) for x in aggs):
                raise ValueError("initial must be a non-empty sequence of Aggregate")
        M = len(aggs)
        self.aggs, self.ids, self.next_id, self.initial_count = aggs, list(range(M)), M, M
        self.n = np.array([x.n for x in aggs], dtype=float)
        cache: dict = {}                    # identical objects (N0 monomers) share one R_out
        self.R = np.array([cache[id(x)] if id(x) in cache else cache.setdefault(id(x), _outer_radius(x))
                           for x in aggs], dtype=float)
        n, R = self.n, self.R
        K = np.asarray(self.kernel(R[:, None], R[None, :], n[:, None], n[None, :]), dtype=float)
        K = np.array(np.broadcast_to(K, (M, M)), dtype=float)
        np.fill_diagonal(K, 0.0)
        if not np.all(np.isfinite(K)) or np.any(K < 0):
            raise ValueError("kernel returned negative or non-finite rates")
        self.K, self.S = K, K.sum(axis=1)
        self.m = M
        self.t = 0.0
        self.events: list[Event] = []
        self.misses_in_row = 0
        self.since_refresh = 0

    def propose(self, rng: np.random.Generator, after: Optional[Proposal] = None):
        """The next event (a :class:`Proposal`) after the committed state, or after ``after`` and
        the misses before it; or the stop reason (a string)."""
        p, m = self.params, self.m
        depth = 0 if after is None else after.index + 1 - len(self.events)   # uncommitted misses before it
        if self.misses_in_row + depth >= p.max_consecutive_misses:
            return "misses"
        if self.n[:m].max() >= p.max_size:
            return "max_size"
        if m <= p.min_aggregates or m < 2:
            return "min_aggregates"
        if p.max_events is not None and len(self.events) + depth >= p.max_events:
            return "max_events"
        Sm = np.clip(self.S[:m], 0.0, None)
        tot = Sm.sum()                  # = 2 sum_{i<j} k_ij
        if tot <= 0.0:
            return "no_rate"
        W = 0.5 * tot / self.V          # events / s in V
        t = (self.t if after is None else after.time) + rng.exponential(1.0 / W)
        if t > p.t_max:
            return "t_max"
        # pair selection: P(i) = S_i / sum S, P(j | i) = k_ij / S_i
        # => P({i, j}) = 2 k_ij / sum S = k_ij / sum_{i<j} k_ij
        i = int(min(np.searchsorted(np.cumsum(Sm), rng.random() * tot, side="right"), m - 1))
        row = self.K[i, :m]
        crow = np.cumsum(row)
        j = int(min(np.searchsorted(crow, rng.random() * crow[-1], side="right"), m - 1))
        if j == i or row[j] <= 0.0:     # only reachable through round-off at a cumsum edge
            j = int(np.flatnonzero(row > 0)[-1])
        if i > j:
            i, j = j, i
        return Proposal(len(self.events) + depth, t, i, j, self.ids[i], self.ids[j], self.aggs[i], self.aggs[j],
                        depth, rng.bit_generator.state)

    def commit(self, prop: Proposal, out: Optional[Aggregate]) -> None:
        """Record the outcome of the next event ``prop`` (depth 0 of the current state)."""
        if prop.index != len(self.events):
            raise ValueError(f"commit takes the next event (number {len(self.events)}), got event {prop.index}")
        i, j, m = prop.i, prop.j, self.m
        ai, aj = self.aggs[i], self.aggs[j]
        self.t = prop.time
        if out is None:
            self.events.append(Event(prop.time, self.ids[i], self.ids[j], ai.n, aj.n, "miss", -1, m))
            self.misses_in_row += 1
            return
        self.misses_in_row = 0
        if not isinstance(out, Aggregate) or out.n != ai.n + aj.n:
            raise ValueError(f"realise must return None or an Aggregate of {ai.n + aj.n} primaries")
        K, S, n, R, aggs, ids = self.K, self.S, self.n, self.R, self.aggs, self.ids
        # merged aggregate replaces i; j is removed (the last row moves into j)
        nid = self.next_id
        self.next_id += 1
        self.events.append(Event(prop.time, ids[i], ids[j], ai.n, aj.n, "merge", nid, m - 1))
        S[:m] -= K[:m, i] + K[:m, j]
        aggs[i], ids[i] = out, nid
        n[i] = out.n
        R[i] = _outer_radius(out)
        knew = np.asarray(self.kernel(R[i], R[:m], n[i], n[:m]), dtype=float)
        knew = np.array(np.broadcast_to(knew, (m,)), dtype=float)
        knew[i] = 0.0
        knew[j] = 0.0
        if not np.all(np.isfinite(knew)) or np.any(knew < 0):
            raise ValueError("kernel returned negative or non-finite rates")
        K[i, :m] = knew
        K[:m, i] = knew
        S[:m] += knew
        S[i] = knew.sum()
        last = m - 1
        if j != last:
            K[j, :m] = K[last, :m]
            K[:m, j] = K[:m, last]
            K[j, j] = 0.0
            S[j] = S[last]
            n[j], R[j] = n[last], R[last]
            aggs[j], ids[j] = aggs[last], ids[last]
        aggs.pop()
        ids.pop()
        m -= 1
        self.m = m
        K[m, :] = 0.0
        K[:, m] = 0.0
        self.since_refresh += 1
        if self.since_refresh >= 64:    # remove round-off drift of the row sums
            S[:m] = K[:m, :m].sum(axis=1)
            self.since_refresh = 0
        if self.check_consistency:
            self._check()

    def _check(self) -> None:
        m, kern = self.m, self.kernel
        Rm, nm = self.R[:m], self.n[:m]
        Kf = np.array(np.broadcast_to(kern(Rm[:, None], Rm[None, :], nm[:, None], nm[None, :]), (m, m)), dtype=float)
        np.fill_diagonal(Kf, 0.0)
        ok_R = np.allclose(Rm, [_outer_radius(x) for x in self.aggs], rtol=1e-12, atol=0)
        ok_n = np.array_equal(nm, [x.n for x in self.aggs])
        ok_K = np.allclose(self.K[:m, :m], Kf, rtol=1e-12, atol=0)
        ok_S = np.allclose(self.S[:m], Kf.sum(axis=1), rtol=1e-9, atol=1e-12 * Kf.max(initial=0.0))
        if not (ok_R and ok_n and ok_K and ok_S and len(self.aggs) == m == len(self.ids)):
            raise RuntimeError("incremental rate matrix inconsistent with the population")

    def result(self, stop: str) -> "MonteCarloResult":
        ev = self.events
        return MonteCarloResult(params=self.params, events=tuple(ev), aggregates=tuple(self.aggs),
                                ids=tuple(self.ids), final_time=float(ev[-1].time if ev else 0.0),
                                stop_reason=stop, initial_count=self.initial_count)


def run_monte_carlo(params: MonteCarloParams,
                    realise: Realise,
                    seed: int | np.random.Generator | None = None,
                    kernel: Kernel | None = None,
                    initial: Sequence[Aggregate] | None = None,
                    check_consistency: bool = False) -> MonteCarloResult:
    """Sample a sequence of binary aggregation events (sec 2.2, eq 10).

    Parameters
    ----------
    params : :class:`MonteCarloParams` (V from N0 and phi, stop criteria).
    realise : ``realise(agg_i, agg_j, rng) -> Aggregate | None`` (None = miss).
        The merged aggregate must contain agg_i.n + agg_j.n primaries.
    seed : int or numpy Generator; the same seed gives the same history.
    kernel : ``kernel(r_out_i, r_out_j, n_i, n_j) -> k_ij`` (m^3/s);
        default :class:`ShearKernel` (params.shear_rate).
    initial : optional starting population (default: N0 monomers); V stays
        ``params.volume`` (N0 = params.n_particles sets V only).
    check_consistency : testing aid: after every merge, rebuild the rate
        matrix from scratch and raise RuntimeError if the incrementally
        updated matrix or row sums differ (O(M^2) per event).
    """
    proc = MonteCarloProcess(params, kernel, initial, check_consistency)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    while True:
        prop = proc.propose(rng)
        if isinstance(prop, str):
            return proc.result(prop)
        proc.commit(prop, realise(prop.agg_i, prop.agg_j, rng))


def instant_sticking(agg_i: Aggregate, agg_j: Aggregate, rng: np.random.Generator,
                     max_tries: int = 1000) -> Aggregate:
    """Ballistic hit-and-stick realisation (always a merge; for tests and quick libraries).

    Both aggregates get uniform random orientations; aggregate j approaches
    i (centre of mass at the origin) along a random direction u with a random
    impact parameter uniform in a disc of radius max|r_i| + max|r_j| + 2a
    (centres from the centres of mass; it contains every line that can
    produce a contact), and
    stops at the first sphere-sphere contact (distance exactly 2a: no
    overlap).  Approaches that pass without contact are redrawn.  This is NOT
    the DEM encounter of sec 2.3 (no hydrodynamics): collision efficiency 1.
    """
    a = agg_i.radius
    Pi = random_rotation(rng).apply(agg_i.centres - agg_i.centre_of_mass)
    Pj = random_rotation(rng).apply(agg_j.centres - agg_j.centre_of_mass)
    Pi, Pj = np.atleast_2d(Pi), np.atleast_2d(Pj)
    bmax = np.max(np.linalg.norm(Pi, axis=1)) + np.max(np.linalg.norm(Pj, axis=1)) + 2 * a
    for _ in range(max_tries):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        rho = bmax * math.sqrt(rng.random())
        phi = 2 * math.pi * rng.random()
        b = rho * (math.cos(phi) * e1 + math.sin(phi) * e2)
        # j at Pj + b + s u, s decreasing from +inf; contact of (p, q) when |w + s u| = 2a, w = q + b - p
        w = (Pj + b)[None, :, :] - Pi[:, None, :]
        wu = w @ u
        disc = wu * wu - np.einsum("abk,abk->ab", w, w) + 4 * a * a
        if not np.any(disc >= 0):
            continue
        s = np.where(disc >= 0, -wu + np.sqrt(np.clip(disc, 0, None)), -np.inf).max()
        Pj_final = Pj + b + s * u
        return merge_aggregates(Aggregate(Pi, a), Aggregate(Pj_final, a))
    raise RuntimeError("instant_sticking: no contact found")  # pragma: no cover
