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

# The population balance and the alpha kernel from an alpha table (default: the committed full-scale one)
#   make pbe [PBE_TABLE=...] [PBE_ARGS="--shear-rate 10 --strain 3e4"] -> OUT/pbe/growth.csv, growth.png
#   make kernel [KERNEL_TABLE=...] -> OUT/kernel/alpha_kernel.json (+ .loo.csv): python3 -m postproc.kernel predict
PBE_TABLE    ?= results/paper_full/alpha_table.csv
PBE_ARGS     ?=
KERNEL_TABLE ?= results/paper_full/alpha_table.csv
.PHONY: pbe kernel
pbe: setup ## population balance with an alpha table (PBE_TABLE=, PBE_ARGS=) -> OUT/pbe/
	@mkdir -p $(OUT)/pbe
	$(RUN) -m postproc.pbe --alpha-table $(PBE_TABLE) --out $(OUT)/pbe/growth.csv --figure $(OUT)/pbe/growth.png $(PBE_ARGS)
kernel: setup ## choose and fit the alpha kernel of an alpha table (KERNEL_TABLE=) -> OUT/kernel/alpha_kernel.json
	@mkdir -p $(OUT)/kernel
	$(RUN) -m postproc.kernel fit $(KERNEL_TABLE) --out $(OUT)/kernel/alpha_kernel.json
