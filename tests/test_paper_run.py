"""The ``make paper`` driver (postproc/paper_run.py) and its make targets (mk/paper.mk): the command
lines of every step (dry run, and a run whose steps are a stub interpreter that logs them), the pair
tables read with read_table, exit status 3 of the grid campaigns tolerated, the invocation record
(start, end, exit status on every exit, also a failed or killed run) and the signals passed on to the
running step.  No yade, no encounters."""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import time

import pytest

from engines.errors import InputError
from postproc import paper_run as pr

from paths import PY, ROOT

ENV = dict(os.environ, PYTHONPATH=ROOT)     # the driver alone: its steps run a stub interpreter
DRIVER = [PY, "-m", "postproc.paper_run"]


def _make_n(tmp_path, *args):
    r = subprocess.run(["make", "-n", "--no-print-directory", "paper", f"PAPER_OUT={tmp_path}/p", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_make_paper_dry_run(tmp_path):
    """make -n paper: the driver lists every step's command line (the plan not made yet: placeholders
    for the pair tables' rows), with make's variables passed on."""
    out = _make_n(tmp_path, "SCALE=quick", "PAPER_LIB=/nonexistent/lib", "JOBS=2", "EXECUTOR=mpi")
    work = f"{tmp_path}/p/quick"
    assert "-m postproc.paper_run --out" in out and "--dry-run" in out
    assert (f"yade_scripts/collision_map.py --executor mpi --i monomer --j monomer --out {work}/demo/monomer__monomer.csv"
            f" --extra-y0 1.2,1.5,2,3,4,6 --grid-n 10") in out
    assert f"-m postproc.figures {work}/demo/monomer__monomer.csv --out {work}/demo/figures > {work}/demo/figures.log" in out
    assert f"yade_scripts/rotation.py --library /nonexistent/lib --out {work}/rotation --scale quick --jobs 2" in out
    # another PAPER_LIB: no supplementary library unless named (PAPER_SUPP)
    assert f"paper_plan.py --library /nonexistent/lib --out-dir {work}/plan --scale quick --jobs 2" in out
    assert "mpiexec" in out and f"collision_map.py --executor mpi --table {work}/plan/grid_pairs.txt" in out
    assert "-n 2 " in out and "adaptive_map.py --executor mpi" in out
    assert f"-m postproc.alpha_table MAPS... --out {tmp_path}/p/alpha_table.csv" in out and f"{work}/plan/maps.txt" in out
    assert f"-m postproc.paper --out {tmp_path}/p --work {work} --scale quick --library /nonexistent/lib --started" in out
    # Fig 2 lands where the report looks for it (PaperInputs setup_dir: WORK/setup/*.png)
    assert f"-m postproc.setup_figure --i I --j J --x0 0.25 --y0 0.5 --out {work}/setup/fig2_setup.png" in out
    assert not os.path.exists(f"{tmp_path}/p")                      # a dry run creates nothing
    full = _make_n(tmp_path, "SCALE=full", "PAPER_SUPP=/x/sup")
    assert "--grid-n 20" in full and "--scale full" in full and "--executor local --jobs" in full
    assert "paper_plan.py --library data/aggregates --supplement /x/sup --out-dir" in full
    default = _make_n(tmp_path)
    assert "paper_plan.py --library data/aggregates --supplement data/aggregates_large --out-dir" in default
    none = _make_n(tmp_path, "PAPER_SUPP=")
    assert "paper_plan.py --library data/aggregates --out-dir" in none and "--supplement data" not in none
    args = _make_n(tmp_path, "PAPER_ARGS=--colloid-vdw-cutoff 3e-8", "PLAN_ARGS=--n-j 8 --grid-n 8")
    assert "--scale quick --jobs" in args and "--n-j 8 --grid-n 8" in args
    assert f"--out-dir {tmp_path}/p/quick/campaign --colloid-vdw-cutoff 3e-8" in args


def test_make_paper_dry_run_records_nothing(tmp_path):
    """make -n paper runs the driver (with --dry-run) but must not record an invocation (it would add a
    made-up span, or an unreadable line, to the run's wall time)."""
    _make_n(tmp_path, "SCALE=quick")
    assert not (tmp_path / "p" / "quick" / "invocations.csv").exists()
    (tmp_path / "p").mkdir(exist_ok=True)
    (tmp_path / "p" / "started_at").write_text("1000\n")                     # an old run's start
    _make_n(tmp_path, "SCALE=quick")
    assert not (tmp_path / "p" / "quick" / "invocations.csv").exists()
    assert (tmp_path / "p" / "started_at").read_text() == "1000\n"


def test_step_targets_call_the_driver(tmp_path):
    """make -n paper-plan (-campaigns, -check) calls the driver's section with --dry-run: it lists the
    section's steps (the plan first) and creates nothing."""
    steps = {"paper-plan": ["paper_plan.py"], "paper-campaigns": ["paper_plan.py", "collision_map.py", "adaptive_map.py"],
             "paper-check": ["paper_plan.py", "adaptive_map.py"]}
    for target, section in (("paper-plan", " plan"), ("paper-campaigns", " campaigns"), ("paper-check", " check")):
        r = subprocess.run(["make", "-n", "--no-print-directory", target, f"PAPER_OUT={tmp_path}/p", "SCALE=full"],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
        line = [ln for ln in r.stdout.splitlines() if "postproc.paper_run" in ln]
        assert r.returncode == 0 and len(line) == 1 and line[0].endswith(section + " --dry-run"), r.stdout
        assert "--scale full" in line[0]
        ran = [s for ln in r.stdout.splitlines() if "postproc.paper_run" not in ln
               for s in ("paper_plan.py", "collision_map.py", "adaptive_map.py") if f"yade_scripts/{s}" in ln]
        assert ran == steps[target], r.stdout
    assert not os.path.exists(tmp_path / "p")


# --------------------------------------------------------------------------- a run with a stub interpreter
def _plan_folder(work, adaptive=True, grid=True):
    """The plan's outputs as paper_plan.py writes them (shell-quoted names, options per row)."""
    plan = work / "plan"
    plan.mkdir(parents=True)
    rows = ["i j options"]
    (plan / "grid_pairs.txt").write_text("\n".join(
        rows + (["monomer monomer --pair-id mm --grid-n 6 --reps 1 --seed 0"] if grid else [])) + "\n")
    (plan / "adaptive_pairs.txt").write_text("\n".join(rows + ([
        "monomer 'data/my lib/agg 1.csv' --pair-id m__a --est-max-encounters 24  # a comment",
        "rod:3 doublet --pair-id r__d --est-target-half-width 0.02"] if adaptive else [])) + "\n")
    (plan / "check_pairs.txt").write_text("i j options\nrod:4 monomer --pair-id r4 --est-max-encounters 8\n")
    (plan / "setup_pair.txt").write_text("'data/my lib/agg 1.csv' rod:3\n")
    (plan / "sphere_pairs.txt").write_text("i j options\nmonomer monomer --pair-id mm\n")
    (plan / "maps.txt").write_text(f"{work}/campaign/mm.csv\n{work}/adaptive/m__a.csv\n")


def _stub(tmp_path, body=""):
    """An interpreter that logs its argv (one JSON list a line) and exits 0, or as ``body`` says."""
    stub, log = tmp_path / "stub", tmp_path / "argv.log"
    stub.write_text(f"#!{PY}\nimport json, sys, time\nopen({str(log)!r}, 'a').write(json.dumps(sys.argv[1:]) + "
                    f"'\\n')\na = sys.argv[1:]\n{body}\n")
    stub.chmod(0o755)
    return str(stub), log


def _logged(log):
    return [json.loads(ln) for ln in log.read_text().splitlines()]


def test_run_with_a_stub_runs_every_step_in_order(tmp_path):
    stub, log = _stub(tmp_path, "sys.exit(3 if '--table' in a else 0)")      # some encounter of the grid: 'error'
    out = tmp_path / "p"
    _plan_folder(out / "quick")
    r = subprocess.run(DRIVER + ["--out", str(out), "--jobs", "3", "--python", stub, "--paper-args=--max-steps 9",
                                 "--plan-args=--n-j 2"],
                       cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=60, input="")
    assert r.returncode == 0, r.stdout + r.stderr
    work = out / "quick"
    calls = _logged(log)
    assert [c[0] if not c[0] == "-m" else c[1] for c in calls] == [
        "yade_scripts/collision_map.py", "postproc.figures", "postproc.efficiency", "yade_scripts/rotation.py",
        "yade_scripts/paper_plan.py", "yade_scripts/sphere_alpha.py", "yade_scripts/collision_map.py",
        "yade_scripts/adaptive_map.py", "yade_scripts/adaptive_map.py", "postproc.setup_figure", "postproc.alpha_table",
        "postproc.paper"]
    assert calls.pop(5) == ["yade_scripts/sphere_alpha.py", "--i", "monomer", "--j", "monomer", "--pair-id", "mm",
                            "--quiet", "--alpha-out", f"{work}/sphere_alpha/mm.csv", "--out",
                            f"{work}/sphere_alpha/mm.boundary.csv", "--max-steps", "9"]
    assert calls[5] == ["yade_scripts/collision_map.py", "--executor", "local", "--jobs", "3", "--table",
                        f"{work}/plan/grid_pairs.txt", "--out-dir", f"{work}/campaign", "--max-steps", "9"]
    # the adaptive rows as read_table reads them: quotes removed, comments dropped, options kept in order
    assert calls[6] == ["yade_scripts/adaptive_map.py", "--executor", "local", "--jobs", "3", "--i", "monomer", "--j",
                        "data/my lib/agg 1.csv", "--pair-id", "m__a", "--est-max-encounters", "24", "--out-dir",
                        f"{work}/adaptive", "--max-steps", "9"]
    assert calls[7][5:10] == ["--i", "rod:3", "--j", "doublet", "--pair-id"]
    assert calls[4][-2:] == ["--n-j", "2"] and "--supplement" not in calls[4]
    assert calls[8] == ["-m", "postproc.setup_figure", "--i", "data/my lib/agg 1.csv", "--j", "rod:3", "--x0", "0.25",
                        "--y0", "0.5", "--out", f"{work}/setup/fig2_setup.png"]
    assert calls[9] == ["-m", "postproc.alpha_table", f"{work}/campaign/mm.csv", f"{work}/adaptive/m__a.csv",
                        "--out", f"{out}/alpha_table.csv"]
    started = (out / "started_at").read_text().strip()
    assert calls[10][-2:] == ["--started", started]
    assert (work / "demo" / "figures.log").exists()         # postproc.figures' output goes there, as make demo
    rows = [ln.split(",") for ln in (work / "invocations.csv").read_text().split()]
    assert len(rows) == 1 and rows[0][0] == started and rows[0][2] == "0"
    assert "CSV:    " in r.stdout and "monomer__monomer_map.png" in r.stdout


@pytest.fixture
def planned(tmp_path, monkeypatch):
    """A work folder with a plan; the plan step itself is a stub (it writes nothing)."""
    out = tmp_path / "p"
    _plan_folder(out / "quick")
    return out


def test_a_failed_step_stops_the_run_and_is_recorded(planned, tmp_path):
    stub, log = _stub(tmp_path, "sys.exit(5 if 'yade_scripts/adaptive_map.py' in a else 0)")
    r = subprocess.run(DRIVER + ["--out", str(planned), "--python", stub], cwd=ROOT, env=ENV, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 5
    assert [c[0] for c in _logged(log)][-1] == "yade_scripts/adaptive_map.py"      # the first adaptive row, no more
    assert (planned / "quick" / "invocations.csv").read_text().strip().endswith(",5")


def test_header_only_tables_and_sections(planned, tmp_path):
    _plan_folder(tmp_path / "q" / "quick", adaptive=False, grid=False)
    assert pr.pair_rows(str(tmp_path / "q" / "quick" / "plan" / "adaptive_pairs.txt")) == []
    stub, log = _stub(tmp_path)
    run = lambda *a: subprocess.run(DRIVER + list(a) + ["--python", stub], cwd=ROOT, env=ENV, capture_output=True,  # noqa: E731
                                    text=True, timeout=60)
    assert run("campaigns", "--out", str(tmp_path / "q")).returncode == 0
    assert [c[0] for c in _logged(log)] == ["yade_scripts/paper_plan.py"]          # no pairs: no campaign run
    log.unlink()
    assert run("plan", "--out", str(planned)).returncode == 0 and len(_logged(log)) == 1
    r = run("check", "--out", str(planned))
    assert r.returncode == 2 and "SCALE=full only" in r.stderr
    os.rename(planned / "quick", planned / "full")
    log.unlink()
    assert run("check", "--out", str(planned), "--scale", "full").returncode == 0
    check = _logged(log)[-1]
    assert check[:5] == ["yade_scripts/adaptive_map.py", "--executor", "local", "--jobs", str(os.cpu_count() or 1)]
    assert check[-2:] == ["--out-dir", f"{planned}/full/adaptive_check"]
    assert not (planned / "full" / "invocations.csv").exists()        # only make paper records its runs


def test_pair_tables_and_setup_pair_errors(tmp_path):
    with pytest.raises(InputError, match="cannot read table"):
        pr.pair_rows(str(tmp_path / "none.txt"))
    (tmp_path / "bad.txt").write_text("i j options\n--i x\n")
    with pytest.raises(InputError, match="expected 'i j"):
        pr.pair_rows(str(tmp_path / "bad.txt"))
    (tmp_path / "s.txt").write_text("")
    assert pr.setup_pair(str(tmp_path / "s.txt")) is None
    (tmp_path / "s.txt").write_text("a b c\n")
    with pytest.raises(InputError, match="expected 'i j'"):
        pr.setup_pair(str(tmp_path / "s.txt"))


def test_step_environment_and_launchers():
    env = pr.step_env({"OMP_NUM_THREADS": "4", "OPENBLAS_NUM_THREADS": "2", "PYTHONPATH": "/elsewhere"})
    assert env["OMP_NUM_THREADS"] == "1" and env["OPENBLAS_NUM_THREADS"] == "2"
    assert env["PYTHONPATH"] == f"{pr.ROOT}:{pr.YADEPY}"
    assert pr.step_env({})["OPENBLAS_NUM_THREADS"] == "1"
    p = pr.PaperRun(out="o", jobs=4, executor="mpi", python="py", mpiexec=["mpiexec", "--oversubscribe"])
    assert p.campaign_cmd("s.py") == ["mpiexec", "--oversubscribe", "-n", "4", "py", "-m", "mpi4py.futures", "s.py",
                                      "--executor", "mpi"]
    assert pr.PaperRun(out="o", jobs=2, executor="serial", python="py").campaign_cmd("s.py") == [
        "py", "s.py", "--executor", "serial", "--jobs", "2"]
    assert pr.PaperRun(out="o", scale="full").demo_grid_n == 20 and pr.PaperRun(out="o").work == os.path.join("o", "quick")


# --------------------------------------------------------------------------- the invocation record and signals
@pytest.mark.parametrize("via", ["driver", "make"])
@pytest.mark.parametrize("how", ["fails", "killed-group", "killed-alone", "interrupted-group"])
def test_paper_records_failed_and_killed_invocations(tmp_path, how, via):
    """Each invocation's span and exit status goes to WORK/invocations.csv when it ends, also when a step
    fails or the run is stopped: SIGTERM or SIGINT (Ctrl-C) to the process group, or SIGTERM to the driver
    (or the make) alone, passed on to the running step, which must stop too.  The steps are a stub."""
    stub, marker = tmp_path / "stub", tmp_path / "running"
    stub.write_text("#!/bin/sh\n" + ("exit 7\n" if how == "fails" else f"touch {marker}\nexec sleep 60\n"))
    stub.chmod(0o755)
    if via == "make":      # the make target runs the driver with this interpreter (RUN), the steps with the stub (PY)
        cmd = ["make", "--no-print-directory", "paper", f"PY={stub}", f"RUN=env PYTHONPATH={ROOT} {PY}",
               f"PAPER_OUT={tmp_path}/p", "SCALE=quick"]
    else:
        cmd = DRIVER + ["--out", f"{tmp_path}/p", "--scale", "quick", "--python", str(stub)]
    t0 = time.time()
    # SIGINT at its default in the child, as in a terminal: a test run from a background job (nohup, CI)
    # inherits it ignored
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    log = tmp_path / "p" / "quick" / "invocations.csv"
    if how != "fails":
        deadline = time.time() + 60
        while not marker.exists() and time.time() < deadline:
            time.sleep(0.05)
        assert marker.exists(), "the stub run never started"
        time.sleep(0.2)
        if how == "killed-alone":
            os.kill(proc.pid, signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGINT if how == "interrupted-group" else signal.SIGTERM)
    text = proc.communicate(timeout=30)[0]            # the stub's sleep 60 must not outlive the run
    want = {"fails": 7, "killed-group": 143, "killed-alone": 143, "interrupted-group": 130}[how]
    # the driver exits with the status it records; make fails (status 2, or dies by the signal it got)
    assert proc.returncode == want if via == "driver" else proc.returncode != 0, text
    assert time.time() - t0 < 30
    rows = [line.split(",") for line in log.read_text().split()]
    assert len(rows) == 1
    start, end, status = float(rows[0][0]), float(rows[0][1]), int(rows[0][2])
    assert t0 - 1 <= start <= end <= time.time() + 1
    assert status == want
    assert start == float((tmp_path / "p" / "started_at").read_text())


def test_bad_input_is_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    r = subprocess.run(DRIVER + ["--out", str(tmp_path / "file")], cwd=ROOT, env=ENV, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and r.stderr.strip().startswith("python3 -m postproc.paper_run: error:")
    assert "is not a folder" in r.stderr and "\n" not in r.stderr.strip()
    r = subprocess.run(DRIVER + ["--out", str(tmp_path), "--jobs", "0"], cwd=ROOT, env=ENV, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "--jobs must be >= 1" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["file"]


def test_make_help_is_the_default_goal():
    """A bare make lists every target with one line and runs nothing else (no setup, no tests)."""
    r = subprocess.run(["make", "-n", "--no-print-directory"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip().splitlines() == [
        ln for ln in r.stdout.strip().splitlines() if "tools/make_help.py" in ln]
    r = subprocess.run(["make", "--no-print-directory"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    listed = {ln.split()[0]: ln.split(None, 1)[1] for ln in r.stdout.splitlines()[2:] if ln.strip()}
    phony = set()
    for f in ["Makefile"] + sorted(os.listdir(os.path.join(ROOT, "mk"))):
        path = os.path.join(ROOT, f if f == "Makefile" else os.path.join("mk", f))
        for ln in open(path):
            if ln.startswith(".PHONY:"):
                phony.update(ln.split(":", 1)[1].split())
    assert phony and phony <= set(listed), phony - set(listed)
    assert all(d != "(no description)" for d in listed.values()), listed
    for t in ("help", "test", "demo", "paper", "paper-plan", "paper-campaigns", "paper-check", "notebook"):
        assert t in listed


def test_make_demo_and_test_unchanged():
    """README's two commands: make demo runs the demo map, its figures and alpha; make test the suite."""
    r = subprocess.run(["make", "-n", "--no-print-directory", "demo", "JOBS=2"], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0
    assert "collision_map.py --executor local --jobs 2 --i monomer --j monomer --out out/demo/monomer__monomer.csv" \
        in r.stdout and "-m postproc.efficiency out/demo/monomer__monomer.csv" in r.stdout
    r = subprocess.run(["make", "-n", "--no-print-directory", "test"], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and any(ln.endswith("-m pytest -q") for ln in r.stdout.splitlines())
    assert shlex.split(r.stdout.splitlines()[0]) == ["bash", "tools/setup.sh"]
