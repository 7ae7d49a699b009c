"""Studies: the domain of each campaign the project runs (pure at import; workers import yade).

* ``map_format``: the CSV format of a collision map (columns, outcomes, grid nodes, aggregate
  digest), the one module ``postproc`` reads it from.
* ``collision_map``: a map is a pair set-up (``PairSetup``: aggregates, start, stop criteria,
  configuration, validated once) x a design; the section 2.3 grid (``GridDesign``), the worker's
  task function, tables of pairs; each map an ``engines.campaign.Study``.
* ``adaptive_map``: the adaptive design (``AdaptiveDesign``) of a pair, driven by ``estimator``
  (the adaptive stratified sampler of alpha, eq 11).
* ``paper_plan``: the paper's campaigns chosen from a library (pairs, design per pair).
* ``aggregate_library``: a library of aggregates grown by Monte Carlo shear aggregation
  (sec 2.2): its files, summary, events and sidecar.
* ``rotation``: one aggregate tumbling in shear (Figs 7-8): the library's picks, the scales,
  the start orientation, resumable rigid and flexible runs.
"""
