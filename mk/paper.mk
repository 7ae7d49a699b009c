# Entry points of the paper's aggregate results (issue 12; methods: docs/paper_results.md).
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
#        [JOBS=K] [EXECUTOR=mpi]
#        sections 1-8 of issue 12: the demo map (Figs 3-4; SCALE=quick: a 10 x 10 grid), the rotation runs
#        (Figs 7-8) and the set-up picture (Fig 2) where this checkout has those targets, the plan of the
#        particle-cluster and cluster-cluster campaigns from the library (paper-plan), the campaigns
#        (paper-campaigns: grid pairs by collision_map.py --table, adaptive pairs by adaptive_map.py;
#        resumable: run it again after a kill), the alpha table + correlation, the population balance,
#        and PAPER_OUT/report.md (postproc/paper.py); the runs in PAPER_OUT/$(SCALE)/.  SCALE=quick (default): 6 x 6 x 2 grids and
#        about 20 pairs, labelled quick everywhere; SCALE=full: 20 x 20 x 4, about 40 pairs.
#        PAPER_ARGS: run options for every encounter (e.g. "--colloid-vdw-cutoff 3e-8");
#        PLAN_ARGS: options of yade_scripts/paper_plan.py (e.g. "--n-j 8 --grid-n 8").
#   make paper-plan / paper-campaigns: the steps alone (same variables)
#   make paper-check [SCALE=full]: section 6's check of the adaptive estimator on aggregate pairs (plan's
#        check_pairs.txt: a particle-cluster and a cluster-cluster pair at a third of the grid's encounters)
#        -> PAPER_WORK/adaptive_check/; the report sets each beside its grid map.  Not part of make paper
#        (at quick scale a third of a 6 x 6 x 2 grid is below the estimator's pilot)
.PHONY: adaptive-map alpha-table paper paper-run paper-plan paper-campaigns paper-check

ADAPTIVE_SCRIPT := yade_scripts/adaptive_map.py
ADAPTIVE_CMD     = $(subst $(CAMPAIGN_SCRIPT),$(ADAPTIVE_SCRIPT),$(CAMPAIGN_CMD))
ALPHA_TABLE     ?= $(OUT)/paper/alpha_table.csv
SCALE           ?= quick
PAPER_OUT       ?= $(OUT)/paper
PAPER_LIB       ?= data/aggregates
# the supplementary library (sizes PAPER_LIB lacks: 20 and 27-50; section 4 only); empty: none
# (by default only beside the committed main library: another PAPER_LIB gets none unless named)
PAPER_SUPP      ?= $(if $(filter data/aggregates data/aggregates/,$(PAPER_LIB)),$(if $(wildcard data/aggregates_large/summary.csv),data/aggregates_large))
# the runs of each scale in their own folder (a map rerun at another resolution would be refused as
# 'different parameters'); report.md, figures/, alpha_table.csv at PAPER_OUT
PAPER_WORK       = $(PAPER_OUT)/$(SCALE)
PAPER_PLAN       = $(PAPER_WORK)/plan
PAPER_DEMO_GRID  = $(if $(filter quick,$(SCALE)),10,20)
# adaptive_map.py for each row "i j options" of the pair table $(1) (after its header), maps into $(2)
adaptive_rows = tail -n +2 $(1) | while read -r pi pj rest; do \
  echo "$(ADAPTIVE_CMD) --i $$pi --j $$pj $$rest --out-dir $(2) $(PAPER_ARGS)"; \
  eval "$(ADAPTIVE_CMD) --i $$pi --j $$pj $$rest --out-dir $(2) $(PAPER_ARGS)" < /dev/null || exit $$?; done
# a target another part of issue 12 provides (make rotation, make setup-figure): run it where it exists
has_target = grep -qs '^$(1):' $(MAKEFILE_LIST)

adaptive-map: setup
	@if [ -z "$(I)" ] || [ -z "$(J)" ]; then \
	  echo "usage: make adaptive-map I=<aggregate i> J=<aggregate j> [JOBS=K] [EXECUTOR=local|mpi|serial] [ARGS=...]" >&2; \
	  echo "       aggregates: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file" >&2; exit 2; fi
	$(ADAPTIVE_CMD) --i '$(I)' --j '$(J)' --out-dir $(OUT)/adaptive $(ARGS)

alpha-table: setup
	$(RUN) -m postproc.alpha_table $(CSV) --out $(ALPHA_TABLE)

paper-plan: setup
	@mkdir -p $(PAPER_PLAN)
	$(RUN) yade_scripts/paper_plan.py --library $(PAPER_LIB)$(if $(PAPER_SUPP), --supplement $(PAPER_SUPP)) --out-dir $(PAPER_PLAN) --scale $(SCALE) --jobs $(JOBS) $(PLAN_ARGS)

# collision_map.py exit status 3 (some encounter ended in 'error': the CSV is written, the table
# counts them) does not stop the paper
paper-campaigns: paper-plan
	@if [ $$(wc -l < $(PAPER_PLAN)/grid_pairs.txt) -gt 1 ]; then \
	  echo "$(CAMPAIGN_CMD) --table $(PAPER_PLAN)/grid_pairs.txt --out-dir $(PAPER_WORK)/campaign $(PAPER_ARGS)"; \
	  $(CAMPAIGN_CMD) --table $(PAPER_PLAN)/grid_pairs.txt --out-dir $(PAPER_WORK)/campaign $(PAPER_ARGS) \
	    || [ $$? -eq 3 ] || exit $$?; fi
	@$(call adaptive_rows,$(PAPER_PLAN)/adaptive_pairs.txt,$(PAPER_WORK)/adaptive)

paper-check: paper-plan
	@if [ "$(SCALE)" != full ]; then echo "make paper-check: SCALE=full only (a third of a $(SCALE)-scale grid is below the adaptive estimator's pilot)" >&2; exit 2; fi
	@$(call adaptive_rows,$(PAPER_PLAN)/check_pairs.txt,$(PAPER_WORK)/adaptive_check)

# every invocation appends its span (start, end epoch s, exit status) to PAPER_WORK/invocations.csv
# when it ends, also when it fails or is killed: SIGTERM/SIGINT to this make, or to its process group,
# is passed on to the run (paper-run, in the background so that the shell's trap runs at once) and
# recorded as 143/130.  make -n records nothing (make runs $(MAKE) lines even then).
paper: setup
	@mkdir -p $(PAPER_OUT) $(PAPER_WORK)
	@date +%s > $(PAPER_OUT)/started_at
	@s=$$(cat $(PAPER_OUT)/started_at 2>/dev/null); \
	  if [ -n "$(findstring n,$(firstword -$(MAKEFLAGS)))" ]; then \
	    $(MAKE) --no-print-directory paper-run PAPER_STARTED=$$s; exit $$?; fi; \
	  [ -n "$$s" ] || { echo "make paper: no start time in $(PAPER_OUT)/started_at" >&2; exit 2; }; \
	  trap 'rc=$$?; echo "$$s,$$(date +%s),$$rc" >> $(PAPER_WORK)/invocations.csv' EXIT; \
	  $(MAKE) --no-print-directory paper-run PAPER_STARTED=$$s & c=$$!; \
	  trap 'kill -TERM $$c 2>/dev/null; wait $$c; exit 143' TERM; \
	  trap 'kill -TERM $$c 2>/dev/null; wait $$c; exit 130' INT; \
	  wait $$c

paper-run:
	$(MAKE) --no-print-directory demo DEMO_DIR=$(PAPER_WORK)/demo GRID_N=$(PAPER_DEMO_GRID)
	@if $(call has_target,rotation); then \
	  $(MAKE) --no-print-directory rotation ROT_LIB=$(PAPER_LIB) ROT_OUT=$(PAPER_WORK)/rotation ROT_SCALE=$(SCALE); \
	else echo "make paper: no 'rotation' target in this checkout: Figs 7-8 not run"; fi
	$(MAKE) --no-print-directory paper-campaigns
	@if $(call has_target,setup-figure); then \
	  mkdir -p $(PAPER_WORK)/setup && \
	  $(MAKE) --no-print-directory setup-figure I="$$(cut -d' ' -f1 $(PAPER_PLAN)/setup_pair.txt)" \
	    J="$$(cut -d' ' -f2 $(PAPER_PLAN)/setup_pair.txt)" SETUP_OUT=$(PAPER_WORK)/setup/fig2_setup.png; \
	else echo "make paper: no 'setup-figure' target in this checkout: Fig 2 not run"; fi
	$(RUN) -m postproc.alpha_table $$(cat $(PAPER_PLAN)/maps.txt) --out $(PAPER_OUT)/alpha_table.csv
	$(RUN) -m postproc.paper --out $(PAPER_OUT) --work $(PAPER_WORK) --scale $(SCALE) --library $(PAPER_LIB)$(if $(PAPER_SUPP), --supplement $(PAPER_SUPP)) \
	  --started $(if $(PAPER_STARTED),$(PAPER_STARTED),$$(cat $(PAPER_OUT)/started_at))
