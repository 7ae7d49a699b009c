"""The report builder of ``make paper``: ``out/paper/report.md`` from given figures, tables and claims.

Each of the paper's claims sits beside our result with its interval and a verdict:

* ``agree``: the paper's value lies in our interval (or, for a claimed sign/trend, our interval
  lies on the claimed side of zero);
* ``disagree``: it does not (or our interval lies on the other side) - a ``reason`` is required;
* ``cannot tell``: no interval, an interval wider than the claim's own scale allows
  (``max_width``), or one that straddles zero for a trend claim.

A verdict compares like with like.  A claim may say what each side measured (:class:`Basis`: the
quantity's definition, its window, the set-up); where the paper's and ours differ in any of them the
quantities are unlike and no "agree" or "disagree" is given: the builder refuses such a claim (as it
refuses a disagreement without a reason) unless it states "cannot tell" and its reason names the
difference.  Compare the paper's quantity with ours made the paper's way instead.

:func:`verdict` computes it from the numbers; a claim may also state its verdict (checked:
a claimed "agree" that the numbers contradict is refused).  The report says which scale it was
built at (``quick`` runs are labelled as such in the title and beside every table), links every
figure (refusing missing files unless ``allow_missing``) and has a JSON sidecar with every claim.
Pure; no ``yade``.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from typing import List, Optional, Sequence

import pandas as pd

from engines.outputs import atomic_write_text, write_sidecar

__all__ = ["VERDICTS", "Basis", "unlike", "Claim", "Figure", "Table", "verdict", "render", "build_report"]

VERDICTS = ("agree", "disagree", "cannot tell")
KINDS = ("value", "negative", "positive")


@dataclass(frozen=True)
class Basis:
    """What a number measures: ``definition`` (the quantity, e.g. "local slope d ln(max y - y0)/d ln y0"),
    ``window`` (the range it is taken over, e.g. "y0 in [3, 6] (R_i + R_j)"), ``setup`` (how it was made,
    e.g. "start 5 (R_i + R_j) upstream").  An empty field: not stated (not compared)."""

    definition: str = ""
    window: str = ""
    setup: str = ""


def unlike(paper: Optional[Basis], ours: Optional[Basis]) -> List[str]:
    """The fields in which the paper's quantity and ours differ ("definition", "window", "setup"), each
    with both sides; [] when either basis is missing or every field stated on both sides matches."""
    if paper is None or ours is None:
        return []
    out = []
    for f in ("definition", "window", "setup"):
        a, b = getattr(paper, f).strip(), getattr(ours, f).strip()
        if a and b and a != b:
            out.append(f"{f}: the paper's {a!r}, ours {b!r}")
    return out


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and our result.

    key: short id (e.g. "fig4b-exponent"); statement: the paper's claim in words, with its place;
    kind: "value" (the paper gives a number: ``paper_value``), "negative"/"positive" (the paper
    claims a decrease/increase: our ``ours`` is the fitted slope or difference);
    ours, low, high: our result and its interval (None: not computed); unit: of the numbers;
    max_width: a "value" interval wider than this cannot tell (None: no limit);
    verdict: stated verdict (None: computed); reason: why we disagree (required then), or a note;
    source: where our number comes from (file, figure);
    paper_basis, our_basis: what each number measures (:class:`Basis`; module doc: unlike ones get no
    agree/disagree).
    """

    key: str
    statement: str
    kind: str = "value"
    paper_value: Optional[float] = None
    ours: Optional[float] = None
    low: Optional[float] = None
    high: Optional[float] = None
    unit: str = ""
    max_width: Optional[float] = None
    verdict: Optional[str] = None
    reason: str = ""
    source: str = ""
    paper_basis: Optional[Basis] = None
    our_basis: Optional[Basis] = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"claim {self.key!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "value" and self.paper_value is None:
            raise ValueError(f"claim {self.key!r}: a 'value' claim needs the paper's value")
        if self.verdict is not None and self.verdict not in VERDICTS:
            raise ValueError(f"claim {self.key!r}: verdict must be one of {VERDICTS}, got {self.verdict!r}")
        if (self.low is None) != (self.high is None):
            raise ValueError(f"claim {self.key!r}: give both ends of the interval or neither")
        if self.low is not None and not (self.low <= self.high):
            raise ValueError(f"claim {self.key!r}: interval [{self.low}, {self.high}] is reversed")


@dataclass(frozen=True)
class Figure:
    """A figure file (PNG) with its caption (relative links are made from the report's folder)."""

    path: str
    caption: str


@dataclass(frozen=True)
class Table:
    """A table: a DataFrame or a CSV path, a title, optional float format and a note."""

    title: str
    data: object
    note: str = ""
    float_format: str = ".4g"


def verdict(claim: Claim) -> str:
    """The verdict the numbers give (module doc)."""
    lo, hi = claim.low, claim.high
    if lo is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return "cannot tell"
    if claim.kind == "value":
        if claim.max_width is not None and hi - lo > claim.max_width:
            return "cannot tell"
        return "agree" if lo <= claim.paper_value <= hi else "disagree"
    sign = -1.0 if claim.kind == "negative" else 1.0
    if lo <= 0.0 <= hi:
        return "cannot tell"
    return "agree" if sign * lo > 0 else "disagree"


def _final_verdict(c: Claim) -> str:
    diff = unlike(c.paper_basis, c.our_basis)
    if diff:
        if c.verdict != "cannot tell" or not c.reason.strip():
            raise ValueError(f"claim {c.key!r} compares unlike quantities ({'; '.join(diff)}): no agree or "
                             "disagree; compare like with like, or state 'cannot tell' with the reason")
        return "cannot tell"
    computed = verdict(c)
    v = c.verdict or computed
    if c.verdict is not None and computed != "cannot tell" and c.verdict != computed:
        raise ValueError(f"claim {c.key!r}: stated verdict {c.verdict!r} contradicts the numbers ({computed!r})")
    if v == "disagree" and not c.reason.strip():
        raise ValueError(f"claim {c.key!r}: we disagree with the paper, so the claim needs a reason")
    return v


def _num(v, fmt=".4g") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def _table_md(df: pd.DataFrame, fmt: str) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(_cell(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        lines.append("| " + " | ".join(_cell(format(v, fmt) if isinstance(v, float) else v) for v in row) + " |")
    return "\n".join(lines)


def render(title: str, claims: Sequence[Claim], figures: Sequence[Figure] = (), tables: Sequence[Table] = (),
           scale: str = "full", report_dir: str = ".", intro: str = "", run_info: Optional[dict] = None,
           allow_missing: bool = False) -> str:
    """The report as Markdown text (see :func:`build_report`)."""
    quick = scale != "full"
    tag = f" (SCALE={scale}: coarse, not the paper's resolution)" if quick else ""
    out: List[str] = [f"# {title}{tag}", ""]
    if quick:
        out += [f"> **{scale} run.** Coarser grids and fewer strata than the paper: every number below is "
                "labelled with this scale and is not the full-scale result.", ""]
    if intro:
        out += [intro.strip(), ""]
    if run_info:
        out += ["| run | |", "|---|---|"] + [f"| {_cell(k)} | {_cell(v)} |" for k, v in run_info.items()] + [""]
    out += ["## The paper's claims beside our results", "",
            "| claim | paper | ours | interval | verdict | why / note |", "|---|---|---|---|---|---|"]
    for c in claims:
        v = _final_verdict(c)
        paper = _num(c.paper_value) if c.kind == "value" else ("decreases" if c.kind == "negative" else "increases")
        iv = "–" if c.low is None else f"[{_num(c.low)}, {_num(c.high)}]"
        unit = f" {c.unit}" if c.unit else ""
        diff = unlike(c.paper_basis, c.our_basis)
        note = c.reason + (f" [unlike quantities, no verdict: {'; '.join(diff)}]" if diff else "") + (
            f" (source: {c.source})" if c.source else "")
        out.append(f"| **{_cell(c.key)}**: {_cell(c.statement)} | {paper}{unit} | {_num(c.ours)}{unit} | {iv} | "
                   f"**{v}** | {_cell(note)} |")
    out.append("")
    if tables:
        out += ["## Tables", ""]
        for t in tables:
            df = t.data if isinstance(t.data, pd.DataFrame) else pd.read_csv(t.data)
            out += [f"### {t.title}" + (f" ({scale})" if quick else ""), ""]
            if not isinstance(t.data, pd.DataFrame):
                out += [f"File: `{os.path.relpath(str(t.data), report_dir)}`", ""]
            out += [_table_md(df, t.float_format), ""]
            if t.note:
                out += [t.note, ""]
    if figures:
        out += ["## Figures", ""]
        for k, f in enumerate(figures, start=1):
            rel = os.path.relpath(f.path, report_dir)
            if not os.path.exists(f.path):
                if not allow_missing:
                    raise FileNotFoundError(f"figure {f.path!r} ({f.caption!r}) does not exist")
                out += [f"**Figure {k} MISSING** (`{rel}`): {f.caption}", ""]
                continue
            out += [f"![Figure {k}]({rel})", "", f"*Figure {k}{' (' + scale + ')' if quick else ''}.* {f.caption}", ""]
    return "\n".join(out).rstrip() + "\n"


def build_report(path: str, title: str, claims: Sequence[Claim], figures: Sequence[Figure] = (),
                 tables: Sequence[Table] = (), scale: str = "full", intro: str = "", run_info: Optional[dict] = None,
                 allow_missing: bool = False, meta: Optional[dict] = None) -> str:
    """Write the report (Markdown, atomically) and its sidecar (claims with verdicts, figures, tables,
    scale, run info); returns path.  Refuses a disagreeing claim without a reason, a stated verdict the
    numbers contradict, an agree/disagree between unlike quantities (module doc), and missing figures
    (unless allow_missing: then listed as MISSING)."""
    report_dir = os.path.dirname(os.path.abspath(path))
    text = render(title, claims, figures, tables, scale, report_dir, intro, run_info, allow_missing)
    atomic_write_text(path, text)
    side = dict(meta or {}, scale=scale, title=title, run_info=run_info or {},
                claims=[dict(asdict(c), verdict=_final_verdict(c), unlike=unlike(c.paper_basis, c.our_basis))
                        for c in claims],
                figures=[dict(asdict(f), exists=os.path.exists(f.path)) for f in figures],
                tables=[{"title": t.title, "source": None if isinstance(t.data, pd.DataFrame) else str(t.data)}
                        for t in tables])
    write_sidecar(path, side)
    return path

