"""Simulation: the plants, the one closed loop that samples, holds and steps them, and the engine that runs members.

* :mod:`reglab.simulation.plants`: B simulated plants behind one interface (one MuJoCo ``MjData``, a
  ``mujoco.batch`` of many, python-control LTI plants);
* :mod:`reglab.simulation.loop`: :class:`~reglab.simulation.loop.ClosedLoop`, every run's loop.
"""
