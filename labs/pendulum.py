"""Lab 3: the inverted pendulum under LQ state feedback with a Kalman observer (thesis 3.4).

* :class:`PendulumParameters`: the rod, gravity, the torque limit, the noise,
  the LQ weights, the Kalman observer's process noise and the sample time;
  parameter sets ``thesis`` (the defaults) and ``physical`` (g = 9.81 m/s^2).
* :class:`PendulumPlant`: ``assets/mjcf/pendulum.xml`` with the parameters
  written in, a rod hinged at its lower end under a hinge torque, only its
  angle measured (with noise); its ports, the operating points ``upright`` and
  ``hanging``, and :meth:`~PendulumPlant.analytic_linearization`, the thesis's
  (A, B, C) with g, to check MuJoCo's linearization against.
* :class:`PendulumPhysics`: the angle, velocity, tip position and energy of a state.
* :class:`PendulumTask`: the scenarios ``balance`` (start tilted, balance, step
  the reference) and ``linear-vs-nonlinear`` (the rod released near hanging
  beside its linearization, :mod:`reglab.model.linearity`), their specs and
  metrics, and the default controller, a
  :class:`reglab.controllers.ObserverStateFeedback` designed from MuJoCo's
  linearization at ``upright``.
* :class:`PendulumLab`: the lab ``pendulum``.

The physics, the parameter sets' sources, the design, the scenarios' specs and
where the thesis differs (its Kalman gain among them): docs/labs/pendulum.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np
from reglab.analysis import settling_time, steady_state_error
from reglab.controllers import ObserverStateFeedback
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.linearity import comparison_scenario
from reglab.model.parameters import Parameters, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.ports import InputPort, OutputPort, ReferencePort, StatePort
from reglab.model.scenario import Reference, Scenario
from reglab.model.spec import Bound, Requirement, SettlingBand, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory

__all__ = ["PendulumLab", "PendulumParameters", "PendulumPhysics", "PendulumPlant", "PendulumTask"]


class PendulumPhysics(Physics):
    """Named physical quantities of the pendulum model."""

    def angle(self) -> float:
        """Angle from the upward vertical, rad."""
        return float(self.named.data.qpos["hinge"][0])

    def angular_velocity(self) -> float:
        """rad/s."""
        return float(self.named.data.qvel["hinge"][0])

    def tip_position(self) -> np.ndarray:
        """World position of the rod's tip, m."""
        return self.named.data.site_xpos["tip"].copy()

    def energy(self) -> float:
        """Kinetic plus potential energy (zero potential at the hinge), J.

        Computed here, not read from ``mjData.energy``: MuJoCo fills that only with the model's
        energy flag on, which would cost every step of every run.
        """
        m, d = self.model.ptr, self.data.ptr
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        return float(d.energy.sum())


@dataclass(frozen=True)
class PendulumParameters(Parameters):
    """The pendulum's parameters; the defaults are the set ``thesis`` (docs/labs/pendulum.md)."""

    m: float = quantity(1.0, "kg", "pendulum mass", group="plant", low=1e-6, high=1e4)
    H: float = quantity(2.0, "m", "pendulum length, hinge to tip", group="plant", low=1e-3, high=100.0)
    J: float = quantity(4.0 / 3.0, "kg m^2", "moment of inertia about the hinge", group="plant", low=1e-9, high=1e6)
    g: float = quantity(1.0, "m/s^2", "gravitational acceleration", group="plant", low=0.0, high=100.0)
    torque_limit: float = quantity(20.0, "N m", "actuator range +-torque_limit", group="plant", low=1e-6, high=1e6)
    noise_width: float = quantity(
        0.005, "rad", "measurement noise uniform in [-w/2, w/2]", group="plant", low=0.0, high=1.0
    )
    q_theta: float = quantity(1000.0, "1/rad^2", "LQ weight on theta (Q1[0, 0])", group="controller", low=0.0, high=1e9)
    q_omega: float = quantity(
        1000.0, "s^2/rad^2", "LQ weight on theta' (Q1[1, 1])", group="controller", low=0.0, high=1e9
    )
    q_torque: float = quantity(1.0, "1/(N m)^2", "LQ weight on U (Q2)", group="controller", low=1e-9, high=1e9)
    process_noise: float = quantity(
        0.01,
        "rad^2/s^3",
        "Kalman R1: intensity of a random angular acceleration",
        group="controller",
        low=1e-12,
        high=1e9,
    )
    control_period: float = quantity(0.01, "s", "controller sample time", group="controller", low=1e-4, high=1.0)
    timestep: float = quantity(0.001, "s", "physics time step", group="numerics", low=1e-6, high=0.01)

    def check(self) -> None:
        minimum = self.m * (self.H / 2) ** 2
        if self.J < minimum * (1 - 1e-12):
            raise ReglabError(
                f"J = {self.J:g} kg m^2 is below m (H/2)^2 = {minimum:g} kg m^2 (the parallel-axis theorem); "
                f"use J >= {minimum:g}"
            )


class PendulumPlant(MujocoPlantModel[PendulumParameters]):
    """The rod on its hinge: the MJCF with the parameters written in, its ports and operating points."""

    mjcf = "pendulum.xml"
    physics_class = PendulumPhysics
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {
        "upright": "balanced upright at rest (unstable equilibrium)",
        "hanging": "hanging down at rest (stable equilibrium)",
    }

    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        # A point mass at H/2 (J = m (H/2)^2) has no inertia of its own; MuJoCo needs some.
        j_com = max(p.J - p.m * (p.H / 2) ** 2, 1e-9 * p.J)
        mjcf.option.gravity = [0.0, 0.0, -p.g]
        mjcf.option.timestep = p.timestep
        pole = mjcf.body("pole")
        pole.mass = p.m
        pole.ipos = [0.0, 0.0, p.H / 2]
        # The inertia about the rod's own axis only matters for 3D motion, which the hinge forbids.
        pole.inertia = [j_com, j_com, 1e-3 * j_com]
        rod = mjcf.geom("rod")
        rod.fromto = [0.0, 0.0, 0.0, 0.0, 0.0, p.H]
        rod.size = [0.02 * p.H, 0.0, 0.0]
        mjcf.site("tip").pos = [0.0, 0.0, p.H]
        mjcf.actuator("torque").ctrlrange = [-p.torque_limit, p.torque_limit]

    def make_states(self) -> Sequence[StatePort]:
        return (
            StatePort("theta", "rad", "angle from the upward vertical", -4 * math.pi, 4 * math.pi, joint="hinge"),
            StatePort("theta_dot", "rad/s", "angular velocity", -1e3, 1e3, joint="hinge", quantity="velocity"),
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("torque", "N m", "hinge torque U"),)

    def make_outputs(self) -> Sequence[OutputPort]:
        return (OutputPort("theta", "rad", "measured angle", sensor="theta", noise_width=self.params.noise_width),)

    def make_references(self) -> Sequence[ReferencePort]:
        return (ReferencePort("theta_ref", "rad", "reference angle"),)

    def analytic_linearization(self, at: str = "upright") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The thesis's (A, B, C) at ``at``.

        ``A = [[0, 1], [+-H m g / (2 J), 0]]`` (+ upright, - hanging), ``B = [0, 1/J]^T``, ``C = [1, 0]``.
        """
        p = self.params
        sign = 1.0 if at == "upright" else -1.0
        A = np.array([[0.0, 1.0], [sign * p.H * p.m * p.g / (2 * p.J), 0.0]])
        return A, np.array([[0.0], [1.0 / p.J]]), np.array([[1.0, 0.0]])


class PendulumTask(Task[PendulumParameters]):
    """Balance and step (``balance``), and the linear model against MuJoCo (``linear-vs-nonlinear``)."""

    default_scenario = "balance"
    tuning = Tuning("q_theta", 500.0, 2000.0)
    variations = Variations(
        parameters={"m": 0.1, "H": 0.1, "J": 0.1, "g": 0.1},
        initial_state={"theta": 0.02},
    )

    def make_scenarios(self) -> Mapping[str, Scenario]:
        spec = Spec(
            (
                Requirement("settling_time", 6.0, "<=", "state.theta", SettlingBand(0.02)),
                Requirement("steady_state_error", 4e-3, "<=", "state.theta"),
                Requirement("estimate_error_rms", 0.03, "<=", "estimate.theta_dot"),
                Requirement("peak_torque", 10.0, "<=", "input.torque", Bound()),
            )
        )
        # Two periods of the small-angle swing about hanging (capped: g may be tiny or zero).
        p = self.params
        restoring = p.H * p.m * p.g / (2 * p.J)
        horizon = min(2 * 2 * math.pi / math.sqrt(restoring), 60.0) if restoring > 0 else 10.0
        return {
            "balance": Scenario(
                name="balance",
                description="start tilted 0.1 rad, balance, then step the reference to 0.2 rad at t = 4 s",
                duration=14.0,
                initial_state={"theta": 0.1},
                reference=Reference((0.0,), ((4.0, (0.2,)),)),
                spec=spec,
            ),
            "linear-vs-nonlinear": comparison_scenario(
                self.plant,
                operating_point="hanging",
                direction={"theta": 1.0},
                amplitude=0.2,
                horizon=horizon,
                compared=("theta",),
                amplitudes=(0.01, 0.03, 0.1, 0.2, 0.4, 0.8, 1.6),
                tolerance=0.1,
                unit="rad",
                description="released 0.2 rad from hanging, no torque, beside its linearization; "
                "linearization error against amplitude",
            ),
        }

    def default_controller(self, scenario: Scenario) -> ObserverStateFeedback:
        p, plant = self.params, self.plant
        return ObserverStateFeedback(
            plant.linearize("upright"),
            p.control_period,
            Q1=np.diag([p.q_theta, p.q_omega]),
            Q2=[[p.q_torque]],
            R1=[[p.process_noise]],
            R2=[[max(plant.outputs["theta"].noise_variance, 1e-12)]],
            N=[[0.0], [1.0]],
            input_limits=plant.input_limits,
        )

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        p = self.params
        e = state[0] - reference[0]
        return float(p.q_theta * e * e + p.q_omega * state[1] ** 2 + p.q_torque * inputs[0] ** 2)

    @staticmethod
    def _step(trajectory: Trajectory, scenario: Scenario) -> tuple[float, float, float, bool]:
        """The reference step's time, target and previous value, and whether the run saw 3 s after it."""
        t = trajectory.time
        t_step, (target,) = scenario.reference.steps[0]
        before = t < t_step
        initial = float(trajectory["reference.theta_ref"][before][-1]) if before.any() else 0.0
        # A run cut short (--duration) before the step, or too soon after it, has no such metric.
        return t_step, target, initial, bool(t[-1] >= t_step + 3.0)

    @metric("s", "2 % settling of the true angle after the reference step, from the step")
    def settling_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t_step, target, initial, stepped = self._step(trajectory, scenario)
        if not stepped:
            return math.nan
        return settling_time(
            trajectory.time, trajectory["state.theta"], target, band=0.02, initial=initial, t_step=t_step
        )

    @metric("rad", "|mean(r - theta)| over the last 3 s")
    def steady_state_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        _, target, _, stepped = self._step(trajectory, scenario)
        if not stepped:
            return math.nan
        return abs(steady_state_error(trajectory.time, trajectory["state.theta"], target, window=3.0))

    @metric("rad/s", "RMS of the theta_dot estimate's error after the first second")
    def estimate_error_rms(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t = trajectory.time
        late = t >= 1.0
        if "estimate" not in trajectory.groups or not late.any() or not t[-1] > 1.0:
            return math.nan
        error = trajectory["estimate.theta_dot"][late] - trajectory["state.theta_dot"][late]
        return float(np.sqrt(np.mean(error**2)))

    @metric("N m", "largest |U|")
    def peak_torque(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(np.abs(trajectory["input.torque"])))


class PendulumLab(Lab[PendulumParameters]):
    """Inverted pendulum balanced by a hinge torque; LQ + Kalman observer (thesis Lab 3)."""

    name = "pendulum"
    page = "../docs/labs/pendulum.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "inverted pendulum: LQ state feedback on a Kalman observer (thesis 3.4)"
    parameter_type = PendulumParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"thesis": {}, "physical": {"g": 9.81}}
    default_parameter_set = "thesis"
    plant_type = PendulumPlant
    task_type = PendulumTask
    plant: PendulumPlant
    task: PendulumTask
