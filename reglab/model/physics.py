"""dm_control ``Physics`` for the labs' models: named access outside the hot loop.

Each lab module may define a ``Physics`` subclass naming its physical
quantities (as dm_control's suite does); the stepping loop itself uses the raw
``mujoco`` model and data underneath (``physics.model.ptr``, ``physics.data.ptr``).
"""

from __future__ import annotations

import logging
import os

# reglab never renders through dm_control (pictures go to rerun).  Without a
# display, dm_control's automatic backend search warns through GLFW at import;
# choose "no renderer" unless the user picked a backend.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "disable"

import mujoco
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco.wrapper import core as dm_core

__all__ = ["Physics", "make_physics"]


class _QuietInstability(logging.Filter):
    """Drops MuJoCo's "Nan, Inf or huge value ... The simulation is unstable" lines that dm_control logs.

    dm_control routes every MuJoCo warning to absl's logger; reglab reads the same warnings from
    ``data.warning`` and stops the run with one line that says what diverged and when, so the raw lines
    would only stand in front of it.
    """

    def filter(self, record: logging.LogRecord) -> bool:
        return "simulation is unstable" not in record.getMessage()


logging.getLogger("absl").addFilter(_QuietInstability())


class Physics(dm_mujoco.Physics):
    """Base class of the labs' Physics classes."""


def make_physics(model: mujoco.MjModel, physics_class: type[Physics] | None = None) -> Physics:
    """Wrap a compiled ``mujoco.MjModel`` (shared, not copied) in a dm_control Physics."""
    cls = physics_class or Physics
    return cls.from_model(dm_core.MjModel(model))
