"""``make help``: every target of the Makefile and mk/*.mk with its one-line description.

A target is described on its rule line, after ``##``::

    demo: setup ## the monomer-monomer map at the paper's parameters, its alpha and figures -> OUT/demo/

Usage: ``python3 tools/make_help.py Makefile mk/*.mk`` (make help passes $(MAKEFILE_LIST)).  A rule
without a description is listed as such (tests/test_paper_run.py::test_make_help_is_the_default_goal
fails on one).
"""
from __future__ import annotations

import re
import sys
from typing import List, Sequence, Tuple

RULE = re.compile(r"^([A-Za-z][\w-]*(?:\s+[A-Za-z][\w-]*)*)\s*:(?![:=])([^#]*)(?:##\s*(.*))?$")


def targets(paths: Sequence[str]) -> List[Tuple[str, str]]:
    """(target, description) of every explicit rule in the files, in their order ('' where undescribed)."""
    out = []
    for path in paths:
        with open(path) as fh:
            for line in fh:
                m = RULE.match(line.rstrip("\n"))
                if not m or line.startswith((".", "\t")):
                    continue
                for t in m.group(1).split():
                    out.append((t, (m.group(3) or "").strip()))
    return out


def main(argv: Sequence[str]) -> int:
    rows = targets([p for p in argv if not p.endswith(".d")])
    width = max((len(t) for t, _ in rows), default=0)
    print("make TARGET [VARIABLE=value ...]   (details: the comment at the top of Makefile and mk/*.mk)\n")
    for t, d in rows:
        print(f"  {t:<{width}}  {d or '(no description)'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
