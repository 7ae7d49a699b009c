"""The aggregate library's generation machinery (the paper's sec 2.2): journal, resume after a kill,
refusal of other parameters, speculative parallel realisation, progress, the parameter record.

Fakes without physics (tests/fakes.FlakySticking: misses drawn from the event's stream) and the
instant realisation; the DEM check of the committed library (a prefix of its events) needs yade.
"""
import json
import os
import signal
import subprocess
import time

import numpy as np
import pandas as pd
import pytest

from engines.aggregates import load_aggregate
from engines.aggregates.growth import grow_aggregates
from engines.aggregates.montecarlo import MonteCarloParams, instant_sticking
from engines.campaign import ExecutorPool
from engines.campaign.journal import first_difference
from engines.config import RunConfig, dataclass_from_record, dataclass_record
from engines.dynamics import StepControl
from engines.studies.aggregate_library import (JOURNAL_NAME, LibrarySpec, generate_library,
                                               library_parameters, spec_from_record)
from engines.studies.library_compare import compare_libraries
from fakes import FlakySticking

from paths import ENV, PY, ROOT
SCRIPT = os.path.join(ROOT, "yade_scripts", "generate_aggregates.py")
COMMITTED = os.path.join(ROOT, "data", "aggregates")


GEN_SCRIPT = "yade_scripts/generate_aggregates.py"
_INSTANT = ["--out", "{tmp}/lib", "--realisation", "instant", "--n-particles", "10", "--max-size", "3"]
BAD_INPUTS = [
    ("generate_aggregates.py --jobs 0", [GEN_SCRIPT, *_INSTANT, "--jobs", "0"], "jobs must be an integer >= 1"),
    ("generate_aggregates.py --from-record with a library option", [GEN_SCRIPT, "--out", "{tmp}/lib", "--from-record",
     "{tmp}/summary.csv.json", "--seed", "3"], "do not also set --seed"),
    ("generate_aggregates.py --from-record of a missing sidecar", [GEN_SCRIPT, "--out", "{tmp}/lib", "--from-record",
     "{tmp}/summary.csv.json"], "cannot read it"),
    ("generate_aggregates.py --compare with no library there", [GEN_SCRIPT, *_INSTANT, "--compare", "{tmp}"],
     "no library there"),
]


def history(g):
    """Everything of a growth that the library is made of (exact)."""
    return (g.events.to_csv(index=False), [(f.id, f.parents, f.round, f.aggregate.centres.tobytes()) for f in g.formed],
            g.stop_reason, g.final_ids)


# ---------------------------------------------------------------------------
# speculation: JOBS=1 and JOBS=2 give the same history
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("jobs", [2, 3])
def test_speculative_parallel_equals_serial(jobs):
    p = MonteCarloParams(n_particles=40, max_size=8)
    fake = FlakySticking(miss=0.7, sleep_s=0.002)
    serial = grow_aggregates(p, fake, seed=11)
    done = []
    with ExecutorPool("local", jobs) as pool:
        par = grow_aggregates(p, fake, seed=11, executor=pool.get(jobs)[0], jobs=jobs,
                              on_result=lambda k, r: done.append(k))
    assert serial.n_misses > 20 and serial.n_merges > 10 and serial.rounds >= 1
    assert history(par) == history(serial)
    # speculation ran: realisations were started ahead, and those a merge invalidated were discarded
    assert len(set(done)) == len(done) > serial.n_events


def test_memo_replays_exactly_and_realises_nothing():
    p = MonteCarloParams(n_particles=30, max_size=6)
    memo = {}
    first = grow_aggregates(p, FlakySticking(0.6), seed=4, on_result=memo.__setitem__)

    def never(ai, aj, rng):
        raise AssertionError("a journalled event was realised again")
    again = grow_aggregates(p, never, seed=4, memo=json.loads(json.dumps(memo)))   # through JSON, as the journal
    assert history(again) == history(first)


def test_different_seeds_differ():
    p = MonteCarloParams(n_particles=30, max_size=6)
    assert history(grow_aggregates(p, instant_sticking, seed=1)) != history(grow_aggregates(p, instant_sticking, seed=2))


# ---------------------------------------------------------------------------
# journal: kill (SIGKILL, SIGTERM, SIGINT), resume, identical library; other parameters refused
# ---------------------------------------------------------------------------

GEN = """
import sys
from engines.aggregates.montecarlo import MonteCarloParams
from engines.campaign import Terminated, terminate_as_interrupt
from engines.studies.aggregate_library import LibrarySpec, generate_library
from fakes import FlakySticking
out, jobs, sleep = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
spec = LibrarySpec(out=out, seed=3, realisation="instant", monte_carlo=MonteCarloParams(n_particles=40, max_size=8),
                   jobs=jobs, quiet=True)
try:
    with terminate_as_interrupt():
        generate_library(spec, realise=FlakySticking(0.6, sleep))
except Terminated as exc:
    sys.exit(128 + exc.signum)
except KeyboardInterrupt:
    sys.exit(130)
"""


def generate(out, jobs, sleep=0.0, **kw):
    return subprocess.Popen([PY, "-c", GEN, out, str(jobs), str(sleep)], env=ENV, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def journal_lines(out):
    try:
        with open(os.path.join(out, JOURNAL_NAME), "rb") as fh:
            return fh.read().count(b"\n")
    except OSError:
        return 0


def library_files(folder):
    out = {}
    for f in sorted(os.listdir(folder)):
        if f.startswith("agg_") or f in ("summary.csv", "events.csv"):
            with open(os.path.join(folder, f), "rb") as fh:
                out[f] = fh.read()
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("ref") / "lib")
    p = generate(out, 1)
    assert p.wait(timeout=120) == 0, p.stderr.read()
    return out


@pytest.mark.parametrize("sig,jobs", [(signal.SIGKILL, 2), (signal.SIGTERM, 2), (signal.SIGINT, 1)])
def test_killed_generation_resumes_to_the_same_library(tmp_path, reference, sig, jobs):
    out = str(tmp_path / "lib")
    p = generate(out, jobs, sleep=0.05, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t_end = time.monotonic() + 60
    while journal_lines(out) < 15 and time.monotonic() < t_end and p.poll() is None:
        time.sleep(0.02)
    assert p.poll() is None, "the generation ended before it was killed"
    p.send_signal(sig)
    rc = p.wait(timeout=30)
    assert rc == {signal.SIGKILL: -9, signal.SIGTERM: 143, signal.SIGINT: 130}[sig], p.stderr.read()
    killed_at = journal_lines(out) - 1
    assert 14 <= killed_at and not os.path.exists(os.path.join(out, "summary.csv"))
    with open(os.path.join(out, "summary.csv.json")) as fh:   # the sidecar says it is not finished
        assert json.load(fh)["status"] == "running"
    p = generate(out, jobs, sleep=0.05)              # the same command: resumes
    assert p.wait(timeout=120) == 0, p.stderr.read()
    assert library_files(out) == library_files(reference)
    assert compare_libraries(out, reference) == []
    with open(os.path.join(out, "summary.csv.json")) as fh:
        side = json.load(fh)
    assert side["statistics"]["n_events"] > killed_at and side["status"] == "complete"


def test_other_parameters_refused_naming_the_parameter(tmp_path):
    out = str(tmp_path / "lib")

    def run(n0, *extra):
        return subprocess.run([PY, SCRIPT, "--out", out, "--realisation", "instant", "--n-particles", str(n0),
                               "--max-size", "6", "--figures", "false", "--quiet", *extra],
                              env=ENV, capture_output=True, text=True, timeout=120)
    assert run(30).returncode == 0
    r = run(31)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "monte_carlo.n_particles: 30 -> 31" in r.stderr, r.stderr
    r = run(31, "--restart")
    assert r.returncode == 0, r.stderr
    assert os.path.exists(os.path.join(out, JOURNAL_NAME + ".old"))


def test_first_difference():
    a = {"x": 1, "c": {"t": 1e-4, "s": "rk5"}}
    assert first_difference(a, a) is None
    assert first_difference(a, {"x": 1, "c": {"t": 1e-5, "s": "rk5"}}) == "c.t: 0.0001 -> 1e-05"
    assert first_difference(a, {"x": 1, "c": {"t": 1e-4, "s": "rk5", "new": 0}}) == "c.new: (not recorded) -> 0"


# ---------------------------------------------------------------------------
# progress, record, regeneration
# ---------------------------------------------------------------------------

def test_progress_lines(tmp_path):
    r = subprocess.run([PY, SCRIPT, "--out", str(tmp_path / "lib"), "--realisation", "instant", "--n-particles", "30",
                        "--max-size", "6", "--figures", "false"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("[library] event")]
    assert len(lines) >= 5
    for word in ("events", "merges", "largest", "missing", "elapsed", "ETA"):
        assert word in lines[-1]
    assert "missing none" in lines[-1]


def test_record_pins_every_parameter():
    cfg = RunConfig(control=StepControl(tol=3e-5))
    spec = LibrarySpec(out="x", seed=9, config=cfg, monte_carlo=MonteCarloParams(n_particles=50, max_size=7))
    assert spec.config.control.scheme == "rk5"               # "auto" pinned to what it means for rigid bodies
    rec = json.loads(json.dumps({"parameters": library_parameters(spec)}))
    again, missing = spec_from_record(rec, "y", jobs=2)
    assert missing == [] and again.config == spec.config and again.monte_carlo == spec.monte_carlo
    assert again.dem == spec.dem and again.seed == 9 and again.jobs == 2
    assert again.config.control.tol == 3e-5 and again.config.hydro == spec.config.hydro
    # a parameter added after the record was written is named, never silently defaulted
    del rec["parameters"]["run_config"]["hydro"]["rigid_min_gap"]
    _, missing = spec_from_record(rec, "y")
    assert missing == ["run_config.hydro.rigid_min_gap"]
    rec["parameters"]["run_config"]["control"]["gone"] = 1
    with pytest.raises(ValueError, match="run_config.control.gone"):
        spec_from_record(rec, "y")
    with pytest.raises(ValueError, match="format"):
        spec_from_record({"parameters": {"format": 1}}, "y")
    obj, miss = dataclass_from_record(RunConfig, dataclass_record(cfg))
    assert obj == cfg and miss == []


def test_a_record_without_scan_samples_was_made_with_four():
    """StopCriteria.scan_samples came after the first libraries (default 8 now, 4 before): a record
    without it regenerates with 4 (LEGACY_STOP), one with it keeps its value."""
    spec = LibrarySpec(out="x", seed=9, monte_carlo=MonteCarloParams(n_particles=50, max_size=7))
    rec = json.loads(json.dumps({"parameters": library_parameters(spec)}))
    assert spec_from_record(rec, "y")[0].dem.stop.scan_samples == 8
    del rec["parameters"]["dem"]["stop"]["scan_samples"]
    again, missing = spec_from_record(rec, "y")
    assert again.dem.stop.scan_samples == 4 and "dem.stop.scan_samples" not in missing


def test_regenerate_from_record_identical(tmp_path):
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    base = [PY, SCRIPT, "--figures", "false", "--quiet"]
    r = subprocess.run(base + ["--out", a, "--realisation", "instant", "--n-particles", "40", "--max-size", "8",
                               "--seed", "2", "--step-tol", "2e-4"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(base + ["--out", b, "--from-record", os.path.join(a, "summary.csv.json"), "--compare", a,
                               "--jobs", "2"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip().endswith("identical"), r.stdout + r.stderr
    with open(os.path.join(b, "summary.csv.json")) as fh:
        assert json.load(fh)["parameters"]["run_config"]["control"]["tol"] == 2e-4
    r = subprocess.run(base + ["--out", b, "--from-record", os.path.join(a, "summary.csv.json"), "--seed", "3"],
                       env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--seed" in r.stderr
    # a record made by another code version: the same library (the version is not a parameter) ...
    side = os.path.join(a, "summary.csv.json")
    rec = json.load(open(side))
    rec["parameters"]["version"] = "0.0.1"
    open(side, "w").write(json.dumps(rec))
    assert compare_libraries(b, a) == []
    rec["parameters"]["seed"] = 99                       # ... but any other parameter differs
    open(side, "w").write(json.dumps(rec))
    assert any("parameters differ" in d and "seed" in d for d in compare_libraries(b, a))
    os.unlink(os.path.join(a, "agg_n002_id000040.csv"))
    assert any("aggregate files differ" in d for d in compare_libraries(b, a))


#: the OpenBLAS kernels data/aggregates was generated with (found by regenerating its first events
#: with OPENBLAS_CORETYPE = Prescott, Haswell, SkylakeX: only SkylakeX repeats it bit for bit)
LIBRARY_BLAS_CORE = "SkylakeX"


@pytest.mark.parametrize("folder,k", [(COMMITTED, 16), (os.path.join(ROOT, "data", "aggregates_large"), 12)],
                         ids=["aggregates", "aggregates_large"])
def test_committed_library_prefix_regenerates(tmp_path, folder, k):
    """The first k events of each committed library (data/aggregates: the first merge is event 11;
    the supplementary data/aggregates_large: 5 merges in its first 12) regenerate identically from
    its record (DEM: needs yade).

    Bit for bit only with the BLAS kernels the library was made with (OpenBLAS SkylakeX: make
    aggregates asks for them on AVX-512 machines; engines/blas.py, docs/reproducibility.md); with other
    kernels the round-off of the dense solves differs (~1e-11 relative in strain_end on Prescott and
    Haswell kernels), so there the same outcomes and aggregates are asserted to 1e-8 (and under two
    named kernel families: tests/test_reproducibility.py)."""
    pytest.importorskip("engines.yade.runs", reason="the yade package is installed by `make setup`")
    if not os.path.exists(os.path.join(folder, "summary.csv.json")):
        pytest.skip(f"no committed library at {folder}")
    from engines.blas import openblas_core
    exact = openblas_core() == LIBRARY_BLAS_CORE
    with open(os.path.join(folder, "summary.csv.json")) as fh:
        record = json.load(fh)
    spec, missing = spec_from_record(record, str(tmp_path / "lib"), max_events=k, quiet=True)
    print(f"parameters not in the record (defaults used): {missing}")
    res = generate_library(spec)
    ours = pd.read_csv(os.path.join(spec.out, "events.csv")).drop(columns="wall_s")
    theirs = pd.read_csv(os.path.join(folder, "events.csv")).drop(columns="wall_s").iloc[:k]
    if exact:
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    else:
        print(f"BLAS kernels {openblas_core()!r}, not {LIBRARY_BLAS_CORE!r}: compared to 1e-8, not bit for bit")
        pd.testing.assert_frame_equal(ours, theirs, check_exact=False, rtol=1e-8, atol=1e-20)
    assert len(res.summary) >= 1
    for name in res.summary["file"]:       # the aggregates formed in those events (exactly, with its kernels)
        a = load_aggregate(os.path.join(spec.out, name)).centres
        b = load_aggregate(os.path.join(folder, name)).centres
        assert np.array_equal(a, b) if exact else np.allclose(a, b, rtol=0, atol=1e-8 * np.abs(b).max())
    assert np.isfinite(res.wall_s)
