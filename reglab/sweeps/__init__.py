"""Sweeps: many runs of one lab over parameters and seeds (:mod:`reglab.sweeps.study`), in this process, in
worker processes, or as Ray tasks (:mod:`reglab.sweeps.ray_executor`)."""
