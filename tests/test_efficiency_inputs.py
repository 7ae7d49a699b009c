"""What ``postproc.efficiency`` reads and refuses: incomplete or restarted campaigns, real error rows,
undecided runs, relative paths (make notebook).

BAD_INPUTS: (description, argv of ``python3 -m postproc.efficiency``, expected message substring),
run in a folder holding the files :func:`make_files` writes (collected for the docs' bad-input table).
"""
import json
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from engines.outputs import write_sidecar
from postproc import efficiency as eff
import synthetic as syn

from paths import ROOT


def _grid(n=4, reps=2, **kw):
    return syn.synthetic_campaign(grid_n=n, reps=reps, hit_radius=0.6, **kw)


def make_files(d):
    """The files BAD_INPUTS name, in folder d."""
    d = str(d)
    p = lambda name: os.path.join(d, name)  # noqa: E731
    open(p("empty.csv"), "w").close()
    with open(p("header.csv"), "w") as fh:
        fh.write(",".join(syn.CAMPAIGN_COLUMNS) + "\n")
    write_sidecar(p("header.csv"), {"status": "running"})
    os.makedirs(p("folder.csv"), exist_ok=True)
    syn.write_campaign(p("running.csv"), _grid(), {**syn.default_meta(4, 2), "status": "running"})
    syn.write_campaign(p("tampered.csv"), _grid(), {**syn.default_meta(4, 2), "csv_sha256": "0" * 64})
    syn.write_campaign(p("short.csv"), _grid(), {**syn.default_meta(4, 2), "n_rows": 99})
    syn.write_campaign(p("other_grid.csv"), _grid(), {**syn.default_meta(8, 2)})
    _grid().to_csv(p("nosidecar.csv"), index=False)
    df = _grid()
    syn.write_campaign(p("dup.csv"), pd.concat([df, df.iloc[:3]]), {**syn.default_meta(4, 2)})
    full = _grid(n=8, reps=1)
    syn.write_campaign(p("quarter.csv"), full[(full["ix"] < 4) & (full["iy"] < 4)], {**syn.default_meta(8, 1)})
    uneven = _grid()
    syn.write_campaign(p("uneven.csv"), uneven.drop(index=[0]), {**syn.default_meta(4, 2), "n_rows": 31})
    syn.write_campaign(p("badside.csv"), _grid())
    with open(p("badside.csv.json"), "w") as fh:
        fh.write("{not json")
    with open(p("binary.csv"), "wb") as fh:
        fh.write(b"\x00\xff\xfe garbage \x00")


BAD_INPUTS_PROGRAM = ["-m", "postproc.efficiency"]
BAD_INPUTS_FILES = make_files
BAD_INPUTS = [
    ("empty CSV", ["empty.csv"], "empty.csv: empty file"),
    ("header-only CSV", ["header.csv"], "header.csv: no rows (a header only)"),
    ("missing file", ["missing.csv"], "missing.csv: no such file"),
    ("a directory", ["folder.csv"], "folder.csv: is a directory"),
    ("a glob matching nothing", ["nothing*.csv"], "no campaign files match"),
    ("not a CSV", ["binary.csv"], "binary.csv: "),
    ("unreadable sidecar", ["badside.csv"], "badside.csv.json: unreadable sidecar"),
    ("sidecar not complete (interrupted or restarted campaign)", ["running.csv"],
     "status 'running', not 'complete'"),
    ("CSV not the one its sidecar describes", ["tampered.csv"], "checksum differs"),
    ("row count differs from the sidecar", ["short.csv"], "32 rows, its sidecar records 99"),
    ("grid size differs from the sidecar", ["other_grid.csv"], "column grid_n = ['4'] differs from its sidecar's 8"),
    ("no sidecar", ["nosidecar.csv"], "no sidecar"),
    ("duplicated (ix, iy, rep) rows", ["dup.csv"], "rows share their (ix, iy, rep)"),
    ("incomplete grid (16 of 64 nodes)", ["quarter.csv"], "16 of 64 grid nodes have runs"),
    ("a node short of repetitions", ["uneven.csv"], "repetitions per node range 1..2, expected 2"),
]


@pytest.fixture
def bad_dir(tmp_path, monkeypatch):
    make_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("what, argv, message", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_is_one_line_naming_the_file(bad_dir, capsys, what, argv, message):
    assert eff.main(argv + ["--n-boot", "0"]) == 2
    out, err = capsys.readouterr()
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("efficiency: error: ")
    assert argv[0] in err and "alpha" not in out


def test_bad_input_from_the_command_line(bad_dir):
    """The module run as users run it: exit status 2, one line, no traceback."""
    r = subprocess.run(["/usr/bin/python3", "-m", "postproc.efficiency", "empty.csv"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=ROOT), timeout=60)
    assert r.returncode == 2 and r.stderr.strip() == "efficiency: error: empty.csv: empty file, not a campaign CSV"


@pytest.mark.parametrize("name, flag", [("running.csv", "--allow-partial"), ("quarter.csv", "--allow-partial"),
                                        ("tampered.csv", "--allow-partial"), ("nosidecar.csv", "--allow-partial"),
                                        ("dup.csv", "--allow-duplicates")])
def test_flags_read_on_purpose_and_label_it(bad_dir, capsys, name, flag):
    assert eff.main([name, "--n-boot", "0", flag]) == 0
    out = capsys.readouterr().out
    alpha_line = next(s for s in out.splitlines() if s.startswith("alpha = "))
    assert alpha_line.endswith(eff.PARTIAL_LABEL) and "CAVEAT: " in out
    c = eff.load_campaign(name, allow_partial=flag == "--allow-partial", allow_duplicates=flag == "--allow-duplicates")
    r = eff.collision_efficiency(c, n_boot=0)
    assert r.caveats and r.to_dict()["caveats"] == c.caveats


def test_complete_campaign_has_no_caveats(tmp_path, capsys):
    path = syn.write_campaign(str(tmp_path / "ok.csv"), _grid())
    assert eff.main([path, "--n-boot", "0"]) == 0
    out = capsys.readouterr().out
    assert "PARTIAL" not in out and "CAVEAT" not in out
    assert eff.load_campaign(path).caveats == []


# ---------------------------------------------------------------------------- the checks on DataFrames

def test_dataframe_duplicates_and_incomplete_grid_are_errors_unless_allowed():
    df = _grid()
    with pytest.raises(eff.CampaignFileError, match=r"share their \(ix, iy, rep\)"):
        eff.collision_efficiency(pd.concat([df, df]), n_boot=0)
    with pytest.raises(eff.CampaignFileError, match="15 of 16 grid nodes"):
        eff.collision_efficiency(df[~((df["ix"] == 3) & (df["iy"] == 3))], n_boot=0)
    r = eff.collision_efficiency(pd.concat([df, df]), n_boot=200, allow_duplicates=True)
    assert r.caveats and r.reps_max == 4
    # the interval of a duplicated campaign is not mistaken for the true one silently
    assert eff.collision_efficiency(df, n_boot=0).caveats == []


# ---------------------------------------------------------------------------- real error rows

def test_error_rows_as_collision_map_writes_them(tmp_path):
    """An error row has empty cells (steps, strain, ...): read, counted and bracketed."""
    df = _grid(n=2, reps=2)
    cols = ["steps", "strain", "t_end_s", "wall_s", "min_gap_m", "max_y_dev"]
    df[cols] = df[cols].astype(object)
    df.loc[0, cols] = None
    df.loc[0, "outcome"] = "error"
    path = syn.write_campaign(str(tmp_path / "err.csv"), df)
    assert ",error,,,,,,," in open(path).read()
    c = eff.load_campaign(path)
    r = eff.collision_efficiency(c, n_boot=0)
    assert r.n_error == 1 and np.isnan(c.df.loc[0, "steps"])
    assert r.alpha_undetermined_miss <= r.alpha <= r.alpha_undetermined_hit


# ---------------------------------------------------------------------------- undecided runs

def test_all_undetermined_interval_contains_every_possible_alpha():
    df = _grid(n=4, reps=1)
    df["outcome"] = "undetermined"
    for pol in eff.UNDETERMINED_POLICIES:
        r = eff.collision_efficiency(df, undetermined=pol, n_boot=100)
        assert (r.alpha_undetermined_miss, r.alpha_undetermined_hit) == (0.0, pytest.approx(1.5))
        assert r.ci_low <= 0.0 and r.ci_high >= 1.5, (pol, r.ci_low, r.ci_high)
        assert r.ci_widened_to_undecided
        assert any("no encounter was decided" in s for s in r.notes)
        assert "widened to the undecided bracket" in eff.format_result(r)


def test_interval_contains_the_undecided_bracket():
    df = _grid(n=6, reps=3, p_undetermined=0.3, seed=4)
    for pol in eff.UNDETERMINED_POLICIES:
        r = eff.collision_efficiency(df, undetermined=pol, n_boot=300)
        assert r.ci_low <= r.alpha_undetermined_miss and r.ci_high >= r.alpha_undetermined_hit
        assert r.ci_low <= r.alpha <= r.ci_high
    clean = eff.collision_efficiency(_grid(n=6, reps=3), n_boot=300)        # nothing undecided: unchanged
    assert not clean.ci_widened_to_undecided
    assert clean.ci_high - clean.ci_low == pytest.approx(2 * 1.959964 * clean.sd, rel=1e-6)


# ---------------------------------------------------------------------------- make notebook

@pytest.mark.slow
def test_make_notebook_with_a_relative_csv(tmp_path):
    pytest.importorskip("nbclient")
    camp = tmp_path / "camp"
    path = syn.write_campaign(str(camp / "rel.csv"), syn.synthetic_campaign(grid_n=6, reps=1, hit_radius=0.7))
    rel = os.path.relpath(path, ROOT)
    out_rel = os.path.relpath(str(tmp_path / "out"), ROOT)
    assert not os.path.isabs(rel)
    r = subprocess.run(["make", "-s", "--no-print-directory", "notebook", f"CSV={rel}", f"OUT={out_rel}"], cwd=ROOT,
                       capture_output=True, text=True, timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    nb = json.load(open(tmp_path / "out" / "postproc" / "collision_efficiency.ipynb"))
    text = "".join(o.get("text", "") if isinstance(o.get("text", ""), str) else "".join(o["text"])
                   for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", []))
    expected = eff.collision_efficiency(eff.load_campaign(path), n_boot=1000).alpha
    assert f"alpha = {expected:.4f}" in text and "SYNTHETIC demo" not in text
    assert os.path.exists(tmp_path / "out" / "postproc" / "rel_map.png")


@pytest.mark.slow
def test_make_notebook_reads_a_partial_campaign_with_the_flag_it_recommends(tmp_path):
    pytest.importorskip("nbclient")
    path = syn.write_campaign(str(tmp_path / "part.csv"), _grid(n=6, reps=2),
                              {**syn.default_meta(6, 2), "status": "running"})
    run = lambda *extra: subprocess.run(["make", "-s", "--no-print-directory", "notebook", f"CSV={path}",  # noqa: E731
                                         f"OUT={tmp_path / 'out'}", *extra], cwd=ROOT, capture_output=True,
                                        text=True, timeout=600, env=dict(os.environ, MPLBACKEND="Agg"))
    r = run()
    assert r.returncode != 0 and "Traceback" not in r.stderr and "--allow-partial" in r.stderr
    assert len([s for s in r.stderr.splitlines() if "error" in s]) <= 2      # the tool's one line (+ make's own)
    r = run("POSTPROC_ARGS=--allow-partial")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    nb = json.load(open(tmp_path / "out" / "postproc" / "collision_efficiency.ipynb"))
    text = "".join(o.get("text", "") if isinstance(o.get("text", ""), str) else "".join(o["text"])
                   for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", []))
    assert "PARTIAL campaign" in text


@pytest.mark.slow
def test_a_failing_notebook_cell_is_one_line(tmp_path, monkeypatch, capsys):
    pytest.importorskip("nbclient")
    import nbformat
    from postproc import notebook
    bad = tmp_path / "bad.ipynb"
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("raise ValueError('a broken cell')")]
    nbformat.write(nb, str(bad))
    monkeypatch.setattr(notebook, "NOTEBOOK", str(bad))
    path = syn.write_campaign(str(tmp_path / "c.csv"), _grid())
    assert notebook.main([path, "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()        # (the kernel may print its own notes before)
    last = err.splitlines()[-1]
    assert "Traceback" not in err and "ValueError: a broken cell" in last and "bad.ipynb" in last
