"""Print the environment that selects a floating-point kernel family on this CPU (for the Makefile).

    python3 tools/numeric_env.py                      # the portable family (every AVX2 + FMA CPU)
    python3 tools/numeric_env.py --record SIDECAR     # the family a library was made with, if this CPU runs it

Prints ``KEY=VALUE`` words (``env`` syntax; nothing where the CPU has no AVX2 + FMA, or a variable is
already set: the user's choice wins).  With ``--record``: the record's ``numeric_environment.family``
where this CPU can run it, else the portable family (the library's own run then warns that its
numbers will diverge by round-off).  The families and why: engines/blas.py, docs/reproducibility.md.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from engines.blas import PORTABLE, cpu_flags, environment_for  # noqa: E402


def recorded_family(path: str):
    """The kernel family a library sidecar records (None: not recorded, or no readable sidecar)."""
    try:
        with open(path) as fh:
            rec = json.load(fh)
    except (OSError, ValueError):
        return None
    env = rec.get("numeric_environment") if isinstance(rec, dict) else None
    return env.get("family") if isinstance(env, dict) else None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--record", help="a library's summary.csv.json: ask for the family it was made with")
    p.add_argument("--cpuinfo", default="/proc/cpuinfo", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    try:
        with open(args.cpuinfo) as fh:
            flags = cpu_flags(fh.read())
    except OSError:
        return 0
    for family in ([recorded_family(args.record)] if args.record else []) + [PORTABLE]:
        if family is None:
            continue
        try:
            env = environment_for(family, flags)
        except ValueError:
            continue
        print(" ".join(f"{k}={v}" for k, v in env.items()))
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
