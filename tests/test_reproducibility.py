"""Reproducible libraries: the kernel families (engines/blas.py, tools/numeric_env.py) and the three-way
comparison of engines.studies.library_compare (identical / round-off divergence / different)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from engines.blas import PORTABLE, SKYLAKEX, cpu_flags, environment_for, family_of, numeric_stamps
from engines.studies.library_compare import classify_libraries

from paths import ENV, PY, ROOT

AMD = frozenset("fpu sse sse2 ssse3 sse4_1 sse4_2 avx avx2 fma bmi2".split())
SKX = AMD | frozenset("avx512f avx512cd avx512bw avx512dq avx512vl".split())
ICL = SKX | frozenset("avx512_vnni avx512ifma avx512vbmi avx512_vbmi2 avx512_bitalg avx512_vpopcntdq".split())
OLD = frozenset("fpu sse sse2 sse3".split())
TOOL = os.path.join(ROOT, "tools", "numeric_env.py")


def test_portable_family_on_every_avx2_cpu():
    assert environment_for(PORTABLE, AMD, environ={}) == {"OPENBLAS_CORETYPE": "Haswell"}
    assert environment_for(PORTABLE, SKX, environ={}) == {"OPENBLAS_CORETYPE": "Haswell",
                                                          "NPY_DISABLE_CPU_FEATURES": "AVX512F,AVX512CD,AVX512_SKX"}
    assert environment_for(PORTABLE, ICL, environ={})["NPY_DISABLE_CPU_FEATURES"].split(",") == [
        "AVX512F", "AVX512CD", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL", "AVX512_ICL"]
    assert environment_for(SKYLAKEX, SKX, environ={}) == {"OPENBLAS_CORETYPE": "SkylakeX"}
    # the user's own choice wins
    assert environment_for(PORTABLE, SKX, environ={"OPENBLAS_CORETYPE": "Zen"}) == {
        "NPY_DISABLE_CPU_FEATURES": "AVX512F,AVX512CD,AVX512_SKX"}


@pytest.mark.parametrize("family,flags,lacks", [(PORTABLE, OLD, "avx2"), (SKYLAKEX, AMD, "avx512f")])
def test_a_family_the_cpu_cannot_run_is_refused(family, flags, lacks):
    with pytest.raises(ValueError, match=lacks):
        environment_for(family, flags, environ={})
    with pytest.raises(ValueError, match="unknown kernel family"):
        environment_for("zen-fast", AMD, environ={})


def test_family_of_and_cpu_flags():
    assert family_of("Haswell", False) == PORTABLE and family_of("SkylakeX", True) == SKYLAKEX
    assert family_of("Zen", False) is None and family_of("Haswell", True) is None
    assert cpu_flags("processor : 0\nflags\t\t: fpu avx2 fma\nbugs : x\n") == {"fpu", "avx2", "fma"}


def _tool(*args, cpu, env_extra=None):
    env = {k: v for k, v in ENV.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    env.update(env_extra or {})
    return subprocess.run([PY, TOOL, "--cpuinfo", str(cpu), *args], env=env, capture_output=True, text=True,
                          timeout=60).stdout.split()


def test_numeric_env_tool_asks_for_the_recorded_family_where_it_runs(tmp_path):
    cpus = {}
    for name, flags in (("amd", AMD), ("skx", SKX), ("old", OLD)):
        cpus[name] = tmp_path / name
        cpus[name].write_text("processor\t: 0\nflags\t\t: " + " ".join(sorted(flags)) + "\n")
    rec = tmp_path / "summary.csv.json"
    rec.write_text(json.dumps({"numeric_environment": {"family": SKYLAKEX}}))
    assert _tool(cpu=cpus["amd"]) == ["OPENBLAS_CORETYPE=Haswell"]
    assert _tool(cpu=cpus["skx"]) == ["OPENBLAS_CORETYPE=Haswell", "NPY_DISABLE_CPU_FEATURES=AVX512F,AVX512CD,AVX512_SKX"]
    assert _tool("--record", str(rec), cpu=cpus["skx"]) == ["OPENBLAS_CORETYPE=SkylakeX"]
    assert _tool("--record", str(rec), cpu=cpus["amd"]) == ["OPENBLAS_CORETYPE=Haswell"]    # cannot run SkylakeX
    assert _tool("--record", str(rec), cpu=cpus["old"]) == []                               # OpenBLAS's own pick
    assert _tool(cpu=cpus["amd"], env_extra={"OPENBLAS_CORETYPE": "Prescott"}) == []
    assert _tool("--record", str(tmp_path / "missing.json"), cpu=cpus["amd"]) == ["OPENBLAS_CORETYPE=Haswell"]
    # the committed libraries record the family they were made with
    for lib in ("aggregates", "aggregates_large"):
        with open(os.path.join(ROOT, "data", lib, "summary.csv.json")) as fh:
            assert json.load(fh)["numeric_environment"]["family"] == SKYLAKEX


def test_the_portable_environment_is_what_a_child_runs():
    """The variables the Makefile passes select the kernels in a child, and numpy accepts them
    silently (it warns on a target the CPU lacks)."""
    flags = cpu_flags(open("/proc/cpuinfo").read()) if os.path.exists("/proc/cpuinfo") else frozenset()
    if not {"avx2", "fma"} <= flags:
        pytest.skip("this CPU has no AVX2 + FMA: OpenBLAS picks its own kernels")
    env = {k: v for k, v in ENV.items() if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}
    env.update(environment_for(PORTABLE, flags, environ={}))
    r = subprocess.run([PY, "-c", "import json; from engines.blas import numeric_stamps; "
                                  "print(json.dumps(numeric_stamps()))"], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    stamps = json.loads(r.stdout)
    if stamps["blas_core"] is None:
        pytest.skip("numpy's BLAS is not OpenBLAS")
    assert stamps == {"blas_core": "Haswell", "numpy_avx512": [], "family": PORTABLE}
    assert set(numeric_stamps()) == {"blas_core", "numpy_avx512", "family"}


# --------------------------------------------------------------------------- the three-way comparison
@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A small instant-realisation library (no yade; seconds)."""
    out = str(tmp_path_factory.mktemp("lib") / "a")
    r = subprocess.run([PY, os.path.join(ROOT, "yade_scripts", "generate_aggregates.py"), "--out", out,
                        "--realisation", "instant", "--n-particles", "60", "--max-size", "8", "--seed", "5",
                        "--figures", "false", "--quiet"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    with open(os.path.join(out, "summary.csv.json")) as fh:
        assert json.load(fh)["numeric_environment"] == numeric_stamps()
    return out


def _copy(src, tmp_path, name="b"):
    dst = str(tmp_path / name)
    shutil.copytree(src, dst)
    return dst


def _edit(folder, name, fn):
    path = os.path.join(folder, name)
    df = pd.read_csv(path, float_precision="round_trip")
    fn(df)
    df.to_csv(path, index=False, float_format="%.17g")


def test_identical_copy(library, tmp_path):
    c = classify_libraries(_copy(library, tmp_path), library)
    assert c.verdict == "identical" and c.exit_status == 0 and c.text() == "identical"


def test_roundoff_divergence_is_the_same_process(library, tmp_path):
    a, b = _copy(library, tmp_path, "a"), _copy(library, tmp_path)
    miss = len(pd.read_csv(os.path.join(b, "events.csv"))) - 1       # instant: every event merges; make the last a miss
    for folder in (a, b):
        _edit(folder, "events.csv", lambda df: df.__setitem__("new_id", np.where(df.index == miss, -1, df["new_id"])))

    def perturb(df):
        df.loc[3:, "time_s"] *= 1 + 1e-10 * np.arange(1, len(df) - 2)   # grows along the history
        df.loc[miss, "j"] = df["j"].max() + 1000                       # a miss drew another pair

    _edit(b, "events.csv", perturb)
    _edit(b, "summary.csv", lambda df: df.__setitem__("sa", df["sa"] * (1 + 1e-7)))
    name = sorted(f for f in os.listdir(b) if f.startswith("agg_n"))[-1]
    with open(os.path.join(b, name)) as fh:
        lines = fh.read().splitlines()
    values = [float(v) for v in lines[-1].split(",")]
    k = int(np.argmax(np.abs(values[:3])))                             # a nonzero coordinate
    values[k] *= 1 + 1e-12
    lines[-1] = ",".join(repr(v) for v in values)
    with open(os.path.join(b, name), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    c = classify_libraries(b, a)
    assert c.verdict == "roundoff" and c.exit_status == 0, c.text()
    assert c.first_numeric_event == 4
    assert dict(c.thresholds)[1e-12] == 4 and dict(c.thresholds)[1e-2] is None
    text = c.text()
    assert text.startswith("same process, round-off divergence") and "drew another pair" in text
    assert "1 of" in " ".join(c.numeric) and "sa 1e-07" in text


@pytest.mark.parametrize("what", ["outcome", "merge partner", "size", "parameter", "file"])
def test_a_different_history_is_different(library, tmp_path, what):
    b = _copy(library, tmp_path)
    merges = np.nonzero(pd.read_csv(os.path.join(b, "events.csv"))["new_id"].to_numpy() != -1)[0]
    if what == "outcome":
        _edit(b, "events.csv", lambda df: df.__setitem__("new_id", np.where(df.index == merges[0], -1, df["new_id"])))
    elif what == "merge partner":
        _edit(b, "events.csv", lambda df: df.__setitem__("i", np.where(df.index == merges[-1], 10 ** 6, df["i"])))
    elif what == "size":
        _edit(b, "summary.csv", lambda df: df.__setitem__("n", df["n"] + (df.index == 0)))
    elif what == "parameter":
        side = os.path.join(b, "summary.csv.json")
        rec = json.load(open(side))
        rec["parameters"]["seed"] = 99
        open(side, "w").write(json.dumps(rec))
    else:
        os.unlink(os.path.join(b, sorted(f for f in os.listdir(b) if f.startswith("agg_n"))[0]))
    c = classify_libraries(b, library)
    assert c.verdict == "different" and c.exit_status == 1, c.text()
    assert c.text().startswith("differs: ")


def test_a_legacy_field_is_read_as_then_not_a_difference(library, tmp_path):
    """A record without a field a later version added (dem.stop.scan_samples: 4 before, 8 now) is read
    with the old value on both sides, and named; the code version is not a parameter."""
    b = _copy(library, tmp_path)
    side = os.path.join(b, "summary.csv.json")
    rec = json.load(open(side))
    rec["parameters"]["version"] = "0.0.1"
    rec["parameters"]["run_config"]["hydro"].pop("backend")
    open(side, "w").write(json.dumps(rec))
    c = classify_libraries(library, b)
    assert c.verdict == "different" and "backend" in c.text()       # 'auto' here, legacy 'numpy' there
    rec2 = json.load(open(os.path.join(library, "summary.csv.json")))
    rec2["parameters"]["run_config"]["hydro"]["backend"] = "numpy"
    c3 = _copy(library, tmp_path, "c")
    open(os.path.join(c3, "summary.csv.json"), "w").write(json.dumps(rec2))
    c = classify_libraries(c3, b)
    assert c.verdict == "identical", c.text()
    assert any(f.startswith("run_config.hydro.backend = 'numpy'") for f in c.legacy)
    assert "legacy fields read as then" in c.text()


# --------------------------------------------------------------------------- off this machine's kernels
PREFIX = """
import json, sys
from engines.studies.aggregate_library import generate_library, spec_from_record
rec = json.load(open(sys.argv[1]))
spec, _ = spec_from_record(rec, sys.argv[2], max_events=int(sys.argv[3]), quiet=True, jobs=1)
generate_library(spec)
"""


def _prefix(folder, out, k, coretype):
    env = dict(ENV, OPENBLAS_CORETYPE=coretype)
    env.pop("NPY_DISABLE_CPU_FEATURES", None)
    r = subprocess.run([PY, "-c", PREFIX, os.path.join(folder, "summary.csv.json"), out, str(k)], env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    with open(os.path.join(out, "summary.csv.json")) as fh:
        return json.load(fh)["numeric_environment"]


def test_committed_prefix_under_two_kernel_families(tmp_path):
    """The first 12 events of data/aggregates regenerated under two OpenBLAS kernel families, neither
    of them the library's (SkylakeX): Haswell (the portable family) and Prescott (generic SSE3).  Each
    repeats the committed events' outcomes and partners and its numbers to 1e-8; the two compare as
    the same process (identical or round-off divergence), never as different histories."""
    pytest.importorskip("engines.yade.runs", reason="the yade package is installed by `make setup`")
    folder, k = os.path.join(ROOT, "data", "aggregates"), 12
    committed = pd.read_csv(os.path.join(folder, "events.csv"), float_precision="round_trip").drop(
        columns="wall_s").iloc[:k]
    outs = {}
    for core in ("Haswell", "Prescott"):
        outs[core] = str(tmp_path / core)
        stamps = _prefix(folder, outs[core], k, core)
        assert stamps["blas_core"] in (core, None)
        ours = pd.read_csv(os.path.join(outs[core], "events.csv"), float_precision="round_trip").drop(columns="wall_s")
        pd.testing.assert_frame_equal(ours, committed, check_exact=False, rtol=1e-8, atol=1e-20)
    c = classify_libraries(outs["Haswell"], outs["Prescott"])
    assert c.verdict in ("identical", "roundoff"), c.text()
    print(f"Haswell vs Prescott, first {k} events: {c.text()}")
