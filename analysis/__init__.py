"""reglab's design and analysis tools: linearization, Riccati equations, LQ and Kalman design, step metrics.

Plain functions on python-control ``StateSpace`` objects and MuJoCo models::

    from reglab.analysis import linearize, lq, kalman
    plant = linearize(model, point, sensors=["theta"])
    design = lq(plant, Q1=[1000, 1000], Q2=1)
"""

if __name__ != "reglab.analysis":
    # An editable install puts the checkout on sys.path (for editors); the folder is not a package of its own.
    raise ImportError(f"this folder is the package reglab.analysis: `import reglab.analysis`, not `import {__name__}`")

from reglab.analysis.bode import bode_figure
from reglab.analysis.constraints import soft_constraint_modes
from reglab.analysis.design import (
    KalmanDesign,
    LQDesign,
    dare_residual,
    discrete_lq,
    kalman,
    lq,
    sampled_cost,
    sampled_kalman,
    sampled_lq,
    sampled_noise,
    static_prefilter,
    zoh,
)
from reglab.analysis.linearize import OperatingPoint, continuous_dynamics, linearize, linearize_discrete, sensor_indices
from reglab.analysis.metrics import (
    StepInfo,
    dc_gain,
    lti_step_info,
    overshoot,
    rise_time,
    settling_time,
    steady_state_error,
    step_info,
)
from reglab.analysis.realization import observable_canonical_form
from reglab.analysis.report import LinearReport, linear_report
from reglab.analysis.riccati import RiccatiError, care_residual, is_detectable, is_stabilizable, solve_are
from reglab.analysis.structure import invariant_zeros, minimal_realization

from reglab.errors import ReglabError

__all__ = [
    "KalmanDesign",
    "LQDesign",
    "LinearReport",
    "OperatingPoint",
    "ReglabError",
    "RiccatiError",
    "StepInfo",
    "bode_figure",
    "care_residual",
    "continuous_dynamics",
    "dare_residual",
    "dc_gain",
    "discrete_lq",
    "invariant_zeros",
    "is_detectable",
    "is_stabilizable",
    "kalman",
    "linear_report",
    "linearize",
    "linearize_discrete",
    "lq",
    "lti_step_info",
    "minimal_realization",
    "observable_canonical_form",
    "overshoot",
    "rise_time",
    "sampled_cost",
    "sampled_kalman",
    "sampled_lq",
    "sampled_noise",
    "sensor_indices",
    "settling_time",
    "soft_constraint_modes",
    "solve_are",
    "static_prefilter",
    "steady_state_error",
    "step_info",
    "zoh",
]
