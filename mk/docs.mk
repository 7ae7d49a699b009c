# Generated reference pages in docs/ (each checked by a test: regenerate after changing what it shows).
# reference-doc: docs/reference.md from every yade_scripts/*.py --help (tests/test_reference_doc.py)
.PHONY: reference-doc
reference-doc: setup  ## docs/reference.md from every script's --help
	$(RUN) tools/make_reference_doc.py
