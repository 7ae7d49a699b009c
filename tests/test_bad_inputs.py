"""Bad input to the encounter, shear and library scripts: one line, exit status 2, before any work
(starts in contact, outputs that cannot be written, bad options and files, solves too large for the
memory); and docs/bad_inputs.md is the table of every BAD_INPUTS list.

The case format and how a case runs: tests/bad_inputs.py.
"""
import os

import numpy as np
import pytest

import bad_inputs as bi

pytest.importorskip("yade", reason="the scripts import yade (installed by `make setup`)")

ENC = "yade_scripts/encounter.py"
SHEAR = "yade_scripts/shear_single.py"
LIB = "yade_scripts/generate_aggregates.py"
MAP = "yade_scripts/collision_map.py"


def _a_file(tmp):
    p = tmp / "afile"
    p.write_text("not a folder\n")
    return p


def _overlapping(tmp):
    p = tmp / "overlap.csv"
    p.write_text("x,y,z,radius\n0,0,0,5e-7\n9e-7,0,0,5e-7\n")
    return p


def _big(tmp):
    """10^4 touching spheres on a cubic lattice (a valid aggregate)."""
    from engines.aggregates import save_aggregate
    n = 22
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)[:10_000] * 1e-6
    p = tmp / "big.csv"
    save_aggregate(p, g, 5e-7)
    return p


BAD_INPUTS = [
    ("spheres start overlapping",
     [ENC, "--upstream", "0.5", "--x0", "0.1", "--y0", "0.1"], "the bodies start in contact or overlapping"),
    ("a map whose upstream cannot separate the bodies",
     [MAP, "--grid-n", "4", "--upstream", "0.5", "--out", "{tmp}/map.csv"], "upstream 0.5 cannot separate the bodies"),
    ("output folder is a file",
     lambda tmp: [SHEAR, "--agg", "rod:6", "--out", str(_a_file(tmp) / "x.csv")], "is not a folder"),
    ("output folder cannot take files",
     [SHEAR, "--agg", "rod:6", "--out", "/proc/no-such-folder/x.csv"], "cannot be written"),
    ("trajectory is a folder", [ENC, "--trajectory", "{tmp}"], "is a folder, not a file"),
    ("outcome and trajectory the same file",
     [ENC, "--out", "{tmp}/r.csv", "--trajectory", "{tmp}/r.csv"], "name the same file"),
    ("library folder is a file", lambda tmp: [LIB, "--out", str(_a_file(tmp))], "is not a folder"),
    ("negative contact gap", [ENC, "--contact-gap", "-1"], "StopCriteria.contact_gap must be > 0"),
    ("unknown builtin aggregate", [ENC, "--i", "rod:0"], "rod"),
    ("missing aggregate file", [ENC, "--j", "{tmp}/missing.csv"], "is neither a builtin"),
    ("aggregate file is a folder", [ENC, "--j", "{tmp}"], "cannot read aggregate file"),
    ("overlapping spheres in an aggregate file",
     lambda tmp: [ENC, "--i", str(_overlapping(tmp))], "overlap"),
    ("quaternion of zero length", [ENC, "--quat-i", "0,0,0,0"], "non-zero quaternion"),
    ("negative strain", [SHEAR, "--strain", "-1"], "--strain must be finite and > 0"),
    ("quaternion with 2 numbers", [SHEAR, "--quat", "1,2"], "--quat needs 4 numbers"),
    ("negative shear rate", [SHEAR, "--shear-rate", "-5"], "shear_rate"),
    ("library of aggregates of size 0", [LIB, "--out", "{tmp}/lib", "--max-size", "0"],
     "max_size must be an integer >= 2"),
    ("a library whose upstream cannot separate every shape",
     [LIB, "--out", "{tmp}/lib", "--upstream", "1.5"], "a library needs --upstream >= 2"),
    ("a library with encounters too large for the memory",
     [LIB, "--out", "{tmp}/lib", "--max-size", "6000"], "the largest DEM encounter (--max-size 6000) of 11998"),
    ("aggregate of 10^4 spheres", lambda tmp: [SHEAR, "--agg", str(_big(tmp))], "GiB for its dense"),
    ("encounter with an aggregate of 10^4 spheres",
     lambda tmp: [ENC, "--i", str(_big(tmp))], "an encounter of 10001 spheres needs about"),
]


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_input_is_one_line(desc, case, expected, tmp_path):
    out = bi.run_case(case, tmp_path)
    bi.check(out, expected)
    assert os.listdir(tmp_path) == [] or all(f in ("afile", "big.csv", "overlap.csv") for f in os.listdir(tmp_path)), \
        f"bad input left files behind: {os.listdir(tmp_path)}"


def test_doc_is_current():
    """docs/bad_inputs.md lists every case of every BAD_INPUTS list, in order, with a message containing the
    expected text (cheap: the programs are not run; the tests above run them).  Regenerate: make bad-inputs-doc."""
    rows = bi.parse(bi.DOC.read_text(encoding="utf-8"))
    cases = bi.collect()
    want = []
    for source, desc, case, expected in cases:
        with bi.fresh_tmp() as tmp:
            o = bi.run_case(case, tmp, execute=False)
        want.append((source, desc, o, expected))
    assert len(rows) == len(want), f"{len(rows)} rows for {len(want)} cases: run `make bad-inputs-doc`"
    for (shown, message, where), (source, desc, o, expected) in zip(rows, want):
        ref = bi.row(source, desc, bi.Outcome(o.shown, None, expected)).split(" | ")
        assert shown == ref[0].lstrip("| "), f"stale input {shown!r}: run `make bad-inputs-doc`"
        assert where == ref[2].rstrip(" |\n"), f"stale case {where!r}: run `make bad-inputs-doc`"
        assert expected in bi.unquote(message), f"{where}: {expected!r} not in {message!r}: run `make bad-inputs-doc`"
