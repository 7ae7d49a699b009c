# Colloidal aggregates in shear flow: Stokesian Dynamics + YADE (Frungieri & Vanni).
# All Python runs on Debian's interpreter with Debian's numpy/scipy/yade.
PY      := /usr/bin/python3
YADEPY  := /usr/lib/x86_64-linux-gnu/yade-double/py
# one BLAS thread by default: the systems of a scene are small and OpenBLAS threads spin on a busy
# machine (a 2-sphere solve takes 3.3 ms with 2 threads under load, 0.9 ms with 1); bench-hydro sets 2 itself
# OpenBLAS picks its kernels from the CPU model; on a VM whose CPUID names no model (this project's
# 2-core machine: "Intel(R) Xeon(R) Processor") it falls back to its Prescott (SSE3) kernels: a dense
# LU of 440 unknowns 4.6 ms instead of 2.6 ms, and other round-off than the AVX-512 (SkylakeX) kernels
# the committed aggregate library was made with.  Where the CPU has AVX-512 F/BW/DQ/VL and
# OPENBLAS_CORETYPE is unset, the make targets ask for SkylakeX (engines/blas.py reports the kernels).
AVX512  := $(shell grep -qw avx512bw /proc/cpuinfo 2>/dev/null && grep -qw avx512vl /proc/cpuinfo && grep -qw avx512dq /proc/cpuinfo && grep -qw avx512f /proc/cpuinfo && echo yes)
BLAS_ENV := $(if $(AVX512),OPENBLAS_CORETYPE=$${OPENBLAS_CORETYPE:-SkylakeX})
RUN     := env $(BLAS_ENV) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=$${OPENBLAS_NUM_THREADS:-1} PYTHONPATH=$(CURDIR):$(YADEPY) $(PY)
JOBS    ?= $(shell nproc)
EXECUTOR ?= local
OUT     ?= out

.PHONY: help setup test check-long bench bench-hydro bench-encounter bench-grid-coverage bad-inputs-doc clean

# bare make lists the targets (it installs and runs nothing)
.DEFAULT_GOAL := help

help: ## this list: every target with one line (tools/make_help.py)
	@$(PY) tools/make_help.py $(MAKEFILE_LIST)

setup: ## install the Debian packages the project needs (idempotent; root for apt-get)
	@bash tools/setup.sh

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
