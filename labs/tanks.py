"""Lab 4: the four-tank process under LQ state feedback on a Kalman observer (thesis 3.5).

Two pumps feed four coupled tanks (``assets/mjcf/tanks.xml``); the nonlinear
equations (3.11) are reglab's C plugin ``reglab.fourtank``, whose four levels
are the act states of the two pump actuators.  Only x1, x2 are measured.

* :class:`TanksParameters`: the tanks, pumps, valves, noise, design weights
  and scenario settings; :class:`TanksLab` names the parameter sets
  ``thesis``, ``johansson-minimum-phase`` and ``johansson-non-minimum-phase``.
* :func:`tank_dynamics`: (3.11) in Python, the reference the plugin is tested
  against; :func:`levels_for_pumps` and :func:`pumps_for_levels`: the
  operating point for given pump voltages or given lower levels.
* :class:`TanksPlant`: the MuJoCo model at its operating point ``x0`` (pumps
  at ``u0``), its ports and the analytic linearization there;
  :class:`TanksPhysics` names the levels and the pump flows.
* :class:`TanksTask`: the scenarios ``operating-point``, ``far``, ``integral``
  (a :class:`TanksScenario` with integral action) and ``linear-vs-nonlinear``,
  their metrics and spec; the default controller, an
  :class:`reglab.controllers.ObserverStateFeedback` (LQ on a Kalman observer,
  designed at x0); the thesis's Kalman gain as the thesis computed it; the
  observer's frequency response.
* :class:`TanksPresentation`: the panels, and in the recording the water in
  each tank and the observer's frequency response.

The physics, the parameter sets' sources, the design, the scenarios' specs
and where the thesis differs: docs/labs/tanks.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import rerun as rr
from reglab.analysis import settling_time, solve_are, steady_state_error
from reglab.controllers import ObserverStateFeedback
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.linearity import comparison_scenario
from reglab.model.parameters import Parameters, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.ports import InputPort, OutputPort, Port, ReferencePort, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Episode, Reference, Scenario
from reglab.model.spec import Line, Requirement, SettlingBand, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory

__all__ = [
    "TanksLab",
    "TanksParameters",
    "TanksPhysics",
    "TanksScenario",
    "levels_for_pumps",
    "pumps_for_levels",
    "tank_dynamics",
]

# Johansson's laboratory process, converted from his cm, s, V to SI: A_i 28 / 32 cm^2, a_i 0.071 / 0.057
# cm^2, k_i in cm^3/(V s), tanks 20 cm tall (g = 9.81 m/s^2 and pumps of 0 to 10 V, as the defaults).
_JOHANSSON = {
    "A1": 28e-4,
    "A2": 32e-4,
    "A3": 28e-4,
    "A4": 32e-4,
    "a1": 0.071e-4,
    "a2": 0.057e-4,
    "a3": 0.071e-4,
    "a4": 0.057e-4,
    "tank_height": 0.20,
    "noise_width": 0.001,
}
_AREAS = ("A1", "A2", "A3", "A4")
_OUTLETS = ("a1", "a2", "a3", "a4")


@dataclass(frozen=True)
class TanksParameters(Parameters):
    """The four tanks' parameters; the defaults are the thesis's set (lengths in m: its ratios with A_i = 1 m^2)."""

    A1: float = quantity(1.0, "m^2", "cross section of tank 1", group="plant", low=1e-9, high=1e9)
    A2: float = quantity(1.0, "m^2", "cross section of tank 2", group="plant", low=1e-9, high=1e9)
    A3: float = quantity(1.0, "m^2", "cross section of tank 3", group="plant", low=1e-9, high=1e9)
    A4: float = quantity(1.0, "m^2", "cross section of tank 4", group="plant", low=1e-9, high=1e9)
    a1: float = quantity(0.02, "m^2", "outlet cross section of tank 1", group="plant", low=0.0, high=1e9)
    a2: float = quantity(0.02, "m^2", "outlet cross section of tank 2", group="plant", low=0.0, high=1e9)
    a3: float = quantity(0.02, "m^2", "outlet cross section of tank 3", group="plant", low=0.0, high=1e9)
    a4: float = quantity(0.02, "m^2", "outlet cross section of tank 4", group="plant", low=0.0, high=1e9)
    k1: float = quantity(0.1, "m^3/(V s)", "pump 1 gain", group="plant", low=0.0, high=1e9)
    k2: float = quantity(0.1, "m^3/(V s)", "pump 2 gain", group="plant", low=0.0, high=1e9)
    gamma1: float = quantity(
        0.3, "", "valve 1: fraction of pump 1's flow into tank 1", group="plant", low=0.0, high=1.0
    )
    gamma2: float = quantity(
        0.3, "", "valve 2: fraction of pump 2's flow into tank 2", group="plant", low=0.0, high=1.0
    )
    g: float = quantity(9.81, "m/s^2", "gravitational acceleration", group="plant", low=1e-9, high=1e6)
    pump_max: float = quantity(10.0, "V", "pump voltage range [0, pump_max]", group="plant", low=1e-6, high=1e3)
    tank_height: float = quantity(
        5.0, "m", "tank height (for drawing; levels are not limited)", group="plant", low=1e-9, high=1e9
    )
    noise_width: float = quantity(
        0.01, "m", "level measurement noise uniform in [-w/2, w/2]", group="plant", low=0.0, high=1e9
    )
    pump1_op: float = quantity(
        1.0,
        "V",
        "pump 1 voltage at the operating point the design linearizes at",
        group="controller",
        low=0.0,
        high=1e3,
    )
    pump2_op: float = quantity(
        1.0,
        "V",
        "pump 2 voltage at the operating point the design linearizes at",
        group="controller",
        low=0.0,
        high=1e3,
    )
    q_level: float = quantity(
        1000.0, "1/m^2", "LQ weight on x1, x2 (Q1 = q_level I)", group="controller", low=0.0, high=1e12
    )
    q_pump: float = quantity(
        1.0, "1/V^2", "LQ weight on the pump voltages (Q2 = q_pump I)", group="controller", low=1e-12, high=1e12
    )
    integral_weight: float = quantity(
        0.1, "1/(m^2 s^2)", "LQ weight on the integrated level errors", group="controller", low=0.0, high=1e12
    )
    process_noise: float = quantity(
        1e-5, "m^2/s", "Kalman R1: intensity of random inflows on each level", group="controller", low=1e-15, high=1e9
    )
    control_period: float = quantity(1.0, "s", "controller sample time", group="controller", low=1e-3, high=100.0)
    far_reference: float = quantity(
        4.0, "m", "the lower levels' reference in scenarios far and integral", group="scenario", low=0.0, high=1e9
    )
    timestep: float = quantity(1.0, "s", "physics time step", group="numerics", low=1e-4, high=10.0)

    def check(self) -> None:
        """What the lab's design and physics need beyond each parameter's own range, said in its terms."""
        for outlet in _OUTLETS:
            if getattr(self, outlet) <= 0:
                raise ReglabError(
                    f"{outlet} = 0 m^2: a tank without an outlet never comes to rest, so there is no operating "
                    f"point to design at; use {outlet} > 0"
                )
        for pump in ("pump1_op", "pump2_op"):
            if getattr(self, pump) > self.pump_max:
                raise ReglabError(
                    f"{pump} = {getattr(self, pump):g} V is beyond the pumps' range [0, {self.pump_max:g}] V "
                    "(pump_max); use a voltage within it"
                )
        levels = levels_for_pumps(self, self.pump1_op, self.pump2_op)
        if np.any(levels <= 0):
            empty = ", ".join(f"x{i + 1}" for i in np.flatnonzero(levels <= 0))
            raise ReglabError(
                f"the operating point (pump1_op = {self.pump1_op:g} V, pump2_op = {self.pump2_op:g} V, "
                f"gamma1 = {self.gamma1:g}, gamma2 = {self.gamma2:g}) leaves {empty} empty, where the outflow "
                "a sqrt(2 g x) has an infinite slope and no linearization; use pump voltages and valves that "
                "feed every tank"
            )
        # The linear rates a_i g / (A_i sqrt(2 g x_i)) at the operating point: RK4 is stable for a real rate
        # times its step up to about 2.78; beyond, the physics blows up whatever the controller does.
        areas = np.array([getattr(self, name) for name in _AREAS])
        outlets = np.array([getattr(self, name) for name in _OUTLETS])
        rates = outlets * self.g / (areas * np.sqrt(2 * self.g * levels))
        fastest = int(np.argmax(rates))
        if rates[fastest] * self.timestep > 2.5:
            i = fastest + 1
            raise ReglabError(
                f"tank {i} drains with a time constant of {1 / rates[fastest]:.3g} s at the operating point "
                f"(a{i} = {outlets[fastest]:g} m^2, A{i} = {areas[fastest]:g} m^2), too fast for the physics "
                f"timestep {self.timestep:g} s; use a timestep below {2.5 / rates[fastest]:.3g} s or a smaller "
                f"a{i}/A{i}"
            )


def tank_dynamics(params: TanksParameters) -> Callable[..., np.ndarray]:
    """(3.11) in Python, ``f(t, x, u) -> dx/dt``: the reference the C plugin is checked against.

    The same clamp as the plugin's for empty tanks (the outflow of a level
    below zero is zero), so a solver's trial step below zero stays finite.
    """
    p = params
    a = np.array([p.a1, p.a2, p.a3, p.a4])
    A = np.array([p.A1, p.A2, p.A3, p.A4])
    g1, g2, k1, k2, g = p.gamma1, p.gamma2, p.k1, p.k2, p.g

    def f(t, x, u, params=None):
        q = a * np.sqrt(2 * g * np.maximum(x, 0))
        return (
            np.array(
                [
                    -q[0] + q[2] + g1 * k1 * u[0],
                    -q[1] + q[3] + g2 * k2 * u[1],
                    -q[2] + (1 - g2) * k2 * u[1],
                    -q[3] + (1 - g1) * k1 * u[0],
                ]
            )
            / A
        )

    return f


def levels_for_pumps(params: TanksParameters, u1: float, u2: float) -> np.ndarray:
    """The steady-state levels ``[x1, x2, x3, x4]`` for constant pump voltages ``u1, u2``.

    From (3.11) at rest: the upper tanks drain what their pump sends them, the
    lower tanks that plus their own share: ``a_i sqrt(2 g x_i) = inflow_i``.
    """
    p = params
    k1, k2, g1, g2 = p.k1, p.k2, p.gamma1, p.gamma2
    inflow3, inflow4 = (1 - g2) * k2 * u2, (1 - g1) * k1 * u1
    inflow1, inflow2 = inflow3 + g1 * k1 * u1, inflow4 + g2 * k2 * u2
    flows = np.array([inflow1, inflow2, inflow3, inflow4])
    if np.any(flows < 0):
        raise ReglabError(f"pump voltages ({u1:g}, {u2:g}) V drive water out of a tank; use voltages >= 0")
    outlets = np.array([getattr(p, k) for k in _OUTLETS])
    return (flows / outlets) ** 2 / (2 * p.g)


def pumps_for_levels(params: TanksParameters, x1: float, x2: float) -> tuple[np.ndarray, np.ndarray]:
    """The pump voltages ``[u1, u2]`` and all four levels that hold the lower levels at ``x1, x2``.

    The outflows of the lower tanks ``a_i sqrt(2 g x_i)`` must equal their
    inflows, which are linear in u: ``[[gamma1 k1, (1 - gamma2) k2], [(1 - gamma1) k1, gamma2 k2]] u``.
    Raises ReglabError when no nonnegative voltages within the pumps' range do
    it (or when gamma1 + gamma2 = 1 makes the two levels inseparable).
    """
    p = params
    if x1 < 0 or x2 < 0:
        raise ReglabError(f"levels ({x1:g}, {x2:g}) must be >= 0")
    k1, k2, g1, g2 = p.k1, p.k2, p.gamma1, p.gamma2
    mix = np.array([[g1 * k1, (1 - g2) * k2], [(1 - g1) * k1, g2 * k2]])
    if abs(np.linalg.det(mix)) < 1e-12 * max(1.0, np.abs(mix).max() ** 2):
        raise ReglabError("gamma1 + gamma2 = 1: the pumps cannot set x1 and x2 independently")
    outflow = np.array([p.a1 * math.sqrt(2 * p.g * x1), p.a2 * math.sqrt(2 * p.g * x2)])
    u = np.linalg.solve(mix, outflow)
    if np.any(u < -1e-12) or np.any(u > p.pump_max + 1e-12):
        raise ReglabError(
            f"levels x1 = {x1:g}, x2 = {x2:g} need pump voltages ({u[0]:.4g}, {u[1]:.4g}) V, outside the pumps' "
            f"range [0, {p.pump_max:g}] V"
        )
    u = np.clip(u, 0.0, p.pump_max)
    return u, levels_for_pumps(p, *u)


class TanksPhysics(Physics):
    """Named physical quantities of the four-tank model."""

    def levels(self) -> np.ndarray:
        """x1..x4 (the set's length unit)."""
        return self.data.act.copy()

    def pump_flows(self) -> np.ndarray:
        """k_j u_j (volume per second) of both pumps (the plugin's actuator forces)."""
        return self.data.actuator_force.copy()


@dataclass(frozen=True)
class TanksScenario(Scenario):
    """A control scenario of the four tanks: ``integral`` adds integral action on the measured levels."""

    integral: bool = False


class TanksPlant(MujocoPlantModel["TanksParameters"]):
    """The four tanks (reglab's C plugin ``reglab.fourtank``), kept at their operating point's keyframe."""

    mjcf = "tanks.xml"
    physics_class = TanksPhysics
    # The keyframe x0 is the operating point the pumps' voltages hold.
    also_reads = ("pump1_op", "pump2_op")
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {
        "x0": "the levels the operating-point pump voltages hold (pump1_op, pump2_op)"
    }

    # ------------------------------------------------------------------ model
    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        mjcf.option.timestep = p.timestep
        keys = (*_AREAS, *_OUTLETS, "k1", "k2", "gamma1", "gamma2", "g")
        mjcf.plugins[0].config = {key: repr(float(getattr(p, key))) for key in keys}
        for name in ("pump1", "pump2"):
            mjcf.actuator(name).ctrlrange = [0.0, p.pump_max]
        key = mjcf.key("x0")
        key.act = list(self.x0)
        key.ctrl = list(self.u0)

    @property
    def plugins(self) -> bool:
        return True

    def levels_for_pumps(self, u1: float, u2: float) -> np.ndarray:
        """Steady-state levels for constant pump voltages (see :func:`levels_for_pumps`)."""
        return levels_for_pumps(self.params, u1, u2)

    def pumps_for_levels(self, x1: float, x2: float) -> tuple[np.ndarray, np.ndarray]:
        """Pump voltages and all four levels holding x1, x2 (see :func:`pumps_for_levels`)."""
        return pumps_for_levels(self.params, x1, x2)

    @property
    def x0(self) -> np.ndarray:
        """The operating point's levels."""
        return self.levels_for_pumps(self.params.pump1_op, self.params.pump2_op)

    @property
    def u0(self) -> np.ndarray:
        return np.array([self.params.pump1_op, self.params.pump2_op])

    def analytic_linearization(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of (3.11) at x0: d/dx (a sqrt(2 g x)) = a sqrt(2 g) / (2 sqrt(x)) = a g / sqrt(2 g x)."""
        p, x = self.params, self.x0
        c = [
            getattr(p, a) * p.g / math.sqrt(2 * p.g * xi) / getattr(p, A)
            for a, A, xi in zip(_OUTLETS, _AREAS, x, strict=True)
        ]
        A = np.diag([-c[0], -c[1], -c[2], -c[3]])
        A[0, 2] = p.a3 * p.g / math.sqrt(2 * p.g * x[2]) / p.A1
        A[1, 3] = p.a4 * p.g / math.sqrt(2 * p.g * x[3]) / p.A2
        B = np.array(
            [
                [p.gamma1 * p.k1 / p.A1, 0.0],
                [0.0, p.gamma2 * p.k2 / p.A2],
                [0.0, (1 - p.gamma2) * p.k2 / p.A3],
                [(1 - p.gamma1) * p.k1 / p.A4, 0.0],
            ]
        )
        return A, B, np.eye(4)[:2]

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        # The levels are the pumps' act entries: pump 1 holds x1 and x2, pump 2 x3 and x4.
        return tuple(
            StatePort(f"x{i}", "m", f"level of tank {i}", -1e9, 1e9, actuator=f"pump{(i + 1) // 2}", entry=(i + 1) % 2)
            for i in range(1, 5)
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (
            InputPort("u1", "V", "pump 1 voltage", actuator="pump1"),
            InputPort("u2", "V", "pump 2 voltage", actuator="pump2"),
        )

    def make_outputs(self) -> Sequence[OutputPort]:
        w = self.params.noise_width
        return (
            OutputPort("x1", "m", "measured level 1", state="x1", noise_width=w),
            OutputPort("x2", "m", "measured level 2", state="x2", noise_width=w),
        )

    def make_references(self) -> Sequence[ReferencePort]:
        return (
            ReferencePort("x1_ref", "m", "reference for x1", low=0.0),
            ReferencePort("x2_ref", "m", "reference for x2", low=0.0),
        )

    def derived_signals(self) -> Sequence[Port]:
        return (Port("pump1_flow", "m^3/s", "k1 u1"), Port("pump2_flow", "m^3/s", "k2 u2"))

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        gains = np.array([self.params.k1, self.params.k2])
        return lambda trajectory, start, stop: trajectory.values("input")[start:stop] * gains


class TanksTask(Task["TanksParameters"]):
    """To the operating point, far from it, with integral action, and the linear model against MuJoCo."""

    default_scenario = "operating-point"
    tuning = Tuning("q_level", 500.0, 2000.0)
    also_reads = ("pump1_op", "pump2_op")
    # The tanks start empty (the task's start): only the rig varies.
    variations = Variations(
        parameters={
            **{k: 0.1 for k in (*_AREAS, *_OUTLETS)},
            "k1": 0.1,
            "k2": 0.1,
            "gamma1": 0.1,
            "gamma2": 0.1,
        }
    )

    # -------------------------------------------------------------- scenarios
    def make_scenarios(self) -> Mapping[str, Scenario]:
        unit = "m"
        spec = Spec(
            (
                Requirement("static_error", 0.2, "<=", "state.x1"),
                Requirement(
                    "settling_time",
                    300.0,
                    "<=",
                    "state.x1",
                    SettlingBand(0.02, channels=(("state.x1", 0), ("state.x2", 1))),
                ),
                Requirement("pump_margin", 0.05, ">=", "input.u1"),
            )
        )
        empty = {f"x{i}": 0.0 for i in range(1, 5)}
        x0 = self.plant.x0  # type: ignore[attr-defined]
        r0 = tuple(float(v) for v in x0[:2])
        far = (self.params.far_reference,) * 2
        return {
            "operating-point": TanksScenario(
                "operating-point",
                f"from empty tanks to r = x0[:2] = {r0[0]:.6g} {unit}",
                600.0,
                Reference(r0),
                spec,
                empty,
            ),
            "far": TanksScenario(
                "far",
                f"from empty tanks to r = {far[0]:g} {unit}, far from x0: a large static error",
                600.0,
                Reference(far),
                spec,
                empty,
            ),
            "integral": TanksScenario(
                "integral",
                f"r = {far[0]:g} {unit} with integral action: no static error",
                600.0,
                Reference(far),
                spec,
                empty,
                integral=True,
            ),
            # All four levels scaled by (1 + a) from x0, pumps held at u0, beside the linearization.
            "linear-vs-nonlinear": comparison_scenario(
                self.plant,
                operating_point="x0",
                direction={f"x{i + 1}": float(x0[i]) for i in range(4)},
                amplitude=1.0,
                horizon=300.0,
                compared=("x1", "x2", "x3", "x4"),
                amplitudes=(0.01, 0.1, 0.5, 1.0, 2.14, 3.0),
                unit="x0",
                description="levels start at 2 x0, pumps held at u0, beside the linearization at x0; "
                "linearization error against amplitude",
            ),
        }

    def initial_control(self, scenario: Scenario) -> np.ndarray:
        return np.zeros(2)

    # ---------------------------------------------------------------- control
    def default_controller(self, scenario: Scenario) -> ObserverStateFeedback:
        p, plant = self.params, self.plant
        assert isinstance(plant, TanksPlant)
        x0 = plant.x0
        C = np.eye(4)[:2]
        integral = isinstance(scenario, TanksScenario) and scenario.integral
        return ObserverStateFeedback(
            plant.linearize("x0"),
            p.control_period,
            Q1=p.q_level * np.eye(2),
            Q2=p.q_pump * np.eye(2),
            R1=p.process_noise * np.eye(4),
            R2=max(plant.outputs["x1"].noise_variance, 1e-15) * np.eye(2),
            M=C,
            x0=x0,
            u0=plant.u0,
            y0=x0[:2],
            r0=x0[:2],
            input_limits=plant.input_limits,
            integral_weight=p.integral_weight if integral else None,
        )

    def thesis_kalman_gain(self) -> np.ndarray:
        """The thesis's published K, as it computed it: ``SolveARES[A, C^T, N^T, R1, R2]`` (A, not A^T).

        N = [1, 1, 0, 0]^T, R1 = 1, R2 = I; why it is the thesis's: docs/labs/tanks.md.
        """
        A, _, C = self.plant.analytic_linearization()  # type: ignore[attr-defined]
        N = np.array([[1.0], [1.0], [0.0], [0.0]])
        return solve_are(A, C.T, N.T, [[1.0]], np.eye(2)) @ C.T

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        p = self.params
        e = state[:2] - reference
        du = inputs - self.plant.u0  # type: ignore[attr-defined]
        return float(p.q_level * e @ e + p.q_pump * du @ du)

    def _static_errors(self, trajectory: Trajectory) -> list[float]:
        """|r - x| of x1 and x2 (means over the last 60 s), in % of r."""
        t, r, X = trajectory.time, trajectory.values("reference")[-1], trajectory.values("state")
        return [
            100 * abs(steady_state_error(t, X[:, j], float(r[j]), window=60.0)) / max(abs(r[j]), 1e-12)
            for j in range(2)
        ]

    # A run shorter than 120 s measures none of them.
    @metric("%", "largest |r - x| of x1, x2 (mean over the last 60 s), in % of r")
    def static_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return max(self._static_errors(trajectory)) if trajectory.time[-1] >= 120.0 else math.nan

    @metric("s", "last time either lower level is outside 2 % of its reference")
    def settling_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t, r, X = trajectory.time, trajectory.values("reference")[-1], trajectory.values("state")
        if t[-1] < 120.0:
            return math.nan
        return max(settling_time(t, X[:, j], float(r[j]), initial=0.0) for j in range(2))

    @metric("V", "smallest distance of the final pump voltages (last 60 s) from their limits")
    def pump_margin(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t, U = trajectory.time, trajectory.values("input")
        if t[-1] < 120.0:
            return math.nan
        final_u = U[t >= t[-1] - 60.0].mean(axis=0)
        return float(min(np.min(final_u), np.min(self.params.pump_max - final_u)))

    @metric("%", "|r1 - x1| (mean over the last 60 s), in % of r1")
    def static_error_x1(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return self._static_errors(trajectory)[0] if trajectory.time[-1] >= 120.0 else math.nan

    @metric("%", "|r2 - x2| (mean over the last 60 s), in % of r2")
    def static_error_x2(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return self._static_errors(trajectory)[1] if trajectory.time[-1] >= 120.0 else math.nan

    def observer_frequency_response(self, scenario: Scenario | None = None, omega: np.ndarray | None = None):
        """The default observer's frequency response (thesis fig 3.9), as data.

        Returns ``(omega, gains)`` with ``omega`` in rad/s and ``gains`` a dict
        mapping ``"u1->x1"`` etc. (from each pump voltage and each measured
        level to each estimated level) to complex responses of the discrete
        observer ``xhat[k+1] = (Ad - K C) xhat + Bd u + K y`` at z = exp(j omega Ts).
        """
        ctrl = self.default_controller(scenario or self.make_scenarios()[self.default_scenario])
        ts = ctrl.sample_time
        omega = np.logspace(-4, math.log10(math.pi / ts), 200) if omega is None else np.asarray(omega, float)
        K = ctrl.kalman_design.gain
        F = ctrl.Ad - K @ ctrl.C
        inputs = np.hstack([ctrl.Bd, K])
        names = ["u1", "u2", "y1", "y2"]
        gains = {}
        eye = np.eye(4)
        responses = np.array([np.linalg.solve(np.exp(1j * w * ts) * eye - F, inputs) for w in omega])
        for j, src in enumerate(names):
            for i in range(4):
                gains[f"{src}->x{i + 1}"] = responses[:, i, j]
        return omega, gains


class TanksPresentation(Presentation):
    """The levels, the pumps and their flows; the water in the tanks; the observer's frequency response."""

    def lines(self, scenario: Scenario) -> Sequence[Line]:
        top = self.params.pump_max
        return (Line("u1_max", "input.u1", top), Line("u2_max", "input.u2", top))

    def panels(self) -> list[tuple[str, list[str]]]:
        unit = "m"
        panels = [
            (
                f"lower levels x1, x2 [{unit}]",
                [
                    "state.x1",
                    "estimate.x1",
                    "output.x1",
                    "reference.x1_ref",
                    "state.x2",
                    "estimate.x2",
                    "output.x2",
                    "reference.x2_ref",
                ],
            ),
            (f"upper levels x3, x4 [{unit}]", ["state.x3", "estimate.x3", "state.x4", "estimate.x4"]),
            ("pump voltages [V]", ["input.u1", "input.u2"]),
            ("pump flows", ["derived.pump1_flow", "derived.pump2_flow"]),
        ]
        return panels

    # ----------------------------------------------------------- recording
    _TANK_XY: ClassVar = ((-0.4, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.4, 0.0))
    _TANK_BASE: ClassVar = (0.0, 0.0, 1.4, 1.4)

    def record_block(self, rec, trajectory: Trajectory, start: int, stop: int) -> None:
        """The water in each tank, as a box whose height follows the level (drawn 1 m = one tank height)."""
        rows = np.arange(start, stop)
        scale = 1.0 / self.params.tank_height
        levels = np.clip(trajectory.values("state")[start:stop], 0.0, None) * scale
        indexes = [
            rr.TimeColumn("step", sequence=rows.astype(np.int64)),
            rr.TimeColumn("sim_time", duration=np.array(trajectory.time[start:stop], dtype=np.float64)),
        ]
        for i in range(4):
            (x, y), base = self._TANK_XY[i], self._TANK_BASE[i]
            height = levels[:, i]
            centers = np.column_stack([np.full(rows.size, x), np.full(rows.size, y), base + height / 2])
            half = np.column_stack([np.full(rows.size, 0.14), np.full(rows.size, 0.14), height / 2])
            rec.send_columns(
                f"/world/water{i + 1}", indexes=indexes, columns=rr.Boxes3D.columns(centers=centers, half_sizes=half)
            )

    def record_final(self, rec, trajectory: Trajectory, scenario: Scenario) -> None:
        for i in range(4):
            rec.log(
                f"/world/water{i + 1}",
                rr.Boxes3D.from_fields(colors=[[40, 110, 220, 200]], fill_mode="solid"),
                static=True,
            )
        self._record_observer_frequency_response(rec, scenario)

    def extra_views(self) -> list:
        import rerun.blueprint as rrb

        return [
            rrb.TimeSeriesView(
                name="observer frequency response [dB] (timeline frequency_mrad_per_s)",
                origin="/observer_frequency_response",
            )
        ]

    def _record_observer_frequency_response(self, rec, scenario: Scenario) -> None:
        omega, gains = self.task.observer_frequency_response(scenario)  # type: ignore[attr-defined]
        # A timeline of its own: frequency in mrad/s (rerun timelines are integer sequences).
        index = [rr.TimeColumn("frequency_mrad_per_s", sequence=np.round(omega * 1e3).astype(np.int64))]
        for name, g in gains.items():
            entity = f"/observer_frequency_response/{name.replace('->', '_to_')}"
            rec.log(entity, rr.SeriesLines(names=[f"|{name}| [dB]"]), static=True)
            rec.send_columns(
                entity, indexes=index, columns=rr.Scalars.columns(scalars=20 * np.log10(np.abs(g) + 1e-300))
            )


class TanksLab(Lab["TanksParameters"]):
    """Four-tank process: LQ on a Kalman observer around an operating point (thesis Lab 4)."""

    name = "tanks"
    page = "../docs/labs/tanks.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "four-tank process: LQ + Kalman observer around an operating point (thesis 3.5)"
    parameter_type = TanksParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {
        "thesis": {},
        "johansson-minimum-phase": {
            **_JOHANSSON,
            "k1": 3.33e-6,
            "k2": 3.35e-6,
            "gamma1": 0.70,
            "gamma2": 0.60,
            "pump1_op": 3.0,
            "pump2_op": 3.0,
            "far_reference": 0.17,
            "q_level": 1e4,
            "integral_weight": 1e3,
            "process_noise": 1e-6,
        },
        "johansson-non-minimum-phase": {
            **_JOHANSSON,
            "k1": 3.14e-6,
            "k2": 3.29e-6,
            "gamma1": 0.43,
            "gamma2": 0.34,
            "pump1_op": 3.15,
            "pump2_op": 3.15,
            "far_reference": 0.16,
            "q_level": 1e4,
            "integral_weight": 100.0,
            "process_noise": 1e-6,
        },
    }
    default_parameter_set = "thesis"
    max_duration = 1e6
    plant_type = TanksPlant
    task_type = TanksTask
    plant: TanksPlant
    task: TanksTask
    presentation_type = TanksPresentation
