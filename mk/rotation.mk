# Rotation in shear (the paper's Figs 7-8) and the paper's Fig 2 set-up picture.
#
#   make rotation [ROT_LIB=data/aggregates] [ROT_OUT=$(OUT)/rotation] [ROT_SCALE=quick|full] [ROT_JOBS=2] [ARGS=...]
#        the library's rod-like 12-sphere (S.A. nearest 3.3) and round 6-sphere (S.A. nearest 1.5)
#        aggregates (ARGS="--rod FILE --round FILE" to choose), rigid and flexible, in simple shear:
#        ROT_OUT/fig7a_omega_x_rod-like.png, fig7b_n1_z_rod-like.png, fig7c_rod-like.png (Fig 8: the round one),
#        rotation_summary.json/.csv (per-orbit descriptors; again from the tables: python3 -m postproc.rotation ROT_OUT),
#        tables/<label>_<mode>.csv (+ .json sidecars); quick: 3 rigid orbits, 1.1 flexible (2-3 half orbits; minutes);
#        full: 3 orbits each (about 12 min flexible per aggregate on one core); resumable (ROT_OUT/rotation_runs.csv.journal)
#   make setup-figure I=<aggregate i> J=<aggregate j> [X0=0.25] [Y0=0.5] [SETUP_OUT=$(OUT)/figures/setup_<i>__<j>.png] [ARGS=...]
#        the paper's Fig 2: both aggregates at their start, the shear flow, the capture disc and
#        the (x0, y0) grid square (postproc/setup_figure.py; PNG + JSON sidecar)
.PHONY: rotation setup-figure

ROT_LIB   ?= data/aggregates
ROT_OUT   ?= $(OUT)/rotation
ROT_SCALE ?= quick
ROT_JOBS  ?= 2
X0        ?= 0.25
Y0        ?= 0.5

rotation: setup ## rigid and flexible aggregates rotating in shear (Figs 7-8) -> ROT_OUT
	$(RUN) yade_scripts/rotation.py --library $(ROT_LIB) --out $(ROT_OUT) --scale $(ROT_SCALE) --jobs $(ROT_JOBS) $(ARGS)

setup-figure: setup ## the encounter set-up picture of a pair (Fig 2; I=, J=)
	@if [ -z "$(I)" ] || [ -z "$(J)" ]; then \
	  echo "usage: make setup-figure I=<aggregate i> J=<aggregate j> [X0=0.25] [Y0=0.5] [SETUP_OUT=file.png] [ARGS=...]" >&2; \
	  echo "       aggregates: monomer, doublet, rod:N, tetrahedron, or an aggregate CSV file" >&2; exit 2; fi
	$(RUN) -m postproc.setup_figure --i '$(I)' --j '$(J)' --x0 $(X0) --y0 $(Y0) $(if $(SETUP_OUT),--out '$(SETUP_OUT)',--out-dir $(OUT)/figures) $(ARGS)
