"""engines.resources: the memory estimate of the dense hydrodynamic solve."""
import tracemalloc

import numpy as np
import pytest

from engines import resources
from engines.errors import InputError
from engines.flows import SimpleShear
from engines.hydrodynamics import HydroModel, levels, mobility_solve

A = 5e-7


def test_unknowns_are_the_levels_table():
    assert resources._UNKNOWNS == {name: lv.unknowns for name, lv in levels.LEVELS.items()}


def _lattice(n, spacing):
    m = int(np.ceil(n ** (1 / 3)))
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    return g * spacing * A


@pytest.mark.parametrize("level", ["FTS", "FT", "F"])
def test_estimate_bounds_the_measured_peak(level):
    """Dense part <= measured peak of a real solve <= the estimate (crowded two-body cluster: every
    lubricated pair there is)."""
    n = 300
    x = _lattice(n, 2.05)
    bodies = np.r_[np.zeros(n // 2, int), np.ones(n - n // 2, int)]
    model = HydroModel(level=level)
    mobility_solve(x[:10], A, 1e-3, SimpleShear(100.0), bodies=bodies[:10], model=model)   # tables loaded
    tracemalloc.start()
    try:
        mobility_solve(x, A, 1e-3, SimpleShear(100.0), bodies=bodies, model=model)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = resources.solve_memory(n, level)
    assert est.dense <= peak <= est.dense + est.pairs, (est, peak)


def test_ten_thousand_spheres_need_at_least_180_gib():
    """Two copies of the 110 000 x 110 000 mobility are 180.3 GiB; the pairs come on top."""
    est = resources.solve_memory(10_000, "FTS")
    assert est.unknowns == 110_000
    assert abs(est.dense - 2 * 110_000 ** 2 * 8) == 0 and 180 < est.dense / resources.GIB < 181
    assert est.pairs == resources.PAIR_BYTES * 10_000 * 740 // 2


def test_default_cutoff_is_the_models():
    assert resources.DEFAULT_CUTOFF == HydroModel().lubrication_cutoff


def test_require_memory_refuses_with_estimate_and_limit(monkeypatch):
    monkeypatch.setattr(resources, "available_memory", lambda: (8 << 30, "test limit"))
    with pytest.raises(InputError, match=r"an encounter of 10001 spheres needs about \d+ GiB .* more than "
                                         r"the 8 GiB available \(test limit\)"):
        resources.require_memory(10_001, "FTS", "an encounter")
    assert resources.require_memory(20, "FTS").total < 8 << 30


def test_available_memory_is_positive_and_named():
    avail, source = resources.available_memory()
    assert avail > 0 and source


def test_cgroup_limit_counts(monkeypatch, tmp_path):
    (tmp_path / "memory.max").write_text(str(3 << 30) + "\n")
    (tmp_path / "memory.current").write_text(str(1 << 30) + "\n")
    monkeypatch.setattr(resources, "_cgroup_dirs", lambda: [str(tmp_path)])
    assert resources._cgroup_available() == 2 << 30
    (tmp_path / "memory.max").write_text("max\n")
    assert resources._cgroup_available() != 2 << 30          # "max": no limit from this folder
