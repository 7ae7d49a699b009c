"""docs/reference.md is the --help of every script, as the scripts print it today (make reference-doc)."""
import importlib.util
import os

from paths import ROOT


def _generator():
    path = os.path.join(ROOT, "tools", "make_reference_doc.py")
    spec = importlib.util.spec_from_file_location("make_reference_doc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_reference_page_is_current():
    gen = _generator()
    assert gen.scripts() == sorted(f for f in os.listdir(os.path.join(ROOT, "yade_scripts")) if f.endswith(".py"))
    with open(gen.DOC, encoding="utf-8") as f:
        committed = f.read()
    fresh = gen.render()
    for name in gen.scripts():                                   # one section per script, its usage first
        assert f"\n## {name}\n\n```text\nusage: {name} " in fresh, name
    assert committed == fresh, "docs/reference.md is out of date: run make reference-doc"
