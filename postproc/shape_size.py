"""Fig 9's size and shape separated, and the S.A._i x S.A._j interaction tested (the cluster-cluster pairs).

Along Fig 9's S.A._j axis the size of j changes too (in the committed selection n_j runs from 18 to 3 as
S.A._j grows), so the slope of alpha in S.A._j alone mixes shape and size.  Two weighted regressions on
the logit scale separate them (alpha from the alpha table, postproc/alpha_table.py):

* :func:`shape_size_fit` (Fig 9, per central i an intercept):
  logit alpha = c_i + b_n ln n_j + b_s S.A._j; b_s is the partial effect of S.A._j at fixed n_j;
* :func:`interaction_fit` (the paper's "magnified when both are rod-shaped"):
  logit alpha = b0 + b_q ln(n_i / n_j) + b_i S.A._i + b_j S.A._j + b_ij S.A._i S.A._j; the test of the
  interaction is b_ij / se(b_ij) (t with the fit's degrees of freedom, two-sided p).  With fewer than
  ``MIN_CENTRALS`` (4) central aggregates the interaction is the difference of the centrals' S.A._j
  slopes, confounded with everything else that differs between them (size first): the result says
  ``established: False`` and why, whatever the statistic.

Each pair's sigma on the logit scale is its alpha interval's half-width / z (at least the rule-of-three
3/(1.645 N) of its N encounters) divided by alpha (1 - alpha) (the delta method); standard errors scaled
by sqrt(chi2/dof) when above 1 (the morphology scatter between pairs then counts as error); t intervals.
Pure numpy/scipy; no ``yade``.
"""
from __future__ import annotations

from typing import List

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["MIN_CENTRALS", "weighted_logit_fit", "shape_size_fit", "interaction_fit", "shape_size_table"]

#: central aggregates i the interaction test needs (S.A._i spanned by at least this many)
MIN_CENTRALS = 4


def _logit_sigma(d: pd.DataFrame) -> np.ndarray:
    a = d["alpha"].to_numpy(float)
    z = stats.norm.ppf(0.5 + d["level"].to_numpy(float) / 2) if "level" in d.columns else 1.96
    s = (d["alpha_hi"].to_numpy(float) - d["alpha_lo"].to_numpy(float)) / (2 * z)
    if "encounters" in d.columns:
        s = np.maximum(s, 3.0 / (1.645 * d["encounters"].to_numpy(float)))
    return s / (a * (1 - a))


def weighted_logit_fit(d: pd.DataFrame, columns: dict, level: float = 0.95) -> dict:
    """Weighted least squares of logit alpha on the named regressors (``columns``: name -> array over the rows
    of ``d``), no intercept added (give one); returns terms, coef, se, low, high, t, p, n, dof, chi2_dof, or
    coef None and a note when the rows do not determine the terms (alpha outside (0, 1), too few rows, a
    singular design)."""
    a = d["alpha"].to_numpy(float)
    names = list(columns)
    base = {"terms": names, "n": int(len(d)), "level": level}
    if len(d) == 0 or np.any(~np.isfinite(a)) or np.any(a <= 0) or np.any(a >= 1):
        return dict(base, coef=None, note="alpha must lie in (0, 1) in every pair (the logit)")
    X = np.column_stack([np.asarray(columns[k], float) for k in names])
    dof = len(d) - X.shape[1]
    if dof < 1 or np.linalg.matrix_rank(X) < X.shape[1]:
        return dict(base, coef=None, note=f"{len(d)} pairs do not determine {X.shape[1]} terms {names} "
                                          f"(rank {np.linalg.matrix_rank(X)})")
    y = np.log(a / (1 - a))
    w = 1.0 / _logit_sigma(d) ** 2
    cov = np.linalg.inv(X.T @ (w[:, None] * X))
    b = cov @ (X.T @ (w * y))
    chi2 = float(np.sum(w * (y - X @ b) ** 2) / dof)
    se = np.sqrt(np.diag(cov) * max(1.0, chi2))
    tq = stats.t.ppf(0.5 + level / 2, dof)
    tstat = b / se
    return dict(base, coef=b.tolist(), se=se.tolist(), low=(b - tq * se).tolist(), high=(b + tq * se).tolist(),
                t=tstat.tolist(), p=(2 * stats.t.sf(np.abs(tstat), dof)).tolist(), dof=int(dof), chi2_dof=chi2,
                note="")


def _term(fit: dict, name: str) -> dict:
    if fit.get("coef") is None:
        return {"coef": None, "low": None, "high": None, "t": None, "p": None, "note": fit.get("note", "")}
    k = fit["terms"].index(name)
    return {"coef": fit["coef"][k], "se": fit["se"][k], "low": fit["low"][k], "high": fit["high"][k],
            "t": fit["t"][k], "p": fit["p"][k], "dof": fit["dof"], "n": fit["n"], "note": ""}


def _centrals(cc: pd.DataFrame) -> List[str]:
    key = "file_i" if "file_i" in cc.columns else "role"
    return sorted(cc[key].astype(str).unique())


def shape_size_fit(cc: pd.DataFrame, level: float = 0.95) -> dict:
    """The partial effect of S.A._j at fixed n_j (module doc) from the cluster-cluster rows ``cc`` (alpha
    table rows: file_i or role, n_j, sa_j, alpha, alpha_lo, alpha_hi[, level, encounters]); also the
    marginal slope (S.A._j alone, per-central intercepts) beside it and the span of n_j along S.A._j."""
    cen = _centrals(cc)
    key = "file_i" if "file_i" in cc.columns else "role"
    ind = {f"central {k + 1}": (cc[key].astype(str) == c).to_numpy(float) for k, c in enumerate(cen)}
    both = weighted_logit_fit(cc, dict(ind, ln_n_j=np.log(cc["n_j"].to_numpy(float)), sa_j=cc["sa_j"]), level)
    alone = weighted_logit_fit(cc, dict(ind, sa_j=cc["sa_j"]), level)
    order = cc.sort_values("sa_j")
    return {"model": "logit alpha = c_i (per central) + b_n ln n_j + b_s S.A._j", "centrals": cen,
            "sa_j_partial": _term(both, "sa_j"), "ln_n_j": _term(both, "ln_n_j"),
            "sa_j_marginal": _term(alone, "sa_j"), "chi2_dof": both.get("chi2_dof"), "n": int(len(cc)),
            "n_j_along_sa_j": [int(v) for v in order["n_j"]],
            "distinct_n_j_with_two_sa_j": int((cc.groupby("n_j")["sa_j"].nunique() > 1).sum())}


def interaction_fit(cc: pd.DataFrame, level: float = 0.95) -> dict:
    """The S.A._i x S.A._j interaction (module doc): its coefficient, interval, t and p, the number of
    central aggregates and whether that number can establish it (``established``, ``why``)."""
    cen = _centrals(cc)
    si, sj = cc["sa_i"].to_numpy(float), cc["sa_j"].to_numpy(float)
    fit = weighted_logit_fit(cc, {"intercept": np.ones(len(cc)), "ln_q": np.log(cc["n_i"] / cc["n_j"]).to_numpy(float),
                                  "sa_i": si, "sa_j": sj, "sa_i_x_sa_j": si * sj}, level)
    term = _term(fit, "sa_i_x_sa_j")
    n_sa = int(len(np.unique(np.round(si, 6))))
    if len(cen) < MIN_CENTRALS:
        why = (f"{len(cen)} central aggregates (S.A._i {', '.join(f'{v:.3g}' for v in sorted(set(np.round(si, 3))))}): "
               f"the interaction is the difference of their S.A._j slopes, confounded with every other difference "
               f"between them (their sizes first); at least {MIN_CENTRALS} centrals spanning S.A._i are needed")
        established = False
    elif term["coef"] is None:
        why, established = term["note"], False
    else:
        established = term["p"] < 1 - level
        why = (f"{len(cen)} centrals: b_ij = {term['coef']:.3g}, t = {term['t']:.3g}, p = {term['p']:.3g}" +
               ("" if established else ": not different from 0"))
    return dict(term, model="logit alpha = b0 + b_q ln(n_i/n_j) + b_i S.A._i + b_j S.A._j + b_ij S.A._i S.A._j",
                n_centrals=len(cen), n_distinct_sa_i=n_sa, established=bool(established), why=why,
                chi2_dof=fit.get("chi2_dof"))


def shape_size_table(shape: dict, inter: dict) -> pd.DataFrame:
    """The report's table of both fits: one row per coefficient shown."""
    def row(what, t):
        return {"term": what, "coefficient": t.get("coef"), "low": t.get("low"), "high": t.get("high"),
                "t": t.get("t"), "p": t.get("p")}
    return pd.DataFrame([row("S.A._j at fixed n_j (partial)", shape["sa_j_partial"]),
                         row("ln n_j at fixed S.A._j", shape["ln_n_j"]),
                         row("S.A._j alone (marginal)", shape["sa_j_marginal"]),
                         row("S.A._i x S.A._j (interaction)", inter)])
