# Collision maps (paper sec 2.3): one pair, or every pair of a table.  Resumable: a killed
# run started again with the same options reruns nothing already finished (OUT/.../*.csv.journal;
# a finished map needs no journal: its CSV and its complete .json sidecar are the record).
# The script creates its output folders once its inputs are valid (a bad option leaves nothing).
#
#   make map I=monomer J=rod:3 [GRID_N=20] [REPS=4] [SEED=0] [ARGS="--extra-y0 1.5,2"]
#        -> $(OUT)/map/<pair_id>.csv (+ .json sidecar, .journal)
#   make campaign TABLE=pairs.txt [ARGS=...]
#        pairs.txt: a header line ("i j options"), then one "i j [--opt value ...]" per line
#        -> $(OUT)/campaign/<pair_id>.csv for every pair
#   JOBS=K          worker processes (default: all cores)
#   EXECUTOR=mpi    mpiexec -n $(JOBS) ... -m mpi4py.futures (rank 0 runs the campaign,
#                   JOBS - 1 ranks are workers); EXECUTOR=serial runs in one process.
#   MPIEXEC_FLAGS   default: --allow-run-as-root (as root) --oversubscribe
.PHONY: map campaign

CAMPAIGN_SCRIPT := yade_scripts/collision_map.py
# one BLAS/OpenMP thread per worker: the workers already take every core
CAMPAIGN_ENV    := env $(BLAS_ENV) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} PYTHONPATH=$(CURDIR):$(YADEPY)
MPIEXEC         ?= mpiexec
MPIEXEC_FLAGS   ?= $(if $(filter 0,$(shell id -u)),--allow-run-as-root) --oversubscribe
MPI_NP          ?= $(JOBS)

# the command line of a campaign script $(1) (collision_map.py, adaptive_map.py) under EXECUTOR
campaign_launch = $(CAMPAIGN_ENV) $(if $(filter mpi,$(EXECUTOR)),$(MPIEXEC) $(MPIEXEC_FLAGS) -n $(MPI_NP) $(PY) \
  -m mpi4py.futures $(1) --executor mpi,$(PY) $(1) --executor $(EXECUTOR) --jobs $(JOBS))
CAMPAIGN_CMD = $(call campaign_launch,$(CAMPAIGN_SCRIPT))

CAMPAIGN_OPTS = $(if $(GRID_N),--grid-n $(GRID_N)) $(if $(REPS),--reps $(REPS)) $(if $(SEED),--seed $(SEED)) $(ARGS)

map: setup ## one pair's collision map (I=, J=, GRID_N=, REPS=) -> OUT/map/
	@if [ -z "$(I)" ] || [ -z "$(J)" ]; then \
	  echo "usage: make map I=<aggregate i> J=<aggregate j> [GRID_N=20] [REPS=4] [JOBS=K] [EXECUTOR=local|mpi|serial] [ARGS=...]" >&2; \
	  echo "       aggregates: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file" >&2; exit 2; fi
	$(CAMPAIGN_CMD) --i '$(I)' --j '$(J)' --out-dir $(OUT)/map $(CAMPAIGN_OPTS)

campaign: setup ## a collision map for every pair of a table (TABLE=) -> OUT/campaign/
	@if [ -z "$(TABLE)" ]; then \
	  echo "usage: make campaign TABLE=<pairs table> [JOBS=K] [EXECUTOR=local|mpi|serial] [ARGS=...]" >&2; \
	  echo "       table: a header line 'i j options', then one 'i j [--opt value ...]' per line" >&2; exit 2; fi
	$(CAMPAIGN_CMD) --table '$(TABLE)' --out-dir $(OUT)/campaign $(CAMPAIGN_OPTS)
