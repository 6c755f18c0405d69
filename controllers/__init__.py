"""Controllers for reglab's labs, and the protocol a student's own controller follows.

>>> from controllers import ObserverStateFeedback, Controller
"""

from controllers.base import Controller, ControllerBase, as_jsonable
from controllers.pid import PID
from controllers.state_feedback import ObserverStateFeedback
from controllers.swingup import EnergySwingUp, LinearStateFeedback, SwingUpSupervisor
from controllers.task_space import JacobianTaskSpacePID, ThesisTaskSpacePID

__all__ = [
    "PID",
    "Controller",
    "ControllerBase",
    "EnergySwingUp",
    "JacobianTaskSpacePID",
    "LinearStateFeedback",
    "ObserverStateFeedback",
    "SwingUpSupervisor",
    "ThesisTaskSpacePID",
    "as_jsonable",
]
