#!/usr/bin/env python3
"""Benchmark of the Stokesian Dynamics solve, ``engines.hydrodynamics.mobility_solve``.

What is timed: one call of ``mobility_solve`` (far-field assembly, one dpotrf of
M_inf and dpotri of its 6N Schur block (``resistance.ft_system``), lubrication corrections, Cholesky factorisation and solve, stresslets), SI
radius 5e-7 m, viscosity 1e-3 Pa s, the paper's shear flow ``SimpleShear(10.0)``,
with external forces and torques on every sphere (torques are zero for free spheres
at level F, which does not resolve rotation).

Configurations: seeded random compact aggregates of N spheres (compact growth, surface
gaps 0.005-0.02 a between a new sphere and the sphere it grows on, no pair closer than
0.005 a), N = 2, 10, 20, 40, 80, 160, 320.
  path "free":  one aggregate of N free spheres;
  path "rigid": two aggregates of N/2 (``bodies``), the second placed along a random
                direction so that the smallest surface gap between them is 0.01 a (as
                at the end of an encounter).
Levels F, FT, FTS, lubrication on and off.

Timing: median of k repeats (k adapted to the cost, >= 3; also the best is recorded),
after a warm-up call (the first call per level builds the spline tables).
Floor: the median time of scipy.linalg.lu_factor of a random well-conditioned dense
matrix of size 11N (whatever the level).

Errors (against the reference: FTS with lubrication on, same configuration and path, computed
by the reference path of ``mobility_solve`` (``mobility_solve(..., ft_method="full")``: R_FU, R_FE,
R_SE, R_SU sliced from the full ``grand_resistance``), so the FTS + lubrication rows measure
the fast path (``resistance.ft_system``, no full inverse of M_inf) against it, ~1e-15):
  err_vel    = max_i |U_i - U_i^ref| / max_i |U_i^ref|          (vector 2-norm per sphere)
  err_angvel = max_i |Om_i - Om_i^ref| / max_i |Om_i^ref|
for two cases: "force": the timed forces (and torques), fluid at rest; "shear": no
external loads, SimpleShear(10.0) (force- and torque-free spheres or bodies).  In the
shear case U includes u_inf; ``err_vel_shear_dist`` is relative to the disturbance
scale max_i |U_i^ref - u_inf(x_i)| instead.  err_vel / err_angvel = max over both cases.

OPENBLAS_NUM_THREADS: the main run uses the environment's value; for N >= 80 the
timings are repeated in a subprocess with the other value (1 <-> 2), rows tagged by
``blas_threads``.

Output: CSV (--out) + JSON sidecar (<out>.json) + a printed table.  ``--quick``: N = 2, 10
only, few repeats, no thread comparison (smoke test).
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import os
import platform
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import scipy  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from scipy.linalg import lapack  # noqa: E402

from engines.blas import openblas_core  # noqa: E402
from engines.flows import Quiescent, SimpleShear  # noqa: E402
from engines.hydrodynamics import HydroModel, mobility_solve  # noqa: E402

#: the pair-correction range the solver targets were set with (hard cut at gap 2 a).  The default
#: HydroModel since 0.5 corrects up to gap 7 a with a taper (continuous two-sphere mobilities,
#: within 1e-4 of exact); for compact free-sphere clusters that is several times the pairs.
BENCH_CUTOFF = dict(lubrication_cutoff=2.0, lubrication_taper=0.0)


def bench_model(level, lubrication) -> HydroModel:
    """The HydroModel of every timed solve: ``level``, ``lubrication`` and BENCH_CUTOFF."""
    return HydroModel(level, bool(lubrication), **BENCH_CUTOFF)
from engines.hydrodynamics import farfield, lubrication, resistance  # noqa: E402
from engines.outputs import write_sidecar  # noqa: E402

A = 5e-7          # m
MU = 1e-3         # Pa s
GAMMA = 10.0      # 1/s
FULL_N = (2, 10, 20, 40, 80, 160, 320)
QUICK_N = (2, 10)
LEVELS = ("F", "FT", "FTS")
PATHS = ("free", "rigid")
COLUMNS = [
    "n", "level", "lubrication", "path", "blas_threads", "time_s", "time_best_s", "repeats",
    "lu_time_s", "ratio_to_lu", "lu_time_best_s", "ratio_best", "err_vel", "err_angvel", "err_vel_force", "err_angvel_force",
    "err_vel_shear", "err_angvel_shear", "err_vel_shear_dist", "n_lubricated_pairs",
    "n_regularised", "min_gap_a", "residual", "factorisation",
]


# ----------------------------------------------------------------------------- geometry
def compact_aggregate(n: int, rng: np.random.Generator, gap_lo=0.005, gap_hi=0.02,
                      n_cand=96) -> np.ndarray:
    """Compact random aggregate of n unit spheres (units of a), centred at the origin.

    Compact growth: each new sphere is placed at surface gap U(gap_lo, gap_hi) from a
    randomly chosen existing sphere, in a random direction; of n_cand such candidates
    that keep every surface gap >= gap_lo, the one with the most neighbours within a
    gap of 2 gap_hi is taken (ties: nearest the centroid).  Most spheres thus have
    several neighbours at gaps ~0.005-0.04 a and none overlaps.
    """
    x = np.zeros((n, 3))
    m = 1
    while m < n:
        base = x[rng.integers(m, size=n_cand)]
        v = rng.normal(size=(n_cand, 3))
        v /= np.linalg.norm(v, axis=1)[:, None]
        cand = base + (2.0 + rng.uniform(gap_lo, gap_hi, size=(n_cand, 1))) * v
        dist = np.linalg.norm(cand[:, None, :] - x[None, :m, :], axis=2)
        ok = dist.min(axis=1) >= 2.0 + gap_lo
        if not np.any(ok):
            continue
        nb = np.count_nonzero(dist < 2.0 + 2 * gap_hi, axis=1)
        cen = x[:m].mean(axis=0)
        score = nb - 1e-3 * np.linalg.norm(cand - cen, axis=1)
        score[~ok] = -np.inf
        x[m] = cand[int(np.argmax(score))]
        m += 1
    return x - x.mean(axis=0)


def min_gap_between(xa, xb) -> float:
    return float(np.linalg.norm(xa[:, None] - xb[None], axis=2).min() - 2.0)


def two_aggregates(n: int, rng: np.random.Generator, gap=0.01):
    """Two compact aggregates of n//2 and n - n//2 spheres, smallest gap between them = gap."""
    na = n // 2
    xa = compact_aggregate(na, rng)
    xb = compact_aggregate(n - na, rng)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    reach = np.linalg.norm(xa, axis=1).max() + np.linalg.norm(xb, axis=1).max() + 4.0
    t_hi = reach                       # gap > target here
    t = t_hi
    while min_gap_between(xa, xb + t * d) > gap:   # march in until we pass the target
        t_hi, t = t, t - 0.05
    t_lo = t
    for _ in range(60):                # bisection: gap(t_lo) <= target < gap(t_hi)
        tm = 0.5 * (t_lo + t_hi)
        if min_gap_between(xa, xb + tm * d) > gap:
            t_hi = tm
        else:
            t_lo = tm
    x = np.vstack([xa, xb + t_hi * d])
    bodies = np.r_[np.zeros(na, int), np.ones(n - na, int)]
    return x, bodies


def neighbour_stats(x, cut=0.02):
    r = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x)) * 1e9
    gaps = r - 2.0
    nb = np.count_nonzero(gaps < cut, axis=1)
    return {"mean_neighbours_gap_lt_%g" % cut: float(nb.mean()) if len(x) > 1 else 0.0,
            "min_gap_a": float(gaps.min()) if len(x) > 1 else float("inf")}


# ----------------------------------------------------------------------------- timing
def timeit(fn, budget_s: float, min_rep=3, max_rep=15, warm=True):
    """Median and best of k calls of fn() after an optional warm-up; k from the budget."""
    if warm:
        out = fn()
    times = []
    while True:
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        k = len(times)
        if k >= max_rep or (k >= min_rep and sum(times) > budget_s):
            break
    return float(np.median(times)), float(min(times)), len(times), out


_LU_CACHE: dict = {}


def lu_floor(m: int, budget_s: float) -> float:
    """(median, best) time of lu_factor of a random well-conditioned m x m matrix."""
    if m in _LU_CACHE:
        return _LU_CACHE[m]
    rng = np.random.default_rng(m)
    M = rng.standard_normal((m, m)) / np.sqrt(m) + 3.0 * np.eye(m)   # cond ~ 2
    t, tb, _, _ = timeit(lambda: sla.lu_factor(M, check_finite=False), budget_s, min_rep=5)
    _LU_CACHE[m] = (t, tb)
    return t, tb


def loads(n, rng):
    F = 6 * np.pi * MU * A * (GAMMA * A) * rng.normal(size=(n, 3))
    T = 8 * np.pi * MU * A ** 3 * GAMMA * rng.normal(size=(n, 3))
    return F, T


def reference_solve(*args, **kw):
    """mobility_solve(*args, **kw) through the reference path: slices of the full grand resistance."""
    return mobility_solve(*args, **kw, ft_method="full")


def rel_err(v, ref, scale=None):
    s = np.linalg.norm(ref, axis=1).max() if scale is None else scale
    return float(np.linalg.norm(v - ref, axis=1).max() / s) if s > 0 else 0.0


# ----------------------------------------------------------------------------- one N
def bench_n(n, seed, budget_s, with_errors, log):
    rng = np.random.default_rng(seed + n)
    geo = {"free": (compact_aggregate(n, rng) * A, None)}
    xr, bodies = two_aggregates(n, rng)
    geo["rigid"] = (xr * A, bodies)
    F, T = loads(n, rng)
    shear = SimpleShear(GAMMA)
    m = 11 * n
    lu_t, lu_b = lu_floor(m, budget_s)
    rows, info = [], {}
    for path in PATHS:
        X, bod = geo[path]
        info[path] = neighbour_stats(X / A)

        def torques(level):
            return None if (level == "F" and bod is None) else T

        refs = {}
        if with_errors:
            for lv in LEVELS:   # reference: FTS + lubrication (reference path), loads of this level
                key = torques(lv) is None
                if key not in refs:
                    rf = reference_solve(X, A, MU, Quiescent(), F, torques(lv), bod, model=bench_model("FTS", True))
                    rs = reference_solve(X, A, MU, shear, None, None, bod, model=bench_model("FTS", True))
                    refs[key] = (rf, rs)
        for level in LEVELS:
            for lub in (True, False):
                Tq = torques(level)

                def call():
                    return mobility_solve(X, A, MU, shear, F, Tq, bod, model=bench_model(level, lub))

                t_med, t_best, k, r = timeit(call, budget_s)
                row = dict(n=n, level=level, lubrication=int(lub), path=path,
                           time_s=t_med, time_best_s=t_best, repeats=k, lu_time_s=lu_t,
                           ratio_to_lu=t_med / lu_t, lu_time_best_s=lu_b, ratio_best=t_best / lu_b,
                           n_lubricated_pairs=r.n_lubricated_pairs,
                           n_regularised=r.n_regularised, min_gap_a=r.min_gap / A,
                           residual=r.residual, factorisation=r.factorisation)
                if with_errors:
                    rf, rs = refs[Tq is None]
                    ff = mobility_solve(X, A, MU, Quiescent(), F, Tq, bod, model=bench_model(level, lub))
                    fs = mobility_solve(X, A, MU, shear, None, None, bod, model=bench_model(level, lub))
                    ev_f = rel_err(ff.velocities, rf.velocities)
                    ea_f = rel_err(ff.angular_velocities, rf.angular_velocities)
                    ev_s = rel_err(fs.velocities, rs.velocities)
                    ea_s = rel_err(fs.angular_velocities, rs.angular_velocities)
                    dist = np.linalg.norm(rs.velocities - shear.velocity(X), axis=1).max()
                    ev_d = rel_err(fs.velocities, rs.velocities, scale=dist)
                    row.update(err_vel_force=ev_f, err_angvel_force=ea_f, err_vel_shear=ev_s,
                               err_angvel_shear=ea_s, err_vel_shear_dist=ev_d,
                               err_vel=max(ev_f, ev_s), err_angvel=max(ea_f, ea_s))
                rows.append(row)
                log(row)
    return rows, info


# ----------------------------------------------------------------------------- breakdown
def breakdown(n, seed, reps=3):
    """Stage times (s, median of reps) of one FTS + lubrication free-sphere solve."""
    rng = np.random.default_rng(seed + n)
    x = compact_aggregate(n, rng)
    model = bench_model("FTS", True)
    F, T = loads(n, rng)
    st: dict = {}

    def rec(name, t):
        st.setdefault(name, []).append(t)

    for _ in range(reps):
        t0 = time.perf_counter()
        resistance.check_overlap(x, model)
        t1 = time.perf_counter(); rec("check_overlap", t1 - t0)
        M = farfield.grand_mobility(x, "FTS")
        t2 = time.perf_counter(); rec("farfield_assembly", t2 - t1)
        c, info = lapack.dpotrf(M, lower=0, overwrite_a=1, clean=0)
        t3 = time.perf_counter(); rec("dpotrf_Minf", t3 - t2)
        R, info = lapack.dpotri(c, lower=0, overwrite_c=1)
        t4 = time.perf_counter(); rec("dpotri_Minf", t4 - t3)
        if hasattr(resistance, "_mirror_upper"):
            resistance._mirror_upper(R)
        else:
            iu = np.triu_indices(R.shape[0], 1)
            R[(iu[1], iu[0])] = R[iu]
        t5 = time.perf_counter(); rec("symmetrise", t5 - t4)
        pairs = resistance.cKDTree(x).query_pairs(2.0 + model.lubrication_cutoff, output_type="ndarray")
        rvec = x[pairs[:, 1]] - x[pairs[:, 0]]
        r = np.linalg.norm(rvec, axis=1)
        t6 = time.perf_counter(); rec("pair_search", t6 - t5)
        blocks = lubrication.pair_correction_blocks(np.maximum(r, 2 + model.min_gap), rvec / r[:, None], "FTS")
        t7 = time.perf_counter(); rec("lub_blocks", t7 - t6)
        resistance._scatter_pairs(R, blocks, pairs, n, "FTS")
        t8 = time.perf_counter(); rec("lub_scatter", t8 - t7)
        k6 = 6 * n
        Rff = R[:k6, :k6]
        b = np.hstack([F, T]).ravel() / (MU * A * A) + R[:k6, k6:] @ np.tile(np.ones(5), n)
        t9 = time.perf_counter(); rec("rhs", t9 - t8)
        cf = sla.cho_factor(Rff, lower=False, check_finite=False)
        t10 = time.perf_counter(); rec("cho_factor_RFU", t10 - t9)
        y = sla.cho_solve(cf, b, check_finite=False)
        t11 = time.perf_counter(); rec("cho_solve", t11 - t10)
        _ = np.linalg.norm(Rff @ y - b)
        t12 = time.perf_counter(); rec("residual_check", t12 - t11)
        _ = R[k6:, k6:] @ np.tile(np.ones(5), n) - R[k6:, :k6] @ y
        t13 = time.perf_counter(); rec("stresslets", t13 - t12)
    xs = x * A
    t_tot, _, _, _ = timeit(lambda: mobility_solve(xs, A, MU, SimpleShear(GAMMA), F, T, None, model=bench_model("FTS", True)),
                            1.0, min_rep=reps, max_rep=reps)
    out = {k: float(np.median(v)) for k, v in st.items()}
    out["sum_of_stages"] = float(sum(out.values()))
    out["mobility_solve_total"] = t_tot
    out["n_pairs"] = int(len(pairs))
    return out


# ----------------------------------------------------------------------------- main
def blas_threads() -> str:
    return os.environ.get("OPENBLAS_NUM_THREADS", "unset")


def fmt(v, f):
    return "" if v is None or v == "" else (f % v)


def print_table(rows, out=sys.stdout):
    hdr = ("%5s %-3s %3s %-5s %3s %10s %10s %7s %10s %10s %7s %9s %9s %9s %9s %6s %9s"
           % ("n", "lvl", "lub", "path", "thr", "time_s", "lu_s", "ratio", "best_s", "lu_best", "r_best",
              "err_vel", "err_ang",
              "errU_F", "errU_S", "pairs", "resid"))
    print(hdr, file=out)
    print("-" * len(hdr), file=out)
    for r in rows:
        print("%5d %-3s %3d %-5s %3s %10.4g %10.4g %7.2f %10.4g %10.4g %7.2f %9s %9s %9s %9s %6d %9.1e"
              % (r["n"], r["level"], r["lubrication"], r["path"], r["blas_threads"], r["time_s"],
                 r["lu_time_s"], r["ratio_to_lu"], r["time_best_s"], r["lu_time_best_s"], r["ratio_best"], fmt(r.get("err_vel"), "%.2e"),
                 fmt(r.get("err_angvel"), "%.2e"), fmt(r.get("err_vel_force"), "%.2e"),
                 fmt(r.get("err_vel_shear"), "%.2e"), r["n_lubricated_pairs"], r["residual"]),
              file=out)


def targets(rows):
    """Check the speed targets on the FTS + lubrication rows of the main thread setting."""
    res = []
    sel = {(r["n"], r["path"], r["blas_threads"]): r for r in rows
           if r["level"] == "FTS" and r["lubrication"] == 1}
    for (n, path, thr), r in sorted(sel.items()):
        ok = lambda c: "MET" if c else "MISSED"  # noqa: E731
        if n == 40:
            res.append(f"N=40 {path} thr={thr}: median {1e3 * r['time_s']:.2f} ms {ok(r['time_s'] <= 0.010)}, "
                       f"best {1e3 * r['time_best_s']:.2f} ms {ok(r['time_best_s'] <= 0.010)} (target <= 10 ms)")
        if n == 160:
            res.append(f"N=160 {path} thr={thr}: median {r['time_s']:.3f} s {ok(r['time_s'] <= 0.5)}, "
                       f"best {r['time_best_s']:.3f} s {ok(r['time_best_s'] <= 0.5)} (target <= 0.5 s)")
        if n >= 80:
            res.append(f"N={n} {path} thr={thr}: ratio to LU median {r['ratio_to_lu']:.2f} "
                       f"{ok(r['ratio_to_lu'] <= 2)}, best {r['ratio_best']:.2f} {ok(r['ratio_best'] <= 2)} "
                       f"(target <= 2)")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="out/bench/hydro.csv")
    ap.add_argument("--quick", action="store_true", help="N = 2, 10 only (smoke test)")
    ap.add_argument("--n", type=int, nargs="*", help="override the list of N")
    ap.add_argument("--seed", type=int, default=20240501)
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds of timed calls per row (repeats = max(3, budget/time), <= 15)")
    ap.add_argument("--no-errors", action="store_true", help="timings only")
    ap.add_argument("--no-thread-compare", action="store_true",
                    help="skip the OPENBLAS_NUM_THREADS 1 <-> 2 rerun for N >= 80")
    ap.add_argument("--no-breakdown", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)

    ns = tuple(args.n) if args.n else (QUICK_N if args.quick else FULL_N)
    budget = args.budget if args.budget is not None else (0.05 if args.quick else 0.6)
    t_start = time.perf_counter()
    log = (lambda r: None) if args.quiet else (
        lambda r: print(f"  n={r['n']:4d} {r['level']:3s} lub={r['lubrication']} {r['path']:5s} "
                        f"{r['time_s']:.4g} s (x{r['repeats']})", file=sys.stderr, flush=True))

    # warm-up: the first call per level builds the spline tables
    xw = compact_aggregate(4, np.random.default_rng(0)) * A
    for lv in LEVELS:
        mobility_solve(xw, A, MU, SimpleShear(GAMMA), None, None, None, model=bench_model(lv, True))

    thr = blas_threads()
    rows, geometry = [], {}
    for n in ns:
        r, g = bench_n(n, args.seed, budget, not args.no_errors, log)
        for x in r:
            x["blas_threads"] = thr
        rows += r
        geometry[n] = g

    # thread comparison for N >= 80 (a fresh process: OpenBLAS reads the variable at load)
    other = None
    big = [n for n in ns if n >= 80]
    if big and not args.quick and not args.no_thread_compare:
        other = "1" if thr != "1" else "2"
        tmp = os.path.splitext(args.out)[0] + f".threads{other}.csv"
        env = dict(os.environ, OPENBLAS_NUM_THREADS=other, OMP_NUM_THREADS="1")
        cmd = [sys.executable, os.path.abspath(__file__), "--out", tmp, "--n", *map(str, big),
               "--seed", str(args.seed), "--budget", str(budget), "--no-errors",
               "--no-thread-compare", "--no-breakdown", "--quiet"]
        subprocess.run(cmd, env=env, check=True)
        with open(tmp) as fh:
            extra = list(csv.DictReader(fh))
        for f in (tmp, tmp + ".json"):
            if os.path.exists(f):
                os.remove(f)
        conv = {"n": int, "lubrication": int, "repeats": int, "n_lubricated_pairs": int,
                "n_regularised": int}
        for e in extra:
            row = {}
            for kcol, v in e.items():
                if v == "":
                    row[kcol] = None
                elif kcol in conv:
                    row[kcol] = conv[kcol](v)
                elif kcol in ("level", "path", "blas_threads", "factorisation"):
                    row[kcol] = v
                else:
                    row[kcol] = float(v)
            rows.append(row)

    bd = {}
    if not args.no_breakdown:
        for n in ([10] if args.quick else [n for n in (40, 160, 320) if n in ns]):
            bd[n] = breakdown(n, args.seed)

    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})

    try:
        load = os.getloadavg()
    except OSError:
        load = None
    side = {
        "what": "bench_hydro: mobility_solve timings (see module docstring)",
        "date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "parameters": {"radius_m": A, "viscosity_Pa_s": MU, "flow": f"SimpleShear({GAMMA})",
                       "n": list(ns), "levels": list(LEVELS), "paths": list(PATHS),
                       "seed": args.seed, "budget_s_per_row": budget,
                       "timing": "time_s = median of `repeats` calls after one warm-up call; time_best_s = best of them",
                       "lu_floor": "median (and best) scipy.linalg.lu_factor of random well-conditioned 11N x 11N",
                       "aggregate": "compact growth, gaps U(0.005, 0.02) a to the parent, all gaps >= 0.005 a",
                       "rigid": "two aggregates of N/2, smallest gap 0.01 a between them",
                       "errors": "max_i |dU_i| / max_i |U_ref_i| (same for Omega) vs FTS + lubrication "
                                 "through the reference path (slices of grand_resistance); "
                                 "cases force (quiescent, timed loads) and shear (load-free); "
                                 "err_vel_shear_dist relative to max |U_ref - u_inf|"},
        "machine": {"nproc": os.cpu_count(), "platform": platform.platform(),
                    "processor": platform.processor(), "python": sys.version.split()[0],
                    "executable": sys.executable, "numpy": np.__version__, "scipy": scipy.__version__,
                    "OPENBLAS_NUM_THREADS": thr, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "unset"),
                    "thread_compare": other, "blas_libs": _blas_libs(), "blas_core": openblas_core(),
                    "loadavg_at_end": load},
        "geometry": {str(k): v for k, v in geometry.items()},
        "breakdown_FTS_lub_free": {str(k): v for k, v in bd.items()},
        "targets": targets(rows),
        "notes": ["level F does not resolve sphere rotation: free spheres rotate with Omega_inf, "
                  "so err_angvel_force = 1 by construction on the free path",
                  "rigid path at N = 2 and level F: single-sphere bodies have no rotational "
                  "resistance at level F (singular 6B system); mobility_solve returns NaN"],
        "wall_s": time.perf_counter() - t_start,
    }
    write_sidecar(args.out, side)

    if not args.quiet:
        print(f"# bench_hydro  {side['date_utc']}  nproc={os.cpu_count()}  OPENBLAS_NUM_THREADS={thr}"
              f"  loadavg={load}  numpy {np.__version__} scipy {scipy.__version__}")
        print("# time_s: median of repeats after warm-up; lu_s: lu_factor(11N); errors vs FTS+lub reference "
              "(max over force/shear cases; errU_F force case, errU_S shear case)")
        print_table(rows)
        if bd:
            print("\n# breakdown (s), FTS + lubrication, free spheres:")
            for n, d in bd.items():
                print(f"  N={n}: " + ", ".join(f"{k}={v:.4g}" for k, v in d.items()))
        print("\n# targets:")
        for t in side["targets"]:
            print("  " + t)
        print(f"\nwrote {args.out} and {args.out}.json ({side['wall_s']:.0f} s)")
    return 0


def _blas_libs():
    try:
        with open("/proc/self/maps") as fh:
            libs = {ln.split()[-1] for ln in fh if ("blas" in ln or "lapack" in ln) and ".so" in ln}
        return sorted(p for p in libs if "dist-packages" not in p)
    except OSError:
        return []


if __name__ == "__main__":
    sys.exit(main())
