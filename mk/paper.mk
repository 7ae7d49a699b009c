# The paper's aggregate results (methods: docs/paper_results.md); the driver: postproc/paper_run.py.
#
#   make adaptive-map I=monomer J=rod:3 [ARGS="--est-max-encounters 400 --est-target-half-width 0.02"]
#        adaptive stratified estimate of alpha (yade_scripts/adaptive_map.py; --design auto: the
#        orientation-free design for two monomers) -> $(OUT)/adaptive/<pair_id>.csv (+ .json, .journal);
#        resumable; JOBS=K, EXECUTOR=local|mpi|serial as make map
#   make alpha-table [CSV="out/map/a.csv out/adaptive/b.csv"] [ALPHA_TABLE=$(OUT)/paper/alpha_table.csv]
#        one row per collision map (grid or adaptive), + .json sidecar, and the fitted correlation
#        <stem>.correlation.json (+ .json), or a plain statement why none could be fitted
#        (CSV default: $(OUT)/campaign/*.csv, as make efficiency)
#   make paper [SCALE=quick|full] [PAPER_OUT=$(OUT)/paper] [PAPER_LIB=data/aggregates] [PAPER_SUPP=data/aggregates_large]
#        [JOBS=K] [EXECUTOR=mpi] [PAPER_ARGS="--colloid-vdw-cutoff 3e-8"] [PLAN_ARGS="--n-j 8 --grid-n 8"]
#        the demo map (Figs 3-4; SCALE=quick: a 10 x 10 grid), the rotation runs (Figs 7-8), the plan of the
#        particle-cluster and cluster-cluster campaigns from the library, the campaigns (grid pairs and
#        adaptive pairs), the set-up picture (Fig 2), the alpha table + correlation, the population balance
#        and PAPER_OUT/report.md; the runs in PAPER_OUT/$(SCALE)/, each invocation's span and exit status on
#        PAPER_OUT/$(SCALE)/invocations.csv.  Resumable: run it again after a kill.  SCALE=quick (default):
#        6 x 6 x 2 grids and about 20 pairs, labelled quick everywhere; SCALE=full: 20 x 20 x 4, about 40 pairs.
#        PAPER_ARGS: run options for every campaign encounter; PLAN_ARGS: options of yade_scripts/paper_plan.py.
#        make -n paper (-plan, -campaigns, -check) lists the commands it would run (and runs and records nothing).
#        Only PAPER_ARGS and PLAN_ARGS reach the steps (ARGS, REPS, SEED of make map do not).
#   make paper-plan / paper-campaigns: those steps alone (same variables)
#   make paper-check [SCALE=full]: the check of the adaptive estimator on aggregate pairs (the plan's
#        check_pairs.txt: a particle-cluster and a cluster-cluster pair at a third of the grid's encounters)
#        -> PAPER_OUT/full/adaptive_check/; the report sets each beside its grid map.  Not part of make paper
#        (at quick scale a third of a 6 x 6 x 2 grid is below the estimator's pilot)
.PHONY: adaptive-map alpha-table paper paper-plan paper-campaigns paper-check

ADAPTIVE_CMD     = $(call campaign_launch,yade_scripts/adaptive_map.py)
ALPHA_TABLE     ?= $(OUT)/paper/alpha_table.csv
# ALPHA_TABLE_ARGS: e.g. --allow-partial, --allow-mixed-versions (postproc/alpha_table.py)
ALPHA_TABLE_ARGS ?=
SCALE           ?= quick
PAPER_OUT       ?= $(OUT)/paper
PAPER_LIB       ?= data/aggregates
# the supplementary library (sizes PAPER_LIB lacks: 20, 23, 24 and 27-70 in part; section 4 only); empty: none
# (by default only beside the committed main library: another PAPER_LIB gets none unless named)
PAPER_SUPP      ?= $(if $(filter data/aggregates data/aggregates/,$(PAPER_LIB)),$(if $(wildcard data/aggregates_large/summary.csv),data/aggregates_large))
PAPER_RUN        = $(RUN) -m postproc.paper_run --out $(PAPER_OUT) --scale $(SCALE) --library $(PAPER_LIB) \
  --supplement='$(PAPER_SUPP)' --jobs $(JOBS) --executor $(EXECUTOR) --mpiexec='$(MPIEXEC) $(MPIEXEC_FLAGS)' \
  --mpi-np $(MPI_NP) --paper-args='$(PAPER_ARGS)' --plan-args='$(PLAN_ARGS)' --demo-extra-y0 '$(DEMO_EXTRA_Y0)' \
  --rotation-jobs $(ROT_JOBS) --setup-x0 $(X0) --setup-y0 $(Y0) --python $(PY)
# under make -n: the driver's dry run
PAPER_DRY        = $(if $(findstring n,$(firstword -$(MAKEFLAGS))), --dry-run)

adaptive-map: setup ## adaptive estimate of one pair's alpha (I=, J=) -> OUT/adaptive/
	@if [ -z "$(I)" ] || [ -z "$(J)" ]; then \
	  echo "usage: make adaptive-map I=<aggregate i> J=<aggregate j> [JOBS=K] [EXECUTOR=local|mpi|serial] [ARGS=...]" >&2; \
	  echo "       aggregates: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file" >&2; exit 2; fi
	$(ADAPTIVE_CMD) --i '$(I)' --j '$(J)' --out-dir $(OUT)/adaptive $(ARGS)

alpha-table: setup ## the alpha table and correlation of collision maps (CSV=) -> ALPHA_TABLE
	$(RUN) -m postproc.alpha_table $(CSV) --out $(ALPHA_TABLE) $(ALPHA_TABLE_ARGS)

# '+': under make -n the driver runs too, with --dry-run (it prints its commands, runs and records nothing)
paper: setup ## the paper's results: every section and PAPER_OUT/report.md (SCALE=quick|full)
	+exec $(PAPER_RUN)$(PAPER_DRY)

paper-plan: setup ## the plan of the paper's campaigns alone -> PAPER_OUT/SCALE/plan/
	+$(PAPER_RUN) plan$(PAPER_DRY)

paper-campaigns: setup ## the plan and the paper's campaigns alone (grid and adaptive pairs)
	+$(PAPER_RUN) campaigns$(PAPER_DRY)

paper-check: setup ## the adaptive estimator on the plan's check pairs (SCALE=full) -> PAPER_OUT/full/adaptive_check/
	+$(PAPER_RUN) check$(PAPER_DRY)
