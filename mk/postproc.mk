# Post-processing of campaign CSVs (postproc/): efficiency (eq 11), figures, notebook.
# CSV: files or globs, relative to the repository root or absolute; the notebook runs in postproc/,
# so its paths are made absolute here (several: joined with ":", the os.pathsep postproc splits on).
CSV ?= $(OUT)/campaign/*.csv
.PHONY: efficiency figures notebook
efficiency: setup
	$(RUN) -m postproc.efficiency $(CSV)
figures: setup
	$(RUN) -m postproc.figures $(CSV) --out $(OUT)/figures
notebook: setup
	@mkdir -p $(OUT)/postproc
	CAMPAIGN_CSV="$(subst $(eval) ,:,$(strip $(abspath $(CSV))))" POSTPROC_OUT="$(abspath $(OUT)/postproc)" $(RUN) -c "import nbformat, nbclient; nb = nbformat.read('postproc/collision_efficiency.ipynb', 4); nbclient.NotebookClient(nb, kernel_name='python3', timeout=600, resources={'metadata': {'path': 'postproc'}}).execute(); nbformat.write(nb, '$(OUT)/postproc/collision_efficiency.ipynb')"
