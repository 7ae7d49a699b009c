# Colloidal aggregates in shear flow: Stokesian Dynamics + YADE (Frungieri & Vanni).
# All Python runs on Debian's interpreter with Debian's numpy/scipy/yade.
PY      := /usr/bin/python3
YADEPY  := /usr/lib/x86_64-linux-gnu/yade-double/py
# one BLAS thread by default: the systems of a scene are small and OpenBLAS threads spin on a busy
# machine (a 2-sphere solve takes 3.3 ms with 2 threads under load, 0.9 ms with 1); bench-hydro sets 2 itself
# Floating-point kernels: OpenBLAS picks its kernels from the CPU and numpy dispatches some ufuncs to
# AVX-512 code, so round-off differs from machine to machine (and an aggregate library's history with
# it).  Every target asks for one portable family that any x86-64 CPU with AVX2 + FMA runs, Intel or
# AMD: OpenBLAS Haswell, numpy without AVX-512 (tools/numeric_env.py prints the variables; a variable
# you set yourself wins; engines/blas.py, docs/reproducibility.md).  make aggregates asks for the
# family the library records instead, where this CPU can run it.
# (asked of the system's python3, not of PY: it runs at parse time and needs only the standard library)
HOST_PY  := $(firstword $(wildcard /usr/bin/python3) python3)
BLAS_ENV := $(shell $(HOST_PY) tools/numeric_env.py 2>/dev/null)
RUN     := env $(BLAS_ENV) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} PYTHONPATH=$(CURDIR):$(YADEPY) $(PY)
JOBS    ?= $(shell nproc)
EXECUTOR ?= local
OUT     ?= out

.PHONY: help setup test check-long bench bench-hydro bench-encounter bench-alpha bench-grid-coverage bad-inputs-doc clean

# bare make lists the targets (it installs and runs nothing)
.DEFAULT_GOAL := help

help: ## this list: every target with one line (tools/make_help.py)
	@$(PY) tools/make_help.py $(MAKEFILE_LIST)

setup: ## install the Debian packages the project needs (idempotent; root for apt-get), build the kernel caches
	@bash tools/setup.sh
	@$(RUN) tools/build_kernel_caches.py

test: setup ## the test suite (pytest; a few minutes)
	$(RUN) -m pytest -q

# the hard physics cases at full length (tests marked long: ~7 min on this 2-core machine)
check-long: setup ## the hard physics cases at full length (tests marked long)
	$(RUN) -m pytest -q -m long

bench: bench-hydro bench-encounter ## both benchmarks

bench-hydro: setup ## hydrodynamics benchmark -> OUT/bench/hydro.csv
	@mkdir -p $(OUT)/bench
	env $(BLAS_ENV) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-2} PYTHONPATH=$(CURDIR):$(YADEPY) $(PY) bench/bench_hydro.py --out $(OUT)/bench/hydro.csv

bench-encounter: setup ## encounter benchmark (BENCH_ARGS=) -> OUT/bench/encounter.csv
	@mkdir -p $(OUT)/bench
	$(RUN) bench/bench_encounter.py --out $(OUT)/bench/encounter.csv $(BENCH_ARGS)

bench-alpha: setup ## grid, adaptive and qmc designs against each other (BENCH_ARGS=) -> OUT/bench/alpha.csv
	@mkdir -p $(OUT)/bench
	$(RUN) bench/bench_alpha.py --out $(OUT)/bench/alpha.csv $(BENCH_ARGS)

# GRIDCOV_ARGS: e.g. --replicates out/replicates --run 20 --reference results/paper_full/full/campaign/agg_n002_id000208__monomer.csv
bench-grid-coverage: setup ## coverage of the grid interval: synthetic maps, 200 seeds (GRIDCOV_ARGS=) -> OUT/bench/grid_coverage.csv
	@mkdir -p $(OUT)/bench
	$(RUN) bench/bench_grid_coverage.py --out $(OUT)/bench/grid_coverage.csv $(GRIDCOV_ARGS)

# docs/bad_inputs.md: every BAD_INPUTS case of tests/*.py and the message it gives (tests check it is current)
bad-inputs-doc: setup ## regenerate docs/bad_inputs.md from the tests' BAD_INPUTS cases
	$(RUN) tools/make_bad_inputs_doc.py

clean: ## remove OUT and .pytest_cache
	rm -rf $(OUT) .pytest_cache

# campaign targets (demo, map, campaign, figures, aggregates, ...) live in mk/*.mk
include $(sort $(wildcard mk/*.mk))
