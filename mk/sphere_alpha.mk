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

# alpha of two monomers over flow conditions (yade_scripts/sphere_sweep.py): every shear rate x cutoff x
# retardation of SWEEP_ARGS (default: 0.1 ... 1000 1/s, 20 nm and none, three retardation models), resumable
#   make sphere-sweep [JOBS=2] [SWEEP_ARGS="--shear-rates 1,10,100 --cutoffs 2e-8,none"] -> OUT/sphere_sweep/
SWEEP_DIR  ?= $(OUT)/sphere_sweep
SWEEP_ARGS ?=
.PHONY: sphere-sweep
sphere-sweep: setup ## monomer-monomer alpha against C_A (shear rates x cutoffs x retardations) + figure -> OUT/sphere_sweep/
	@mkdir -p $(SWEEP_DIR)
	$(RUN) yade_scripts/sphere_sweep.py --out $(SWEEP_DIR)/alpha_vs_ca.csv --jobs $(JOBS) $(SWEEP_ARGS)
	$(RUN) -m postproc.sphere_sweep $(SWEEP_DIR)/alpha_vs_ca.csv
