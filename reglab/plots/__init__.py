"""Pictures: a run's plot (:mod:`reglab.plots.run`), a sweep's (:mod:`reglab.plots.sweep`) and the thesis's
figures from reglab's runs (:mod:`reglab.plots.figures`)."""
