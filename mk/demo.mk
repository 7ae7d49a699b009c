# The README's main job: the monomer-monomer collision map at the paper's Table 1 parameters
# (20x20 grid, one repetition per node), its collision efficiency (eq 11) and its figures.
# DEMO_EXTRA_Y0: runs released at x0 = 0 beyond the capture region (units of R_out,i + R_out,j;
# they never enter eq 11), the paper's Fig 4b (deflection against y0, fit window, local slope).
DEMO_DIR ?= $(OUT)/demo
DEMO_EXTRA_Y0 ?= 1.2,1.5,2,3,4,6
.PHONY: demo
demo: setup ## the monomer-monomer map at the paper's parameters, its alpha and figures -> OUT/demo/
	@mkdir -p $(DEMO_DIR)
	$(CAMPAIGN_CMD) --i monomer --j monomer --out $(DEMO_DIR)/monomer__monomer.csv \
	  $(if $(DEMO_EXTRA_Y0),--extra-y0 $(DEMO_EXTRA_Y0)) $(CAMPAIGN_OPTS)
	@$(RUN) -m postproc.figures $(DEMO_DIR)/monomer__monomer.csv --out $(DEMO_DIR)/figures > $(DEMO_DIR)/figures.log
	@$(RUN) -m postproc.efficiency $(DEMO_DIR)/monomer__monomer.csv
	@echo "CSV:    $(DEMO_DIR)/monomer__monomer.csv (+ .json sidecar)"
	@echo "figure: $$(ls $(DEMO_DIR)/figures/*map*.png | head -1)"
