"""The population balance's command line (``python3 -m postproc.pbe``): a run from a constant alpha and from an
alpha table (its particle-cluster pairs when no correlation can be fitted), and the inputs it refuses.

BAD_INPUTS: (description, argv of ``python3 -m postproc.pbe``, expected message substring), run in a folder
holding the files :func:`make_files` writes (collected for the docs' bad-input table).
"""
import json
import os
import subprocess

import pandas as pd
import pytest

from postproc import alpha_table as at
from postproc import pbe

from paths import ROOT

A = 5e-7


def _table(n_i=(2, 5, 10), alpha=(0.13, 0.08, 0.05)) -> pd.DataFrame:
    rows = []
    for n, a in zip(n_i, alpha):
        rows.append({"pair_id": f"p{n}", "file_i": f"agg{n}.csv", "file_j": "monomer", "n_i": n, "n_j": 1,
                     "mass_ratio": float(n), "sa_i": 1.0 + 0.2 * n, "sa_j": 1.0, "r_out_i_m": A * 1.34 * n ** 0.594,
                     "r_out_j_m": A, "alpha": a, "alpha_lo": a * 0.8, "alpha_hi": a * 1.2, "alpha_bracket_lo": a * 0.8,
                     "alpha_bracket_hi": a * 1.2, "level": 0.95, "interval": "bootstrap", "encounters": 400,
                     "estimator": "grid", "n_undetermined": 0, "n_error": 0, "vdw_cutoff_m": 2e-8,
                     "retardation": "schenkel-kitchener", "model_hash": "0" * 16, "source_csv": f"p{n}.csv"})
    return pd.DataFrame(rows, columns=list(at.TABLE_COLUMNS))


def make_files(d):
    """The files BAD_INPUTS name, in folder d."""
    d = str(d)
    _table().to_csv(os.path.join(d, "table.csv"), index=False)
    _table(n_i=(4,), alpha=(0.1,)).to_csv(os.path.join(d, "one_pair.csv"), index=False)
    _table().iloc[:0].to_csv(os.path.join(d, "header.csv"), index=False)
    _table().drop(columns=["alpha"]).to_csv(os.path.join(d, "no_alpha.csv"), index=False)
    open(os.path.join(d, "empty.csv"), "w").close()
    os.makedirs(os.path.join(d, "lib"), exist_ok=True)
    os.makedirs(os.path.join(d, "emptylib"), exist_ok=True)
    open(os.path.join(d, "emptylib", "summary.csv"), "w").close()
    os.makedirs(os.path.join(d, "oddlib"), exist_ok=True)
    pd.DataFrame({"n": [2, 3]}).to_csv(os.path.join(d, "oddlib", "summary.csv"), index=False)
    os.makedirs(os.path.join(d, "folder.csv"), exist_ok=True)


LAW = ["--radius-law", "1.34,0.594"]
BAD_INPUTS_PROGRAM = ["-m", "postproc.pbe"]
BAD_INPUTS_FILES = make_files
BAD_INPUTS = [
    ("no alpha given", ["--out", "p.csv"] + LAW, "one of the arguments --alpha --alpha-table is required"),
    ("alpha 0", ["--alpha", "0", "--out", "p.csv"] + LAW, "alpha must be a number in (0, 1], got 0.0"),
    ("alpha above 1", ["--alpha", "1.5", "--out", "p.csv"] + LAW, "alpha must be a number in (0, 1], got 1.5"),
    ("alpha not a number", ["--alpha", "nan", "--out", "p.csv"] + LAW, "alpha must be a number in (0, 1], got nan"),
    ("a constant alpha without a radius law", ["--alpha", "0.3", "--out", "p.csv"], "no radius law: give --library"),
    ("a radius law of one number", ["--alpha", "0.3", "--radius-law", "1.3", "--out", "p.csv"],
     "--radius-law: expected PREFACTOR,EXPONENT, got '1.3'"),
    ("a negative radius-law exponent", ["--alpha", "0.3", "--radius-law", "1.3,-0.5", "--out", "p.csv"],
     "RadiusLaw: exponent must be finite and > 0, got -0.5"),
    ("a library folder without summary.csv", ["--alpha", "0.3", "--library", "lib", "--out", "p.csv"],
     "--library lib: no summary.csv there"),
    ("a library whose summary.csv is empty", ["--alpha", "0.3", "--library", "emptylib", "--out", "p.csv"],
     "summary.csv: not a library summary"),
    ("a library summary without R_out", ["--alpha", "0.3", "--library", "oddlib", "--out", "p.csv"],
     "summary.csv: needs rows with columns n, r_out_m, sa"),
    ("an alpha table that does not exist", ["--alpha-table", "missing.csv", "--out", "p.csv"],
     "--alpha-table missing.csv: no such file"),
    ("an empty alpha table", ["--alpha-table", "empty.csv", "--out", "p.csv"], "empty.csv: not an alpha table"),
    ("a header-only alpha table", ["--alpha-table", "header.csv", "--out", "p.csv"], "header.csv: no rows"),
    ("an alpha table without its alpha column", ["--alpha-table", "no_alpha.csv", "--out", "p.csv"],
     "missing columns ['alpha']"),
    ("an alpha table of one pair", ["--alpha-table", "one_pair.csv", "--out", "p.csv"] + LAW,
     "fewer than two particle-cluster pairs"),
    ("a grid short of 1e4 spheres", ["--alpha", "0.3", "--max-size", "100", "--out", "p.csv"] + LAW,
     "max_size must lie in [1e4, 1e12] primary spheres, got 100.0"),
    ("a grid ratio above 2", ["--alpha", "0.3", "--grid-ratio", "3", "--out", "p.csv"] + LAW,
     "grid_ratio must lie in (1, 2], got 3.0"),
    ("a volume fraction of 0", ["--alpha", "0.3", "--volume-fraction", "0", "--out", "p.csv"] + LAW,
     "volume_fraction must be a number in (0, 0.74], got 0.0"),
    ("a loss limit of 10 %", ["--alpha", "0.3", "--loss-limit", "0.1", "--out", "p.csv"] + LAW,
     "loss_limit must be a number in (0, 0.01], got 0.1"),
    ("one output time", ["--alpha", "0.3", "--times", "1", "--out", "p.csv"] + LAW,
     "times must be an integer in [2, 100000], got 1"),
    ("an output that is a folder", ["--alpha", "0.3", "--out", "folder.csv"] + LAW, "is a folder, not a file"),
]


@pytest.fixture
def files(tmp_path, monkeypatch):
    make_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("what, argv, message", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_is_one_line(files, capsys, what, argv, message):
    before = sorted(os.listdir(files))
    try:
        status = pbe.main(argv)
    except SystemExit as exc:                     # argparse's own errors: usage + one line
        status = exc.code
    out, err = capsys.readouterr()
    assert status == 2 and message in err and "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith(("pbe: error: ", "python3 -m postproc.pbe: error: "))
    assert len(err.strip().splitlines()) == 1 or what == "no alpha given"
    assert sorted(os.listdir(files)) == before                                   # nothing written


def test_a_run_from_an_alpha_table(files):
    """The module as users run it: the table's 3 pairs are too few for the correlation's 3 parameters, so its
    particle-cluster pairs give alpha; R_out(n) from the table's aggregates; CSV + sidecar + figure."""
    r = subprocess.run(["/usr/bin/python3", "-m", "postproc.pbe", "--alpha-table", "table.csv", "--max-size", "1e4",
                        "--times", "20", "--out", "out/p.csv", "--figure", "out/p.png"], cwd=files, capture_output=True,
                       text=True, env=dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1"), timeout=300)
    assert r.returncode == 0, r.stderr
    assert "mass retained 0.99900" in r.stdout and "alpha from the table (particle-cluster pairs)" in r.stdout
    df = pd.read_csv(files / "out" / "p.csv")
    assert set(df["curve"]) == {"alpha = 1", "alpha from the table (particle-cluster pairs)"}
    assert (df.groupby("curve")["gamma_t"].count() == 20).all() and df["mass_retained"].min() >= 0.999 - 1e-9
    side = json.load(open(files / "out" / "p.csv.json"))
    assert side["radius_law"]["fitted_on_sizes"] == [2, 10] and side["radius_law"]["r1_over_a"] == pytest.approx(1)
    assert side["extrapolated"]["alpha from the table (particle-cluster pairs)"]["alpha"]["data_largest_size"] == 10
    assert side["size_grid"]["largest_pivot"] >= 1e4 and side["alpha"]["q_range"] == [2.0, 10.0]
    assert os.path.getsize(files / "out" / "p.png") > 5000 and os.path.exists(files / "out" / "p.png.json")
