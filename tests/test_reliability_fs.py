"""Reliability, part two: full and read-only file systems (the probe list of a hostile user).

Real file systems where the tests run as root: a small tmpfs mounted for the test (filled up, or
remounted read-only), unmounted after it.  Elsewhere those tests skip, and the same failures are
simulated by monkeypatching the os-level calls (``os.fsync`` raising ENOSPC, a journal ``open``
raising EACCES, the CSV writer raising ENOSPC), which run everywhere.  Every case: one line and
exit status 2, and the finished work kept (the journal resumes exactly; a finished single run is in
a named rescue file).
"""
from __future__ import annotations

import errno
import json
import os
import subprocess
import uuid

import pandas as pd
import pytest

import bad_inputs as bi
from test_reliability import TRAJ, _fake_encounter

from engines import outputs
from engines.campaign import journal as journal_mod
from engines.campaign import runner as runner_mod
from engines.studies import collision_map as cm


def save_or_rescue(*a, **k):        # imported on use: each test fails on its own on code without it
    return outputs.save_or_rescue(*a, **k)


def _output_error():
    from engines.errors import OutputError
    return OutputError

MAP = "yade_scripts/collision_map.py"


def _mount(where, size: str) -> bool:
    where.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def small_fs(tmp_path):
    """``small_fs(size) -> Path``: a fresh tmpfs of ``size`` mounted under tmp_path (root only: else skip)."""
    mounted = []

    def make(size: str = "4m"):
        where = tmp_path / f"fs-{uuid.uuid4().hex[:6]}"
        if not _mount(where, size):
            pytest.skip("a tmpfs cannot be mounted here (not root): the simulated tests below cover it")
        mounted.append(where)
        return where
    yield make
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _fill(folder) -> None:
    """Fill the file system of ``folder`` to the last byte."""
    with open(os.path.join(folder, "filler"), "ab", buffering=0) as fh:
        for n in (65536, 4096, 512, 1):
            try:
                while fh.write(b"\0" * n):
                    pass
            except OSError:
                pass


def _remount_ro(where) -> None:
    subprocess.run(["mount", "-o", "remount,ro", str(where)], check=True, capture_output=True)


@pytest.fixture
def fake_map(monkeypatch, capsys):
    """``fake_map(*argv) -> (status, stderr)``: collision_map.py in this process, serial, encounters faked."""
    monkeypatch.setattr(cm.EncounterJob, "__call__", _fake_encounter)
    main, _ = bi._program([MAP])

    def run(*argv):
        capsys.readouterr()
        status = main(["--executor", "serial", "--quiet", "--grid-n", "3"] + [str(a) for a in argv])
        return status, capsys.readouterr().err
    return run


def _one_line(err: str, text: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and text in lines[-1], err
    assert "Traceback" not in err, err


# --------------------------------------------------------------------------- real file systems (root)
def test_map_onto_a_full_disk_is_refused(small_fs, fake_map):
    fs = small_fs("4m")
    _fill(fs)
    status, err = fake_map("--out", fs / "m.csv")
    assert status == 2
    _one_line(err, "No space left on device")
    assert sorted(os.listdir(fs)) == ["filler"]


def test_disk_fills_during_a_campaign(small_fs, fake_map, monkeypatch, tmp_path):
    """The journal write that meets a full disk stops the campaign in one line; the journal stays
    intact and, once there is room, the same command resumes to the same CSV as an undisturbed run."""
    fs = small_fs("4m")
    calls = []

    def filling(job, task):
        calls.append(task.key)
        if len(calls) == 5:
            _fill(fs)
        return _fake_encounter(job, task)
    monkeypatch.setattr(cm.EncounterJob, "__call__", filling)
    status, err = fake_map("--out", fs / "m.csv")
    assert status == 2
    _one_line(err, "cannot be written (No space left on device)")
    header, entries, good = journal_mod.read_journal(str(fs / "m.csv.journal"))
    assert header is not None and len(entries) == 4 and good == os.path.getsize(fs / "m.csv.journal")
    os.unlink(fs / "filler")
    assert fake_map("--out", fs / "m.csv")[0] == 0
    assert fake_map("--out", tmp_path / "ref.csv")[0] == 0
    a, b = pd.read_csv(fs / "m.csv"), pd.read_csv(tmp_path / "ref.csv")
    assert a.drop(columns="wall_s").equals(b.drop(columns="wall_s"))


def test_read_only_file_system(small_fs, fake_map, tmp_path):
    """Outputs, trajectories and figures onto a read-only file system: refused before any work; a
    campaign whose folder turned read-only is refused on resume with its journal intact."""
    fs = small_fs("4m")
    assert fake_map("--out", fs / "done.csv")[0] == 0
    journal = (fs / "done.csv.journal").read_bytes()
    _remount_ro(fs)
    for argv in (["--out", fs / "m.csv"], ["--out", tmp_path / "m.csv", "--trajectories", fs / "t"],
                 ["--out", fs / "done.csv", "--restart"]):
        status, err = fake_map(*argv)
        assert status == 2
        _one_line(err, "Read-only file system")
    assert (fs / "done.csv.journal").read_bytes() == journal
    import synthetic
    path = synthetic.write_campaign(str(tmp_path / "map.csv"), synthetic.synthetic_campaign(grid_n=4, reps=1))
    out = bi.run_case(["-m", "postproc.figures", path, "--out", str(fs / "figs")], tmp_path)
    assert out.status == 2 and "Read-only file system" in out.message


def test_shear_run_rescued_when_the_disk_fills(small_fs, monkeypatch, tmp_path, capsys):
    """The disk fills while the run computes: the finished time series goes to a named rescue file."""
    from engines.yade import runs
    fs = small_fs("4m")
    rescue = tmp_path / "rescue"
    rescue.mkdir()
    monkeypatch.setenv("SHEARAGG_RESCUE_DIR", str(rescue))
    real = runs.run_shear_single

    def run_then_fill(*a, **k):
        r = real(*a, **k)
        _fill(fs)
        return r
    monkeypatch.setattr(runs, "run_shear_single", run_then_fill)
    main, _ = bi._program(["yade_scripts/shear_single.py"])
    status = main(["--agg", "rod:3", "--strain", "2", "--out", str(fs / "s.csv")])
    err = capsys.readouterr().err
    assert status == 2
    _one_line(err, "could not be written to")
    saved = [p for p in os.listdir(rescue) if p.endswith(".csv")]
    assert len(saved) == 1 and saved[0].startswith("s.rescue-") and str(rescue / saved[0]) in err
    assert len(pd.read_csv(rescue / saved[0])) > 0
    assert json.loads((rescue / (saved[0] + ".json")).read_text())["agg"] == "rod:3"


# --------------------------------------------------------------------------- simulated (everywhere)
def _enospc(*a, **k):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_simulated_full_disk_in_the_journal(fake_map, monkeypatch, tmp_path):
    """os.fsync raising ENOSPC on the 5th journal line: one line, exit 2, the journal holds the four
    lines before (no torn line); the resume completes to the undisturbed CSV."""
    real, n = os.fsync, []

    def fsync(fd):
        if os.path.realpath(f"/proc/self/fd/{fd}").endswith(".journal"):
            n.append(fd)
            if len(n) == 6:          # the header, four tasks, then the disk is full
                _enospc()
        return real(fd)
    monkeypatch.setattr(os, "fsync", fsync)
    status, err = fake_map("--out", tmp_path / "m.csv")
    monkeypatch.setattr(os, "fsync", real)
    assert status == 2
    _one_line(err, "cannot be written (No space left on device); every task finished before is kept")
    _, entries, good = journal_mod.read_journal(str(tmp_path / "m.csv.journal"))
    assert len(entries) == 4 and good == os.path.getsize(tmp_path / "m.csv.journal")
    assert fake_map("--out", tmp_path / "m.csv")[0] == 0
    assert fake_map("--out", tmp_path / "ref.csv")[0] == 0
    a, b = pd.read_csv(tmp_path / "m.csv"), pd.read_csv(tmp_path / "ref.csv")
    assert a.drop(columns="wall_s").equals(b.drop(columns="wall_s"))


def test_simulated_full_disk_at_the_csv(fake_map, monkeypatch, tmp_path):
    monkeypatch.setattr(runner_mod, "write_csv_rows", _enospc)
    status, err = fake_map("--out", tmp_path / "m.csv")
    assert status == 2
    _one_line(err, "all 9 tasks are finished and kept in")
    monkeypatch.undo()
    monkeypatch.setattr(cm.EncounterJob, "__call__", _fake_encounter)
    assert fake_map("--out", tmp_path / "m.csv")[0] == 0
    side = json.loads((tmp_path / "m.csv.json").read_text())
    assert side["status"] == "complete" and side["ran_this_session"] == 0      # nothing ran again


def test_simulated_read_only_journal(fake_map, monkeypatch, tmp_path):
    assert fake_map("--out", tmp_path / "m.csv")[0] == 0

    def ro_open(path, *a, **k):
        if str(path).endswith(".journal"):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return open(path, *a, **k)
    monkeypatch.setattr(journal_mod, "open", ro_open, raising=False)
    status, err = fake_map("--out", tmp_path / "m.csv", "--shear-rate", "20", "--restart")
    assert status == 2
    _one_line(err, "cannot be opened for writing (Permission denied)")


def test_save_or_rescue(monkeypatch, tmp_path):
    rescue = tmp_path / "r"
    rescue.mkdir()
    monkeypatch.setenv("SHEARAGG_RESCUE_DIR", str(rescue))
    target = str(tmp_path / "full" / "x.csv")

    def save(path):
        if path == target:
            _enospc()
        outputs.write_csv_rows(path, TRAJ, [{c: 1.0 for c in TRAJ}])
    with pytest.raises(_output_error(), match=r"could not be written to .*x.csv \(No space left on device\); it is saved in"):
        save_or_rescue(save, target)
    assert [p.startswith("x.rescue-") for p in os.listdir(rescue)] == [True]
    with pytest.raises(_output_error(), match="it is lost"):
        save_or_rescue(_enospc, target)
    assert save_or_rescue(save, str(tmp_path / "ok.csv")) == str(tmp_path / "ok.csv")


def test_output_folder_replaced_by_a_file_during_the_run(monkeypatch, tmp_path):
    """The real writer onto a folder that became a file: the result goes to the rescue folder."""
    rescue = tmp_path / "r"
    rescue.mkdir()
    monkeypatch.setenv("SHEARAGG_RESCUE_DIR", str(rescue))
    (tmp_path / "gone").write_text("a file now")
    target = str(tmp_path / "gone" / "x.csv")
    with pytest.raises(_output_error(), match="it is saved in"):
        save_or_rescue(lambda p: outputs.write_csv_rows(p, TRAJ, [{c: 2.0 for c in TRAJ}]), target)
    (saved,) = os.listdir(rescue)
    assert pd.read_csv(rescue / saved)["t_s"].tolist() == [2.0]
