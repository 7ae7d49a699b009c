"""The floors of the project, read from the code (ast; nothing is imported or run): a checker for tests/test_layout.py.

A project module is a .py file of engines/ or postproc/ (a package's ``__init__.py`` is the package).  Its imports
are every ``import`` and ``from ... import`` statement in it, at module level or inside a function: a
function-level import hides a circle from the interpreter, not from the design.  Each module stands on one floor
(FLOORS); it may import modules of its own floor or lower ones, never a higher one, and the imports never run in
a circle.  Scripts (yade_scripts/), bench/, tools/ and tests/ stand above every floor.

Every function takes the repository root, so the tests can run it on a made-up tree.
"""
from __future__ import annotations

import ast
import os
import re

__all__ = ["PACKAGES", "FLOORS", "TOP", "MAX_MODULE_LINES", "MAX_SCRIPT_LINES", "TRACKER", "modules", "floor_of",
           "import_graph", "circles", "upward_imports", "library_imports_postproc", "private_imports",
           "long_files", "tree_entries", "tree_differences", "tracker_words"]

PACKAGES = ("engines", "postproc")

#: floor -> the modules on it: a name stands for that module and, unless it is the bare package ``engines``,
#: every module below it; the longest matching name decides (``engines.aggregates.growth`` is on floor 2).
FLOORS = {
    # what everything may use: the error types, the compiled-kernel switch, the BLAS report, the flows, the writers
    0: ("engines", "engines.errors", "engines.jit", "engines.blas", "engines.flows", "engines.outputs"),
    # the physics kernels: pure functions and systems of arrays (no yade, no campaign machinery)
    1: ("engines.hydrodynamics", "engines.colloids", "engines.dynamics", "engines.aggregates", "engines.encounter"),
    # generic machinery over the kernels: the run configuration, options, resources, campaigns; the growth of a
    # library (speculative, journalled execution of Monte Carlo events: it seeds its realisations from the
    # campaign's task_rng and drives an executor, so it is machinery, not a kernel)
    2: ("engines.config", "engines.groups", "engines.cli", "engines.resources", "engines.campaign",
        "engines.aggregates.growth"),
    # the YADE adapters (the only library code that imports yade)
    3: ("engines.yade",),
    # the studies: what each campaign computes, its rows, its map format, its designs and estimators
    4: ("engines.studies",),
    # post-processing: reads outputs and public library names
    5: ("postproc",),
}
#: what stands on top of every floor (may import anything, is imported by no project module)
TOP = ("yade_scripts", "bench", "tools", "tests")

MAX_MODULE_LINES = 600          # a module of engines/ or postproc/
MAX_SCRIPT_LINES = 120          # a script of yade_scripts/

#: words that name a tracker item, which a clone cannot look up: "issue" or "item" (either in the plural) and a
#: number, with or without "#"
TRACKER = re.compile(r"\bissues?\s*#?\s*\d+|\bitems?\s+#?\d+", re.I)


def _py_files(root: str, folder: str):
    for d, dirs, files in os.walk(os.path.join(root, folder)):
        dirs[:] = sorted(x for x in dirs if x != "__pycache__" and not x.startswith("."))
        for f in sorted(files):
            if f.endswith(".py"):
                yield os.path.join(d, f)


def modules(root: str) -> dict:
    """{dotted module name: path} of every project module (engines/, postproc/)."""
    out = {}
    for pkg in PACKAGES:
        for path in _py_files(root, pkg):
            name = os.path.relpath(path, root)[:-3].replace(os.sep, ".")
            out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = path
    return out


def floor_of(name: str):
    """The floor of module ``name`` (None: on no floor)."""
    best, floor = -1, None
    for f, names in FLOORS.items():
        for n in names:
            hit = name == n or (n != "engines" and name.startswith(n + "."))
            if hit and len(n) > best:
                best, floor = len(n), f
    return floor


def _imports(name: str, path: str, known) -> list:
    """[(target module, imported name or None, line)] of the project modules ``path`` imports."""
    tree = ast.parse(open(path, encoding="utf-8").read(), path)
    package = name if path.endswith("__init__.py") else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                for k in range(len(parts), 0, -1):          # import a.b.c: the deepest project module named
                    if ".".join(parts[:k]) in known:
                        out.append((".".join(parts[:k]), None, node.lineno))
                        break
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[: len(up) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                if full in known:                           # from a.b import c, c a module
                    out.append((full, None, node.lineno))
                elif base in known:
                    out.append((base, a.name, node.lineno))
    return out


def import_graph(root: str) -> dict:
    """{module: {imported module: first line}} over the project modules (self-imports left out)."""
    known = modules(root)
    graph = {}
    for name, path in known.items():
        edges = {}
        for target, _, line in _imports(name, path, known):
            if target != name:
                edges.setdefault(target, line)
        graph[name] = edges
    return graph


def circles(graph: dict) -> list:
    """The import circles: every strongly connected set of more than one module (sorted), by Tarjan."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def upward_imports(graph: dict) -> list:
    """'a (floor m) -> b (floor n)' for every import of a higher floor, and 'a: on no floor' for a module FLOORS
    does not place."""
    out = []
    for a in sorted(graph):
        fa = floor_of(a)
        if fa is None:
            out.append(f"{a}: on no floor (add it to FLOORS)")
            continue
        for b in sorted(graph[a]):
            fb = floor_of(b)
            if fb is not None and fb > fa:
                out.append(f"{a} (floor {fa}) -> {b} (floor {fb})")
    return out


def library_imports_postproc(graph: dict) -> list:
    return [f"{a} -> {b}" for a in sorted(graph) if a.split(".")[0] == "engines"
            for b in sorted(graph[a]) if b.split(".")[0] == "postproc"]


def private_imports(root: str) -> list:
    """'file:line: from M import _x' for every import of a private name of another project module, by the project
    modules and by the scripts, bench/ and tools/ (tests may reach inside)."""
    known = modules(root)
    importers = dict(known)
    for folder in ("yade_scripts", "bench", "tools"):
        for path in _py_files(root, folder):
            importers[os.path.relpath(path, root)] = path
    out = []
    for name, path in sorted(importers.items()):
        for target, attr, line in _imports(name, path, known):
            if attr and attr.startswith("_") and not attr.startswith("__") and target != name:
                out.append(f"{os.path.relpath(path, root)}:{line}: from {target} import {attr}")
    return out


def _lines(path: str) -> int:
    with open(path, encoding="utf-8") as f:
        return sum(1 for _ in f)


def long_files(root: str) -> list:
    """'path (n lines > limit)' for modules of engines/ and postproc/ over MAX_MODULE_LINES and scripts of
    yade_scripts/ over MAX_SCRIPT_LINES."""
    out = []
    for folder, limit in (("engines", MAX_MODULE_LINES), ("postproc", MAX_MODULE_LINES),
                          ("yade_scripts", MAX_SCRIPT_LINES)):
        for path in _py_files(root, folder):
            n = _lines(path)
            if n > limit:
                out.append(f"{os.path.relpath(path, root)} ({n} lines > {limit})")
    return out


# ----------------------------------------------------------------------------- the tree of ARCHITECTURE.md

#: folders whose every subfolder and .py module the tree names (tests/: its folders only)
TREE_FOLDERS = ("engines", "postproc", "yade_scripts", "bench", "tools", "docs", "campaigns", ".ci", "mk")
TREE_FOLDERS_ONLY = ("tests",)
NAME_COLUMN = 20                # an entry starts before this column; description lines continue further right


def tree_entries(text: str) -> list:
    """The paths the first fenced block of ``text`` names: one entry per line whose first word starts before
    NAME_COLUMN, two spaces of indentation per level below the folder above it (``name/`` is a folder)."""
    block = re.search(r"^```[^\n]*\n(.*?)^```", text, re.M | re.S)
    if not block:
        return []
    out, parents = [], []
    for line in block.group(1).splitlines():
        stripped = line.lstrip(" ")
        indent = len(line) - len(stripped)
        if not stripped or indent >= NAME_COLUMN:
            continue
        depth = indent // 2
        name = stripped.split()[0]
        parents = parents[:depth]
        while len(parents) < depth:                 # a deeper line under a file: keep the path well formed
            parents.append("?")
        path = "".join(parents) + name
        out.append(path)
        if name.endswith("/"):
            parents.append(name)
    return out


def _real_entries(root: str) -> set:
    want = set()
    for folder in TREE_FOLDERS + TREE_FOLDERS_ONLY:
        top = os.path.join(root, folder)
        if not os.path.isdir(top):
            continue
        want.add(folder + "/")
        for d, dirs, files in os.walk(top):
            dirs[:] = sorted(x for x in dirs if x != "__pycache__" and not x.startswith("."))
            rel = os.path.relpath(d, root).replace(os.sep, "/")
            for x in dirs:
                want.add(f"{rel}/{x}/")
            if folder in TREE_FOLDERS:
                for f in files:
                    if f.endswith(".py") and f != "__init__.py":
                        want.add(f"{rel}/{f}")
    return want


def tree_differences(root: str, doc: str = "ARCHITECTURE.md") -> list:
    """What the tree of ``doc`` misses ('missing: path') and names that do not exist ('not there: path')."""
    named = tree_entries(open(os.path.join(root, doc), encoding="utf-8").read())
    out = [f"not there: {p}" for p in named
           if not (os.path.isdir(os.path.join(root, p)) if p.endswith("/") else os.path.isfile(os.path.join(root, p)))]
    out += [f"missing: {p}" for p in sorted(_real_entries(root) - set(named))]
    return out


# ----------------------------------------------------------------------------- words

#: where code and docs must name features, not tracker items (results/ is generated history)
WORD_PLACES = ("README.md", "ARCHITECTURE.md", "docs", "engines", "postproc", "yade_scripts", "mk", "tests", "bench",
               "tools", "campaigns", "Makefile")
WORD_SUFFIXES = (".py", ".md", ".mk", ".txt", ".ipynb", "Makefile")


def tracker_words(root: str, places=WORD_PLACES) -> list:
    """'path:line: text' for every line that names a tracker item (TRACKER)."""
    paths = []
    for place in places:
        full = os.path.join(root, place)
        if os.path.isfile(full):
            paths.append(full)
        for d, dirs, files in os.walk(full) if os.path.isdir(full) else ():
            dirs[:] = sorted(x for x in dirs if x != "__pycache__" and not x.startswith("."))
            paths += [os.path.join(d, f) for f in sorted(files) if f.endswith(WORD_SUFFIXES)]
    out = []
    for path in paths:
        with open(path, encoding="utf-8", errors="replace") as f:
            for k, line in enumerate(f, 1):
                if TRACKER.search(line):
                    out.append(f"{os.path.relpath(path, root)}:{k}: {line.strip()[:120]}")
    return out
