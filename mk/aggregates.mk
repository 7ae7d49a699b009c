# Aggregate library by Monte Carlo + DEM shear aggregation (paper sec 2.2; yade_scripts/generate_aggregates.py).
#
#   make aggregates [JOBS=K]
#        regenerates the committed library data/aggregates from its recorded seed and parameters
#        (data/aggregates/summary.csv.json: every parameter, none from today's defaults) into
#        $(OUT)/aggregates, then compares: prints "identical", "same process, round-off divergence ..." (exit 0, labelled)
#        or "differs: ..." (and fails); docs/reproducibility.md says what holds on which machines.
#        Resumable: a killed run resumes from $(OUT)/aggregates/events.journal (same command).
#   make aggregates AGG_LIBRARY=data/aggregates_large AGG_REGEN=$(OUT)/aggregates_large
#        the same for the supplementary library (the sizes the main one lacks: 20, 23, 24 and 27-70 in part; data/aggregates_large/README.md)
#   make aggregates-check        compare $(OUT)/aggregates with data/aggregates only (no generation):
#        prints "... identical", "... same process, round-off divergence ..." or "... differs: ..." (and fails)
#   make aggregates-new [AGG_OUT=$(OUT)/aggregates-new] [AGG_SEED=0] [AGG_MAX_SIZE=20] [AGG_N0=150]
#                       [AGG_REALISATION=dem|instant] [JOBS=K] [ARGS="--volume-fraction 1e-4 --restart ..."]
#        a new library -> AGG_OUT/agg_n<N>_id<id>.csv (one aggregate each), summary.csv (+ .json sidecar),
#           events.csv (+ .json), events.journal, figures/{sa_vs_n,rg_vs_n,aggregates}.png (+ .json)
#   AGG_REALISATION=instant: ballistic hit-and-stick, seconds (e.g. AGG_MAX_SIZE=100 AGG_N0=1000);
#   dem (default): one DEM encounter per sampled event, minutes to hours.
.PHONY: aggregates aggregates-check aggregates-new

AGG_LIBRARY     ?= data/aggregates
AGG_REGEN       ?= $(OUT)/aggregates
AGG_OUT         ?= $(OUT)/aggregates-new
AGG_SEED        ?= 0
AGG_MAX_SIZE    ?= 20
AGG_N0          ?= 150
AGG_REALISATION ?= dem
AGG_ENV         := env $(BLAS_ENV) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} PYTHONPATH=$(CURDIR):$(YADEPY)
AGG_CMD         := $(AGG_ENV) $(PY) yade_scripts/generate_aggregates.py
# a regeneration asks for the kernel family its record names, where this CPU runs it (else the portable one)
AGG_REGEN_CMD    = env $(shell $(HOST_PY) tools/numeric_env.py --record $(AGG_LIBRARY)/summary.csv.json) \
                   OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} PYTHONPATH=$(CURDIR):$(YADEPY) \
                   $(PY) yade_scripts/generate_aggregates.py

aggregates: setup ## regenerate the committed aggregate library and compare (identical?)
	@mkdir -p $(AGG_REGEN)
	$(AGG_REGEN_CMD) --from-record $(AGG_LIBRARY)/summary.csv.json --out $(AGG_REGEN) --jobs $(JOBS) \
	  --compare $(AGG_LIBRARY) $(ARGS)

aggregates-check: ## compare a regenerated library (AGG_REGEN) with AGG_LIBRARY
	$(AGG_CMD) --out $(AGG_REGEN) --compare $(AGG_LIBRARY) --compare-only

aggregates-new: setup ## a new aggregate library (AGG_SEED=, AGG_MAX_SIZE=, ...) -> AGG_OUT
	@mkdir -p $(AGG_OUT)
	$(AGG_CMD) --out $(AGG_OUT) --seed $(AGG_SEED) --max-size $(AGG_MAX_SIZE) --n-particles $(AGG_N0) \
	  --realisation $(AGG_REALISATION) --jobs $(JOBS) $(ARGS)
