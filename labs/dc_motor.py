"""Lab 1: DC motor speed control with a PID controller (thesis 3.2).

* :class:`DCMotorParameters`: the motor, the supply, the noise, the load and the
  PID's settings; the defaults are the only parameter set, ``ctms``.
* :class:`DCMotorPlant`: ``assets/mjcf/dc_motor.xml`` with the parameters
  written in, a flywheel on a damped hinge turned by an armature circuit
  (reglab's C plugin ``reglab.dcmotor``, or with ``motor = native`` MuJoCo's
  ``<dcmotor>``, both made by :func:`reglab.model.plugins.make_dc_motor`); its
  ports, the operating point ``rest`` and the coefficients of ``w / V``.
* :class:`DCMotorPhysics`: the speed, current and torque of a state.
* :class:`DCMotorTask`: the scenario ``step`` (a speed reference step, then a
  load torque on the flywheel), its spec and metrics on the true speed, and
  the default controller, a :class:`reglab.controllers.PID` clamped to the supply.
* :class:`DCMotorPresentation`: the supply's limits beside the voltage.
* :class:`DCMotorLab`: the lab ``dc_motor``.

The physics, the parameter set's source, the PID's design, the scenario's spec
and where the thesis differs: docs/labs/dc_motor.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from reglab.analysis import overshoot, settling_time, steady_state_error
from reglab.controllers import PID
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.model.lab import Lab
from reglab.model.parameters import Parameters, choice, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.plugins import make_dc_motor
from reglab.model.ports import InputPort, OutputPort, ReferencePort, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Disturbance, Reference, Scenario
from reglab.model.spec import Line, OvershootLimit, Requirement, SettlingBand, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory

__all__ = ["DCMotorLab", "DCMotorParameters", "DCMotorPhysics", "DCMotorPlant", "DCMotorTask"]

STEP_TIME, LOAD_TIME = 0.5, 4.0
TARGET = 1.0  # rad/s: the reference step


class DCMotorPhysics(Physics):
    """Named physical quantities of the DC motor model."""

    def speed(self) -> float:
        """Flywheel angular velocity, rad/s."""
        return float(self.named.data.qvel["hinge"][0])

    def current(self) -> float:
        """Armature current, A (the actuator's act state)."""
        return float(self.data.act[0])

    def torque(self) -> float:
        """Motor torque K i on the shaft, N m."""
        return float(self.named.data.actuator_force["motor"][0])


@dataclass(frozen=True)
class DCMotorParameters(Parameters):
    """The motor's parameters; the defaults are CTMS's (docs/labs/dc_motor.md says where they come from)."""

    J: float = quantity(0.01, "kg m^2", "flywheel inertia", group="plant", low=1e-9, high=1e6)
    b: float = quantity(0.1, "N m s", "viscous friction", group="plant", low=0.0, high=1e6)
    K: float = quantity(
        0.01, "N m/A", "motor constant (= back-EMF constant, V s/rad)", group="plant", low=0.0, high=1e3
    )
    R: float = quantity(1.0, "ohm", "armature resistance", group="plant", low=1e-6, high=1e6)
    L: float = quantity(0.5, "H", "armature inductance", group="plant", low=1e-6, high=1e3)
    supply_voltage: float = quantity(
        24.0, "V", "the voltage range is +-supply_voltage", group="plant", low=1e-3, high=1e5
    )
    motor: Literal["plugin", "native"] = choice(
        "plugin",
        ("plugin", "native"),
        "armature circuit: reglab's C plugin or MuJoCo's native <dcmotor>",
        group="plant",
    )
    noise_width: float = quantity(
        0.002, "rad/s", "speed measurement noise uniform in [-w/2, w/2]", group="plant", low=0.0, high=10.0
    )
    load_torque: float = quantity(0.05, "N m", "load torque applied at t = 4 s", group="scenario", low=-1e3, high=1e3)
    kp: float = quantity(16.0, "V s/rad", "PID proportional gain", group="controller", low=0.0, high=1e6)
    ki: float = quantity(32.0, "V/rad", "PID integral gain", group="controller", low=0.0, high=1e6)
    kd: float = quantity(0.0, "V s^2/rad", "PID derivative gain", group="controller", low=0.0, high=1e6)
    tf: float = quantity(0.02, "s", "PID derivative filter time constant", group="controller", low=0.0, high=10.0)
    setpoint_weight: float = quantity(
        1.0, "", "PID proportional setpoint weight b", group="controller", low=0.0, high=1.0
    )
    control_period: float = quantity(0.01, "s", "PID sample time", group="controller", low=1e-4, high=1.0)
    timestep: float = quantity(0.001, "s", "physics time step", group="numerics", low=1e-6, high=0.01)


class DCMotorPlant(MujocoPlantModel[DCMotorParameters]):
    """The motor and flywheel: the MJCF with the circuit (reglab's plugin or MuJoCo's native motor)."""

    mjcf = "dc_motor.xml"
    physics_class = DCMotorPhysics
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {"rest": "at rest, no current, no voltage"}

    @property
    def plugins(self) -> bool:
        """Whether the model needs reglab's C plugins (``motor = plugin``)."""
        return self.params.motor == "plugin"

    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        mjcf.option.timestep = p.timestep
        mjcf.body("flywheel").inertia = [0.6 * p.J, 0.6 * p.J, p.J]
        mjcf.joint("hinge").damping = [p.b, 0.0, 0.0]  # linear viscous friction -b w
        mjcf.actuator("motor").ctrlrange = [-p.supply_voltage, p.supply_voltage]
        make_dc_motor(mjcf.spec, "motor", resistance=p.R, inductance=p.L, motorconst=p.K, kind=p.motor)

    def make_states(self) -> Sequence[StatePort]:
        return (
            StatePort("theta", "rad", "flywheel angle", -1e9, 1e9, joint="hinge"),
            StatePort("omega", "rad/s", "flywheel speed", -1e5, 1e5, joint="hinge", quantity="velocity"),
            StatePort("current", "A", "armature current", -1e6, 1e6, actuator="motor"),
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("voltage", "V", "terminal voltage", actuator="motor"),)

    def make_outputs(self) -> Sequence[OutputPort]:
        return (OutputPort("omega", "rad/s", "measured speed", sensor="omega", noise_width=self.params.noise_width),)

    def make_references(self) -> Sequence[ReferencePort]:
        return (ReferencePort("omega_ref", "rad/s", "speed reference"),)

    def transfer_function_coefficients(self) -> tuple[list[float], list[float]]:
        """Numerator and denominator of ``w / V = K / (J L s^2 + (J R + b L) s + b R + K^2)``."""
        p = self.params
        return [p.K], [p.J * p.L, p.J * p.R + p.b * p.L, p.b * p.R + p.K**2]


class DCMotorTask(Task[DCMotorParameters]):
    """A speed step, then a load torque (``step``), under CTMS's specification."""

    default_scenario = "step"
    tuning = Tuning("kp", 12.0, 20.0)
    variations = Variations(parameters={"J": 0.1, "b": 0.1, "K": 0.1, "R": 0.1, "L": 0.1})

    def make_scenarios(self) -> Mapping[str, Scenario]:
        spec = Spec(
            (
                Requirement("settling_time", 2.0, "<=", "state.omega", SettlingBand(0.02, until=LOAD_TIME)),
                Requirement("overshoot", 5.0, "<=", "state.omega", OvershootLimit(until=LOAD_TIME)),
                Requirement("steady_state_error", 1.0, "<=", "state.omega"),
                Requirement("load_steady_state_error", 1.0, "<=", "state.omega"),
            )
        )
        return {
            "step": Scenario(
                name="step",
                description="1 rad/s speed step at t = 0.5 s, then a load torque step at t = 4 s",
                duration=7.0,
                reference=Reference((0.0,), ((STEP_TIME, (1.0,)),)),
                spec=spec,
                disturbances=(Disturbance("load", "hinge", -self.params.load_torque, LOAD_TIME),),
            ),
        }

    def default_controller(self, scenario: Scenario) -> PID:
        p = self.params
        return PID(
            p.kp,
            p.ki,
            p.kd,
            sample_time=p.control_period,
            tf=p.tf,
            b=p.setpoint_weight,
            u_min=-p.supply_voltage,
            u_max=p.supply_voltage,
        )

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        e = state[1] - reference[0]
        return float(e * e + 1e-4 * inputs[0] ** 2)

    # The step response is judged before the load, the load's rejection after it; a run cut short before
    # the load measures none of them.
    @staticmethod
    def _before_load(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray] | None:
        """Time and true speed before the load step; None for a run that ends before it."""
        t, w = trajectory.time, trajectory["state.omega"]
        if t[-1] < LOAD_TIME:
            return None
        before_load = t < LOAD_TIME
        return t[before_load], w[before_load]

    @metric("s", "2 % settling of the true speed after the reference step, from the step")
    def settling_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        step = self._before_load(trajectory)
        return math.nan if step is None else settling_time(*step, TARGET, initial=0.0, t_step=STEP_TIME)

    @metric("%", "overshoot of the reference step, in % of the step")
    def overshoot(self, trajectory: Trajectory, scenario: Scenario) -> float:
        step = self._before_load(trajectory)
        return math.nan if step is None else overshoot(*step, TARGET, initial=0.0, t_step=STEP_TIME)

    @metric("%", "|mean(r - w)| over [3, 4] s, before the load, in % of the step")
    def steady_state_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t, w = trajectory.time, trajectory["state.omega"]
        if t[-1] < LOAD_TIME:
            return math.nan
        return 100 * abs(steady_state_error(t, w, TARGET, window=1.0, end=LOAD_TIME)) / TARGET

    @metric("%", "|mean(r - w)| over the last second, load on, in % of the step")
    def load_steady_state_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t, w = trajectory.time, trajectory["state.omega"]
        if t[-1] < LOAD_TIME + 1.0:
            return math.nan
        return 100 * abs(steady_state_error(t, w, TARGET, window=1.0)) / TARGET

    @metric("rad/s", "largest drop of the speed below the reference after the load step")
    def load_dip(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t, w = trajectory.time, trajectory["state.omega"]
        if t[-1] < LOAD_TIME:
            return math.nan
        return float(TARGET - w[t >= LOAD_TIME].min())

    @metric("V", "largest |V|")
    def peak_voltage(self, trajectory: Trajectory, scenario: Scenario) -> float:
        if trajectory.time[-1] < LOAD_TIME:
            return math.nan
        return float(np.abs(trajectory["input.voltage"]).max())


class DCMotorPresentation(Presentation):
    """The supply's limits beside the voltage; the picture from above."""

    picture_view = (90.0, -35.0, 1.0)

    def lines(self, scenario: Scenario) -> Sequence[Line]:
        supply = self.params.supply_voltage
        return (Line("supply_upper", "input.voltage", supply), Line("supply_lower", "input.voltage", -supply))


class DCMotorLab(Lab[DCMotorParameters]):
    """A DC motor and flywheel under PID speed control (thesis Lab 1)."""

    name = "dc_motor"
    page = "../docs/labs/dc_motor.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "DC motor speed control with PID (thesis 3.2)"
    parameter_type = DCMotorParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"ctms": {}}
    default_parameter_set = "ctms"
    plant_type = DCMotorPlant
    task_type = DCMotorTask
    plant: DCMotorPlant
    task: DCMotorTask
    presentation_type = DCMotorPresentation
