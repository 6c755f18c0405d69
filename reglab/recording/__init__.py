"""Recordings: a run's rerun file (:mod:`reglab.recording.recorder`) and live viewing (:mod:`reglab.recording.live`)."""
