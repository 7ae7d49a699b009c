"""The kernel (postproc/kernel.py): the fit recovers a known logit-linear alpha, its leave-one-out intervals
cover at their nominal rate with a between-pair scatter, the support and the conditions are enforced."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pandas as pd
import pytest

from postproc.kernel import choose_kernel, cross_validate, descriptors, features, fit_form, load_kernel, main, \
    table_data

A = 5e-7
PAIRS = [(f"rod:{n}", j) for n in range(2, 13) for j in ("monomer", "doublet", "rod:3")] + [("tetrahedron", "monomer")]
TERMS = ("ln_ni", "ln_nj", "sa_i1")
TRUE = np.array([-1.0, -0.6, -0.3, -0.2])


def _table(tau, se, seed):
    rng = np.random.default_rng(seed)
    rows = []
    for i, j in PAIRS:
        f = features(descriptors(i, A), descriptors(j, A))
        y = TRUE[0] + sum(b * f[t] for b, t in zip(TRUE[1:], TERMS)) + rng.normal(0, tau) + rng.normal(0, se)
        sig = lambda t: 1 / (1 + math.exp(-t))   # noqa: E731
        rows.append({"pair_id": f"{i}__{j}", "file_i": i, "file_j": j, "alpha": sig(y), "alpha_lo": sig(y - 1.96 * se),
                     "alpha_hi": sig(y + 1.96 * se), "level": 0.95})
    return pd.DataFrame(rows)


def test_fit_recovers_known_coefficients_and_scatter():
    data = table_data(_table(tau=0.0, se=0.01, seed=1), A)
    fit = fit_form(data, TERMS)
    assert fit.coef == pytest.approx(TRUE, abs=0.05)
    assert fit.tau < 0.02
    data = table_data(_table(tau=0.3, se=0.05, seed=2), A)
    assert 0.15 < fit_form(data, TERMS).tau < 0.45


def test_leave_one_out_coverage_is_nominal_with_scatter():
    cover = [cross_validate(table_data(_table(tau=0.2, se=0.05, seed=s), A), TERMS)["coverage"] for s in range(6)]
    assert 0.85 <= np.mean(cover) <= 1.0           # 95 % intervals over 6 x 34 held-out pairs
    # without the scatter term the intervals would be too narrow: tau carries it
    data = table_data(_table(tau=0.2, se=0.05, seed=7), A)
    assert fit_form(data, TERMS).tau > 0.1


def test_choose_support_conditions_and_cli(tmp_path):
    cond = {"shear_rate_1_s": 10.0, "hamaker_J": 0.97e-20, "radius_m": A, "viscosity_Pa_s": 1e-3,
            "vdw_cutoff_m": 2e-8, "retardation": "schenkel-kitchener", "retardation_wavelength_m": 1e-7,
            "contact_gap_m": 2e-9}
    t = _table(tau=0.1, se=0.05, seed=3)
    path = str(tmp_path / "t.csv")
    t.to_csv(path, index=False)
    json.dump({"conditions": cond}, open(path + ".json", "w"))
    kernel, cv = choose_kernel(table_data(t, A), cond)
    assert cv[0]["lpd"] >= max(r["lpd"] for r in cv if "lpd" in r)
    out = str(tmp_path / "k.json")
    assert main(["fit", path, "--out", out]) == 0
    k = load_kernel(out)
    assert k.name == kernel.name
    assert main(["predict", "--kernel", out, "--i", "rod:7", "--j", "monomer"]) == 0
    assert main(["predict", "--kernel", out, "--i", "rod:40", "--j", "monomer"]) == 2          # outside the support
    assert main(["predict", "--kernel", out, "--i", "rod:40", "--j", "monomer", "--extrapolate"]) == 0
    assert main(["predict", "--kernel", out, "--i", "rod:7", "--j", "monomer", "--shear-rate", "100"]) == 2
    assert main(["predict", "--kernel", out, "--i", "rod:7", "--j", "monomer", "--shear-rate", "100",
                 "--colloid-hamaker", "9.7e-20"]) == 0                                    # the same C_A
    assert main(["predict", "--kernel", str(tmp_path / "none.json"), "--i", "rod:7", "--j", "monomer"]) == 2
    assert os.path.exists(out[:-5] + ".loo.csv") and os.path.exists(out[:-5] + ".loo.csv.json")
