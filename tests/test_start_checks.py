"""Pure checks before any work: encounter starts in contact, outputs that cannot be written, one-line
script errors.  No yade."""
import dataclasses
import os

import numpy as np
import pytest

from engines.aggregates import builtin_aggregate
from engines.aggregates.morphology import outer_radius
from engines.errors import InputError
from engines.cli import input_errors, run_script
from engines.encounter import (EncounterSetup, StartError, StartPlacement, StopCriteria, any_shape_upstream,
                               body_reach, check_starts, place_pair, start_gap)
from engines.outputs import check_writable
from engines.studies import collision_map as cm

A = 5e-7


def _pair(name_i, name_j):
    ai, aj = builtin_aggregate(name_i, A), builtin_aggregate(name_j, A)
    return ai, aj, outer_radius(ai.centres, A) + outer_radius(aj.centres, A)


def test_body_reach_bounds_the_outer_radius():
    for name in ("monomer", "doublet", "rod:4", "tetrahedron"):
        agg = builtin_aggregate(name, A)
        assert body_reach(agg.centres, A) >= outer_radius(agg.centres, A) * (1 - 1e-12)
    # an L-shaped body: the enclosing sphere is not centred on the centre of mass
    c = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [0, 2, 0]], float) * A
    assert body_reach(c, A) > outer_radius(c, A)
    # the bound behind a library's upstream: reach <= 2 R_out - a for any shape (here a lopsided one)
    lop = np.array([[2 * k, 0, 0] for k in range(5)] + [[0, 2, 0], [0, -2, 0], [0, 0, 2], [0, 0, -2]], float) * A
    for centres in (c, lop, builtin_aggregate("rod:7", A).centres):
        assert body_reach(centres, A) <= 2 * outer_radius(centres, A) - A + 1e-18
    assert any_shape_upstream(A, 2e-9) == 2.0


def test_place_refuses_overlap_and_contact_but_not_a_gap():
    ai, aj, r_sum = _pair("monomer", "monomer")
    with pytest.raises(StartError, match="smallest gap -4.8e-07 m"):
        EncounterSetup(StartPlacement(x0=0.1, y0=0.1, upstream=0.5)).place(ai.centres, aj.centres, r_sum, A)
    touching = StartPlacement(x0=0.0, y0=0.0, upstream=1.0)
    with pytest.raises(StartError):
        EncounterSetup(touching).place(ai.centres, aj.centres, r_sum, A)
    ok = EncounterSetup(StartPlacement(x0=0.0, y0=0.0, upstream=1.01))
    xi, xj = ok.place(ai.centres, aj.centres, r_sum, A)
    assert start_gap(xi, xj, A) == pytest.approx(0.01 * r_sum)
    np.testing.assert_array_equal(np.r_[xi, xj], np.r_[place_pair(ai.centres, aj.centres, r_sum, ok.start)])


def test_check_starts_uses_every_orientation():
    """A rod pair at an upstream where only some orientations touch: the exact check finds them."""
    ai, aj, r_sum = _pair("rod:6", "rod:6")
    along_z = (0.0, 0.0, 0.0, 1.0)                      # builtin rods lie along x
    turn = (0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5))      # x onto z: the rods point at each other
    stop = StopCriteria()
    safe = [EncounterSetup(StartPlacement(x0=0.0, y0=0.0, upstream=0.6, quat_i=along_z, quat_j=along_z), stop)]
    check_starts(ai.centres, aj.centres, A, r_sum, safe)        # side by side at 0.6 r_sum: separated
    bad = safe + [EncounterSetup(StartPlacement(x0=0.0, y0=0.0, upstream=0.6, quat_i=turn, quat_j=turn), stop)]
    with pytest.raises(StartError, match="1 of 2 encounters"):
        check_starts(ai.centres, aj.centres, A, r_sum, bad)


def test_map_refuses_an_upstream_that_cannot_separate(tmp_path):
    spec = cm.MapSpec(grid_n=4, upstream=0.5, out=str(tmp_path / "m.csv"))
    with pytest.raises(InputError, match="upstream 0.5 cannot separate the bodies: 8 of 16"):
        cm.prepare_pair(spec)
    assert os.listdir(tmp_path) == []
    cm.prepare_pair(dataclasses.replace(spec, upstream=1.01))      # every node separated
    spec = cm.MapSpec(i="rod:3", j="tetrahedron", grid_n=3, upstream=1.2, out=str(tmp_path / "m.csv"))
    cm.prepare_pair(spec)                     # the bound from the bodies' reach separates every start


def test_check_writable(tmp_path):
    check_writable(None)
    check_writable(str(tmp_path / "new" / "deeper" / "x.csv"))      # creatable: fine, nothing created
    assert os.listdir(tmp_path) == []
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        check_writable(str(tmp_path / "f" / "x.csv"), "--out")
    with pytest.raises(InputError, match="is a folder, not a file"):
        check_writable(str(tmp_path), "--out")
    with pytest.raises(InputError, match="is not a folder"):
        check_writable(str(tmp_path / "f"), "--out", folder=True)
    check_writable(str(tmp_path / "lib"), folder=True)
    with pytest.raises(InputError, match="no new file can be made"):
        check_writable("/proc/no-such-folder/x.csv")
    assert sorted(os.listdir(tmp_path)) == ["f"]


def test_run_script_one_line_and_status(capsys):
    def body(argv):
        with input_errors("bad: "):
            raise ValueError("two\nlines")
    assert run_script("prog.py", body) == 2
    assert capsys.readouterr().err == "prog.py: error: bad: two lines\n"

    def interrupted(argv):
        raise KeyboardInterrupt
    assert run_script("prog.py", interrupted) == 130

    def failing(argv):                        # a failure is not bad input: it propagates
        raise RuntimeError("bug")
    with pytest.raises(RuntimeError):
        run_script("prog.py", failing)
