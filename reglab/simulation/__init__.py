"""Simulation: the plants, the one closed loop that samples, holds and steps them, and the runs made on it.

* :mod:`reglab.simulation.plants`: B simulated plants behind one interface (one MuJoCo ``MjData``, a
  ``mujoco.batch`` of many, python-control LTI plants);
* :mod:`reglab.simulation.loop`: :class:`~reglab.simulation.loop.ClosedLoop`, every run's loop;
* :mod:`reglab.simulation.connection`: a controller made and checked against a lab's ports, once;
* :mod:`reglab.simulation.run`: one run (:func:`reglab.run`) and its set-up;
* :mod:`reglab.simulation.engine`: many members in lock-step, the engine of checks and sweeps;
* :mod:`reglab.simulation.trajectory`: a run's record; :mod:`reglab.simulation.env`: a lab as a dm_env
  environment.
"""
