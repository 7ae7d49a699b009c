"""The layout's promises: layering, one definition per concept, options generated from the dataclasses,
named flows, no import side effects of the YADE adapters."""
import dataclasses
import os
import re
import subprocess

import numpy as np
import pytest

from engines.cli import add_run_options, add_stop_options, config_from_args, stop_from_args
from engines.config import RunConfig
from engines.encounter import StartPlacement, StopCriteria
from engines.flows import FLOWS, LinearFlow, PureExtension, SimpleShear, named_flow

from paths import PY, ROOT, YADEPY


def _python_files(*folders):
    for folder in folders:
        for d, _, files in os.walk(os.path.join(ROOT, folder)):
            for f in files:
                if f.endswith(".py"):
                    yield os.path.join(d, f)


def test_only_the_adapters_and_scripts_import_yade():
    pattern = re.compile(r"^\s*(import yade\b|from yade\b)", re.M)
    offenders = [os.path.relpath(p, ROOT) for p in _python_files("engines", "postproc")
                 if pattern.search(open(p).read())
                 and not os.path.relpath(p, ROOT).startswith(os.path.join("engines", "yade") + os.sep)]
    assert offenders == []


def test_no_test_helpers_in_the_library():
    offenders = [os.path.relpath(p, ROOT) for p in _python_files("engines")
                 if re.search(r"^(class|def) (Fake|fake_)", open(p).read(), re.M)]
    assert offenders == []


def test_no_library_module_imports_the_table_generator():
    offenders = [os.path.relpath(p, ROOT) for p in _python_files("engines")
                 if "_generate_two_sphere_table" in open(p).read()
                 and not p.endswith("_generate_two_sphere_table.py")
                 and re.search(r"^\s*(from|import) .*_generate_two_sphere_table", open(p).read(), re.M)]
    assert offenders == []


def test_importing_the_adapters_leaves_the_environment_and_main_alone():
    """engines.yade.* do not edit os.environ or __main__ when imported (engines.yade.prepare_import does,
    when called)."""
    code = ("import os, __main__\n"
            "def check():\n"
            "    env, names = dict(os.environ), set(vars(__main__))\n"
            "    import engines.yade.scene, engines.yade.engine, engines.yade.runs, engines.yade.realise\n"
            "    import engines.studies.collision_map\n"
            "    changed = {k for k in set(env) | set(os.environ) if env.get(k) != os.environ.get(k)}\n"
            "    print('ENV', sorted(changed)); print('MAIN', sorted(set(vars(__main__)) - names))\n"
            "check()\n")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS",)}
    env["PYTHONPATH"] = f"{ROOT}:{YADEPY}"
    r = subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True, timeout=120, cwd=ROOT)
    if "No module named 'yade'" in r.stderr:
        pytest.skip("yade is not installed (make setup)")
    assert r.returncode == 0, r.stderr
    assert "ENV []" in r.stdout and "MAIN []" in r.stdout, r.stdout


# ----------------------------------------------------------------------------- options

def _parser():
    import argparse
    p = argparse.ArgumentParser()
    add_stop_options(p)
    add_run_options(p, flow=True)
    return p


def test_stop_and_run_options_come_from_the_dataclasses():
    """Every field of StopCriteria (and StartPlacement.upstream, RunConfig's scalars) is an option whose
    default is the dataclass default, and parsing nothing gives the defaults back."""
    p = _parser()
    opts = {a.dest: a for a in p._actions}
    for f in dataclasses.fields(StopCriteria):
        assert f"__{f.name}" in opts and opts[f"__{f.name}"].default == f.default, f.name
    assert opts["__upstream"].default == StartPlacement.upstream
    args = p.parse_args([])
    assert stop_from_args(args) == (StartPlacement.upstream, StopCriteria())
    assert config_from_args(args) == RunConfig()
    args = p.parse_args(["--max-strain", "none", "--max-steps", "7", "--contact-gap", "1e-9", "--flow", "extension",
                         "--step-scheme", "euler", "--hydro-level", "FT"])
    up, stop = stop_from_args(args)
    assert stop == StopCriteria(contact_gap=1e-9, max_steps=7)
    cfg = config_from_args(args)
    assert cfg.flow_name == "extension" and cfg.control.scheme == "euler" and cfg.hydro.level == "FT"
    np.testing.assert_array_equal(cfg.flow.gradient, PureExtension(cfg.shear_rate).gradient)
    with pytest.raises(SystemExit):
        p.parse_args(["--hydro-level", "FTT"])           # choices from the level table


@pytest.mark.parametrize("bad", [dict(contact_gap=0.0), dict(miss_factor=-1.0), dict(max_strain=float("nan")),
                                 dict(max_steps=0), dict(max_steps=2.5)])
def test_stop_criteria_refuse_bad_values(bad):
    with pytest.raises(ValueError, match="StopCriteria"):
        StopCriteria(**bad)


def test_strain_limit_default_and_explicit():
    start = StartPlacement(y0=0.25, upstream=5.0)
    assert StopCriteria().strain_limit(start) == pytest.approx(3 * (5.0 + 2.0) / 0.25)
    assert StopCriteria().strain_limit(StartPlacement(y0=1e-6)) == 20000.0
    assert StopCriteria().strain_limit(StartPlacement(y0=10.0)) == 50.0
    assert StopCriteria(max_strain=12.0).strain_limit(start) == 12.0


# ----------------------------------------------------------------------------- flows

def test_named_flows():
    assert set(FLOWS) >= {"simple-shear", "extension"}
    np.testing.assert_array_equal(named_flow("simple-shear", 3.0).gradient, SimpleShear(3.0).gradient)
    np.testing.assert_array_equal(named_flow("extension", 2.0).gradient, PureExtension(2.0).gradient)
    s = SimpleShear(4.0)
    assert s.gradient[2, 1] == 4.0 and s.rate == 4.0
    np.testing.assert_allclose(s.angular_velocity, [2.0, 0, 0])      # eq 1: Omega = gamma/2 e_x
    with pytest.raises(ValueError, match="known flows"):
        named_flow("vortex", 1.0)
    with pytest.raises(ValueError, match="flow must be one of"):
        RunConfig(flow_name="vortex")


def test_a_new_flow_is_one_class():
    class PlanarExtension(LinearFlow):
        name = "test-planar-extension"
        description = "planar extension u = rate (x, -y, 0)"

        def __init__(self, rate):
            super().__init__(np.diag([rate, -rate, 0.0]))

    try:
        cfg = RunConfig(flow_name="test-planar-extension", shear_rate=2.0)
        np.testing.assert_array_equal(cfg.flow.gradient, np.diag([2.0, -2.0, 0.0]))
        assert cfg.to_dict()["flow"] == "planar extension u = rate (x, -y, 0)"
    finally:
        FLOWS.pop("test-planar-extension")


def test_sidecar_records_the_flow_as_before():
    """The parameter record of the default run is what earlier versions wrote (journals stay resumable)."""
    d = RunConfig().to_dict()
    assert d["flow"] == "simple shear u = gamma y e_z"
    assert set(d) == {"version", "shear_rate", "density", "flow", "colloids", "hydro", "control"}
