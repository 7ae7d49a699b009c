"""The layout's promises: the floors (no import circle, no import up a floor, no library module importing postproc,
no private name imported across modules, short modules and scripts: tests/layout.py reads them from the code),
ARCHITECTURE.md's tree is the real tree, features named instead of tracker items, one definition per concept,
options generated from the dataclasses, named flows, no import side effects of the YADE adapters."""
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

import layout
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



# ----------------------------------------------------------------------------- floors (tests/layout.py)

def test_no_import_circle():
    """Module-level and function-level imports of engines/ and postproc/ never run in a circle."""
    found = [" -> ".join(c) for c in layout.circles(layout.import_graph(ROOT))]
    assert not found, "import circles:\n" + "\n".join(found)


def test_no_import_runs_up_a_floor():
    """Every project module is on a floor (layout.FLOORS) and imports only its own floor and lower ones."""
    found = layout.upward_imports(layout.import_graph(ROOT))
    assert not found, "\n" + "\n".join(found)


def test_the_library_does_not_import_postproc():
    found = layout.library_imports_postproc(layout.import_graph(ROOT))
    assert not found, "\n" + "\n".join(found)


def test_no_private_name_is_imported_across_modules():
    found = layout.private_imports(ROOT)
    assert not found, "\n" + "\n".join(found)


def test_modules_and_scripts_are_short():
    """No module of engines/ or postproc/ over 600 lines (layout.MAX_MODULE_LINES), no script of yade_scripts/ over
    120 (layout.MAX_SCRIPT_LINES)."""
    found = layout.long_files(ROOT)
    assert not found, "\n" + "\n".join(found)


def test_the_architecture_tree_is_the_real_tree():
    """ARCHITECTURE.md's tree names every folder and module of engines/, postproc/, yade_scripts/, bench/, tools/,
    docs/, campaigns/, .ci/, mk/ (and tests/' folders), and nothing that is not there."""
    found = layout.tree_differences(ROOT)
    assert not found, "\n" + "\n".join(found)


def test_code_and_docs_name_features_not_tracker_items():
    found = layout.tracker_words(ROOT)
    assert not found, "\n" + "\n".join(found)



def test_the_readme_is_a_guide():
    """A newcomer reaches the first runnable command within the first 20 lines, and every page the README and
    docs/ link to exists."""
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    assert "make demo" in "\n".join(readme.splitlines()[:20])
    for page in ["README.md"] + [os.path.join("docs", f) for f in sorted(os.listdir(os.path.join(ROOT, "docs")))
                                 if f.endswith(".md")]:
        text = open(os.path.join(ROOT, page), encoding="utf-8").read()
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" not in target:
                assert os.path.exists(os.path.join(ROOT, os.path.dirname(page), target)), f"{page} -> {target}"


# the checker itself, on made-up trees

def _tree(tmp_path, files: dict):
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return str(tmp_path)


GOOD = {
    "engines/__init__.py": "",
    "engines/errors.py": "class InputError(ValueError):\n    pass\n",
    "engines/hydrodynamics/__init__.py": "from .solve import solve\n",
    "engines/hydrodynamics/solve.py": ("from engines.errors import InputError\n\n"
                                        "def solve():\n    from . import levels\n"),
    "engines/hydrodynamics/levels.py": "import numpy as np\nLEVELS = ()\n",
    "engines/config.py": "from engines.hydrodynamics import solve\nimport engines.hydrodynamics.levels as lv\n",
    "engines/studies/__init__.py": "",
    "engines/studies/collision_map.py": "from ..config import *\ndef run():\n    from engines.yade import runs\n",
    "engines/yade/__init__.py": "",
    "engines/yade/runs.py": "from engines.config import RunConfig\n",
    "postproc/__init__.py": "",
    "postproc/efficiency.py": "from engines.studies.collision_map import run, __doc__\n",
    "yade_scripts/map.py": "from postproc.efficiency import run\n" + "x = 1\n" * 100,
}


def test_the_checker_passes_a_good_tree(tmp_path):
    root = _tree(tmp_path, GOOD)
    graph = layout.import_graph(root)
    assert graph["engines.config"] == {"engines.hydrodynamics.solve": 1, "engines.hydrodynamics.levels": 2}
    assert "engines.hydrodynamics.levels" in graph["engines.hydrodynamics.solve"]        # function level, relative
    assert "engines.yade.runs" in graph["engines.studies.collision_map"]
    assert layout.circles(graph) == [] and layout.upward_imports(graph) == []
    assert layout.library_imports_postproc(graph) == [] and layout.private_imports(root) == []
    assert layout.long_files(root) == []


def test_the_checker_finds_a_circle_hidden_in_a_function(tmp_path):
    root = _tree(tmp_path, {**GOOD, "engines/hydrodynamics/levels.py": "def f():\n    from .solve import solve\n"})
    assert layout.circles(layout.import_graph(root)) == [["engines.hydrodynamics.levels",
                                                           "engines.hydrodynamics.solve"]]


def test_the_checker_finds_an_import_up_a_floor_and_into_postproc(tmp_path):
    root = _tree(tmp_path, {**GOOD, "engines/hydrodynamics/levels.py": "import engines.config\n",
                            "engines/studies/adaptive.py": "def f():\n    from postproc import efficiency\n"})
    graph = layout.import_graph(root)
    assert layout.upward_imports(graph) == ["engines.hydrodynamics.levels (floor 1) -> engines.config (floor 2)",
                                            "engines.studies.adaptive (floor 4) -> postproc.efficiency (floor 5)"]
    assert layout.library_imports_postproc(graph) == ["engines.studies.adaptive -> postproc.efficiency"]
    assert layout.circles(graph) == [["engines.config", "engines.hydrodynamics.levels", "engines.hydrodynamics.solve"]]


def test_the_checker_places_every_module_on_a_floor(tmp_path):
    root = _tree(tmp_path, {**GOOD, "engines/newthing.py": ""})
    assert layout.upward_imports(layout.import_graph(root)) == ["engines.newthing: on no floor (add it to FLOORS)"]
    assert layout.floor_of("engines.aggregates.growth") == 2 and layout.floor_of("engines.aggregates.geometry") == 1
    assert layout.floor_of("engines") == 0 and layout.floor_of("postproc.paper") == 5


def test_the_checker_finds_a_private_import(tmp_path):
    root = _tree(tmp_path, {**GOOD, "postproc/figures.py": "def _save():\n    pass\n",
                            "postproc/paper.py": "from .figures import _save\n",
                            "yade_scripts/map.py": "from engines.hydrodynamics.levels import _table\n"})
    assert layout.private_imports(root) == ["postproc/paper.py:1: from postproc.figures import _save",
                                            "yade_scripts/map.py:1: from engines.hydrodynamics.levels import _table"]


def test_the_checker_finds_long_files(tmp_path):
    root = _tree(tmp_path, {**GOOD, "engines/config.py": "x = 1\n" * 601, "yade_scripts/map.py": "x = 1\n" * 121})
    assert layout.long_files(root) == ["engines/config.py (601 lines > 600)", "yade_scripts/map.py (121 lines > 120)"]


TREE = """# Architecture

```
engines/             the package
  errors.py          errors
  hydrodynamics/     SD
    solve.py         the solve,
                     on two lines
  gone.py            not there
mk/                  make
tests/               pytest
```
"""


def test_the_checker_compares_the_tree_with_the_folders(tmp_path):
    root = _tree(tmp_path, {"ARCHITECTURE.md": TREE, "engines/__init__.py": "", "engines/errors.py": "",
                            "engines/hydrodynamics/__init__.py": "", "engines/hydrodynamics/solve.py": "",
                            "engines/hydrodynamics/levels.py": "", "engines/hydrodynamics/data/t.npz": "",
                            "mk/a.mk": "", "tests/test_x.py": "", "tests/sub/y.txt": ""})
    assert layout.tree_entries(TREE) == ["engines/", "engines/errors.py", "engines/hydrodynamics/",
                                         "engines/hydrodynamics/solve.py", "engines/gone.py", "mk/", "tests/"]
    assert layout.tree_differences(root) == ["not there: engines/gone.py", "missing: engines/hydrodynamics/data/",
                                             "missing: engines/hydrodynamics/levels.py", "missing: tests/sub/"]


def test_the_checker_finds_tracker_words(tmp_path):
    word = "iss" + "ue"
    root = _tree(tmp_path, {"README.md": f"the paper campaign\nsee {word} 12\n", "mk/a.mk": f"# {word} #9\n",
                            "tests/t.py": "# it" + "em 4: a case\n# the items\n", "results/r.md": f"{word} 3\n"})
    assert [w.split(": ")[0] for w in layout.tracker_words(root)] == ["README.md:2", "mk/a.mk:1", "tests/t.py:1"]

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
