"""Killed campaigns (the README's resume promise): no orphan workers, no
stale lock, and a rerun gives the CSV of an uninterrupted run.

Fake campaigns (tests/fakes.py, no physics) for the executors; the real collision_map.py on a
3 x 3 monomer grid for the end-to-end resume test.
"""
import csv
import fcntl
import importlib.util
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from engines.campaign import CampaignError, Journal, journal_path, read_journal

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YADEPY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
PY = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
ENV = dict(os.environ, PYTHONPATH=f"{ROOT}:{os.path.join(ROOT, 'tests')}:{YADEPY}", OMP_NUM_THREADS="1",
           OPENBLAS_NUM_THREADS="1")
SCRIPT = os.path.join(ROOT, "yade_scripts", "collision_map.py")
MPIEXEC = ["mpiexec", "--allow-run-as-root", "--oversubscribe"]

# argv: out n reps executor jobs sleep_s pidfile; the campaign process writes its pid to pidfile
FAKE = textwrap.dedent("""
    import os, sys
    from engines.campaign import CampaignOptions, run_tasks
    from fakes import FAKE_COLUMNS, FakeJob, fake_error_row, fake_tasks
    if __name__ == "__main__":
        out, n, reps, ex, jobs, sleep_s, pidfile = sys.argv[1:8]
        with open(pidfile, "w") as fh:
            fh.write(str(os.getpid()))
        r = run_tasks(fake_tasks(int(n), int(reps)), FakeJob(seed=1, sleep_s=float(sleep_s)), out, FAKE_COLUMNS,
                         {"what": "fake"}, fake_error_row, CampaignOptions(executor=ex, jobs=int(jobs), quiet=True))
        print("RESULT", r.total, r.skipped, r.ran, r.complete)
""")


@pytest.fixture
def fake(tmp_path):
    p = tmp_path / "fake.py"
    p.write_text(FAKE)
    return str(p)


def _gone(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _descendants(pid):
    """pids of the living descendants of pid (from /proc)."""
    parent = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    parent[int(d)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return [p for p in out if not _gone(p)]


def _wait_for(cond, timeout=30.0, step=0.02):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if cond():
            return True
        time.sleep(step)
    return False


def _n_journalled(out):
    jp = journal_path(out)
    return len(read_journal(jp)[1]) if os.path.exists(jp) else 0


def _kill_all(pids):
    for p in pids:
        try:
            os.kill(p, signal.SIGKILL)
        except OSError:
            pass


# ---------------------------------------------------------------------------- local executor

@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_local_workers_die_with_a_killed_campaign(tmp_path, fake, sig):
    """Only the campaign process is signalled (not its group): its workers go too, the lock is free,
    the rerun resumes without running a journalled task again."""
    out, pidfile = tmp_path / "k.csv", tmp_path / "pid"
    p = subprocess.Popen([PY, fake, str(out), "6", "2", "local", "2", "0.05", str(pidfile)], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    workers = []
    try:
        assert _wait_for(lambda: _n_journalled(out) >= 6)
        workers = _descendants(p.pid)
        assert len(workers) == 2
        os.kill(p.pid, sig)
        p.wait(timeout=30)
        assert _wait_for(lambda: all(_gone(w) for w in workers), timeout=10), "orphan workers"
    finally:
        _kill_all(workers)
        os.killpg(p.pid, signal.SIGKILL) if p.poll() is None else None
    done = _n_journalled(out)
    r = subprocess.run([PY, fake, str(out), "6", "2", "local", "2", "0", str(pidfile)], env=ENV,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert f"RESULT 72 {done} {72 - done} True" in r.stdout


ORPHAN = textwrap.dedent("""
    import fcntl, os, sys, time
    fh = open(sys.argv[1], "a+b")
    fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
    if os.fork() == 0:           # the 'worker': inherits the locked descriptor and outlives its parent
        os.setsid()
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        time.sleep(120)
        os._exit(0)
    print(os.getpid(), flush=True)
    os._exit(0)                  # the 'campaign' dies; its orphan still holds the lock
""")


def test_stale_lock_of_a_dead_campaign_is_taken_over(tmp_path, capfd):
    jp = str(tmp_path / "s.csv.journal")
    script = tmp_path / "orphan.py"
    script.write_text(ORPHAN)
    r = subprocess.run([PY, str(script), jp], capture_output=True, text=True, timeout=30)
    owner = int(r.stdout.split()[0])
    with open(jp, "a+b") as fh:      # the orphan holds it
        with pytest.raises(OSError):
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    j = Journal(jp, {"what": "fake"})
    try:
        err = capfd.readouterr().err
        assert f"(pid {owner}) is gone" in err and "taking it over" in err
    finally:
        j.close()


def test_lock_of_a_running_campaign_names_it(tmp_path):
    jp = str(tmp_path / "r.csv.journal")
    holder = subprocess.Popen([PY, "-c", "import fcntl, sys, time; fh = open(sys.argv[1], 'a+b'); "
                               "fcntl.flock(fh.fileno(), fcntl.LOCK_EX); print('ok', flush=True); time.sleep(60)", jp],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ok"
        with pytest.raises(CampaignError, match=f"is locked: another campaign \\(pid {holder.pid}\\)"):
            Journal(jp, {"what": "fake"})
    finally:
        holder.kill()
        holder.wait()


# ---------------------------------------------------------------------------- MPI executor

def _mpi_ok():
    return shutil.which("mpiexec") is not None and importlib.util.find_spec("mpi4py") is not None


@pytest.mark.skipif(not _mpi_ok(), reason="mpiexec (openmpi-bin) or mpi4py is not installed")
@pytest.mark.parametrize("target", ["rank0-SIGKILL", "mpiexec-SIGTERM"])
def test_mpi_ranks_die_with_a_killed_campaign(tmp_path, fake, target):
    """Rank 0 killed (SIGKILL): mpiexec ends the worker ranks; mpiexec terminated (a batch system's
    SIGTERM): every rank ends.  The rerun resumes."""
    out, pidfile = tmp_path / "m.csv", tmp_path / "pid"
    cmd = MPIEXEC + ["-n", "3", PY, "-m", "mpi4py.futures", fake, str(out), "6", "2", "mpi", "1", "0.05",
                     str(pidfile)]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    ranks = []
    try:
        assert _wait_for(lambda: _n_journalled(out) >= 6, timeout=60)
        ranks = [d for d in _descendants(p.pid) if "mpi4py.futures" in open(f"/proc/{d}/cmdline").read()]
        assert len(ranks) == 3, ranks
        rank0 = int(open(pidfile).read())
        if target == "rank0-SIGKILL":
            os.kill(rank0, signal.SIGKILL)
        else:
            os.kill(p.pid, signal.SIGTERM)
        assert _wait_for(lambda: all(_gone(r) for r in ranks), timeout=20), "orphan MPI ranks"
        p.wait(timeout=20)
    finally:
        _kill_all(ranks)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    done = _n_journalled(out)
    r = subprocess.run(MPIEXEC + ["-n", "2", PY, "-m", "mpi4py.futures", fake, str(out), "6", "2", "mpi", "1", "0",
                                  str(pidfile)], env=ENV, capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"RESULT 72 {done} {72 - done} True" in r.stdout


# ---------------------------------------------------------------------------- end to end (README promise)

#: 64 encounters (~0.3 s each): plenty left after the kill point (1..6) that the campaign is still
#: running when the signal arrives, even on a loaded machine
MAP = ["--grid-n", "4", "--reps", "4", "--jobs", "2", "--quiet"]
N_ROWS = 64


def _as_in_a_terminal():
    """In the child before exec: SIGINT as a terminal gives it (default).  A test run started in the
    background of a non-interactive shell (``make test &``) ignores SIGINT, and an ignored SIGINT is
    inherited: Python then installs no KeyboardInterrupt handler and Ctrl-C could not be tested."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _map(out, timeout=180):
    return subprocess.run([PY, SCRIPT, *MAP, "--out", str(out)], env=ENV, capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _rows(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(fh)]


def _yade_works():
    r = subprocess.run([PY, "-c", "import engines.yade.runs"], env=ENV, capture_output=True, timeout=60, cwd=ROOT)
    return r.returncode == 0


@pytest.mark.yade
@pytest.mark.slow
def test_killed_map_resumes_to_the_uninterrupted_csv(tmp_path):
    """Kill collision_map.py at random moments (seeded): Ctrl-C (SIGINT to the group), SIGTERM and SIGKILL
    of the campaign process, SIGKILL of one worker; rerun until complete: the CSV equals an
    uninterrupted run's apart from wall_s, and no process is left behind."""
    if not _yade_works():
        pytest.skip("engines.yade.runs cannot be imported here (yade missing)")
    ref = tmp_path / "ref.csv"
    r = _map(ref)
    assert r.returncode == 0, r.stderr
    expected = _rows(ref)
    assert len(expected) == N_ROWS
    rng = random.Random(11)
    for how in ("SIGINT-group", "SIGTERM-parent", "SIGKILL-parent", "SIGKILL-worker"):
        out = tmp_path / f"{how}.csv"
        after = rng.randint(1, 6)                     # encounters journalled before the kill
        p = subprocess.Popen([PY, SCRIPT, *MAP, "--out", str(out)], env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_as_in_a_terminal)
        workers = []
        try:
            assert _wait_for(lambda: _n_journalled(out) >= after or p.poll() is not None, timeout=120)
            assert p.poll() is None, f"{how}: the campaign finished before the kill (make it longer)"
            workers = _descendants(p.pid)
            if how == "SIGINT-group":
                os.killpg(p.pid, signal.SIGINT)
            elif how == "SIGKILL-worker":
                os.kill(workers[0], signal.SIGKILL)
            else:
                os.kill(p.pid, getattr(signal, how.split("-")[0]))
            rc = p.wait(timeout=120)
            err = p.stderr.read()
            assert _wait_for(lambda: all(_gone(w) for w in workers), timeout=10), f"{how}: orphans"
        finally:
            _kill_all(workers)
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        expected_rc = {"SIGINT-group": 130, "SIGTERM-parent": 143, "SIGKILL-parent": -9, "SIGKILL-worker": 0}[how]
        assert rc == expected_rc, (how, after, rc, err)
        r = _map(out)
        assert r.returncode == 0, (how, r.stderr)
        assert _rows(out) == expected, (how, after)
        side = json.load(open(str(out) + ".json"))
        assert side["status"] == "complete" and side["n_rows"] == N_ROWS
