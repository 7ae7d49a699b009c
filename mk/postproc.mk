# Post-processing of campaign CSVs (postproc/): efficiency (eq 11), figures, notebook.
# CSV: files or globs, relative to the repository root or absolute (the notebook: postproc/notebook.py).
CSV ?= $(OUT)/campaign/*.csv
.PHONY: efficiency figures notebook
efficiency: setup ## collision efficiency alpha (eq 11) of campaign CSVs (CSV=)
	$(RUN) -m postproc.efficiency $(CSV)
figures: setup ## figures of campaign CSVs (CSV=) -> OUT/figures/
	$(RUN) -m postproc.figures $(CSV) --out $(OUT)/figures
notebook: setup ## run the post-processing notebook on CSV= -> OUT/postproc/
	$(RUN) -m postproc.notebook $(CSV) --out $(OUT)/postproc
