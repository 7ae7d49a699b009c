"""Growth of an aggregate library by Monte Carlo shear aggregation (the paper's section 2.2).

Pure module (no ``yade``).  The Monte Carlo (:func:`engines.aggregates.montecarlo.run_monte_carlo`)
samples *which* pair meets and *when* from the Smoluchowski shear kernel with outer radii
(eq 10), ``k_ij = (4/3) gamma (R_out,i + R_out,j)^3`` (m^3/s).  A *realisation*
``realise(agg_i, agg_j, rng) -> Aggregate | None`` decides *whether* and *how* the pair
sticks: :func:`engines.aggregates.montecarlo.instant_sticking` (ballistic hit-and-stick), or
one DEM encounter of the two rigid aggregates with Stokesian Dynamics and van der Waals
attraction (``engines.yade.realise.DemRealiser``, sec 2.3):

1. uniform random orientations of both aggregates (i at the origin);
2. an impact point (x0, y0) of j's centre of mass in the plane
   z0 = -upstream (R_out,i + R_out,j) (paper: upstream = 5), drawn with the
   density of the *flux* through the Smoluchowski cross-section
   (:func:`sample_impact_point`);
3. the encounter runs until contact (surface gap <= contact_gap, 2 nm),
   a miss, or 'undetermined' (:class:`engines.encounter.StopCriteria`);
4. on 'aggregated' the two aggregates are merged *with the contact geometry
   the simulation produced*: the final sphere positions, with the small
   residual gap closed by a translation of j along the line of the closest
   pair (:func:`close_contact_gap`), validated by
   :func:`engines.aggregates.geometry.merge_aggregates`;
5. 'missed' and 'undetermined' return None: a miss for the Monte Carlo (the
   event used its waiting time; the observed merge rate is alpha_ij k_ij).

Why flux weighting.  Eq 10 *is* the particle flux through the disc
x^2 + y^2 < (R_out,i + R_out,j)^2 of the undisturbed shear u = gamma y e_z:
``int_disc gamma |y| dS = (4/3) gamma R^3``.  A sampled event is one of the
encounters counted by that flux, so its impact point has density
proportional to |y| over the disc, not uniform.  With this density the
fraction of merges among the sampled events estimates the flux-weighted
collision efficiency of eq 11 (its numerator's weight gamma y).  By symmetry
the disc is reduced to the quadrant x, y > 0 as in the paper (y < 0 maps to
y > 0 by the proper rotation by pi about x, an exact symmetry of the flow;
x < 0 maps to x > 0 by the mirror x -> -x, exact for the ensemble of
orientations when aggregates and their mirror images are equally likely;
``region="half"`` keeps both signs of x for strictly chiral pairs; cost is
the same, one encounter per sample).

:func:`grow_aggregates` runs the process and keeps every merge product
(:class:`GrowthResult`).  Units: SI (m, s) unless stated; impact coordinates in units of
R_out,i + R_out,j.
"""
from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import pandas as pd

from ..encounter import StartPlacement, StopCriteria
from .geometry import Aggregate

__all__ = ["DemRealisationOptions", "sample_impact_point", "close_contact_gap", "grow_aggregates",
           "GrowthResult", "FormedAggregate", "RealiseTask", "realise_task", "event_key", "REGIONS", "EVENT_COLUMNS", "GROWTH_EVENT_COLUMNS"]

REGIONS = ("quadrant", "half")

#: columns of a DEM realisation's event records (one per realise call, in Monte Carlo event order)
EVENT_COLUMNS = ("size_i", "size_j", "x0", "y0", "qi_x", "qi_y", "qi_z", "qi_w", "qj_x", "qj_y",
                 "qj_z", "qj_w", "dem_outcome", "steps", "strain_end", "t_end_s", "min_gap_m",
                 "gap_closed_m", "r_out_i_m", "r_out_j_m", "wall_s")

#: columns of :attr:`GrowthResult.events` (every sampled encounter, global ids)
GROWTH_EVENT_COLUMNS = ("round", "time_s", "i", "j", "size_i", "size_j", "outcome", "new_id", "n_aggregates")


@dataclass(frozen=True)
class DemRealisationOptions:
    """Start plane, stop criteria and impact sampling of the DEM realisation of one event.

    upstream: j starts at z0 = -upstream (R_out,i + R_out,j) (paper: 5; engines.encounter.StartPlacement).
    stop: engines.encounter.StopCriteria (contact gap, miss plane, strain and step limits).
    region: impact points in the quadrant x0, y0 > 0 (the paper's reduction) or the half plane y0 > 0.
    impact: fixed (x0, y0) in units of R_out,i + R_out,j instead of random draws (tests, diagnostics).
    max_shift_fraction: largest translation (units of a) accepted when closing the contact gap.
    """

    upstream: float = StartPlacement.upstream
    stop: StopCriteria = field(default_factory=StopCriteria)
    region: str = field(default="quadrant", metadata={"choices": REGIONS})
    impact: Optional[tuple] = None
    max_shift_fraction: float = 0.05

    def __post_init__(self) -> None:
        StartPlacement(upstream=self.upstream)          # the one validation of the start plane
        if not isinstance(self.stop, StopCriteria):
            raise TypeError(f"DemRealisationOptions.stop must be a StopCriteria, got {type(self.stop).__name__}")
        if not (np.isfinite(self.max_shift_fraction) and self.max_shift_fraction > 0):
            raise ValueError(f"DemRealisationOptions.max_shift_fraction must be finite and > 0, "
                             f"got {self.max_shift_fraction!r}")
        if self.region not in REGIONS:
            raise ValueError(f"DemRealisationOptions.region must be one of {REGIONS}, got {self.region!r}")
        if self.impact is not None:
            imp = tuple(float(v) for v in self.impact)
            if len(imp) != 2 or not all(np.isfinite(imp)):
                raise ValueError(f"DemRealisationOptions.impact must be None or (x0, y0), got {self.impact!r}")
            object.__setattr__(self, "impact", imp)

    def to_dict(self) -> dict:
        """Flat record for sidecars: upstream, the stop criteria's fields, region, impact, max_shift_fraction."""
        d = {"upstream": self.upstream}
        d.update({k: getattr(self.stop, k) for k in self.stop.__dataclass_fields__})
        d.update(region=self.region, impact=self.impact, max_shift_fraction=self.max_shift_fraction)
        return d


def sample_impact_point(rng: np.random.Generator, region: str = "quadrant") -> tuple:
    """Impact point (x0, y0), units of R_out,i + R_out,j, with density proportional to |y| on the unit disc.

    Flux weighting of the Smoluchowski cross-section (eq 10 = int gamma |y| dS over the disc
    of radius R_out,i + R_out,j).  In polar coordinates (r, theta from the x axis) the density
    r^2 sin(theta) dr dtheta factorises: r = U1^(1/3), cos(theta) = U2 uniform in [0, 1]
    (quadrant; "half": uniform in [-1, 1], x0 of either sign).  Always y0 >= 0.
    """
    if region not in REGIONS:
        raise ValueError(f"region must be one of {REGIONS}, got {region!r}")
    r = rng.random() ** (1.0 / 3.0)
    c = rng.random() if region == "quadrant" else 2.0 * rng.random() - 1.0
    s = math.sqrt(max(0.0, 1.0 - c * c))
    return float(r * c), float(r * s)


def close_contact_gap(xi: np.ndarray, xj: np.ndarray, radius: float) -> tuple:
    """Translate j so that the two aggregates touch exactly (closest spheres at 2a, no overlap).

    xi (n_i, 3), xj (n_j, 3): sphere centres (m) at the DEM contact; radius a (m).  Let
    (p, q) be the closest pair, e = (q - p)/|q - p| and h = |q - p| - 2a the residual gap.
    j is moved by s* e where s* is the first contact along the line: the largest root over all
    pairs of |q - p + s e| = 2a.  For h >= 0 the closest pair gives s* = -h (the triangle
    inequality keeps every other pair at >= 2a): j moves by h towards i along the closest-pair
    line.  For h < 0 (a slight overlap) s* also separates every overlapping pair.

    Returns (xj_moved, s*) with s* in m (negative: j moved towards i).
    """
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    xj = np.atleast_2d(np.asarray(xj, dtype=float))
    a = float(radius)
    w = xj[None, :, :] - xi[:, None, :]          # (n_i, n_j, 3) = q - p
    d = np.linalg.norm(w, axis=-1)
    k = np.unravel_index(int(np.argmin(d)), d.shape)
    e = w[k] / d[k]
    we = w @ e
    disc = we * we - np.einsum("abk,abk->ab", w, w) + 4.0 * a * a
    roots = np.where(disc >= 0.0, -we + np.sqrt(np.clip(disc, 0.0, None)), -np.inf)
    s = float(roots.max())   # finite: the closest pair always has disc = 4a^2 >= 0
    return xj + s * e, s


@dataclass(frozen=True)
class FormedAggregate:
    """One merge product of the Monte Carlo process.

    id: its Monte Carlo id (monomers 0..N0-1, products N0, N0+1, ... in formation order).
    time_s: formation time, s.  parents: (id_i, id_j).  parent_sizes: (n_i, n_j).
    round: 1 = the unmodified process; >= 2 = formed after aggregates of >= max_size
        primaries were moved to the sink (see grow_aggregates).
    aggregate: geometry as formed (centred on its centre of mass, m).
    """

    id: int
    time_s: float
    parents: tuple
    parent_sizes: tuple
    round: int
    aggregate: Aggregate


@dataclass(frozen=True)
class GrowthResult:
    """History of one library growth.

    events: every sampled encounter, a DataFrame with columns GROWTH_EVENT_COLUMNS (round, time_s,
        i, j, size_i, size_j, outcome 'merge'|'miss', new_id (-1 for a miss), n_aggregates = active
        aggregates after it), global ids, in order.
    formed: every merge product (FormedAggregate), in formation order.
    final_ids: ids of the population at the end (active and sunk).
    stop_reason: "covered" (every size 2..max_size formed), "uncoverable" (the remaining
        population cannot form a missing size), "max_rounds", or the Monte Carlo stop of the
        last round when it was not "max_size" (engines.aggregates.montecarlo: "misses", "no_rate", ...);
        "max_size" when size filling is off.
    rounds: number of Monte Carlo rounds.  missing_sizes: sizes 2..max_size never formed.
    final_time_s: time of the last event, s.
    results: the realisation of every event (:func:`realise_task`'s dicts: centres, record, wall_s), in order.
    """

    events: pd.DataFrame
    formed: tuple
    final_ids: tuple
    stop_reason: str
    rounds: int
    missing_sizes: tuple
    final_time_s: float
    results: tuple = ()

    @property
    def n_events(self) -> int:
        return len(self.events)

    @property
    def n_merges(self) -> int:
        return int((self.events["outcome"] == "merge").sum())

    @property
    def n_misses(self) -> int:
        return int((self.events["outcome"] == "miss").sum())

    @property
    def miss_rate(self) -> float:
        """Fraction of sampled encounters that missed (NaN if none): 1 - flux-weighted mean efficiency."""
        return self.n_misses / self.n_events if self.n_events else float("nan")

    def ancestry(self, agg_id: int) -> list:
        """Merge events that built aggregate ``agg_id`` (dicts new_id, i, j, time_s), by time."""
        by_id = {f.id: f for f in self.formed}
        out, stack = [], [agg_id]
        while stack:
            k = stack.pop()
            f = by_id.get(k)
            if f is None:
                continue
            out.append({"new_id": f.id, "i": f.parents[0], "j": f.parents[1], "time_s": f.time_s})
            stack.extend(f.parents)
        return sorted(out, key=lambda d: (d["time_s"], d["new_id"]))


def _subset_sums(sizes) -> int:
    """Bitset (python int) of the sums of all sub-multisets of ``sizes``."""
    bits = 1
    for s in sizes:
        bits |= bits << int(s)
    return bits


def event_key(index: int, id_i: int, id_j: int) -> str:
    """Journal key of the realisation of event ``index`` (global number) between aggregates id_i, id_j."""
    return f"e{int(index):07d}:{int(id_i)}:{int(id_j)}"


@dataclass(frozen=True)
class RealiseTask:
    """One realisation to run (picklable: sent to a worker).  Its random stream is
    ``task_rng(seed, 1, index)``: a function of the seed and the event number only, so the
    result does not depend on where, when or in which order it runs."""

    key: str
    index: int
    seed: int
    agg_i: Aggregate
    agg_j: Aggregate


def realise_task(realise, task: RealiseTask) -> dict:
    """Run ``realise(agg_i, agg_j, rng)`` for ``task`` (in a worker or in this process).

    ``realise`` returns an Aggregate, None (a miss), or (Aggregate | None, record dict).  The result
    is JSON-ready: ``{"centres": merged centres (list) or None, "record": dict, "wall_s": float}``
    (floats exact through the journal's JSON, so a journalled result replays bit for bit)."""
    from ..campaign.journal import task_rng
    t0 = time.perf_counter()
    out = realise(task.agg_i, task.agg_j, task_rng(task.seed, 1, task.index))
    rec: dict = {}
    if isinstance(out, tuple):
        out, rec = out
    return {"centres": None if out is None else np.asarray(out.centres, dtype=float).tolist(),
            "record": dict(rec), "wall_s": time.perf_counter() - t0}


class _Realisations:
    """Submits realisations (memo from a journal, a running one of the same key, inline, or to an
    executor) and journals each finished one once (``on_result(key, result)``), speculative ones
    included."""

    def __init__(self, realise, executor, memo, on_result):
        self.realise, self.executor = realise, executor
        self.memo = memo if memo is not None else {}
        self.on_result = on_result
        self.running: dict = {}          # future -> key, not yet collected

    def submit(self, task: RealiseTask) -> Future:
        f: Future = Future()
        if task.key in self.memo:
            f.set_result(self.memo[task.key])
            return f
        running = next((g for g, k in self.running.items() if k == task.key), None)
        if running is not None:     # a discarded speculation that the resampled history needs after all
            return running
        if self.executor is None:
            f.set_result(realise_task(self.realise, task))      # an error propagates at once
        else:
            f = self.executor.submit(realise_task, self.realise, task)
        self.running[f] = task.key
        return f

    def collect(self) -> None:
        for f in [f for f in self.running if f.done()]:
            key = self.running.pop(f)
            if not f.cancelled() and f.exception() is None:
                self.memo[key] = f.result()
                if self.on_result is not None:
                    self.on_result(key, f.result())

    def wait(self) -> None:
        if self.running:
            wait(list(self.running), return_when=FIRST_COMPLETED)
        self.collect()

    def discard(self, f: Future) -> None:
        if f.cancel():
            self.running.pop(f, None)


def _run_round(proc, rng, calls: _Realisations, seed: int, k0: int, gid, jobs: int, radius: float, commit):
    """Run one Monte Carlo round to its stop; return the stop reason.

    Speculation: while the next event's realisation runs, the events after it are sampled on the
    assumption that it misses (a miss leaves the population and the rates unchanged, so these are
    exactly the events the serial process would sample next) and realised on the free workers.
    When an event merges, the speculative events after it are discarded (their results stay in
    the journal, and one the resampled history needs after all, same event and pair, is reused),
    the random stream is rewound to the state right after the merged event's draws,
    and sampling goes on from the new population: the history is the serial one, draw for draw.
    """
    pending: deque = deque()            # (proposal, future), the first = the next event
    tail_stop = None
    max_depth = 4 * jobs
    while True:
        calls.collect()
        while (tail_stop is None and len(pending) < max_depth
               and (not pending or (calls.executor is not None and len(calls.running) < jobs))):
            prop = proc.propose(rng, pending[-1][0] if pending else None)
            if isinstance(prop, str):
                tail_stop = prop
                break
            k = k0 + prop.index
            task = RealiseTask(event_key(k, gid(prop.id_i), gid(prop.id_j)), k, seed, prop.agg_i, prop.agg_j)
            pending.append((prop, calls.submit(task)))
        if not pending:
            return tail_stop
        prop, fut = pending[0]
        if not fut.done():
            calls.wait()
            continue
        res = fut.result()                  # a failed realisation of the next event stops the run
        pending.popleft()
        out = None if res["centres"] is None else Aggregate(res["centres"], radius)
        proc.commit(prop, out)
        commit(prop, res, out)
        if out is not None:
            for _, f in pending:
                calls.discard(f)
            pending.clear()
            rng.bit_generator.state = prop.rng_state
            tail_stop = None


def grow_aggregates(params, realise, seed: int = 0, fill_sizes: bool = True, max_rounds: int = 1000, *,
                    executor=None, jobs: int = 1, memo: Optional[dict] = None,
                    on_result: Optional[Callable] = None, on_event: Optional[Callable] = None) -> GrowthResult:
    """Run the Monte Carlo of sec 2.2 (eq 10 kernel, constant volume) and keep every merge product.

    params: engines.aggregates.montecarlo.MonteCarloParams (N0 monomers of radius a at volume fraction phi;
        V = N0 / n0 fixed; a round stops when the largest aggregate has >= max_size primaries).
    realise: ``realise(agg_i, agg_j, rng) -> Aggregate | None`` or ``-> (Aggregate | None, record)``
        (DemRealiser-based, instant_sticking; picklable when an executor runs it).
    seed: integer >= 0.  Two streams: the Monte Carlo draws (waiting times, pairs) come from
        ``task_rng(seed, 0)``, the realisation of event k (global number 0, 1, ...) from
        ``task_rng(seed, 1, k)`` (:func:`realise_task`), so a realisation's result depends only
        on (seed, k, the pair) and can run anywhere, ahead of time or from a journal.
    fill_sizes: the shear kernel (eq 10, k ~ R_out^3 ~ N^(3/D_f)) makes the largest aggregate
        run away in jumps, so one run rarely forms every size up to max_size.  With
        fill_sizes, after each round the aggregates of >= max_size primaries go to a *sink*
        (they leave the active population, which keeps V and the clock: the process is
        memoryless) and the next round continues the process among the rest, until every
        size 2..max_size has been formed, no missing size can still be formed, or
        ``max_rounds``.  Round 1 is the unmodified process; later rounds censor only the
        collisions with sunk aggregates (pair choice among the active ones keeps the eq 10
        weights).  Each product records its round.
    executor: a concurrent.futures executor for the realisations (None: in this process, one at
        a time); jobs: realisations in flight (the workers); the events after a running one are
        realised speculatively (see :func:`_run_round`); the history is the same for every jobs.
    memo: key -> result of realisations already done (a resumed journal: :func:`event_key`,
        :func:`realise_task`); on_result(key, result): called once per new finished realisation
        (journal it); on_event(info): called after every event with a progress dict (index,
        round, outcome, size_i, size_j, result, events, merges, largest, missing, replayed).
    """
    from .montecarlo import MonteCarloProcess

    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if not (isinstance(jobs, (int, np.integer)) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    from ..campaign.journal import task_rng
    rng = task_rng(seed, 0)
    calls = _Realisations(realise, executor, memo, on_result)
    memo_keys = frozenset(calls.memo)
    events: list = []
    formed: list = []
    records: list = []
    target = set(range(2, params.max_size + 1))
    sizes_formed: set = set()
    pop, pop_ids = None, list(range(params.n_particles))
    sunk_ids: list = []
    next_id = params.n_particles
    t_off = 0.0
    rnd = 0
    while True:
        rnd += 1
        proc = MonteCarloProcess(params, initial=pop)
        M, base, id0 = proc.initial_count, list(pop_ids), next_id

        def gid(local, M=M, base=base, id0=id0):
            return base[local] if local < M else id0 + (local - M)

        def commit(prop, res, out, rnd=rnd, gid=gid, t_off=t_off):
            nonlocal next_id
            gi, gj = gid(prop.id_i), gid(prop.id_j)
            ai, aj = prop.agg_i, prop.agg_j
            nid = -1
            if out is not None:
                nid = next_id
                next_id += 1
                formed.append(FormedAggregate(nid, t_off + prop.time, (gi, gj), (ai.n, aj.n), rnd, out.centred()))
                sizes_formed.add(out.n)
            events.append({"round": rnd, "time_s": t_off + prop.time, "i": gi, "j": gj, "size_i": ai.n,
                           "size_j": aj.n, "outcome": "miss" if out is None else "merge", "new_id": nid,
                           "n_aggregates": proc.m})
            records.append(res)
            if on_event is not None:
                on_event({"index": len(events) - 1, "round": rnd, "outcome": events[-1]["outcome"],
                          "size_i": ai.n, "size_j": aj.n, "result": res, "events": len(events),
                          "merges": len(formed), "largest": max(sizes_formed, default=1),
                          "missing": tuple(sorted(target - sizes_formed)),
                          "replayed": event_key(len(events) - 1, gi, gj) in memo_keys})

        stop = _run_round(proc, rng, calls, seed, len(events), gid, int(jobs), params.radius, commit)
        if proc.events:
            t_off += proc.events[-1].time
        ids_now = [gid(k) for k in proc.ids]
        keep = [k for k, x in enumerate(proc.aggs) if x.n < params.max_size]
        sunk_ids += [ids_now[k] for k, x in enumerate(proc.aggs) if x.n >= params.max_size]
        pop = [proc.aggs[k] for k in keep]
        pop_ids = [ids_now[k] for k in keep]
        if stop != "max_size" or not fill_sizes:
            break
        missing = target - sizes_formed
        if not missing:
            stop = "covered"
            break
        bits = _subset_sums(x.n for x in pop)
        if len(pop) < 2 or not any((bits >> s) & 1 for s in missing):
            stop = "uncoverable"
            break
        if rnd >= max_rounds:
            stop = "max_rounds"
            break
    calls.collect()
    missing = tuple(sorted(target - sizes_formed))
    events = pd.DataFrame(events, columns=list(GROWTH_EVENT_COLUMNS))
    return GrowthResult(events=events, formed=tuple(formed), final_ids=tuple(sorted(pop_ids + sunk_ids)),
                        stop_reason=stop, rounds=rnd, missing_sizes=missing,
                        final_time_s=float(events["time_s"].iloc[-1] if len(events) else 0.0),
                        results=tuple(records))
