"""The teaching tools: grading a controller under variations (:mod:`reglab.teaching.check`), a class's
submissions (:mod:`reglab.teaching.grade`), two controllers side by side (:mod:`reglab.teaching.compare`) and
the lab pages' generated tables (:mod:`reglab.teaching.pages`)."""
