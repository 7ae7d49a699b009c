"""Shared constants and fixtures of the test suite.

The constants live in tests/paths.py (a plain module the tests import: ``from paths import ROOT, PY, ENV``);
pytest puts tests/ on sys.path (rootdir-relative "prepend" imports, pytest.ini's testpaths), so the fixture
modules beside this file (paths, fakes, synthetic, bad_inputs) import by their names.
"""
from __future__ import annotations

import pytest

import paths


@pytest.fixture
def subprocess_env():
    """``subprocess_env(**extra)``: the environment of a project subprocess (paths.subprocess_env)."""
    return paths.subprocess_env


@pytest.fixture
def synthetic_map():
    """``synthetic_map(**kw) -> DataFrame``: a synthetic collision-map campaign (synthetic.synthetic_campaign)."""
    import synthetic
    return synthetic.synthetic_campaign


@pytest.fixture
def synthetic_map_file(tmp_path):
    """``synthetic_map_file(name="map.csv", **kw) -> path``: a synthetic campaign written with its sidecar under
    tmp_path (synthetic.write_campaign)."""
    import synthetic

    def make(name: str = "map.csv", meta=None, **kw) -> str:
        return synthetic.write_campaign(str(tmp_path / name), synthetic.synthetic_campaign(**kw), meta)
    return make
