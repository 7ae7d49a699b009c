"""The collision-efficiency kernel a population balance can call: a correlation chosen by how it predicts.

    python3 -m postproc.kernel fit TABLE.csv [--out KERNEL.json]
    python3 -m postproc.kernel predict --kernel KERNEL.json --i FILE_OR_BUILTIN --j FILE_OR_BUILTIN [--shear-rate G ...]

**Fit.**  Each candidate form is logit alpha = b . f(i, j) with the descriptors of the two aggregates
(:data:`CANDIDATES`: sizes, outer radii R_out, radii of gyration R_g, shape anisotropy S.A., eqs 12-15, and
the mass ratio q = n_i / n_j), fitted by weighted least squares in logit alpha with the variance of each pair
= its own interval's (the alpha table's, converted to logit) + tau^2, a between-pair scatter fitted with the
coefficients (maximum likelihood).  The forms are compared by leave-one-pair-out prediction: each pair's alpha
predicted by the form refitted without it; the score is the mean log predictive density, and beside it the
root-mean-square logit error, the coverage of the 95 % prediction intervals and their median half-width relative
to alpha.  The form with the best score is the kernel.

**Prediction interval.**  For the true alpha of a new pair: var = f^T C f + tau^2 (C the coefficients'
covariance): the between-pair scatter at given descriptors is in it, not only the coefficients' error.

**Support.**  The data's descriptors jointly, in the form's base features (its terms less the squares and
products, :data:`DERIVED`, each scaled by the data's range): a point is inside when it lies in the convex hull of
the table's points (a linear-programming test, which a degenerate set -- all j monomers -- passes too) or within
the largest nearest-neighbour distance among the table's own points; else outside: ``predict`` refuses it unless
``--extrapolate`` (then flagged).

**Conditions.**  The kernel holds for the table's conditions (shear rate, A_H, a, mu, cutoff, retardation,
contact gap: the alpha table's ``conditions``); ``predict`` at another condition compares the dimensionless groups
(engines/groups.py, docs/dimensionless.md) and refuses when they differ: a kernel at one C_A is not one at another.

The kernel JSON holds the formula, units, the features' definitions, coefficients, covariance, tau, the
support points, the conditions and the cross-validation table: another population-balance code can use it without
this package.  beta_ij = alpha_ij (4/3) gamma (R_out,i + R_out,j)^3 (eq 10 with outer radii).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass
from typing import Dict, Optional, Sequence

import numpy as np
import pandas as pd
from scipy.optimize import linprog, minimize_scalar
from scipy.stats import norm

from engines.aggregates import resolve_aggregate
from engines.aggregates.morphology import morphology
from engines.outputs import write_sidecar

__all__ = ["CANDIDATES", "descriptors", "features", "fit_form", "cross_validate", "choose_kernel", "Kernel",
           "load_kernel", "main"]

#: candidate forms: name -> features (definitions in :func:`features`)
CANDIDATES = {
    "paper (ln q, S.A. sum, product)": ("ln_q", "sa_sum", "sa_prod"),
    "ln q quadratic + S.A.": ("ln_q", "ln_q2", "sa_sum", "sa_prod"),
    "sizes separately + S.A.": ("ln_ni", "ln_nj", "sa_i1", "sa_j1"),
    "sizes quadratic + S.A.": ("ln_ni", "ln_ni2", "ln_nj", "sa_i1", "sa_j1"),
    "outer radii + S.A.": ("ln_ri", "ln_rj", "sa_i1", "sa_j1"),
    "outer radii quadratic + R_g/R_out": ("ln_ri", "ln_ri2", "ln_rj", "rg_ri", "rg_rj"),
    "size quadratic + R_out/n^(1/3) (openness)": ("ln_ni", "ln_ni2", "ln_nj", "open_i", "open_j"),
}
FEATURE_DOC = {
    "ln_q": "|ln(n_i / n_j)|", "ln_q2": "ln(n_i/n_j)^2", "sa_sum": "(SA_i - 1) + (SA_j - 1)",
    "sa_prod": "(SA_i - 1)(SA_j - 1)", "ln_ni": "ln n of the larger", "ln_nj": "ln n of the smaller",
    "ln_ni2": "(ln n of the larger)^2", "sa_i1": "SA - 1 of the larger", "sa_j1": "SA - 1 of the smaller",
    "ln_ri": "ln(R_out/a) of the larger", "ln_rj": "ln(R_out/a) of the smaller",
    "ln_ri2": "(ln(R_out/a) of the larger)^2", "rg_ri": "R_g/R_out of the larger", "rg_rj": "R_g/R_out of the smaller",
    "open_i": "ln(R_out / (a n^(1/3))) of the larger", "open_j": "ln(R_out / (a n^(1/3))) of the smaller"}
LEVEL = 0.95
#: features that are functions of others (squares, products): the support is judged on the rest
DERIVED = ("ln_q2", "ln_ni2", "ln_ri2", "sa_prod")


def descriptors(spec: str, radius: float, base: str = ".") -> dict:
    """n, SA (eq 15), R_out/a and R_g/a of an aggregate file or builtin (engines.aggregates)."""
    path = spec if os.path.isabs(spec) or not os.path.exists(os.path.join(base, spec)) else os.path.join(base, spec)
    agg = resolve_aggregate(path, radius)
    m = morphology(agg.centres, radius)
    return {"n": agg.n, "sa": float(m.shape_anisotropy), "r_out": float(m.outer_radius) / radius,
            "r_g": float(m.radius_of_gyration) / radius}


def features(di: dict, dj: dict) -> Dict[str, float]:
    """Every feature of :data:`FEATURE_DOC` of a pair (the larger aggregate first: alpha is symmetric)."""
    if (dj["n"], dj["r_out"]) > (di["n"], di["r_out"]):
        di, dj = dj, di
    li, lj = math.log(di["n"]), math.log(dj["n"])
    ri, rj = math.log(di["r_out"]), math.log(dj["r_out"])
    return {"ln_q": abs(li - lj), "ln_q2": (li - lj) ** 2, "sa_sum": di["sa"] + dj["sa"] - 2,
            "sa_prod": (di["sa"] - 1) * (dj["sa"] - 1), "ln_ni": li, "ln_nj": lj, "ln_ni2": li * li,
            "sa_i1": di["sa"] - 1, "sa_j1": dj["sa"] - 1, "ln_ri": ri, "ln_rj": rj, "ln_ri2": ri * ri,
            "rg_ri": di["r_g"] / di["r_out"], "rg_rj": dj["r_g"] / dj["r_out"],
            "open_i": ri - li / 3, "open_j": rj - lj / 3}


def _logit(p):
    p = np.asarray(p, float)
    return np.log(p / (1 - p))


def table_data(table: pd.DataFrame, radius: float, base: str = ".") -> pd.DataFrame:
    """The table's rows usable for a fit (0 < alpha, lo, hi < 1) with their features, y = logit alpha and its
    standard error from the interval (se = (logit hi - logit lo) / (2 z))."""
    rows = []
    for _, r in table.iterrows():
        a, lo, hi = float(r["alpha"]), float(r["alpha_lo"]), float(r["alpha_hi"])
        if not (0 < lo <= a <= hi < 1):
            continue
        z = norm.ppf(0.5 + float(r.get("level", LEVEL)) / 2)
        f = features(descriptors(str(r["file_i"]), radius, base), descriptors(str(r["file_j"]), radius, base))
        rows.append(dict(f, pair_id=r["pair_id"], alpha=a, y=float(_logit(a)),
                         se=float((_logit(hi) - _logit(lo)) / (2 * z))))
    if len(rows) < 5:
        raise ValueError(f"only {len(rows)} pairs with 0 < alpha_lo <= alpha <= alpha_hi < 1: too few to fit")
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class FormFit:
    """One fitted form: coefficients (intercept first), their covariance, tau (logit scatter), log-likelihood."""

    terms: tuple
    coef: np.ndarray
    cov: np.ndarray
    tau: float
    loglik: float

    def design(self, F: pd.DataFrame) -> np.ndarray:
        return np.column_stack([np.ones(len(F))] + [F[t].to_numpy(float) for t in self.terms])

    def predict(self, F: pd.DataFrame):
        """(logit mean, variance of the true logit alpha of a new pair: f^T C f + tau^2)."""
        X = self.design(F)
        return X @ self.coef, np.einsum("ij,jk,ik->i", X, self.cov, X) + self.tau ** 2


def _wls(X, y, var):
    w = 1.0 / var
    A = X.T @ (X * w[:, None])
    cov = np.linalg.inv(A)
    coef = cov @ (X.T @ (w * y))
    r = y - X @ coef
    return coef, cov, -0.5 * float(np.sum(np.log(2 * np.pi * var) + r * r / var))


def fit_form(data: pd.DataFrame, terms: Sequence[str]) -> FormFit:
    """Weighted least squares with var_k = se_k^2 + tau^2, tau by maximum likelihood."""
    X = np.column_stack([np.ones(len(data))] + [data[t].to_numpy(float) for t in terms])
    if np.linalg.matrix_rank(X) < X.shape[1]:
        raise ValueError(f"the data cannot separate the terms {list(terms)} (rank-deficient design)")
    y, se2 = data["y"].to_numpy(float), data["se"].to_numpy(float) ** 2

    def neg(log_tau):
        return -_wls(X, y, se2 + math.exp(2 * log_tau))[2]
    best = minimize_scalar(neg, bounds=(-12.0, 2.0), method="bounded", options={"xatol": 1e-6})
    tau = math.exp(best.x) if neg(-12.0) > best.fun + 1e-9 else 0.0
    coef, cov, ll = _wls(X, y, se2 + tau * tau)
    return FormFit(tuple(terms), coef, cov, tau, ll)


def cross_validate(data: pd.DataFrame, terms: Sequence[str]) -> dict:
    """Leave-one-pair-out: mean log predictive density of each held-out measured logit alpha (variance
    f^T C f + tau^2 + se^2), RMS logit error, coverage of the 95 % intervals of the measured alphas, median
    relative half-width of the intervals for the true alpha (f^T C f + tau^2), and the per-pair predictions."""
    z = norm.ppf(0.5 + LEVEL / 2)
    out, lpd, err, cover, half = [], [], [], [], []
    for k in range(len(data)):
        fit = fit_form(data.drop(index=data.index[k]), terms)
        row = data.iloc[[k]]
        mu, v = fit.predict(row)
        mu, v = float(mu[0]), float(v[0])
        y, se = float(row["y"].iloc[0]), float(row["se"].iloc[0])
        vt = v + se * se
        lpd.append(-0.5 * (math.log(2 * math.pi * vt) + (y - mu) ** 2 / vt))
        err.append(y - mu)
        cover.append(abs(y - mu) <= z * math.sqrt(vt))
        a = 1 / (1 + math.exp(-mu))
        lo, hi = 1 / (1 + math.exp(-(mu - z * math.sqrt(v)))), 1 / (1 + math.exp(-(mu + z * math.sqrt(v))))
        half.append((hi - lo) / 2 / a)
        out.append({"pair_id": row["pair_id"].iloc[0], "alpha": float(row["alpha"].iloc[0]), "predicted": a,
                    "lo": lo, "hi": hi, "covered": bool(cover[-1])})
    return {"terms": list(terms), "lpd": float(np.mean(lpd)), "rmse_logit": float(np.sqrt(np.mean(np.square(err)))),
            "coverage": float(np.mean(cover)), "median_half_width_rel": float(np.median(half)), "n_pairs": len(data),
            "predictions": out}


def in_hull(points: np.ndarray, p: np.ndarray) -> bool:
    """Whether p is a convex combination of the rows of points (linear programming feasibility)."""
    n = len(points)
    A = np.vstack([points.T, np.ones((1, n))])
    b = np.concatenate([p, [1.0]])
    res = linprog(np.zeros(n), A_eq=A, b_eq=b, bounds=[(0, None)] * n, method="highs")
    return bool(res.status == 0)


@dataclass(frozen=True)
class Kernel:
    """A fitted kernel (:func:`choose_kernel`; :func:`load_kernel` reads its JSON)."""

    name: str
    fit: FormFit
    support: np.ndarray
    conditions: dict

    def predict(self, di: dict, dj: dict, extrapolate: bool = False) -> dict:
        """alpha, its 95 % prediction interval and whether (di, dj) lies in the support; ValueError outside
        it unless ``extrapolate``."""
        f = features(di, dj)
        F = pd.DataFrame([f])
        mu, v = self.fit.predict(F)
        z = norm.ppf(0.5 + LEVEL / 2)
        inside = self.inside(f)
        if not inside and not extrapolate:
            raise ValueError(f"the pair lies outside the kernel's support (the table's descriptors jointly, form "
                             f"{self.name!r}: {', '.join(f'{t} = {f[t]:.3g}' for t in self.fit.terms)}); "
                             f"--extrapolate gives a flagged value")
        s = math.sqrt(float(v[0]))
        sig = lambda t: 1 / (1 + math.exp(-t))   # noqa: E731
        return {"alpha": sig(float(mu[0])), "lo": sig(float(mu[0]) - z * s), "hi": sig(float(mu[0]) + z * s),
                "inside_support": inside, "features": {t: f[t] for t in self.fit.terms}}

    @property
    def base_terms(self) -> tuple:
        return tuple(t for t in self.fit.terms if t not in DERIVED)

    def inside(self, f: dict) -> bool:
        """Whether a pair's features lie in the support (module doc)."""
        cols = [k for k, t in enumerate(self.fit.terms) if t not in DERIVED]
        pts = self.support[:, cols]
        span = np.ptp(pts, axis=0)
        scale = np.where(span > 0, span, 1.0)
        pts = pts / scale
        x = np.array([f[self.fit.terms[k]] for k in cols]) / scale
        if in_hull(pts, x):
            return True
        d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        return bool(np.sqrt(((pts - x) ** 2).sum(-1)).min() <= d.min(axis=1).max())

    def to_dict(self, cv: Optional[list] = None) -> dict:
        return {"what": "collision-efficiency kernel (postproc/kernel.py)", "form": self.name,
                "formula": "logit(alpha) = b0 + sum_k b_k f_k; alpha = 1 / (1 + exp(-logit)); "
                           "beta_ij = alpha_ij (4/3) gamma (R_out,i + R_out,j)^3 (m^3/s)",
                "features": {t: FEATURE_DOC[t] for t in self.fit.terms},
                "units": "n: primaries; R_out, R_g: in the primary radius a; SA: eq 15 (1 for a sphere)",
                "coefficients": dict(zip(("b0",) + self.fit.terms, map(float, self.fit.coef))),
                "covariance": self.fit.cov.tolist(), "tau_logit": self.fit.tau,
                "prediction_interval": "95 %: logit mean +/- 1.96 sqrt(f^T C f + tau^2), f = (1, features)",
                "support": {"points": self.support.tolist(), "terms": list(self.fit.terms),
                            "base_terms": list(self.base_terms),
                            "rule": "in the base terms (the terms less squares and products), each scaled by the "
                                    "points' range: inside the convex hull of the points, or within the largest "
                                    "nearest-neighbour distance among them"},
                "conditions": self.conditions, "cross_validation": cv or []}


def choose_kernel(data: pd.DataFrame, conditions: dict, candidates: Optional[dict] = None):
    """(Kernel of the best leave-one-out score, [cross-validation result per candidate, best first])."""
    results = []
    for name, terms in (candidates or CANDIDATES).items():
        try:
            cv = cross_validate(data, terms)
        except ValueError as exc:
            results.append({"form": name, "terms": list(terms), "error": str(exc)})
            continue
        results.append(dict(cv, form=name))
    ok = sorted((r for r in results if "error" not in r), key=lambda r: -r["lpd"])
    if not ok:
        raise ValueError("no candidate form could be fitted")
    best = ok[0]
    fit = fit_form(data, best["terms"])
    support = data[list(best["terms"])].to_numpy(float)
    return Kernel(best["form"], fit, support, conditions), ok + [r for r in results if "error" in r]


def load_kernel(path: str) -> Kernel:
    with open(path) as fh:
        d = json.load(fh)
    terms = tuple(d["features"])
    coef = np.array([d["coefficients"]["b0"]] + [d["coefficients"][t] for t in terms])
    return Kernel(d["form"], FormFit(terms, coef, np.array(d["covariance"]), float(d["tau_logit"]), float("nan")),
                  np.array(d["support"]["points"]), d.get("conditions") or {})


# --------------------------------------------------------------------------- conditions
def _condition_config(cond: dict):
    from engines.colloids import ColloidParams
    from engines.config import RunConfig
    col = ColloidParams(hamaker=cond["hamaker_J"], radius=cond["radius_m"], viscosity=cond["viscosity_Pa_s"],
                        vdw_cutoff=cond.get("vdw_cutoff_m"), retardation=cond["retardation"],
                        wavelength=cond["retardation_wavelength_m"])
    return RunConfig(shear_rate=cond["shear_rate_1_s"], colloids=col)


#: the groups a kernel's conditions must share with a prediction's (engines/groups.py)
CONDITION_GROUPS = ("attraction", "cutoff_over_a", "wavelength_over_a", "retardation", "contact_gap_over_a")


def condition_differences(cond: dict, cfg, contact_gap: float) -> list:
    """The groups (CONDITION_GROUPS) in which ``cfg`` differs from a kernel's conditions, as text."""
    from engines.groups import dimensionless_groups
    mine = dimensionless_groups(_condition_config(cond), cond["contact_gap_m"])
    yours = dimensionless_groups(cfg, contact_gap)
    out = []
    for g in CONDITION_GROUPS:
        a, b = getattr(mine, g), getattr(yours, g)
        same = a == b if not (isinstance(a, float) and isinstance(b, float)) else math.isclose(a, b, rel_tol=1e-9)
        if not same:
            out.append(f"{g}: kernel {a!r}, yours {b!r}")
    return out


# --------------------------------------------------------------------------- command line
def _fit_main(args) -> int:
    table = pd.read_csv(args.table, float_precision="round_trip")
    side = {}
    if os.path.exists(args.table + ".json"):
        with open(args.table + ".json") as fh:
            side = json.load(fh)
    cond = side.get("conditions") or {}
    if not cond:
        print(f"postproc.kernel: warning: {args.table} records no conditions; predict cannot check a user's",
              file=sys.stderr)
    radius = float(cond.get("radius_m") or 5e-7)
    data = table_data(table, radius, base=args.base)
    kernel, cv = choose_kernel(data, cond)
    out = args.out or os.path.splitext(args.table)[0] + ".kernel.json"
    summary = [{k: r.get(k) for k in ("form", "lpd", "rmse_logit", "coverage", "median_half_width_rel", "n_pairs",
                                      "error")} for r in cv]
    payload = kernel.to_dict(summary)
    payload["source_table"] = os.path.abspath(args.table)
    with open(out, "w") as fh:
        json.dump(payload, fh, indent=2, sort_keys=True)
    pred = out[:-5] + ".loo.csv"
    pd.DataFrame(cv[0]["predictions"]).to_csv(pred, index=False, float_format="%.17g")
    write_sidecar(pred, {"what": "leave-one-pair-out predictions of the chosen form", "form": kernel.name,
                         "kernel": os.path.abspath(out), "level": LEVEL})
    print(f"{'form':45s} {'LOO lpd':>8s} {'rmse':>6s} {'cover':>6s} {'half-w':>7s}")
    for r in summary:
        if r.get("error"):
            print(f"{r['form']:45s} not fitted: {r['error']}")
        else:
            print(f"{r['form']:45s} {r['lpd']:8.3f} {r['rmse_logit']:6.3f} {r['coverage']:6.2f} "
                  f"{r['median_half_width_rel']:7.2f}")
    print(f"chosen: {kernel.name} (tau = {kernel.fit.tau:.3f} in logit); kernel: {out}; predictions: {pred}")
    return 0


def _predict_main(args, cfg, contact_gap) -> int:
    kernel = load_kernel(args.kernel)
    if not kernel.conditions:
        if not args.assume_conditions:
            raise ValueError(f"{args.kernel} records no conditions: --assume-conditions to predict anyway")
    else:
        diff = condition_differences(kernel.conditions, cfg, contact_gap)
        if diff:
            raise ValueError("the kernel holds for other conditions (" + "; ".join(diff) + "): alpha depends on "
                             "these groups (docs/dimensionless.md); fit a kernel at your conditions")
    r = kernel.predict(descriptors(args.i, cfg.radius), descriptors(args.j, cfg.radius), args.extrapolate)
    print(f"alpha = {r['alpha']:.4f} [{r['lo']:.4f}, {r['hi']:.4f}] (95 % prediction interval; form {kernel.name!r})")
    print("inside the support" if r["inside_support"] else "OUTSIDE the support: extrapolated (--extrapolate)")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    from engines.cli import add_run_options, config_from_args
    p = argparse.ArgumentParser(prog="python3 -m postproc.kernel", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit", help="choose and fit the kernel from an alpha table")
    f.add_argument("table", help="alpha_table.csv (postproc.alpha_table)")
    f.add_argument("--out", default=None, help="the kernel JSON (default: TABLE.kernel.json)")
    f.add_argument("--base", default=".", help="folder the table's aggregate files are relative to")
    q = sub.add_parser("predict", help="alpha of a pair with its prediction interval and support")
    q.add_argument("--kernel", required=True, help="a kernel JSON of `fit`")
    q.add_argument("--i", required=True, help="aggregate i: a file or builtin (monomer, doublet, rod:N, ...)")
    q.add_argument("--j", required=True, help="aggregate j")
    q.add_argument("--contact-gap", type=float, default=2e-9, help="the contact rule's gap, m (default 2e-9)")
    q.add_argument("--extrapolate", action="store_true", help="predict outside the support (flagged)")
    q.add_argument("--assume-conditions", action="store_true", help="a kernel without recorded conditions")
    add_run_options(q)
    args = p.parse_args(argv)
    try:
        if args.cmd == "fit":
            return _fit_main(args)
        return _predict_main(args, config_from_args(args), args.contact_gap)
    except (ValueError, OSError, KeyError) as exc:
        print(f"postproc.kernel: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
