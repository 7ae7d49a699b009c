"""Studies: the domain of each campaign the project runs (pure at import; workers import yade).

* ``collision_map``: the paper's section 2.3 grid of encounters of one aggregate pair: tasks,
  CSV columns and outcomes (imported by ``postproc``), metadata, the worker's task function,
  tables of pairs, running on the generic ``engines.campaign`` machinery.
* ``aggregate_library``: a library of aggregates grown by Monte Carlo shear aggregation
  (sec 2.2): its files, summary, events and sidecar.
* ``rotation``: one aggregate tumbling in shear (Figs 7-8): the library's picks, the scales,
  the start orientation, resumable rigid and flexible runs.
"""
