"""Comparing two aggregate libraries: identical, the same process diverging by round-off, or different.

A Monte Carlo + DEM library (engines.studies.aggregate_library) is chaotic in its numbers: a
round-off difference of the floating-point kernels (engines/blas.py: OpenBLAS's SkylakeX against its
Haswell/Zen kernels differ by ~1e-11 relative at the first encounter) grows through every merge, until
merged shapes differ by per cent, while the events, their outcomes and the sizes formed can stay the
same.  :func:`classify_libraries` says which of three things holds:

* ``identical``: every file byte for byte (events apart from wall times; the records apart from the
  code version and legacy fields, below);
* ``roundoff``: the same process -- the same events and outcomes in the same order, every merge
  between the same partners, the same aggregates formed (file names, sizes, parents), the same
  parameters -- whose numbers differ, from
  event N on and growing (the first events past 1e-12, 1e-9, 1e-6, 1e-3 and 1e-2 relative are given),
  with the kernels each side ran.  A missed encounter may have drawn another pair (the Monte Carlo
  weights pairs by R_out, eq 10, which round-off moves): those are counted, not a difference;
* ``different``: an event, an outcome, an aggregate formed, a size or a parameter differs (the first
  such difference named; where numbers had diverged before it, that is said too: a round-off
  divergence can end in a different outcome, and then the histories are different).

Parameters are compared as the records are read for a regeneration (:func:`spec_from_record`): a
field a later version added, absent from an older record, is read with the value the code had then
(LEGACY_STOP, LEGACY_HYDRO) on both sides, and named as such; never reported as a difference.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pandas as pd

from ..aggregates.geometry import load_aggregate
from ..campaign.study import read_sidecar
from .aggregate_library import library_parameters, spec_from_record

__all__ = ["LibraryComparison", "classify_libraries", "compare_libraries", "ROUNDOFF_THRESHOLDS"]

#: columns of events.csv that name what happened (equal in the same process); the rest are numbers
EVENT_KEYS = ("round", "outcome", "new_id", "n_aggregates", "dem_outcome")
#: the partners of an event: equal for every merge of the same process; a missed encounter may draw
#: another pair (the Monte Carlo weights the pairs by R_out, which round-off moves; eq 10)
PARTNER_KEYS = ("i", "j", "size_i", "size_j")
#: columns of summary.csv that name the aggregates formed; the rest (r_out_m, sa, rg_m, formed_at_s) are numbers
SUMMARY_KEYS = ("file", "n", "id", "parent_i", "parent_j", "round", "in_final_population")
#: columns of events.csv that vary between identical runs (not compared)
WALL_COLUMNS = ("wall_s",)
#: what a legacy field (absent from an older record, read with the value the code had then) did
LEGACY_NOTES = {
    "dem.stop.scan_samples": "dense-output samples per step at which the stop events and the smallest gap "
                             "are found; 8 for new libraries",
    "run_config.hydro.backend": "the numpy reference kernels of the hydrodynamics; new libraries: 'auto', the "
                                "compiled kernels where numba is installed (they agree to ~1e-16 relative)",
}
#: relative differences whose first event a round-off divergence reports
ROUNDOFF_THRESHOLDS = (1e-12, 1e-9, 1e-6, 1e-3, 1e-2)


@dataclass(frozen=True)
class LibraryComparison:
    """What :func:`classify_libraries` found.

    verdict: "identical" | "roundoff" | "different"; differences: what differs in what happened
    (events, outcomes, aggregates, sizes, parameters), empty unless "different"; numeric: byte or
    number differences (files, columns), present for "roundoff" (and "different"); n_events: (a, b);
    first_numeric_event: the first event (1-based) whose numbers differ (None: none); thresholds:
    ((relative difference, first event past it), ...); largest: (relative difference, where);
    kernels: (a's, b's) as recorded (OpenBLAS core, numpy AVX-512, family); legacy: the parameters
    read as legacy fields (absent from a record, read with the value the code had then)."""
    verdict: str
    differences: tuple
    numeric: tuple
    n_events: tuple
    first_numeric_event: Optional[int]
    thresholds: tuple
    largest: tuple
    kernels: tuple
    legacy: tuple

    @property
    def exit_status(self) -> int:
        """0 identical or the same process with round-off divergence (labelled), 1 different."""
        return 1 if self.verdict == "different" else 0

    def text(self) -> str:
        """One line: the verdict and what it rests on."""
        legacy = f"; legacy fields read as then: {', '.join(self.legacy)}" if self.legacy else ""
        if self.verdict == "identical":
            return "identical" + legacy
        kernels = f"kernels {_kernel_text(self.kernels[0])} vs {_kernel_text(self.kernels[1])}"
        growth = ", ".join(f"> {t:g} from event {k}" for t, k in self.thresholds if k is not None)
        diverge = (f"numbers differ from event {self.first_numeric_event} on ({growth}; largest "
                   f"{self.largest[0]:.2g} relative, in {self.largest[1]})" if self.largest else "numbers differ")
        shapes = [n for n in self.numeric if n.startswith("summary.csv")]
        diverge += f"; {shapes[0].replace('summary.csv numbers differ', 'aggregates')}" if shapes else ""
        if self.verdict == "roundoff":
            redrawn = [n for n in self.numeric if "drew another pair" in n]
            return (f"same process, round-off divergence (not bit for bit): the same {self.n_events[0]} events and "
                    f"outcomes, the same merges, aggregates and sizes; {diverge}"
                    f"{'; ' + redrawn[0] if redrawn else ''}; {kernels}{legacy}")
        before = f"; before that, {diverge}" if self.first_numeric_event is not None else ""
        return f"differs: {'; '.join(self.differences)}{before}; {kernels}{legacy}"


def _kernel_text(k: dict) -> str:
    if not k:
        return "(not recorded)"
    avx = k.get("numpy_avx512")
    numpy = "" if avx is None else (" + numpy AVX-512" if avx else ", numpy without AVX-512")
    return f"OpenBLAS {k.get('blas_core') or '?'}{numpy}"


def _effective_parameters(side: dict, folder: str):
    """The record as a regeneration reads it (legacy fields filled in), without the code version;
    and the names of the fields it lacked."""
    params = side.get("parameters")
    try:
        spec, missing = spec_from_record(side, folder)
    except (KeyError, TypeError, ValueError):
        return ({k: v for k, v in params.items() if k != "version"} if isinstance(params, dict) else params), []
    rec = library_parameters(spec)
    rec.pop("version", None)
    legacy = _legacy_fields(params, rec)
    return rec, legacy + [f"{m} (not recorded: today's default)" for m in missing]


def _legacy_fields(recorded, effective, where: str = "") -> list:
    """Dotted names present in ``effective`` but absent from ``recorded`` (read as legacy values)."""
    out = []
    if isinstance(recorded, dict) and isinstance(effective, dict):
        for k, v in effective.items():
            sub = f"{where}.{k}" if where else k
            if k not in recorded and k != "version":
                out.append(f"{sub} = {v!r}" + (f" ({LEGACY_NOTES[sub]})" if sub in LEGACY_NOTES else ""))
            else:
                out += _legacy_fields(recorded.get(k), v, sub)
    return out


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Elementwise |a - b| / max(|a|, |b|) (0 where equal, NaN == NaN; inf where one side is NaN)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(a - b) / np.maximum(np.abs(a), np.abs(b))
    rel = np.where(np.isnan(rel), np.inf, rel)
    return np.where(same, 0.0, rel)


def _frames(a: str, b: str, name: str, drop=()):
    fa, fb = (pd.read_csv(os.path.join(d, name), float_precision="round_trip") for d in (a, b))
    return tuple(f.drop(columns=[c for c in drop if c in f.columns]) for f in (fa, fb))


def _keys_differ(fa: pd.DataFrame, fb: pd.DataFrame, keys, what: str) -> Optional[str]:
    """The first row whose key columns differ (None: the same rows, in order)."""
    if list(fa.columns) != list(fb.columns):
        return f"{what} columns differ"
    if len(fa) != len(fb):
        return f"{what} differ in number ({len(fa)} vs {len(fb)})"
    ka, kb = fa[[k for k in keys if k in fa.columns]], fb[[k for k in keys if k in fb.columns]]
    eq = (ka.astype(str).to_numpy() == kb.astype(str).to_numpy()).all(axis=1)
    if eq.all():
        return None
    k = int(np.argmin(eq))
    cols = [c for c in ka.columns if str(ka[c].iloc[k]) != str(kb[c].iloc[k])]
    return (f"{what} {k + 1} differs in what happened ("
            + ", ".join(f"{c}: {ka[c].iloc[k]} vs {kb[c].iloc[k]}" for c in cols) + ")")


def _numeric_rel(fa: pd.DataFrame, fb: pd.DataFrame, keys) -> tuple:
    """(per-row largest relative difference, the column of each) over the columns not in ``keys``."""
    cols = [c for c in fa.columns if c not in keys]
    if not cols or not len(fa):
        return np.zeros(len(fa)), cols
    rel = _relative(fa[cols].to_numpy(dtype=float), fb[cols].to_numpy(dtype=float))
    return rel, cols


def _kernels(side: dict) -> dict:
    env = side.get("numeric_environment")
    if isinstance(env, dict):
        return env
    return {"blas_core": side["blas_core"]} if side.get("blas_core") else {}


def _files(d: str) -> list:
    return sorted(f for f in os.listdir(d) if f.startswith("agg_n") and f.endswith(".csv"))


def classify_libraries(a: str, b: str) -> LibraryComparison:
    """Compare the libraries in folders ``a`` and ``b`` (each with summary.csv + .json, events.csv and
    its aggregate files): identical, round-off divergence of the same process, or different (module doc)."""
    differences, numeric = [], []
    sa, sb = (read_sidecar(os.path.join(d, "summary.csv")) or {} for d in (a, b))
    (pa, la), (pb, lb) = _effective_parameters(sa, a), _effective_parameters(sb, b)
    if pa != pb:
        from ..campaign.journal import first_difference
        differences.append(f"parameters differ ({first_difference(pa, pb)})")
    fa, fb = _files(a), _files(b)
    if fa != fb:
        only_a, only_b = sorted(set(fa) - set(fb)), sorted(set(fb) - set(fa))
        differences.append(f"aggregate files differ: {len(only_a)} only in {a} {only_a[:3]}, "
                           f"{len(only_b)} only in {b} {only_b[:3]}")
    ea, eb = _frames(a, b, "events.csv", WALL_COLUMNS)
    ev_diff = _keys_differ(ea, eb, EVENT_KEYS, "event")
    rel_events = np.zeros(0)
    largest = ()
    redrawn = 0
    if ev_diff is None:
        partners = (ea[list(PARTNER_KEYS)].astype(str).to_numpy() == eb[list(PARTNER_KEYS)].astype(str).to_numpy()).all(1)
        merge = (ea["new_id"].to_numpy() != -1)
        if (merge & ~partners).any():
            ev_diff = _keys_differ(ea[merge], eb[merge], PARTNER_KEYS, "merge")
        redrawn = int((~partners).sum())
    if ev_diff is None:
        rel, cols = _numeric_rel(ea, eb, EVENT_KEYS + PARTNER_KEYS)
        if rel.size:
            rel[~partners] = 0.0                      # another pair: its numbers are not comparable
            rel_events = rel.max(axis=1)
            if rel_events.max() > 0:
                k, c = np.unravel_index(np.argmax(rel), rel.shape)
                largest = (float(rel[k, c]), f"events.csv {cols[c]}, event {k + 1}")
                numeric.append("events.csv numbers differ")
        if redrawn:
            numeric.append(f"{redrawn} missed encounters drew another pair (events "
                           f"{', '.join(str(k + 1) for k in np.nonzero(~partners)[0][:5])}"
                           f"{', ...' if redrawn > 5 else ''})")
    else:
        differences.append(ev_diff)
        n = min(len(ea), len(eb))
        if list(ea.columns) == list(eb.columns) and n:
            rel, _ = _numeric_rel(ea.iloc[:n], eb.iloc[:n], EVENT_KEYS + PARTNER_KEYS)
            rel_events = rel.max(axis=1) if rel.size else rel_events
    ma, mb = _frames(a, b, "summary.csv")
    sum_diff = _keys_differ(ma, mb, SUMMARY_KEYS, "aggregate (summary.csv row)")
    if sum_diff is not None:
        differences.append(sum_diff)
    else:
        rel, cols = _numeric_rel(ma, mb, SUMMARY_KEYS)
        if rel.size and rel.max() > 0:
            numeric.append("summary.csv numbers differ (largest relative: " + ", ".join(
                f"{c} {m:.2g}" for c, m in zip(cols, rel.max(axis=0))) + ")")
            k, c = np.unravel_index(np.argmax(rel), rel.shape)
            if not largest or rel[k, c] > largest[0]:
                largest = (float(rel[k, c]), f"summary.csv {cols[c]} of {ma['file'].iloc[k]}")
    shapes = 0
    for name in sorted(set(fa) & set(fb)):
        with open(os.path.join(a, name), "rb") as ha, open(os.path.join(b, name), "rb") as hb:
            if ha.read() == hb.read():
                continue
        ca, cb = (load_aggregate(os.path.join(d, name)).centres for d in (a, b))
        if ca.shape != cb.shape:
            differences.append(f"{name}: {len(ca)} vs {len(cb)} spheres")
            continue
        shapes += 1
    if shapes:
        numeric.append(f"{shapes} of {len(set(fa) & set(fb))} aggregate files differ in their numbers")
    first = int(np.argmax(rel_events > 0)) + 1 if rel_events.size and rel_events.max() > 0 else None
    thresholds = tuple((t, (int(np.argmax(rel_events > t)) + 1 if rel_events.size and rel_events.max() > t
                            else None)) for t in ROUNDOFF_THRESHOLDS)
    verdict = "different" if differences else ("roundoff" if numeric else "identical")
    legacy = tuple(sorted(set(la) | set(lb)))
    return LibraryComparison(verdict, tuple(differences), tuple(numeric), (len(ea), len(eb)), first, thresholds,
                             largest, (_kernels(sa), _kernels(sb)), legacy)


def compare_libraries(a: str, b: str) -> list:
    """Every difference between the libraries ``a`` and ``b`` (empty: identical), what happened and
    numbers alike (:func:`classify_libraries` tells round-off from a different history)."""
    c = classify_libraries(a, b)
    return list(c.differences) + list(c.numeric)
