"""``make paper``: the driver that runs the paper's sections one after another and records the run.

Steps (each a command line run from the repository root, echoed before it runs, its output passed
through; the same scripts and options as the make targets of each step):

1. the demo map (Figs 3-4): ``yade_scripts/collision_map.py --i monomer --j monomer`` on a 10 x 10
   (quick) or 20 x 20 (full) grid with the x0 = 0 deflection runs and their trajectories (Fig 4a:
   ``--trajectories``, demo/monomer__monomer.csv.traj/), then ``postproc.figures`` and
   ``postproc.efficiency`` of it (as ``make demo``) -> WORK/demo/;
2. the rotation runs (Figs 7-8): ``yade_scripts/rotation.py`` -> WORK/rotation/;
3. the plan of the campaigns (``yade_scripts/paper_plan.py``) -> WORK/plan/ (plan.csv, the pair tables
   grid_pairs.txt, adaptive_pairs.txt, check_pairs.txt, maps.txt, setup_pair.txt, sphere_pairs.txt);
3b. the plan's pairs of two single spheres (sphere_pairs.txt: the monomer-monomer pair) by limiting
   trajectories: ``yade_scripts/sphere_alpha.py`` -> WORK/sphere_alpha/<pair_id>.csv (one row: alpha, err,
   alpha_lo, alpha_hi, ...; engines.studies.sphere_alpha.ALPHA_COLUMNS) and <pair_id>.boundary.csv, with sidecars;
4. the grid campaigns: ``collision_map.py --table WORK/plan/grid_pairs.txt`` -> WORK/campaign/ (exit
   status 3, some encounter ended in 'error', does not stop the paper: the CSV is written and the
   table counts them);
5. the adaptive pairs: ``adaptive_map.py`` for each row of WORK/plan/adaptive_pairs.txt (read by
   ``engines.studies.collision_map.read_table``) -> WORK/adaptive/;
6. the set-up picture (Fig 2) of the pair in setup_pair.txt: ``postproc.setup_figure`` -> WORK/setup/;
7. the alpha table of the maps in maps.txt: ``postproc.alpha_table`` -> OUT/alpha_table.csv;
8. the report: ``postproc.paper`` -> OUT/report.md.

WORK is OUT/SCALE: the runs of each scale in their own folder (a map rerun at another resolution
would be refused as 'different parameters').  Every step resumes: run the same command again after a
kill and nothing finished is rerun.

The whole run (``all``) records its span on WORK/invocations.csv when it ends, also when a step fails
or the run is stopped: one line ``start,end,exit status`` (epoch seconds); the report sums the spans
for its wall time.  SIGTERM or SIGINT (Ctrl-C) to the driver is passed on to the running step as
SIGTERM; the driver waits for it, records 143 (SIGTERM) or 130 (SIGINT) and exits with that status.
The other sections (``plan``, ``campaigns``, ``check``: ``make paper-plan``, ``paper-campaigns``,
``paper-check``) record nothing.  ``--dry-run`` prints the command lines and runs and records nothing.

The steps' environment: the driver's own, with OMP_NUM_THREADS=1, OPENBLAS_NUM_THREADS (1 unless
set) and PYTHONPATH (this checkout and YADE's Python folder) set as the make targets set them.

Command line (``make paper`` passes its variables SCALE, PAPER_OUT, PAPER_LIB, PAPER_SUPP, JOBS,
EXECUTOR, PAPER_ARGS, PLAN_ARGS)::

    python3 -m postproc.paper_run [all|plan|campaigns|check] --out out/paper [--scale quick|full]
        [--library data/aggregates] [--supplement DIR] [--jobs K] [--executor local|mpi|serial]
        [--paper-args "..."] [--plan-args "..."] [--dry-run]
"""
from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

from engines.errors import InputError
from engines.studies.collision_map import read_table

__all__ = ["ROOT", "YADEPY", "SECTIONS", "PaperRun", "Runner", "pair_rows", "setup_pair", "step_env",
           "record_invocation", "run_section", "main"]

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YADEPY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
SECTIONS = ("all", "plan", "campaigns", "check")
CAMPAIGN_SCRIPT = "yade_scripts/collision_map.py"
ADAPTIVE_SCRIPT = "yade_scripts/adaptive_map.py"
SPHERE_SCRIPT = "yade_scripts/sphere_alpha.py"
#: collision_map.py's exit status when some encounter ended in 'error' (the CSV is written)
SOME_ERRORS = 3
#: the exit status of a run stopped by each signal (the shell's convention: 128 + signal number)
STOPPED = {signal.SIGTERM: 143, signal.SIGINT: 130}


@dataclass(frozen=True)
class PaperRun:
    """What make paper runs and where (module doc); ``python``: the interpreter of the steps."""

    out: str
    scale: str = "quick"
    library: str = "data/aggregates"
    supplement: Optional[str] = None
    jobs: int = 1
    executor: str = "local"
    paper_args: List[str] = field(default_factory=list)
    plan_args: List[str] = field(default_factory=list)
    python: str = sys.executable
    mpiexec: List[str] = field(default_factory=lambda: ["mpiexec", "--oversubscribe"])
    mpi_np: Optional[int] = None
    demo_extra_y0: str = "1.2,1.5,2,3,4,6"
    rotation_jobs: int = 2
    setup_x0: str = "0.25"
    setup_y0: str = "0.5"

    @property
    def work(self) -> str:
        return os.path.join(self.out, self.scale)

    @property
    def plan(self) -> str:
        return os.path.join(self.work, "plan")

    @property
    def demo_grid_n(self) -> int:
        return 10 if self.scale == "quick" else 20

    def campaign_cmd(self, script: str) -> List[str]:
        """A campaign script's launcher, as make map runs it (EXECUTOR=mpi: under mpiexec, rank 0 the
        campaign, the other ranks its workers)."""
        if self.executor == "mpi":
            return [*self.mpiexec, "-n", str(self.mpi_np or self.jobs), self.python, "-m", "mpi4py.futures", script,
                    "--executor", "mpi"]
        return [self.python, script, "--executor", self.executor, "--jobs", str(self.jobs)]


def step_env(base: Optional[dict] = None) -> dict:
    """The steps' environment (module doc): one BLAS/OpenMP thread per worker, this checkout importable."""
    env = dict(os.environ if base is None else base)
    env["OMP_NUM_THREADS"] = "1"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["PYTHONPATH"] = f"{ROOT}:{YADEPY}"
    return env


def pair_rows(path: str) -> list:
    """The rows (lineno, i, j, [option tokens]) of a pair table the plan wrote; [] for a table with its
    header line only (the plan has no such pair)."""
    try:
        with open(path) as fh:
            lines = [ln for ln in fh.read().splitlines() if shlex.split(ln, comments=True)]
    except OSError as exc:
        raise InputError(f"cannot read table {path!r}: {exc}") from None
    return read_table(path) if len(lines) > 1 else []


def setup_pair(path: str) -> Optional[List[str]]:
    """The pair "i j" of the set-up picture (the plan's setup_pair.txt, shell-quoted), or None."""
    try:
        with open(path) as fh:
            tok = shlex.split(fh.read())
    except OSError as exc:
        raise InputError(f"cannot read the set-up pair {path!r} (run the plan first): {exc}") from None
    if not tok:
        return None
    if len(tok) != 2:
        raise InputError(f"{path}: expected 'i j', got {' '.join(tok)!r}")
    return tok


class Runner:
    """Runs the steps one at a time; a SIGTERM/SIGINT goes on to the running step (see the module doc)."""

    def __init__(self, dry_run: bool = False, env: Optional[dict] = None):
        self.dry_run = dry_run
        self.env = step_env() if env is None else env
        self.child: Optional[subprocess.Popen] = None
        self.stopped: Optional[int] = None        # the exit status of the signal that stopped the run

    def handle(self, signum, frame) -> None:
        self.stopped = STOPPED[signum]
        if self.child is not None and self.child.poll() is None:
            self.child.send_signal(signal.SIGTERM)

    def run(self, cmd: Sequence[str], ok: Sequence[int] = (0,), stdout: Optional[str] = None) -> int:
        """Run one step (cwd: the repository root, no stdin); returns 0, or the status that ends the run
        (a status not in ``ok``, or that of the signal that stopped it)."""
        print(shlex.join(cmd) + (f" > {stdout}" if stdout else ""), flush=True)
        if self.dry_run:
            return 0
        if self.stopped is not None:
            return self.stopped
        out = open(stdout, "w") if stdout else None
        try:
            self.child = subprocess.Popen(list(cmd), cwd=ROOT, env=self.env, stdin=subprocess.DEVNULL, stdout=out)
            if self.stopped is not None:         # the signal came before the step was known to the handler
                self.child.send_signal(signal.SIGTERM)
            rc = self.child.wait()
        finally:
            self.child = None
            if out is not None:
                out.close()
        if self.stopped is not None:
            return self.stopped
        return 0 if rc in ok else (rc if rc > 0 else 128 - rc)

    def mkdir(self, path: str) -> None:
        if not self.dry_run:
            os.makedirs(path, exist_ok=True)


def _plan(p: PaperRun, r: Runner) -> int:
    r.mkdir(p.plan)
    sup = ["--supplement", p.supplement] if p.supplement else []
    return r.run([p.python, "yade_scripts/paper_plan.py", "--library", p.library, *sup, "--out-dir", p.plan,
                  "--scale", p.scale, "--jobs", str(p.jobs), *p.plan_args])


def _adaptive(p: PaperRun, r: Runner, table: str, out_dir: str) -> int:
    if r.dry_run and not os.path.exists(table):
        r.run([*p.campaign_cmd(ADAPTIVE_SCRIPT), "--i", "I", "--j", "J", "OPTIONS...", "--out-dir", out_dir,
               *p.paper_args])
        print(f"  (for each row 'I J OPTIONS...' of {table})")
        return 0
    for _, i, j, opts in pair_rows(table):
        rc = r.run([*p.campaign_cmd(ADAPTIVE_SCRIPT), "--i", i, "--j", j, *opts, "--out-dir", out_dir,
                    *p.paper_args])
        if rc:
            return rc
    return 0


def _sphere_alpha(p: PaperRun, r: Runner) -> int:
    """The plan's pairs of two single spheres by limiting trajectories -> WORK/sphere_alpha/<pair_id>.csv (one
    row: alpha, err, ...) and <pair_id>.boundary.csv, each with its sidecar (a finished one is not rerun)."""
    table, d = os.path.join(p.plan, "sphere_pairs.txt"), os.path.join(p.work, "sphere_alpha")
    rows = [(0, "I", "J", ["--pair-id", "PAIR"])] if r.dry_run and not os.path.exists(table) else pair_rows(table)
    if rows:
        r.mkdir(d)
    for _, i, j, opts in rows:
        pid = opts[opts.index("--pair-id") + 1] if "--pair-id" in opts else f"{i}__{j}"
        rc = r.run([p.python, SPHERE_SCRIPT, "--i", i, "--j", j, *opts, "--quiet",
                    "--alpha-out", os.path.join(d, pid + ".csv"), "--out", os.path.join(d, pid + ".boundary.csv"),
                    *p.paper_args])
        if rc:
            return rc
    return 0


def _campaigns(p: PaperRun, r: Runner) -> int:
    grid = os.path.join(p.plan, "grid_pairs.txt")
    if (r.dry_run and not os.path.exists(grid)) or pair_rows(grid):
        rc = r.run([*p.campaign_cmd(CAMPAIGN_SCRIPT), "--table", grid, "--out-dir", os.path.join(p.work, "campaign"),
                    *p.paper_args], ok=(0, SOME_ERRORS))
        if rc:
            return rc
    return _adaptive(p, r, os.path.join(p.plan, "adaptive_pairs.txt"), os.path.join(p.work, "adaptive"))


def _demo(p: PaperRun, r: Runner) -> int:
    d = os.path.join(p.work, "demo")
    csv = os.path.join(d, "monomer__monomer.csv")
    r.mkdir(d)
    extra = ["--extra-y0", p.demo_extra_y0] if p.demo_extra_y0 else []
    rc = (r.run([*p.campaign_cmd(CAMPAIGN_SCRIPT), "--i", "monomer", "--j", "monomer", "--out", csv, *extra,
                 "--grid-n", str(p.demo_grid_n), "--trajectories"])            # Fig 4a: csv.traj/
          or r.run([p.python, "-m", "postproc.figures", csv, "--out", os.path.join(d, "figures")],
                   stdout=os.path.join(d, "figures.log"))
          or r.run([p.python, "-m", "postproc.efficiency", csv]))
    if not rc and not r.dry_run:
        print(f"CSV:    {csv} (+ .json sidecar)")
        print(f"figure: {os.path.join(d, 'figures', 'monomer__monomer_map.png')}", flush=True)
    return rc


def _setup_figure(p: PaperRun, r: Runner) -> int:
    path = os.path.join(p.plan, "setup_pair.txt")
    pair = ["I", "J"] if r.dry_run and not os.path.exists(path) else setup_pair(path)
    if pair is None:
        print(f"make paper: no pair in {path}: Fig 2 not drawn", flush=True)
        return 0
    r.mkdir(os.path.join(p.work, "setup"))
    return r.run([p.python, "-m", "postproc.setup_figure", "--i", pair[0], "--j", pair[1], "--x0", p.setup_x0,
                  "--y0", p.setup_y0, "--out", os.path.join(p.work, "setup", "fig2_setup.png")])


def _alpha_table_and_report(p: PaperRun, r: Runner, started: int) -> int:
    maps_txt = os.path.join(p.plan, "maps.txt")
    if r.dry_run and not os.path.exists(maps_txt):
        print(f"  (MAPS...: the map CSVs listed in {maps_txt})")
        maps = ["MAPS..."]
    else:
        try:
            with open(maps_txt) as fh:
                maps = fh.read().split()
        except OSError as exc:
            raise InputError(f"cannot read the plan's map list {maps_txt!r} (run the plan first): {exc}") from None
    sup = ["--supplement", p.supplement] if p.supplement else []
    return (r.run([p.python, "-m", "postproc.alpha_table", *maps, "--out", os.path.join(p.out, "alpha_table.csv")])
            or r.run([p.python, "-m", "postproc.paper", "--out", p.out, "--work", p.work, "--scale", p.scale,
                      "--library", p.library, *sup, "--started", str(started)]))


def run_section(section: str, p: PaperRun, r: Runner, started: Optional[int] = None) -> int:
    """Run one section (``all`` is make paper, the others its steps alone); returns the exit status."""
    if section == "plan":
        return _plan(p, r)
    if section == "campaigns":
        return _plan(p, r) or _campaigns(p, r)
    if section == "check":
        if p.scale != "full":
            print(f"make paper-check: SCALE=full only (a third of a {p.scale}-scale grid is below the adaptive "
                  "estimator's pilot)", file=sys.stderr)
            return 2
        return _plan(p, r) or _adaptive(p, r, os.path.join(p.plan, "check_pairs.txt"),
                                        os.path.join(p.work, "adaptive_check"))
    started = int(time.time()) if started is None else started
    return (_demo(p, r) or r.run([p.python, "yade_scripts/rotation.py", "--library", p.library, "--out",
                                  os.path.join(p.work, "rotation"), "--scale", p.scale, "--jobs", str(p.rotation_jobs)])
            or _plan(p, r) or _sphere_alpha(p, r) or _campaigns(p, r) or _setup_figure(p, r)
            or _alpha_table_and_report(p, r, started))


def record_invocation(work: str, start: int, status: int) -> None:
    """Append ``start,end,status`` to WORK/invocations.csv (the report's wall time sums these spans)."""
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(work, "invocations.csv"), "a") as fh:
        fh.write(f"{start},{int(time.time())},{status}\n")


def run_recorded(p: PaperRun, r: Runner) -> int:
    """make paper: every section, its span recorded on WORK/invocations.csv however it ends."""
    os.makedirs(p.work, exist_ok=True)
    start = int(time.time())
    with open(os.path.join(p.out, "started_at"), "w") as fh:
        fh.write(f"{start}\n")
    status = 1                               # an exception of the driver itself
    try:
        status = run_section("all", p, r, start)
    except InputError:                       # e.g. an unreadable pair table: one line, status 2
        status = 2
        raise
    finally:
        record_invocation(p.work, start, status)
    return status


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.paper_run", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("section", nargs="?", choices=SECTIONS, default="all",
                   help="all: make paper (default); plan, campaigns, check: make paper-plan, paper-campaigns, "
                        "paper-check")
    p.add_argument("--out", required=True, help="the paper folder (PAPER_OUT); the runs go to OUT/SCALE")
    p.add_argument("--scale", choices=("quick", "full"), default="quick")
    p.add_argument("--library", default="data/aggregates", help="the aggregate library (PAPER_LIB)")
    p.add_argument("--supplement", default=None, help="the supplementary library (PAPER_SUPP; empty: none)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (JOBS)")
    p.add_argument("--executor", choices=("local", "mpi", "serial"), default="local", help="EXECUTOR")
    p.add_argument("--mpiexec", default="mpiexec --oversubscribe",
                   help="the MPI launcher and its flags (EXECUTOR=mpi; make passes MPIEXEC MPIEXEC_FLAGS)")
    p.add_argument("--mpi-np", type=int, default=None, help="MPI ranks (default: --jobs)")
    p.add_argument("--paper-args", default="", help="run options of every campaign encounter (PAPER_ARGS)")
    p.add_argument("--plan-args", default="", help="options of yade_scripts/paper_plan.py (PLAN_ARGS)")
    p.add_argument("--demo-extra-y0", default="1.2,1.5,2,3,4,6", help="the demo's x0 = 0 runs (DEMO_EXTRA_Y0)")
    p.add_argument("--rotation-jobs", type=int, default=2, help="processes of the rotation runs (ROT_JOBS)")
    p.add_argument("--setup-x0", default="0.25", help="the set-up picture's start point x0 (X0)")
    p.add_argument("--setup-y0", default="0.5", help="the set-up picture's start point y0 (Y0)")
    p.add_argument("--python", default=sys.executable, help="the interpreter of the steps (default: this one)")
    p.add_argument("-n", "--dry-run", action="store_true", help="print the command lines; run and record nothing")
    return p


def _main(argv) -> int:
    a = build_parser().parse_args(argv)
    if os.path.realpath(os.getcwd()) != os.path.realpath(ROOT):
        # the steps run in the checkout (their scripts' paths are relative to it) and the driver reads the
        # plan's files from here: relative paths given elsewhere are the caller's, made absolute
        a.out, a.library = os.path.abspath(a.out), os.path.abspath(a.library)
        a.supplement = os.path.abspath(a.supplement) if a.supplement else a.supplement
    if a.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {a.jobs}")
    if a.section == "all" and not a.dry_run and os.path.exists(a.out) and not os.path.isdir(a.out):
        raise InputError(f"--out {a.out!r} is not a folder")
    p = PaperRun(out=a.out, scale=a.scale, library=a.library, supplement=a.supplement or None, jobs=a.jobs,
                 executor=a.executor, paper_args=shlex.split(a.paper_args), plan_args=shlex.split(a.plan_args),
                 python=a.python, mpiexec=shlex.split(a.mpiexec), mpi_np=a.mpi_np, demo_extra_y0=a.demo_extra_y0,
                 rotation_jobs=a.rotation_jobs, setup_x0=a.setup_x0, setup_y0=a.setup_y0)
    r = Runner(dry_run=a.dry_run)
    for s in STOPPED:
        signal.signal(s, r.handle)
    if a.section == "all" and not a.dry_run:
        return run_recorded(p, r)
    return run_section(a.section, p, r)


def main(argv: Optional[Sequence[str]] = None) -> int:
    from engines.cli import run_script
    return run_script("python3 -m postproc.paper_run", _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
