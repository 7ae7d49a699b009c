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
.PHONY: adaptive-map alpha-table

ADAPTIVE_SCRIPT := yade_scripts/adaptive_map.py
ALPHA_TABLE     ?= $(OUT)/paper/alpha_table.csv

adaptive-map: setup
	@if [ -z "$(I)" ] || [ -z "$(J)" ]; then \
	  echo "usage: make adaptive-map I=<aggregate i> J=<aggregate j> [JOBS=K] [EXECUTOR=local|mpi|serial] [ARGS=...]" >&2; \
	  echo "       aggregates: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file" >&2; exit 2; fi
	$(subst $(CAMPAIGN_SCRIPT),$(ADAPTIVE_SCRIPT),$(CAMPAIGN_CMD)) --i '$(I)' --j '$(J)' --out-dir $(OUT)/adaptive $(ARGS)

alpha-table: setup
	$(RUN) -m postproc.alpha_table $(CSV) --out $(ALPHA_TABLE)
