"""Reliability: a user's files are never destroyed, a finished run is never lost, and what cannot be done
is refused in one line before any work (the probe list of a hostile user, part one: inputs).

BAD_INPUTS (tabled in docs/bad_inputs.md): an output folder named as a file, pair ids that are paths,
a table row's --out, trajectory folders of another campaign, zero and NaN quaternions, a step
tolerance below double precision, an output larger than the free space, a grid of 10^8
encounters, stop rules that end an encounter before j can reach i.  The tests below: kept files
numbered (.old, .old.1, ...; three restarts keep all three campaigns), trajectory folders claimed by
their campaign, the end reason of an encounter, the jobs cap of a library, progress before a long
task list.  File systems that are full or read-only: tests/test_reliability_fs.py.
"""
from __future__ import annotations

import json
import os
import sys

import pytest

import bad_inputs as bi
from fakes import disk_encounter

from engines.campaign import CampaignError
from engines.encounter import EncounterOutcome, EncounterSetup, StartPlacement, StopCriteria
from engines.errors import InputError
from engines.studies import collision_map as cm

# names new with these checks are imported inside the tests, so that each test fails on its own on
# code without them (the break-check)
STAMP_NAME = "campaign.json"

MAP = "yade_scripts/collision_map.py"
ENC = "yade_scripts/encounter.py"
SHEAR = "yade_scripts/shear_single.py"
TRAJ = ("t_s", "x_m", "y_m", "z_m", "min_gap_m")


def _table(tmp, row: str):
    (tmp / "pairs.txt").write_text(f"i j\n{row}\n")
    return str(tmp / "pairs.txt")


def _claimed(tmp):
    d = tmp / "traj"
    d.mkdir()
    (d / STAMP_NAME).write_text(json.dumps({"out_csv": "/elsewhere/other.csv", "fingerprint": "f"}))
    return [MAP, "--grid-n", "2", "--out", str(tmp / "m.csv"), "--trajectories", str(d)]


def _unclaimed(tmp):
    d = tmp / "traj"
    d.mkdir()
    (d / "ix0_iy0_rep0.csv").write_text(",".join(TRAJ) + "\n")
    return [MAP, "--grid-n", "2", "--out", str(tmp / "m.csv"), "--trajectories", str(d)]


def _figures_into_file(tmp):
    import synthetic
    path = synthetic.write_campaign(str(tmp / "map.csv"), synthetic.synthetic_campaign(grid_n=4, reps=1))
    (tmp / "afile").write_text("x")
    return ["-m", "postproc.figures", path, "--out", str(tmp / "afile")]


BAD_INPUTS = [
    ("--out names a folder", [MAP, "--grid-n", "2", "--out", "{tmp}"], "is a folder, not a file"),
    ("a pair id that climbs out of --out-dir",
     [MAP, "--grid-n", "2", "--pair-id", "../esc", "--out-dir", "{tmp}/d"], "pair id '../esc' is not a name"),
    ("a pair id with a slash", [MAP, "--grid-n", "2", "--pair-id", "a/b", "--out-dir", "{tmp}/d"], "is not a name"),
    ("a table row whose pair id is a path",
     lambda tmp: [MAP, "--table", _table(tmp, "monomer monomer --pair-id /x"), "--out-dir", str(tmp / "d")],
     "pairs.txt:2: pair id '/x' is not a name"),
    ("a table row with --out",
     lambda tmp: [MAP, "--table", _table(tmp, "monomer monomer --out x.csv"), "--out-dir", str(tmp / "d")],
     "--out is not a row option"),
    ("--out beside --table",
     lambda tmp: [MAP, "--table", _table(tmp, "monomer monomer"), "--out", str(tmp / "x.csv"),
                  "--out-dir", str(tmp / "d")], "with --table each pair goes to"),
    ("a trajectory folder of another campaign", _claimed, "holds the files of another campaign"),
    ("a trajectory folder with files no campaign claims", _unclaimed, "no campaign claims"),
    ("--trajectories under /proc", [MAP, "--grid-n", "2", "--out", "{tmp}/m.csv", "--trajectories", "/proc/xx"],
     "cannot be written"),
    ("--trajectories names a file",
     lambda tmp: [MAP, "--grid-n", "2", "--out", str(tmp / "m.csv"), "--trajectories", str(_afile(tmp))],
     "is not a folder"),
    ("shear run with a zero quaternion", [SHEAR, "--agg", "rod:3", "--quat", "0,0,0,0"],
     "--quat must be a finite, non-zero quaternion"),
    ("shear run with a NaN quaternion", [SHEAR, "--agg", "rod:3", "--quat", "nan,0,0,1"],
     "--quat must be a finite, non-zero quaternion"),
    ("an output larger than the free space", [SHEAR, "--agg", "rod:3", "--strain", "1e13", "--out", "{tmp}/s.csv"],
     "the run is expected to write about"),
    ("a step tolerance below double precision", [ENC, "--step-tol", "1e-14"],
     "the run cannot go on: time step"),
    ("a grid of 10^8 encounters", [MAP, "--grid-n", "10000", "--out", "{tmp}/m.csv"],
     "has 100000000 tasks: its task list and journal alone need about"),
    ("a start the strain limit cannot bring to i", [ENC, "--upstream", "1e6"],
     "the strain limit 20000 ends the encounter before j can reach i"),
    ("a strain limit below the approach", [ENC, "--max-strain", "1e-6"], "ends the encounter before j can reach i"),
    ("a map whose strain limit ends every encounter early",
     [MAP, "--grid-n", "2", "--max-strain", "1", "--out", "{tmp}/m.csv"],
     "4 of 4 encounters cannot end otherwise than 'undetermined'"),
    ("figures into a file", _figures_into_file, "is not a folder"),
]


def _afile(tmp):
    p = tmp / "afile"
    p.write_text("x")
    return p


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_input_is_one_line(desc, case, expected, tmp_path):
    before = sorted(os.listdir(tmp_path))
    out = bi.run_case(case, tmp_path)
    bi.check(out, expected)
    made = set(os.listdir(tmp_path)) - set(before) - {"pairs.txt", "traj", "afile", "map.csv", "map.csv.json"}
    assert not made, f"bad input left files behind: {sorted(made)}"


# --------------------------------------------------------------------------- kept files
def test_move_aside_numbers_and_never_overwrites(tmp_path, capsys):
    from engines.outputs import move_aside
    x = tmp_path / "x.csv"
    for k, text in enumerate(("first", "second", "third")):
        x.write_text(text)
        (tmp_path / "x.csv.json").write_text(text + " sidecar")
        dst = move_aside(str(x), (".json",), label="t")
        assert dst == str(x) + (".old" if k == 0 else f".old.{k}")
    assert [(tmp_path / n).read_text() for n in ("x.csv.old", "x.csv.old.1", "x.csv.old.2")] == \
        ["first", "second", "third"]
    assert (tmp_path / "x.csv.old.1.json").read_text() == "second sidecar"
    assert "x.csv.old.2" in capsys.readouterr().err          # it says where each went


def _fake_encounter(job, task):
    """disk_encounter plus the end column and, when asked, a one-row trajectory file."""
    row = disk_encounter(job, task)
    row["end"] = "contact" if row["outcome"] == "aggregated" else "passed"
    if job.setup.traj_dir:
        cm.write_trajectory(os.path.join(job.setup.traj_dir, cm.trajectory_name(task)),
                            {c: [float(job.setup.seed)] for c in TRAJ})
    return row


@pytest.fixture
def fake_map(monkeypatch):
    """``fake_map(*argv) -> exit status``: collision_map.py in this process, serial, encounters faked."""
    monkeypatch.setattr(cm.EncounterJob, "__call__", _fake_encounter)
    main, _ = bi._program([MAP])

    def run(*argv):
        return main(["--executor", "serial", "--quiet", "--grid-n", "2"] + [str(a) for a in argv])
    return run


def test_older_kept_file_survives(fake_map, tmp_path, capsys):
    """mine in x.csv, older in x.csv.old: both kept (x.csv.old.1 takes mine), and the run says so."""
    x = tmp_path / "x.csv"
    x.write_text("mine\n")
    (tmp_path / "x.csv.old").write_text("older\n")
    assert fake_map("--out", x) == 0
    assert (tmp_path / "x.csv.old").read_text() == "older\n"
    assert (tmp_path / "x.csv.old.1").read_text() == "mine\n"
    assert "x.csv.old.1" in capsys.readouterr().err


def test_three_restarts_keep_all_three(fake_map, tmp_path):
    """gamma = 10, 20, 30 with --restart: each earlier CSV, sidecar and journal kept under its own number."""
    x = tmp_path / "x.csv"
    for rate in (10, 20, 30):
        assert fake_map("--out", x, "--shear-rate", rate, "--restart") == 0
    rates = {n: json.loads((tmp_path / n).read_text())["config"]["shear_rate"]
             for n in ("x.csv.json", "x.csv.old.json", "x.csv.old.1.json")}
    assert rates == {"x.csv.json": 30.0, "x.csv.old.json": 10.0, "x.csv.old.1.json": 20.0}
    journals = [json.loads((tmp_path / n).read_text().splitlines()[0])["meta"]["config"]["shear_rate"]
                for n in ("x.csv.journal.old", "x.csv.journal.old.1", "x.csv.journal")]
    assert journals == [10.0, 20.0, 30.0]


def test_folder_as_out_is_untouched(fake_map, tmp_path):
    d = tmp_path / "D"
    d.mkdir()
    (d / "k").write_text("keep")
    assert fake_map("--out", d) == 2
    assert sorted(os.listdir(tmp_path)) == ["D"] and (d / "k").read_text() == "keep"


# --------------------------------------------------------------------------- trajectories claimed by a campaign
def test_two_campaigns_one_trajectory_folder(fake_map, tmp_path, capsys):
    t = tmp_path / "traj"
    assert fake_map("--out", tmp_path / "a.csv", "--seed", 1, "--trajectories", t) == 0
    files = sorted(p for p in os.listdir(t) if p != STAMP_NAME)
    assert len(files) == 4 and json.loads((t / STAMP_NAME).read_text())["out_csv"] == str(tmp_path / "a.csv")
    assert fake_map("--out", tmp_path / "b.csv", "--seed", 2, "--trajectories", t) == 2
    assert "holds the files of another campaign" in capsys.readouterr().err
    assert not (tmp_path / "b.csv.journal").exists()
    assert all((t / f).read_text().splitlines()[1].startswith("1.0") for f in files)   # a's files, untouched
    assert fake_map("--out", tmp_path / "a.csv", "--seed", 1, "--trajectories", t) == 0   # a resumes
    # a with other parameters: refused without --restart, its old trajectories moved aside with it
    assert fake_map("--out", tmp_path / "a.csv", "--seed", 3, "--trajectories", t) == 2
    assert fake_map("--out", tmp_path / "a.csv", "--seed", 3, "--trajectories", t, "--restart") == 0
    assert (tmp_path / "traj.old" / files[0]).read_text().splitlines()[1].startswith("1.0")
    assert (t / files[0]).read_text().splitlines()[1].startswith("3.0")


def test_claim_is_exclusive(tmp_path):
    from engines.campaign.folders import check_claim, claim
    d = str(tmp_path / "t")
    claim(d, str(tmp_path / "a.csv"), "fa", restart=False)
    claim(d, str(tmp_path / "a.csv"), "fa", restart=False)        # the same campaign again: fine
    with pytest.raises(InputError, match="another campaign"):
        check_claim(d, str(tmp_path / "b.csv"), "fb", restart=True)
    with pytest.raises(CampaignError, match="another campaign"):
        claim(d, str(tmp_path / "b.csv"), "fb", restart=True)


def test_pair_ids_are_names():
    for ok in ("monomer__rod3", "agg6__agg5", "p-1.2_x+y"):
        assert cm.check_pair_id(ok) == ok
    for bad in ("../esc", "a/b", "..", ".hidden", "", "a b", "x" * 201, "a\\b"):
        with pytest.raises(InputError, match="is not a name"):
            cm.check_pair_id(bad)


# --------------------------------------------------------------------------- stop rules, end reason
def test_approach_strain_and_unreachable_stops():
    from engines.encounter import approach_strain, short_step_limit, unreachable_stop
    start = StartPlacement(x0=0.25, y0=0.5, upstream=5.0)
    assert approach_strain(start) == pytest.approx(3.0 / 0.5)          # (upstream - 2) / y0
    assert approach_strain(StartPlacement(y0=0.0)) == float("inf")
    assert approach_strain(StartPlacement(upstream=1.5)) == 0.0
    assert unreachable_stop(EncounterSetup(start)) is None       # the defaults reach i
    assert "strain limit 5" in unreachable_stop(EncounterSetup(start, StopCriteria(max_strain=5.0)))
    assert unreachable_stop(EncounterSetup(start, StopCriteria(max_strain=6.5))) is None
    assert short_step_limit(EncounterSetup(start), 1.0) is None
    assert "--max-steps 5 " in short_step_limit(EncounterSetup(start, StopCriteria(max_steps=5)), 1.0)
    assert short_step_limit(EncounterSetup(start, StopCriteria(max_steps=7)), 1.0) is None


def test_a_short_step_limit_is_warned_about(tmp_path, capsys):
    main, _ = bi._program([ENC])
    assert main(["--max-steps", "3"]) == 0
    out = capsys.readouterr()
    assert "warning: --max-steps 3 ends the encounter before j can reach i" in out.err
    assert "outcome=undetermined end=step limit" in out.out


def test_encounter_row_has_its_end_reason():
    row = EncounterOutcome("undetermined", 3, 1.0, 2.0, 1e-8, 0.1, end="step limit").as_row()
    assert row["end"] == "step limit" and list(row)[:2] == ["outcome", "end"]


# --------------------------------------------------------------------------- bounded work
def test_a_long_task_list_is_announced_before_it_is_built(monkeypatch, tmp_path, capsys):
    def stop(*a, **k):
        raise RuntimeError("building")
    monkeypatch.setattr(cm, "encounter_grid", stop)
    spec = cm.MapSpec(grid_n=150, out=str(tmp_path / "m.csv"))
    with pytest.raises(RuntimeError, match="building"):
        cm.prepare_pair(spec)
    err = capsys.readouterr().err
    assert "22500 encounters (150 x 150 nodes x 1)" in err and "of memory" in err and "of disk" in err


def test_library_jobs_capped_at_cores(monkeypatch, tmp_path, capsys):
    from engines.campaign import ExecutorPool
    from engines.studies import aggregate_library as al
    seen = []

    class Recording(ExecutorPool):          # records the jobs asked for, starts at most 2 workers
        def __init__(self, kind="local", jobs=None):
            seen.append(jobs)
            super().__init__(kind, min(jobs, 2))

        def get(self, n_tasks=1 << 30):
            seen.append(n_tasks)
            return super().get(n_tasks)
    monkeypatch.setattr(al, "ExecutorPool", Recording)
    main, _ = bi._program(["yade_scripts/generate_aggregates.py"])
    status = main(["--out", str(tmp_path / "lib"), "--realisation", "instant", "--n-particles", "30",
                   "--max-size", "5", "--figures", "false", "--jobs", "1000", "--quiet"])
    assert status == 0
    assert all(j <= (os.cpu_count() or 1) for j in seen), seen
    assert "--jobs 1000:" in capsys.readouterr().err


if __name__ == "__main__":     # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
