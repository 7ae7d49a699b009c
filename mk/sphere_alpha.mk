# The monomer-monomer alpha by limiting trajectories (no grid): yade_scripts/sphere_alpha.py.
#   make sphere-alpha [SPHERE_ARGS="--colloid-vdw-cutoff none --rel-tol 1e-3"] -> $(OUT)/sphere_alpha/monomer__monomer.csv
SPHERE_DIR  ?= $(OUT)/sphere_alpha
SPHERE_ARGS ?=
.PHONY: sphere-alpha
sphere-alpha: setup ## monomer-monomer alpha by limiting trajectories, +/- its error bound (SPHERE_ARGS=) -> OUT/sphere_alpha/
	@mkdir -p $(SPHERE_DIR)
	$(RUN) yade_scripts/sphere_alpha.py --out $(SPHERE_DIR)/monomer__monomer.csv $(SPHERE_ARGS)
