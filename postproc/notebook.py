"""``make notebook``: run postproc/collision_efficiency.ipynb on campaign CSVs and save the executed copy.

The notebook reads its inputs from the environment of its kernel: ``CAMPAIGN_CSV`` (the CSVs or globs,
made absolute, joined with ``os.pathsep``, the separator postproc splits on) and ``POSTPROC_OUT`` (its
output folder); it runs in postproc/, so relative paths are made absolute here.

Command line::

    python3 -m postproc.notebook FILE.csv [GLOB ...] --out out/postproc [--timeout 600]

-> OUT/collision_efficiency.ipynb (executed, with its outputs) and what the notebook writes into OUT.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

__all__ = ["NOTEBOOK", "run_notebook", "main"]

NOTEBOOK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "collision_efficiency.ipynb")


def run_notebook(csvs: Sequence[str], out: str, timeout: int = 600) -> str:
    """Execute the notebook on ``csvs`` (paths or globs) with its outputs into ``out``; returns the path
    of the executed copy (OUT/collision_efficiency.ipynb)."""
    import nbclient
    import nbformat
    out = os.path.abspath(out)
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ, CAMPAIGN_CSV=os.pathsep.join(os.path.abspath(p) for p in csvs), POSTPROC_OUT=out)
    nb = nbformat.read(NOTEBOOK, 4)
    nbclient.NotebookClient(nb, kernel_name="python3", timeout=timeout,
                            resources={"metadata": {"path": os.path.dirname(NOTEBOOK)}}).execute(env=env)
    path = os.path.join(out, os.path.basename(NOTEBOOK))
    nbformat.write(nb, path)
    return path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m postproc.notebook", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", help="campaign CSV(s) or globs")
    p.add_argument("--out", required=True, help="output folder (the executed notebook and its figures)")
    p.add_argument("--timeout", type=int, default=600, help="seconds per cell (default 600)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    a = build_parser().parse_args(argv)
    print(f"wrote {run_notebook(a.files, a.out, a.timeout)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
