"""The presentation: how a lab's runs look: the recording's panels and lines, what it logs, the page's picture.

A lab's presentation (a subclass of :class:`Presentation`, or the default one) lays out a recording
(:mod:`reglab.recording.recorder`) and a plot (:mod:`reglab.plots.time_series`): the time-series panels, the lines
it draws besides the spec's guides (an actuator's limit, a switching level), what it logs besides the
trajectory (targets, paths, frequency responses) and how the lab page's picture looks at the model.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Scenario
    from reglab.model.spec import Line
    from reglab.simulation.trajectory import Trajectory

__all__ = ["Presentation"]


class Presentation:
    """Base of a lab's presentation (see the module docstring); ``lab`` is the lab it presents."""

    #: How the lab page's picture looks at the model: azimuth and elevation in degrees, and a factor on
    #: MuJoCo's default camera distance.
    picture_view: ClassVar[tuple[float, float, float]] = (90.0, -15.0, 1.0)

    def __init__(self, lab: Lab[Any]):
        self.lab, self.params, self.plant, self.task = lab, lab.params, lab.plant, lab.task

    def lines(self, scenario: Scenario) -> Sequence[Line]:
        """Lines the recording draws besides the spec's guides (an actuator's limit, a switching level)."""
        return ()

    def panels(self) -> list[tuple[str, list[str]]]:
        """Time-series panels for the recording's blueprint: ``(title, [column, ...])``.

        By default one panel per state with its estimate and the output and reference of the same
        name, one panel per input; the recorder adds one for the controller's signals.
        """
        plant = self.plant
        panels = []
        for s in plant.states:
            cols = [f"state.{s.name}", f"estimate.{s.name}"]
            cols += [f"output.{o.name}" for o in plant.outputs if o.name == s.name]
            cols += [f"reference.{r.name}" for r in plant.references if r.name in (s.name, f"{s.name}_ref")]
            panels.append((f"{s.name} [{s.unit}]" if s.unit else s.name, cols))
        for u in plant.inputs:
            panels.append((f"{u.name} [{u.unit}]" if u.unit else u.name, [f"input.{u.name}"]))
        return panels

    def record_block(self, rec: Any, trajectory: Trajectory, start: int, stop: int) -> None:
        """Log lab-specific entities for rows ``start:stop`` to the rerun stream ``rec`` (column-wise)."""

    def record_final(self, rec: Any, trajectory: Trajectory, scenario: Scenario) -> None:
        """Log lab-specific entities once at the end of a recorded run (targets, paths, frequency responses)."""

    def extra_views(self) -> list[Any]:
        """Additional rerun blueprint views for what :meth:`record_final` logs (rerun.blueprint views)."""
        return []
