# The monomer-monomer alpha by limiting trajectories (no grid): yade_scripts/sphere_alpha.py.
#   make sphere-alpha [SPHERE_ARGS="--colloid-vdw-cutoff none --rel-tol 1e-3"] -> $(OUT)/sphere_alpha/monomer__monomer.csv
#   (one row: alpha, err, ...) and monomer__monomer.boundary.csv (one row per azimuth), each with its sidecar, as
#   make paper writes them; a rerun with the same parameters prints the finished result
SPHERE_DIR  ?= $(OUT)/sphere_alpha
SPHERE_ARGS ?=
.PHONY: sphere-alpha
sphere-alpha: setup ## monomer-monomer alpha by limiting trajectories, +/- its error bound (SPHERE_ARGS=) -> OUT/sphere_alpha/
	@mkdir -p $(SPHERE_DIR)
	$(RUN) yade_scripts/sphere_alpha.py --alpha-out $(SPHERE_DIR)/monomer__monomer.csv \
	  --out $(SPHERE_DIR)/monomer__monomer.boundary.csv $(SPHERE_ARGS)
