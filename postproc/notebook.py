"""``make notebook``: run postproc/collision_efficiency.ipynb on campaign CSVs and save the executed copy.

The notebook reads its inputs from the environment of its kernel: ``CAMPAIGN_CSV`` (the CSVs or globs,
made absolute, joined with ``os.pathsep``, the separator postproc splits on), ``POSTPROC_OUT`` (its
output folder) and ``CAMPAIGN_ALLOW_PARTIAL`` / ``CAMPAIGN_ALLOW_DUPLICATES`` ("1": read a partial campaign /
duplicated rows on purpose, as ``--allow-partial`` / ``--allow-duplicates`` of ``postproc.efficiency``); it runs
in postproc/, so relative paths are made absolute here.  Every campaign is read here first
(``postproc.campaign_file.load_campaign``): one that is refused is one line and exit status 2 before the
notebook starts; a cell that fails is one line naming the saved notebook (its traceback is in there), status 1.

Command line::

    python3 -m postproc.notebook FILE.csv [GLOB ...] --out out/postproc [--timeout 600] [--allow-partial]
        [--allow-duplicates]

(``make notebook CSV=... POSTPROC_ARGS=--allow-partial``) -> OUT/collision_efficiency.ipynb (executed, with its
outputs) and what the notebook writes into OUT.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from engines.cli import run_script
from engines.errors import InputError

__all__ = ["NOTEBOOK", "check_campaigns", "run_notebook", "main"]

NOTEBOOK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "collision_efficiency.ipynb")


def check_campaigns(csvs: Sequence[str], allow_partial: bool = False, allow_duplicates: bool = False) -> list:
    """The campaign files ``csvs`` (paths or globs) match, each read as the notebook will read it; InputError (one
    line naming the file) for one that is refused.  No match: [] (the notebook then shows its demo map)."""
    from .campaign_file import CampaignFileError, expand_paths, load_campaign
    files = expand_paths(list(csvs))
    try:
        for f in files:
            load_campaign(f, allow_partial, allow_duplicates)
    except CampaignFileError as exc:
        raise InputError(str(exc)) from None
    return files


def run_notebook(csvs: Sequence[str], out: str, timeout: int = 600, allow_partial: bool = False,
                 allow_duplicates: bool = False) -> str:
    """Execute the notebook on ``csvs`` (paths or globs) with its outputs into ``out``; returns the path
    of the executed copy (OUT/collision_efficiency.ipynb).  A failing cell: RuntimeError (one line), the
    notebook saved with its traceback."""
    import nbclient
    import nbformat
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ, CAMPAIGN_CSV=os.pathsep.join(os.path.abspath(p) for p in csvs), POSTPROC_OUT=out,
               CAMPAIGN_ALLOW_PARTIAL="1" if allow_partial else "", CAMPAIGN_ALLOW_DUPLICATES="1" if allow_duplicates
               else "")
    nb = nbformat.read(NOTEBOOK, 4)
    path = os.path.join(out, os.path.basename(NOTEBOOK))
    try:
        nbclient.NotebookClient(nb, kernel_name="python3", timeout=timeout,
                                resources={"metadata": {"path": os.path.dirname(NOTEBOOK)}}).execute(env=env)
    except nbclient.exceptions.CellExecutionError as exc:
        nbformat.write(nb, path)
        raise RuntimeError(f"a cell of the notebook failed: {exc.ename}: {' '.join(str(exc.evalue).split())} "
                           f"(the notebook with its traceback: {path})") from None
    nbformat.write(nb, path)
    return path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.notebook", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", help="campaign CSV(s) or globs")
    p.add_argument("--out", required=True, help="output folder (the executed notebook and its figures)")
    p.add_argument("--timeout", type=int, default=600, help="seconds per cell (default 600)")
    p.add_argument("--allow-partial", action="store_true",
                   help="read a campaign that is not complete or does not match its sidecar on purpose (labelled)")
    p.add_argument("--allow-duplicates", action="store_true",
                   help="read duplicated (ix, iy, rep) rows as extra repetitions (labelled)")
    return p


def _main(argv) -> int:
    a = build_parser().parse_args(argv)
    check_campaigns(a.files, a.allow_partial, a.allow_duplicates)
    try:
        print(f"wrote {run_notebook(a.files, a.out, a.timeout, a.allow_partial, a.allow_duplicates)}")
    except RuntimeError as exc:
        print(f"python3 -m postproc.notebook: {exc}", file=sys.stderr)
        return 1
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line (module doc): a refused campaign is one line, status 2."""
    return run_script("python3 -m postproc.notebook", _main, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
