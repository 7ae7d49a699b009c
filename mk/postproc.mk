# Post-processing of campaign CSVs (postproc/): efficiency (eq 11), figures, notebook.
# CSV: files or globs, relative to the repository root or absolute (the notebook: postproc/notebook.py).
CSV ?= $(OUT)/campaign/*.csv
# POSTPROC_ARGS: options of the three tools, e.g. --allow-partial (read a campaign that is not complete, labelled)
POSTPROC_ARGS ?=
.PHONY: efficiency figures notebook
efficiency: setup ## collision efficiency alpha (eq 11) of campaign CSVs (CSV=)
	$(RUN) -m postproc.efficiency $(CSV) $(POSTPROC_ARGS)
figures: setup ## figures of campaign CSVs (CSV=) -> OUT/figures/
	$(RUN) -m postproc.figures $(CSV) --out $(OUT)/figures $(POSTPROC_ARGS)
notebook: setup ## run the post-processing notebook on CSV= -> OUT/postproc/
	$(RUN) -m postproc.notebook $(CSV) --out $(OUT)/postproc $(POSTPROC_ARGS)
