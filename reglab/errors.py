"""reglab's public errors.

Every package (``reglab``, ``reglab.labs``, ``reglab.controllers``, ``reglab.analysis``) raises
:class:`ReglabError` or a subclass for anything a user can fix; the command line turns it into a
one-line message and exit status 2.  Anything else escaping is a bug in reglab.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from reglab.simulation.trajectory import Trajectory

__all__ = ["ControllerError", "DivergenceError", "ReglabError", "RiccatiError", "code_location"]


class ReglabError(ValueError):
    """Bad input: the message names what is wrong and what is accepted.

    ``original`` is the exception behind it, when there is one (a controller's own error), for
    ``reglab run --traceback``.
    """

    original: BaseException | None = None

    def caused_by(self, exc: BaseException) -> ReglabError:
        """This error, remembering ``exc`` as its original."""
        self.original = exc
        return self


def code_location(exc: BaseException, owner: type | None = None) -> str:
    """`` (file.py line N)``: where ``exc`` was raised, in the file that defines ``owner`` when the trace passes it.

    A student's controller calling numpy that fails deep inside it is reported at the student's line,
    not numpy's.
    """
    import inspect
    from pathlib import Path

    frames = []
    tb = exc.__traceback__
    while tb is not None:
        frames.append(tb)
        tb = tb.tb_next
    if not frames:
        return ""
    chosen = frames[-1]
    source = None
    if owner is not None:
        try:
            source = inspect.getsourcefile(owner)
        except (TypeError, OSError):
            source = None
    if source is not None:
        own = [f for f in frames if Path(f.tb_frame.f_code.co_filename).resolve() == Path(source).resolve()]
        if own:
            chosen = own[-1]
    return f" ({Path(chosen.tb_frame.f_code.co_filename).name} line {chosen.tb_lineno})"


class RiccatiError(ReglabError):
    """The Riccati equation has no stabilizing solution, or its data are malformed."""


class DivergenceError(ReglabError):
    """The closed loop blew up; ``trajectory`` holds every row before it, ``time`` (s) and ``signal`` say where."""

    def __init__(self, message: str, trajectory: Trajectory, time: float, signal: str):
        super().__init__(message)
        self.trajectory, self.time, self.signal = trajectory, time, signal


class ControllerError(ReglabError):
    """The controller misbehaved during a run (wrong shape, NaN, an exception); rows before it are kept."""

    def __init__(self, message: str, trajectory: Trajectory | None = None, time: float | None = None):
        super().__init__(message)
        self.trajectory, self.time = trajectory, time
