"""Every design from the map script and through the readers: ``collision_map.py --design`` refuses what a design
cannot do, ``postproc.efficiency`` reads an adaptive or qmc map (it used to stop at 'grid_n must be >= 1, got 0'),
``postproc.figures`` names the command that reads one.  Maps here are made with a fake encounter (no yade).

BAD_INPUTS: (description, argv or a callable preparing the files and returning the argv, expected message), collected
for docs/bad_inputs.md.
"""
from __future__ import annotations

import dataclasses
import json
import os

import pytest

import bad_inputs as bi
from engines.campaign import CampaignOptions
from engines.studies import adaptive_map as am
from engines.studies import qmc_map
from engines.studies.collision_map import MapSpec
from engines.studies.estimator import EstimatorParams
from engines.studies.qmc import QmcParams
from postproc import efficiency as eff
from postproc import estimator as pest
from test_estimator import DiskJob

MAP = "yade_scripts/collision_map.py"
_OPTS = CampaignOptions(executor="serial", quiet=True)


def _fake(pp):
    return dataclasses.replace(pp, job=DiskJob(**{f.name: getattr(pp.job, f.name) for f in dataclasses.fields(pp.job)}))


def adaptive_file(tmp, name="adaptive.csv", strip_design=False):
    """A finished adaptive map of two monomers (12 encounters in 2 x 2 strata, the case whose normal interval
    left [0, 1.5]); strip_design: its sidecar as written before the "design" key."""
    out = str(tmp / name)
    params = EstimatorParams.orientation_free(strata=2, max_encounters=12, min_batch=4)
    am.run_adaptive(_fake(am.prepare_adaptive(MapSpec(out=out), params)), params, _OPTS)
    if strip_design:
        side = json.load(open(out + ".json"))
        side.pop("design")
        json.dump(side, open(out + ".json", "w"))
    return out


def qmc_file(tmp, name="qmc.csv"):
    out = str(tmp / name)
    params = QmcParams(replicates=4, first_points=4, max_encounters=16)
    qmc_map.run_qmc_prepared(_fake(qmc_map.prepare_qmc(MapSpec(out=out), params)), params, _OPTS)
    return out


def _running_qmc(tmp):
    out = qmc_file(tmp, "running.csv")
    side = json.load(open(out + ".json"))
    json.dump(dict(side, status="running"), open(out + ".json", "w"))
    return ["-m", "postproc.efficiency", out]


def _unknown_design(tmp):
    out = qmc_file(tmp, "odd.csv")
    side = json.load(open(out + ".json"))
    json.dump(dict(side, design="lattice"), open(out + ".json", "w"))
    return ["-m", "postproc.efficiency", out]


def _table(tmp):
    (tmp / "pairs.txt").write_text("i j options\nmonomer monomer --design qmc\n")
    return [MAP, "--table", str(tmp / "pairs.txt"), "--out-dir", str(tmp / "camp")]


BAD_INPUTS = [
    ("qmc design: first stage not a power of 2", [MAP, "--design", "qmc", "--est-first-points", "12", "--out",
                                                  "{tmp}/bad.csv"], "first_points must be a power of 2, got 12"),
    ("qmc design: budget below the first stage", [MAP, "--design", "qmc", "--est-max-encounters", "10", "--out",
                                                  "{tmp}/bad.csv"], "must cover the first stage"),
    ("qmc design: one replicate (no interval)", [MAP, "--design", "qmc", "--est-replicates", "1", "--out",
                                                 "{tmp}/bad.csv"], "replicates must be >= 2, got 1"),
    ("grid option with a sampling design", [MAP, "--design", "adaptive", "--grid-n", "10", "--out", "{tmp}/bad.csv"],
     "--grid-n belongs to --design grid"),
    ("trajectories with a sampling design", [MAP, "--design", "qmc", "--trajectories", "--out", "{tmp}/bad.csv"],
     "--trajectories belongs to --design grid"),
    ("a design chosen in a table row", _table, "--design in a table row"),
    ("figures of an adaptive map", lambda tmp: ["-m", "postproc.figures", adaptive_file(tmp), "--out", str(tmp / "f")],
     "an adaptive map (no grid): postproc.figures needs a grid map; 'python3 -m postproc.efficiency"),
    ("efficiency of a qmc map not complete", _running_qmc, "status 'running', not 'complete'"),
    ("a sidecar naming an unknown design", _unknown_design, "unknown design 'lattice'"),
]


@pytest.mark.parametrize("desc,case,expected", BAD_INPUTS, ids=[d for d, _, _ in BAD_INPUTS])
def test_bad_design_input_is_one_line(desc, case, expected, tmp_path):
    out = bi.run_case(case, tmp_path)
    bi.check(out, expected)
    assert not os.path.exists(tmp_path / "bad.csv") and not os.path.exists(tmp_path / "f")


@pytest.mark.parametrize("strip", [False, True])
def test_efficiency_reads_an_adaptive_map(tmp_path, capsys, strip):
    """An adaptive map's estimate, from its sidecar's design (or, for a sidecar without the key, from grid_n = 0),
    inside [0, 1.5] (the case 'alpha = 0.3000 [-0.0296, 0.6296]' of the normal interval)."""
    out = adaptive_file(tmp_path, strip_design=strip)
    assert pest.design_of_file(out)[0] == "adaptive"
    r = pest.estimate_from_files(out)
    assert 0.0 <= r.ci_low <= r.alpha <= r.ci_high <= 1.5
    assert eff.main([out, "--json", str(tmp_path / "r.json")]) == 0
    text = capsys.readouterr().out
    assert f"alpha = {r.alpha:.4f}" in text and f"interval = [{r.ci_low:.4f}, {r.ci_high:.4f}]" in text
    assert json.load(open(tmp_path / "r.json"))[0]["design"] == "adaptive"


def test_map_design_of_old_sidecars():
    assert pest.map_design({"grid_n": 20}) == "grid"
    assert pest.map_design({"estimator": {}}) == "adaptive"
    assert pest.map_design(None) == "grid"
    assert pest.map_design({"design": "qmc"}) == "qmc"


def test_alpha_table_takes_every_design(tmp_path):
    from postproc.alpha_table import table_row
    q, a = qmc_file(tmp_path), adaptive_file(tmp_path)
    rq, ra = table_row(q), table_row(a)
    e = pest.qmc_from_files(q)
    assert (rq["alpha"], rq["alpha_lo"], rq["alpha_hi"], rq["estimator"]) == (e.alpha, e.ci_low, e.ci_high, "rqmc-sobol")
    assert ra["estimator"] == "adaptive-stratified" and 0 <= ra["alpha_lo"] <= ra["alpha_hi"] <= 1.5
