"""Pictures: a run's plot (:mod:`reglab.plots.time_series`), a sweep's (:mod:`reglab.plots.sweep_map`) and the thesis's
figures from reglab's runs (:mod:`reglab.plots.thesis_figures`)."""
