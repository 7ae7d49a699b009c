"""Write docs/bad_inputs.md: every BAD_INPUTS case of tests/*.py, run, with the message it gives.

    make bad-inputs-doc        (PYTHONPATH=<repo>:<yade py> /usr/bin/python3 tools/make_bad_inputs_doc.py)

The case format and the runner: tests/bad_inputs.py.  A case that does not give its expected
one-line error stops the generator (the table never shows a wrong row); tests/test_bad_inputs.py
fails when the table and the lists differ.
"""
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, "tests")]

import bad_inputs as bi  # noqa: E402
from engines.outputs import atomic_write_text  # noqa: E402


def main() -> int:
    rows, failed = [], []
    for source, desc, case, expected in bi.collect():
        with bi.fresh_tmp() as tmp:
            out = bi.run_case(case, tmp)
        try:
            bi.check(out, expected)
        except AssertionError as exc:
            failed.append(f"{source}: {desc}: {exc}")
        rows.append(bi.row(source, desc, out))
    if failed:
        print("make_bad_inputs_doc.py: error: cases without their expected message:\n  " + "\n  ".join(failed),
              file=sys.stderr)
        return 1
    atomic_write_text(str(bi.DOC), bi.render(rows))
    print(f"{bi.DOC.relative_to(bi.ROOT)}: {len(rows)} cases")
    return 0


if __name__ == "__main__":
    sys.exit(main())
