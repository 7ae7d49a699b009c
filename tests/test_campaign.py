"""Tests of engines.campaign (resume, determinism, errors, executors), engines.studies.collision_map and
yade_scripts/collision_map.py."""
import csv
import hashlib
import json
import os
import shutil
import signal
import subprocess
import textwrap
import time

import numpy as np
import pytest

from engines.campaign import (CampaignError, CampaignOptions, Journal, Progress, journal_path, read_journal,
                              run_tasks, task_rng)
from engines.outputs import write_sidecar
from engines.studies import collision_map as cm
from engines.studies.collision_map import encounter_grid
from fakes import FAKE_COLUMNS, FakeJob, fake_error_row, fake_tasks

from paths import ENV, PY, ROOT
META = {"what": "fake", "seed": 1}

# a fake campaign in a subprocess: argv = out n reps executor jobs [json FakeJob kwargs]
FAKE_SCRIPT = textwrap.dedent("""
    import json, sys
    from engines.campaign import *
    from fakes import *
    if __name__ == "__main__":
        out, n, reps, ex, jobs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
        kw = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
        for k in ("fail_keys", "crash_keys"):
            kw[k] = tuple(kw.get(k, ()))
        r = run_tasks(fake_tasks(n, reps), FakeJob(seed=1, **kw), out, FAKE_COLUMNS, {"what": "fake", "seed": 1},
                         fake_error_row, CampaignOptions(executor=ex, jobs=jobs, quiet=True))
        print("RESULT", r.total, r.skipped, r.ran, r.errors, r.complete)
""")


@pytest.fixture
def fake_script(tmp_path):
    p = tmp_path / "fake_campaign.py"
    p.write_text(FAKE_SCRIPT)
    return str(p)


def run_fake(script, out, n, reps, ex="serial", jobs=1, timeout=60, **kw):
    cmd = [PY, script, str(out), str(n), str(reps), ex, str(jobs), json.dumps(kw)]
    return subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=timeout)


def read_csv(path, drop=("wall_s",)):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: v for k, v in r.items() if k not in drop} for r in rows]


def lines(path):
    with open(path) as fh:
        return [ln.strip() for ln in fh if ln.strip()]


def journal_keys(path):
    _, entries, _ = read_journal(path)
    return [e["key"] for e in entries]


def opts(**kw):
    kw.setdefault("quiet", True)
    return CampaignOptions(**kw)


# ---------------------------------------------------------------------------- resume

def test_resume_after_hard_exit_reruns_nothing(tmp_path, fake_script):
    out, count = tmp_path / "c.csv", tmp_path / "count.txt"
    all_keys = [t.key for t in fake_tasks(4, 2)]
    r1 = run_fake(fake_script, out, 4, 2, count_file=str(count), exit_after=11)
    assert r1.returncode == 17, r1.stderr            # os._exit mid-campaign: nothing cleaned up
    assert not out.exists()                          # CSV only once complete
    done1 = journal_keys(journal_path(out))
    assert len(done1) == 11 and lines(count) == done1
    r2 = run_fake(fake_script, out, 4, 2, count_file=str(count))
    assert r2.returncode == 0, r2.stderr
    assert "RESULT 32 11 21 0 True" in r2.stdout
    execs = lines(count)
    assert sorted(execs) == sorted(all_keys)         # every task ran exactly once over both runs
    assert [r["key"] for r in read_csv(out)] == sorted(all_keys)
    r3 = run_fake(fake_script, out, 4, 2, count_file=str(count))   # complete: a no-op
    assert "RESULT 32 32 0 0 True" in r3.stdout and len(lines(count)) == 32


def test_resume_after_sigkill_of_local_pool(tmp_path, fake_script):
    out, count = tmp_path / "k.csv", tmp_path / "count.txt"
    cmd = [PY, fake_script, str(out), "5", "2", "local", "2",
           json.dumps({"count_file": str(count), "sleep_s": 0.04})]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    jp = journal_path(out)
    t0 = time.time()
    try:
        while time.time() - t0 < 30:
            if os.path.exists(jp) and len(journal_keys(jp)) >= 8:
                break
            time.sleep(0.02)
    finally:
        os.killpg(p.pid, signal.SIGKILL)             # the campaign and its own workers
        p.wait()
    done1 = set(journal_keys(jp))
    assert 8 <= len(done1) < 50
    n_exec1 = len(lines(count))
    r2 = run_fake(fake_script, out, 5, 2, "local", 2, count_file=str(count))
    assert r2.returncode == 0, r2.stderr
    rerun = set(lines(count)[n_exec1:])
    assert not (rerun & done1)                       # nothing journalled ran again
    assert [r["key"] for r in read_csv(out)] == sorted(t.key for t in fake_tasks(5, 2))


def test_torn_last_line_is_dropped(tmp_path):
    out = tmp_path / "t.csv"
    tasks = fake_tasks(3, 1)
    run_tasks(tasks[:4], FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row, opts(executor="serial"))
    jp = journal_path(out)
    with open(jp, "ab") as fh:
        fh.write(b'{"key": "g0002.0002.000", "digest": "ab", "status": "o')     # killed mid-write
    r = run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row, opts(executor="serial"))
    assert (r.skipped, r.ran, r.complete) == (4, 5, True)
    for ln in open(jp):
        json.loads(ln)                                                       # every line whole again
    assert len(read_csv(out)) == 9


def test_foreign_parameters_refused_then_restart(tmp_path):
    out = tmp_path / "f.csv"
    tasks = fake_tasks(2, 1)
    run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row, opts(executor="serial"))
    with pytest.raises(CampaignError, match="different parameters"):
        run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, {"what": "fake", "seed": 2},
                     fake_error_row, opts(executor="serial"))
    r = run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, {"what": "fake", "seed": 2},
                     fake_error_row, opts(executor="serial", restart=True))
    assert r.ran == 4 and os.path.exists(journal_path(out) + ".old")


class _InterruptAt:
    """Task function: a FakeJob row, KeyboardInterrupt (Ctrl-C) at the given task key."""

    def __init__(self, key, seed=1):
        self.key, self.job = key, FakeJob(seed=seed)

    def __call__(self, task):
        if task.key == self.key:
            raise KeyboardInterrupt
        return self.job(task)


def test_restart_moves_the_old_csv_aside_with_the_journal(tmp_path):
    """A restarted campaign (other parameters) interrupted before it finishes leaves
    no old CSV beside its new journal; the old CSV and its sidecar are kept as .old."""
    out = tmp_path / "r.csv"
    tasks = fake_tasks(2, 1)
    run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row, opts(executor="serial"))
    write_sidecar(str(out), {"status": "complete", "gamma": 10})
    old_csv = out.read_text()
    with pytest.raises(KeyboardInterrupt):
        run_tasks(tasks, _InterruptAt("g0001.0000.000"), out, FAKE_COLUMNS, {"what": "fake", "seed": 2},
                     fake_error_row, opts(executor="serial", restart=True))
    assert not out.exists()
    assert (tmp_path / "r.csv.old").read_text() == old_csv
    assert json.load(open(tmp_path / "r.csv.old.json"))["gamma"] == 10
    assert os.path.exists(journal_path(out) + ".old")
    r = run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, {"what": "fake", "seed": 2}, fake_error_row,
                     opts(executor="serial"))
    assert r.complete and r.skipped == 2 and r.csv_sha256 == hashlib.sha256(out.read_bytes()).hexdigest()


def test_redo_reruns_journalled_tasks_missing_an_output(tmp_path):
    """Outputs asked for after the tasks ran (trajectories) make
    those tasks run again, with the same rows; tasks with the output are not rerun."""
    out, count = tmp_path / "o.csv", tmp_path / "count.txt"
    tasks = fake_tasks(2, 1)
    run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row, opts(executor="serial"))
    before = read_csv(out)
    r = run_tasks(tasks, FakeJob(seed=1, count_file=str(count)), out, FAKE_COLUMNS, META, fake_error_row,
                     opts(executor="serial"), redo=lambda t: t.ix == 1)
    assert (r.skipped, r.ran) == (2, 2) and sorted(lines(count)) == ["g0001.0000.000", "g0001.0001.000"]
    assert read_csv(out) == before


def test_journal_is_locked_while_open(tmp_path):
    jp = str(tmp_path / "x.csv.journal")
    j = Journal(jp, META)
    try:
        with pytest.raises(CampaignError, match="locked"):
            Journal(jp, META)
    finally:
        j.close()
    Journal(jp, META).close()


def test_changed_task_reruns_same_key_with_new_content(tmp_path):
    """A journal entry counts only for the identical task (digest), not just the same key."""
    out = tmp_path / "g.csv"
    fn = FakeJob(seed=1)
    g2 = encounter_grid(2, 1, seed=3)
    g3 = encounter_grid(3, 1, seed=3)                # same keys (0,0,0).., other x0, y0
    enc_row = lambda t: {"key": t.key}                              # noqa: E731
    run_tasks(g2, _KeyRow(), out, ("key",), META, lambda t, m: enc_row(t), opts(executor="serial"))
    r = run_tasks(g3, _KeyRow(), out, ("key",), META, lambda t, m: enc_row(t), opts(executor="serial"))
    assert r.skipped == 0 and r.ran == 9
    del fn


class _KeyRow:
    def __call__(self, task):
        return {"key": task.key}


# ---------------------------------------------------------------------------- determinism

def test_same_seed_same_csv_whatever_the_job_count(tmp_path):
    tasks = fake_tasks(5, 3)
    ref = None
    for ex, jobs in (("serial", 1), ("local", 2), ("local", 3)):
        out = tmp_path / f"d_{ex}{jobs}.csv"
        r = run_tasks(tasks[::-1], FakeJob(seed=7, sleep_s=0.002), out, FAKE_COLUMNS, META, fake_error_row,
                         opts(executor=ex, jobs=jobs))
        assert r.complete
        rows = read_csv(out)
        assert [x["key"] for x in rows] == sorted(t.key for t in tasks)
        ref = ref or rows
        assert rows == ref
    other = run_tasks(tasks, FakeJob(seed=8), tmp_path / "o.csv", FAKE_COLUMNS, META, fake_error_row,
                         opts(executor="serial"))
    assert read_csv(other.out_csv) != ref


def test_orientations_depend_only_on_seed_and_indices():
    a = {t.key: t for t in encounter_grid(3, 4, seed=5, extra_y0=(1.5, 2.0))}
    b = {t.key: t for t in encounter_grid(2, 2, seed=5)}
    for k, t in b.items():                              # other grid size / reps: same draws per (ix, iy, rep)
        assert a[k].quat_i == t.quat_i and a[k].quat_j == t.quat_j
    c = encounter_grid(3, 4, seed=6)
    assert all(a[t.key].quat_i != t.quat_i for t in c)
    q = np.array([t.quat_i for t in a.values()] + [t.quat_j for t in a.values()])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-12)
    assert len({tuple(v) for v in q}) == len(q)         # i and j, every rep: fresh orientations
    t = a["g0002.0001.003"]
    assert (t.x0, t.y0, t.ix, t.iy, t.rep) == (2.5 / 3, 1.5 / 3, 2, 1, 3)
    extra = [t for t in a.values() if t.kind == "extra"]
    assert len(extra) == 8 and all(t.ix == -1 and t.x0 == 0.0 for t in extra)
    assert task_rng(5, 1, 2).random() == task_rng(5, 1, 2).random() != task_rng(5, 2, 1).random()


# ---------------------------------------------------------------------------- errors

def test_failing_and_crashing_tasks_are_recorded(tmp_path):
    out = tmp_path / "e.csv"
    tasks = fake_tasks(4, 1)
    job = FakeJob(seed=1, fail_keys=("g0001.0002.000",), crash_keys=("g0003.0000.000", "g0002.0002.000"))
    r = run_tasks(tasks, job, out, FAKE_COLUMNS, META, fake_error_row, opts(executor="local", jobs=2))
    assert r.complete and r.errors == 3
    rows = {x["key"]: x for x in read_csv(out)}
    assert len(rows) == 16
    bad = {k for k, x in rows.items() if x["outcome"] == "error"}
    assert bad == {"g0001.0002.000", "g0003.0000.000", "g0002.0002.000"}
    assert "fake failure" in r.error_messages["g0001.0002.000"]
    assert "worker process died" in r.error_messages["g0003.0000.000"]
    r2 = run_tasks(tasks, FakeJob(seed=1), out, FAKE_COLUMNS, META, fake_error_row,
                      opts(executor="serial", retry_errors=True))
    assert r2.ran == 3 and r2.errors == 0


def test_progress_is_throttled():
    import io
    s = io.StringIO()
    p = Progress(100, 10, "x", interval_s=3600, stream=s)
    for _ in range(50):
        p.update()
    assert p.lines == 1 and "11/100" in s.getvalue()
    p.update(force=True)
    assert p.lines == 2 and "60/100" in s.getvalue() and "ETA" in s.getvalue()


# ---------------------------------------------------------------------------- MPI

@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="mpiexec (openmpi-bin) is not installed")
def test_mpi_executor_matches_serial(tmp_path, fake_script):
    pytest.importorskip("mpi4py")
    out_mpi, out_ser = tmp_path / "m.csv", tmp_path / "s.csv"
    cmd = ["mpiexec", "--allow-run-as-root", "--oversubscribe", "-n", "3", PY, "-m", "mpi4py.futures",
           fake_script, str(out_mpi), "4", "2", "mpi", "1", json.dumps({"fail_keys": ["g0001.0001.001"]})]
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "RESULT 32 0 32 1 True" in r.stdout
    run_fake(fake_script, out_ser, 4, 2, fail_keys=["g0001.0001.001"])
    assert read_csv(out_mpi) == read_csv(out_ser)


def test_mpi_executor_refused_without_mpiexec(tmp_path):
    pytest.importorskip("mpi4py")
    r = subprocess.run([PY, "-c", "from engines.campaign import ExecutorPool; ExecutorPool('mpi')"],
                       env=ENV, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "mpiexec -n K" in r.stderr


# ---------------------------------------------------------------------------- CLI

SCRIPT = os.path.join(ROOT, "yade_scripts", "collision_map.py")
COLUMNS = ["pair_id", "i", "j", "grid_n", "ix", "iy", "x0", "y0", "upstream", "rep",
           "qi_x", "qi_y", "qi_z", "qi_w", "qj_x", "qj_y", "qj_z", "qj_w",
           "outcome", "steps", "strain", "t_end_s", "wall_s", "min_gap_m", "max_y_dev",
           "r_out_i_m", "r_out_j_m", "end"]      # the documented CSV columns (README, postproc)


def cli(*args, timeout=120):
    return subprocess.run([PY, SCRIPT, *args], env=ENV, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def bad_input_files(d):
    """The files BAD_INPUTS name, in folder d: broken.csv (overlapping spheres), pairs.txt (a bad row 3)."""
    (d / "broken.csv").write_text("x,y,z,radius\n0,0,0,5e-7\n2e-7,0,0,5e-7\n")
    (d / "pairs.txt").write_text("i j options\nmonomer monomer\nmonomer nosuch:agg --reps 2\n")


#: (description, argv of collision_map.py, expected message): run in a folder holding the files of
#: bad_input_files; nothing may be written (collected for docs/bad_inputs.md)
BAD_INPUTS_PROGRAM = ["yade_scripts/collision_map.py"]
BAD_INPUTS_FILES = bad_input_files
BAD_INPUTS = [
    ("aggregate file that does not exist", ["--j", "missing.csv", "--out", "bad.csv"], "neither a builtin"),
    ("aggregate with overlapping spheres", ["--j", "broken.csv", "--out", "bad.csv"], "overlap"),
    ("bad row in a table of pairs", ["--table", "pairs.txt", "--out-dir", "camp"], "pairs.txt:3"),
    ("grid of 0 nodes", ["--grid-n", "0", "--out", "bad.csv"], "--grid-n must be >= 1, got 0"),
    ("extra run beyond the grid's range", ["--extra-y0", "2e6", "--out", "bad.csv"],
     "--extra-y0 values must be in (0, 1e6) (units of R_out,i + R_out,j), got [2000000.0]"),
    ("negative progress interval", ["--progress-interval", "-1", "--out-dir", "camp"],
     "progress_interval_s must be >= 0, got -1.0"),
    ("no output", ["--grid-n", "2"], "--out FILE.csv or --out-dir DIR is required"),
]


@pytest.mark.parametrize("what, argv, message", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_cli_refuses_bad_inputs_before_any_work(tmp_path, what, argv, message):
    bad_input_files(tmp_path)
    before = sorted(os.listdir(tmp_path))
    r = subprocess.run([PY, SCRIPT, *argv], env=ENV, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert r.stderr.startswith("collision_map.py: error: ") and len(r.stderr.strip().splitlines()) == 1
    assert sorted(os.listdir(tmp_path)) == before            # no CSV, journal or folder left behind


def test_make_map_with_a_bad_option_leaves_no_folder(tmp_path):
    """The script validates and creates its output folder, not make."""
    r = subprocess.run(["make", "-s", "--no-print-directory", "map", "I=monomer", "J=monomer", f"OUT={tmp_path}",
                        "ARGS=--progress-interval -1"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "progress_interval_s must be >= 0" in r.stderr
    assert os.listdir(tmp_path) == []


def test_columns_and_outcomes_have_one_definition():
    """The CSV contract: the library's columns are the documented ones; postproc reads the same lists."""
    import synthetic
    from engines.studies import map_format
    from postproc import efficiency
    assert list(map_format.COLUMNS) == COLUMNS == synthetic.CAMPAIGN_COLUMNS
    assert map_format.OUTCOMES == ("aggregated", "missed", "undetermined", "error") == efficiency.OUTCOMES


def test_journal_fingerprint_depends_on_the_physics_only(tmp_path):
    """A resumed map is recognised by its parameters: the fingerprint ignores how many repetitions,
    extra runs, trajectories or which output, and changes with every parameter of a row."""
    from engines.campaign import fingerprint
    from engines.config import RunConfig
    from engines.encounter import StopCriteria

    def fp(**kw):
        spec = cm.MapSpec(**{"i": "monomer", "j": "doublet", "grid_n": 3, "out": str(tmp_path / "a.csv"), **kw})
        return fingerprint(cm.prepare_pair(spec).meta)

    base = fp()
    for same in (dict(reps=2), dict(extra_y0=(1.5, 2.0)), dict(trajectories=""), dict(out=str(tmp_path / "b.csv"))):
        assert fp(**same) == base, same
    for other in (dict(grid_n=4), dict(seed=1), dict(upstream=6.0), dict(j="rod:3"), dict(pair_id="x"),
                  dict(stop=StopCriteria(contact_gap=1e-9)), dict(stop=StopCriteria(max_steps=10)),
                  dict(config=RunConfig(shear_rate=20.0))):
        assert fp(**other) != base, other
    from engines.campaign import task_digest
    digests = [{t.key: task_digest(t) for t in cm.prepare_pair(cm.MapSpec(j="doublet", grid_n=3, reps=r,
                                                                           out="x.csv")).tasks} for r in (1, 2)]
    assert digests[0].items() <= digests[1].items()      # more repetitions reuse every journalled task


def test_cli_help_works():
    r = cli("--help")
    assert r.returncode == 0 and "--grid-n" in r.stdout and "--executor" in r.stdout, r.stderr


def test_cli_table_parsing(tmp_path):
    t = tmp_path / "p.txt"
    t.write_text("# pairs\ni j options\nmonomer rod:3 --reps 2   # comment\n\nagg.csv doublet\n")
    assert cm.read_table(str(t)) == [(3, "monomer", "rod:3", ["--reps", "2"]), (5, "agg.csv", "doublet", [])]
    t.write_text("monomer monomer\n")
    with pytest.raises(cm.InputError, match="header"):
        cm.read_table(str(t))
    assert cm.default_pair_id("monomer", "rod:3") == "monomer__rod3"


def _yade_works():
    r = subprocess.run([PY, "-c", "import engines.yade.runs"], env=ENV, capture_output=True, timeout=60, cwd=ROOT)
    return r.returncode == 0


@pytest.mark.yade
def test_cli_tiny_real_campaign(tmp_path):
    if not _yade_works():
        pytest.skip("engines.yade.runs cannot be imported here (yade missing)")
    out = tmp_path / "mm.csv"
    r = cli("--i", "monomer", "--j", "monomer", "--grid-n", "2", "--out", str(out), "--jobs", "2",
            "--trajectories", timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    with open(out, newline="") as fh:
        rd = csv.DictReader(fh)
        rows = list(rd)
        assert rd.fieldnames == COLUMNS
    assert len(rows) == 4                                   # two monomers: 1 rep per node
    assert [(int(x["ix"]), int(x["iy"]), int(x["rep"])) for x in rows] == [(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0)]
    assert {float(x["x0"]) for x in rows} == {0.25, 0.75}
    # the monomer pair captures within r_c ~ 0.65 (alpha = 0.28 ~ r_c^3): the node at r = 0.35 hits,
    # the three at r >= 0.79 miss
    assert [x["outcome"] for x in rows] == ["aggregated", "missed", "missed", "missed"]
    for x in rows:
        assert float(x["r_out_i_m"]) == float(x["r_out_j_m"]) == 5e-7 and float(x["upstream"]) == 5.0
        assert int(x["steps"]) > 0 and float(x["min_gap_m"]) > 0
    side = json.load(open(str(out) + ".json"))
    for k in ("seed", "grid_n", "reps", "upstream", "version", "config", "model", "status", "columns"):
        assert k in side, k
    assert side["reps"] == 1 and side["grid_n"] == 2 and side["status"] == "complete"
    from engines.jit import AVAILABLE
    assert side["config"]["hydro"]["backend"] == "auto"           # as given (in the fingerprint) ...
    assert side["hydro_backend_resolved"] == ("numba" if AVAILABLE else "numpy")   # ... and as it ran
    from engines.blas import openblas_core
    assert side["blas_core"] == openblas_core()
    assert side["n_rows"] == 4 and side["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    from postproc import efficiency
    assert efficiency.load_campaign(out).caveats == []
    assert side["model"]["sd_level"] == side["config"]["hydro"]["level"]
    assert "vdw_cutoff_m" in side["model"] and "retardation" in side["model"]
    traj = sorted(f for f in os.listdir(str(out) + ".traj") if f != "campaign.json")   # + the folder's claim
    assert os.path.isfile(os.path.join(str(out) + ".traj", "campaign.json"))
    assert traj == ["ix0_iy0_rep0.csv", "ix0_iy1_rep0.csv", "ix1_iy0_rep0.csv", "ix1_iy1_rep0.csv"]
    assert open(os.path.join(str(out) + ".traj", traj[0])).readline().strip() == "t_s,x_m,y_m,z_m,min_gap_m"
    n_journal = len(lines(journal_path(out)))
    before = read_csv(out)
    r2 = cli("--i", "monomer", "--j", "monomer", "--grid-n", "2", "--out", str(out), "--jobs", "1")
    assert r2.returncode == 0 and "4 already" in r2.stderr
    assert len(lines(journal_path(out))) == n_journal and read_csv(out) == before
    side_text = open(str(out) + ".json").read()
    r3 = cli("--i", "monomer", "--j", "monomer", "--grid-n", "2", "--out", str(out), "--shear-rate", "20")
    assert r3.returncode == 2 and "different parameters" in r3.stderr
    assert open(str(out) + ".json").read() == side_text and read_csv(out) == before   # refused: untouched


@pytest.mark.yade
def test_cli_trajectories_asked_for_after_the_campaign(tmp_path):
    """--trajectories on a finished map runs the encounters again (same rows) and
    writes their trajectories, rather than nothing under a sidecar that names the folder."""
    if not _yade_works():
        pytest.skip("engines.yade.runs cannot be imported here (yade missing)")
    out = tmp_path / "t.csv"
    base = ("--i", "monomer", "--j", "monomer", "--grid-n", "2", "--out", str(out), "--jobs", "2")
    assert cli(*base).returncode == 0
    before = read_csv(out)
    r = cli(*base, "--trajectories", timeout=300)
    assert r.returncode == 0 and "4 to run" in r.stderr, r.stderr
    traj = str(out) + ".traj"
    assert sorted(set(os.listdir(traj)) - {"campaign.json"}) == ["ix0_iy0_rep0.csv", "ix0_iy1_rep0.csv",
                                                                 "ix1_iy0_rep0.csv", "ix1_iy1_rep0.csv"]
    assert read_csv(out) == before and json.load(open(str(out) + ".json"))["trajectories"] == traj
    r = cli(*base, "--trajectories")
    assert r.returncode == 0 and "4 already" in r.stderr


@pytest.mark.yade
def test_cli_table_mode_runs_every_pair(tmp_path):
    if not _yade_works():
        pytest.skip("engines.yade.runs cannot be imported here (yade missing)")
    table = tmp_path / "pairs.txt"
    table.write_text("i j options\nmonomer monomer\nmonomer doublet --reps 1 --pair-id md\n")
    r = cli("--table", str(table), "--out-dir", str(tmp_path / "camp"), "--grid-n", "1", "--jobs", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    a, b = read_csv(tmp_path / "camp" / "monomer__monomer.csv"), read_csv(tmp_path / "camp" / "md.csv")
    assert len(a) == len(b) == 1 and b[0]["pair_id"] == "md" and b[0]["j"] == "doublet"
    assert {a[0]["outcome"], b[0]["outcome"]} <= {"aggregated", "missed", "undetermined"}


@pytest.mark.yade
@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="mpiexec (openmpi-bin) is not installed")
def test_cli_real_encounter_under_mpiexec(tmp_path):
    """yade must import inside mpi4py.futures workers (their __main__.__builtins__ is a dict)."""
    if not _yade_works():
        pytest.skip("engines.yade.runs cannot be imported here (yade missing)")
    out = tmp_path / "mpi.csv"
    cmd = ["mpiexec", "--allow-run-as-root", "--oversubscribe", "-n", "2", PY, "-m", "mpi4py.futures", SCRIPT,
           "--executor", "mpi", "--i", "monomer", "--j", "monomer", "--grid-n", "1", "--out", str(out)]
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = read_csv(out)
    assert len(rows) == 1 and rows[0]["outcome"] in ("aggregated", "missed", "undetermined"), rows


def test_pool_close_does_not_hang_on_cancelled_futures():
    """CPython < 3.12 (gh-94440): a ProcessPoolExecutor shut down while only cancelled futures are
    pending never returns; ExecutorPool.close wakes its manager until it has finished.  The state the
    race leaves (a cancelled item queued after the manager's last wake-up) is built directly."""
    import threading
    from concurrent.futures import Future
    from concurrent.futures.process import _WorkItem
    from engines.campaign import ExecutorPool

    pool = ExecutorPool("local", 1)
    ex, _ = pool.get(1)
    assert ex.submit(time.sleep, 0.01).result() is None
    time.sleep(0.3)                                       # the manager is back waiting for results
    item = _WorkItem(Future(), time.sleep, (0,), {})
    assert item.future.cancel()
    ex._pending_work_items[10 ** 6] = item                # queued without a wake-up, then cancelled
    ex._work_ids.put(10 ** 6)
    closer = threading.Thread(target=pool.close, daemon=True)
    closer.start()
    closer.join(30)
    hung = closer.is_alive()
    while closer.is_alive():                              # broken: unblock the manager so the suite can exit
        with ex._shutdown_lock:
            ex._executor_manager_thread_wakeup.wakeup()
        closer.join(0.2)
    assert not hung, "ExecutorPool.close hung on a cancelled future (gh-94440)"


# --------------------------------------------------------------------------- a finished campaign is its CSV and sidecar
from dataclasses import dataclass as _dataclass, field as _field   # noqa: E402

from engines.campaign import Study, run_campaign, trusted_csv   # noqa: E402


@_dataclass(frozen=True)
class FakeStudy(Study):
    """A study of fake tasks (no physics): rows recognised in the CSV by their key."""

    out_csv: str
    tasks: tuple
    job: FakeJob
    record: dict
    label: str = "fake"
    columns: tuple = FAKE_COLUMNS
    sidecar: dict = _field(default_factory=lambda: {"about": "a fake study"})

    def error_row(self, task, message):
        return fake_error_row(task, message)

    def task_columns(self, task):
        return {"key": task.key}


def _study(out, n=3, reps=1, record=META, **kw):
    return FakeStudy(str(out), tuple(fake_tasks(n, reps)), FakeJob(seed=1, **kw), dict(record))


def _serial(**kw):
    return CampaignOptions(executor="serial", **kw)


def _ran(count_file):
    return open(count_file).read().split() if os.path.exists(count_file) else []


def test_complete_sidecar_without_journal_is_a_no_op(tmp_path, capsys):
    """A complete sidecar whose n_rows, csv_sha256 and record match the CSV is proof enough: with no
    journal nothing runs, no journal is made, CSV and sidecar are left byte for byte."""
    out, count = tmp_path / "f.csv", str(tmp_path / "count")
    r = run_campaign(_study(out), _serial(quiet=True))
    side = json.load(open(str(out) + ".json"))
    assert r.complete and side["status"] == "complete" and side["n_rows"] == 9 and side["about"] == "a fake study"
    assert side["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest() and side["seed"] == 1
    os.unlink(journal_path(out))
    csv_bytes, side_bytes = out.read_bytes(), (tmp_path / "f.csv.json").read_bytes()
    capsys.readouterr()
    again = run_campaign(_study(out, count_file=count), _serial())
    assert again.from_csv and again.complete and again.ran == 0 and again.skipped == again.total == 9
    assert _ran(count) == [] and not os.path.exists(journal_path(out))
    assert out.read_bytes() == csv_bytes and (tmp_path / "f.csv.json").read_bytes() == side_bytes
    assert [row["key"] for row in again.rows] == sorted(t.key for t in fake_tasks(3, 1))
    assert "all already done" in capsys.readouterr().err
    assert trusted_csv(str(out), META)[0] is not None


def test_complete_sidecar_seeds_a_journal_for_new_tasks(tmp_path):
    """More tasks of the same parameters: the CSV's rows are taken as finished (into a new journal),
    only the new tasks run, and the CSV is the one a single run of all tasks writes."""
    out, count = tmp_path / "f.csv", str(tmp_path / "count")
    run_campaign(_study(out), _serial(quiet=True))
    os.unlink(journal_path(out))
    r = run_campaign(_study(out, reps=2, count_file=count), _serial(quiet=True))
    assert r.complete and r.ran == 9 and r.skipped == 9
    assert sorted(_ran(count)) == sorted(t.key for t in fake_tasks(3, 2) if t.rep == 1)
    ref = tmp_path / "ref.csv"
    run_campaign(_study(ref, reps=2), _serial(quiet=True))
    assert read_csv(out) == read_csv(ref) and not os.path.exists(str(out) + ".old")
    assert json.load(open(str(out) + ".json"))["n_rows"] == 18


def test_sidecar_with_another_sha_is_not_trusted(tmp_path, capsys):
    """A CSV changed after its sidecar was written (another sha256) is not proof: it is kept as
    .old (with its sidecar), a line says why, and every task runs again."""
    out, count = tmp_path / "f.csv", str(tmp_path / "count")
    run_campaign(_study(out), _serial(quiet=True))
    os.unlink(journal_path(out))
    changed = out.read_text().replace("aggregated", "missed", 1)
    out.write_text(changed)
    assert trusted_csv(str(out), META)[0] is None and "sha256" in trusted_csv(str(out), META)[1]
    capsys.readouterr()
    r = run_campaign(_study(out, count_file=count), _serial(quiet=True))
    err = capsys.readouterr().err
    assert r.ran == 9 and len(_ran(count)) == 9 and not r.from_csv
    assert (tmp_path / "f.csv.old").read_text() == changed and os.path.exists(tmp_path / "f.csv.old.json")
    assert "is not taken as finished" in err and "sha256" in err and "moved it to" in err
    side = json.load(open(str(out) + ".json"))
    assert side["csv_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()


def test_sidecar_of_other_parameters_is_refused_unless_restart(tmp_path):
    """A complete sidecar recording other parameters (another fingerprint) is another campaign's
    finished result: refused as a foreign journal is, nothing touched; restart moves it to .old."""
    out, count = tmp_path / "f.csv", str(tmp_path / "count")
    run_campaign(_study(out), _serial(quiet=True))
    os.unlink(journal_path(out))
    before = out.read_bytes(), (tmp_path / "f.csv.json").read_bytes()
    other = {"what": "fake", "seed": 2}
    with pytest.raises(CampaignError, match=r"other parameters.*seed: 1 -> 2.*--restart"):
        run_campaign(_study(out, record=other, count_file=count), _serial(quiet=True))
    assert (out.read_bytes(), (tmp_path / "f.csv.json").read_bytes()) == before and _ran(count) == []
    assert not os.path.exists(journal_path(out))
    r = run_campaign(_study(out, record=other, count_file=count), _serial(quiet=True, restart=True))
    assert r.ran == 9 and (tmp_path / "f.csv.old").read_bytes() == before[0]
    assert json.load(open(str(out) + ".json"))["seed"] == 2


def test_incomplete_sidecar_is_not_trusted(tmp_path):
    """A sidecar that says running (a run killed before its end) proves nothing: moved aside, rerun."""
    out, count = tmp_path / "f.csv", str(tmp_path / "count")
    run_campaign(_study(out), _serial(quiet=True))
    os.unlink(journal_path(out))
    side = json.load(open(str(out) + ".json"))
    write_sidecar(str(out), dict(side, status="running"))
    assert "status 'running'" in trusted_csv(str(out), META)[1]
    r = run_campaign(_study(out, count_file=count), _serial(quiet=True))
    assert r.ran == 9 and os.path.exists(tmp_path / "f.csv.old")
