"""Modelling illustration (thesis 2.4, fig 2.4): two masses and a spring, an acausal connection, in MuJoCo.

:class:`TwoMassesPlant` edits ``assets/mjcf/two_masses.xml`` to the
parameters (:class:`TwoMassesParameters`, set ``default``): two carts on
slide joints joined by a spring tendon, a force pushing cart 1.  The plant
also gives the exact solution of the linear equations by eigenmodes
(:meth:`TwoMassesPlant.to_modes`, :meth:`~TwoMassesPlant.from_modes` and
:meth:`~TwoMassesPlant.analytic_step`, exact for a force held over a step),
which its derived signals put beside MuJoCo's run with the energy and the
force's work.  :class:`TwoMassesTask` defines the open-loop scenario ``push``
and its metrics; :class:`TwoMassesPresentation` and :class:`TwoMassesLab`
complete the lab.  :func:`delayed_coupling` simulates the carts the
block-diagram way, as two causal blocks with the loop broken by a one-step
delay, and reports what that costs (:class:`DelayedCoupling`).

The equations, the eigenmodes, the scenario's spec and what the delay
costs: docs/labs/two_masses.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from reglab.controllers import OpenLoop
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.model.lab import Lab
from reglab.model.parameters import Parameters, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.ports import InputPort, OutputPort, Port, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Episode, OpenLoopScenario, Reference, Scenario
from reglab.model.spec import Bound, Requirement, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory
from reglab.validation import number

__all__ = [
    "PUSH_TIME",
    "DelayedCoupling",
    "TwoMassesLab",
    "TwoMassesParameters",
    "TwoMassesPhysics",
    "TwoMassesPlant",
    "TwoMassesTask",
    "delayed_coupling",
]

#: When the push ends, s.
PUSH_TIME = 1.0


class TwoMassesPhysics(Physics):
    """Named physical quantities of the two carts."""

    def positions(self) -> np.ndarray:
        """x1, x2 (m)."""
        return self.named.data.qpos[["x1", "x2"]].copy()

    def spring_force(self) -> float:
        """Ff = K (L - (x2 - x1)) (N): pushes the carts apart when compressed."""
        stretch = float(self.data.ten_length[0] - self.model.tendon_lengthspring[0][0])
        return -float(self.model.tendon_stiffness[0]) * stretch


@dataclass(frozen=True)
class TwoMassesParameters(Parameters):
    """The two carts' parameters (the thesis gives no numbers)."""

    m1: float = quantity(1.0, "kg", "mass of cart 1 (pushed)", group="plant", low=1e-3, high=1e3)
    m2: float = quantity(2.0, "kg", "mass of cart 2", group="plant", low=1e-3, high=1e3)
    K: float = quantity(100.0, "N/m", "spring stiffness", group="plant", low=1e-3, high=1e6)
    L: float = quantity(0.5, "m", "spring rest length", group="plant", low=0.05, high=10.0)
    force: float = quantity(
        10.0, "N", "push F on cart 1 during the first second", group="scenario", low=-100.0, high=100.0
    )
    control_period: float = quantity(
        0.01, "s", "sample time of the recorded signals (and the force)", group="numerics", low=1e-4, high=0.1
    )
    timestep: float = quantity(1e-3, "s", "physics time step", group="numerics", low=1e-5, high=0.01)


class TwoMassesPlant(MujocoPlantModel[TwoMassesParameters]):
    """The carts and the tendon spring, and the eigenmode solution they are checked against."""

    mjcf = "two_masses.xml"
    physics_class = TwoMassesPhysics
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {"rest": "at rest, the spring relaxed (x2 - x1 = L)"}

    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        mjcf.option.timestep = p.timestep
        mjcf.body("cart1").mass = p.m1
        mjcf.body("cart2").mass = p.m2
        mjcf.body("cart2").pos = [p.L, 0.0, 0.0]
        mjcf.joint("x2").ref = p.L
        spring = mjcf.tendon("spring")
        # MuJoCo 4's tendon stiffness is a polynomial (k1, k2, k3); the linear spring is k1.
        spring.stiffness = [p.K, 0.0, 0.0]
        spring.springlength = [p.L, p.L]
        mjcf.key("rest").qpos = [0.0, p.L]

    # ---------------------------------------------------------------- physics
    @property
    def frequency(self) -> float:
        """w = sqrt(K (m1 + m2) / (m1 m2)), rad/s."""
        p = self.params
        return math.sqrt(p.K * (p.m1 + p.m2) / (p.m1 * p.m2))

    def to_modes(self, x: np.ndarray) -> np.ndarray:
        """``[x1, x2, x1', x2']`` -> ``[p, s, p', s']`` (centre of mass, stretch, and their rates)."""
        p = self.params
        M = p.m1 + p.m2
        x1, x2, v1, v2 = x
        return np.array([(p.m1 * x1 + p.m2 * x2) / M, x2 - x1 - p.L, (p.m1 * v1 + p.m2 * v2) / M, v2 - v1])

    def from_modes(self, z: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_modes`."""
        p = self.params
        M = p.m1 + p.m2
        c, s, cd, sd = z
        x1 = c - p.m2 * (p.L + s) / M
        v1 = cd - p.m2 * sd / M
        return np.array([x1, x1 + p.L + s, v1, v1 + sd])

    def analytic_step(self, z: np.ndarray, force: float, h: float) -> np.ndarray:
        """The modes ``[p, s, p', s']`` after ``h`` s under the constant ``force`` (N): exact."""
        p = self.params
        M, w = p.m1 + p.m2, self.frequency
        c, s, cd, sd = z
        s_eq = -force / (p.m1 * w * w)  # where the stretch oscillates about while the force acts
        cos, sin = math.cos(w * h), math.sin(w * h)
        return np.array(
            [
                c + cd * h + 0.5 * force / M * h * h,
                s_eq + (s - s_eq) * cos + sd / w * sin,
                cd + force / M * h,
                -(s - s_eq) * w * sin + sd * cos,
            ]
        )

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Kinetic plus spring energy (J) of states ``[x1, x2, x1', x2']`` (rows)."""
        p = self.params
        x = np.atleast_2d(x)
        stretch = x[:, 1] - x[:, 0] - p.L
        return 0.5 * p.m1 * x[:, 2] ** 2 + 0.5 * p.m2 * x[:, 3] ** 2 + 0.5 * p.K * stretch**2

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        return (
            StatePort("x1", "m", "position of cart 1", -1e6, 1e6, joint="x1"),
            StatePort("x2", "m", "position of cart 2", -1e6, 1e6, joint="x2"),
            StatePort("x1_dot", "m/s", "velocity of cart 1", -1e5, 1e5, joint="x1", quantity="velocity"),
            StatePort("x2_dot", "m/s", "velocity of cart 2", -1e5, 1e5, joint="x2", quantity="velocity"),
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("force", "N", "push F on cart 1"),)

    def make_outputs(self) -> Sequence[OutputPort]:
        return (
            OutputPort("x1", "m", "position of cart 1", sensor="x1"),
            OutputPort("x2", "m", "position of cart 2", sensor="x2"),
        )

    def analytic_linearization(self, at: str = "rest") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) on deviations of ``[x1, x2, x1', x2']`` from rest (x2 - L): linear, the same everywhere."""
        p = self.params
        k1, k2 = p.K / p.m1, p.K / p.m2
        A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k1, k1, 0, 0], [k2, -k2, 0, 0]], dtype=float)
        B = np.array([[0.0], [0.0], [1.0 / p.m1], [0.0]])
        return A, B, np.eye(4)[:2]

    def derived_signals(self) -> Sequence[Port]:
        return (
            Port("x1_analytic", "m", "cart 1, eigenmode solution"),
            Port("x2_analytic", "m", "cart 2, eigenmode solution"),
            Port("x1_error", "m", "x1 - x1_analytic"),
            Port("x2_error", "m", "x2 - x2_analytic"),
            Port("spring_force", "N", "Ff = K (L - (x2 - x1))"),
            Port("energy", "J", "kinetic plus spring energy"),
            Port("work", "J", "work done by F on cart 1"),
        )

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        h = episode.sample_time
        # Carried between blocks: the analytic modes, the work done so far, and the previous sample's
        # (x1, force), whose force was held until this sample.
        modes: np.ndarray | None = None
        work = 0.0
        previous: tuple[float, float] | None = None

        def compute(trajectory: Trajectory, start: int, stop: int) -> np.ndarray:
            nonlocal modes, work, previous
            X = trajectory.values("state")[start:stop]
            F = trajectory.values("input")[start:stop, 0]
            if modes is None:
                modes = self.to_modes(X[0])
            out = np.empty((stop - start, 7))
            for i in range(stop - start):
                if previous is not None:
                    x1_before, force_before = previous
                    # The force is held over the sample: its work is F times cart 1's displacement, exactly.
                    work += force_before * (X[i, 0] - x1_before)
                out[i, 0:2] = self.from_modes(modes)[:2]
                out[i, 6] = work
                modes = self.analytic_step(modes, float(F[i]), h)
                previous = (X[i, 0], float(F[i]))
            out[:, 2] = X[:, 0] - out[:, 0]
            out[:, 3] = X[:, 1] - out[:, 1]
            out[:, 4] = self.params.K * (self.params.L - (X[:, 1] - X[:, 0]))
            out[:, 5] = self.energy(X)
            return out

        return compute


class TwoMassesTask(Task[TwoMassesParameters]):
    """A push, then coasting (``push``): MuJoCo against the eigenmodes."""

    default_scenario = "push"
    tuning = Tuning("force", 8.0, 12.0)
    variations = Variations(parameters={"m1": 0.1, "m2": 0.1, "K": 0.1})

    def make_scenarios(self) -> Mapping[str, Scenario]:
        F = self.params.force
        return {
            "push": OpenLoopScenario(
                name="push",
                description="push cart 1 for 1 s, then let both coast: MuJoCo against the eigenmode solution",
                duration=3.0,
                reference=Reference(()),
                spec=Spec(
                    (
                        Requirement(
                            "position_error", 1e-6, "<=", "derived.x1_error", Bound(also=("derived.x2_error",))
                        ),
                        Requirement("energy_error", 1e-6, "<=", "derived.energy"),
                        Requirement("frequency_error", 1e-3, "<=", "derived.x1_error"),
                    )
                ),
                inputs=Reference((F,), ((PUSH_TIME, (0.0,)),)),
            ),
        }

    def default_controller(self, scenario: Scenario) -> OpenLoop:
        """The scenario's input schedule (no force for a scenario without one)."""
        schedule = scenario.inputs if isinstance(scenario, OpenLoopScenario) else Reference((0.0,))
        return OpenLoop(schedule, float(self.params.control_period))

    @metric("m", "largest |x - x_analytic| of both carts")
    def position_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        errors = np.abs(np.column_stack([trajectory["derived.x1_error"], trajectory["derived.x2_error"]]))
        return float(np.max(errors))

    @metric("", "largest |E - W| over the largest E (E: kinetic + spring energy, W: F's work)")
    def energy_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        energy, work = trajectory["derived.energy"], trajectory["derived.work"]
        scale = float(np.max(energy))
        return float(np.max(np.abs(energy - work)) / scale) if scale > 0 else math.nan

    @metric("", "relative error of the coasting oscillation's frequency against w")
    def frequency_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return abs(self.measured_frequency(trajectory) / self.plant.frequency - 1.0)  # type: ignore[attr-defined]

    def measured_frequency(self, trajectory: Trajectory) -> float:
        """The stretch's oscillation frequency while coasting (rad/s), from its zero crossings; NaN if too few."""
        t = trajectory.time
        coasting = t > PUSH_TIME + 1e-9
        s = trajectory["state.x2"][coasting] - trajectory["state.x1"][coasting] - self.params.L
        tc = t[coasting]
        k = np.flatnonzero(np.signbit(s[:-1]) != np.signbit(s[1:]))
        if k.size < 3:
            return math.nan
        crossings = tc[k] - s[k] * (tc[k + 1] - tc[k]) / (s[k + 1] - s[k])
        half_period = (crossings[-1] - crossings[0]) / (crossings.size - 1)
        return math.pi / half_period


class TwoMassesPresentation(Presentation):
    """MuJoCo's carts beside the eigenmodes, the errors, the spring's force and the energy's balance."""

    def panels(self) -> list[tuple[str, list[str]]]:
        return [
            (
                "positions: MuJoCo and analytic [m]",
                ["state.x1", "derived.x1_analytic", "state.x2", "derived.x2_analytic"],
            ),
            ("error against the analytic solution [m]", ["derived.x1_error", "derived.x2_error"]),
            ("spring force [N] and push [N]", ["derived.spring_force", "input.force"]),
            ("energy and work [J]", ["derived.energy", "derived.work"]),
            ("velocities [m/s]", ["state.x1_dot", "state.x2_dot"]),
        ]


class TwoMassesLab(Lab[TwoMassesParameters]):
    """Two carts and a spring, acausally connected: MuJoCo against the eigenmode solution (thesis 2.4)."""

    name = "two_masses"
    page = "../docs/labs/two_masses.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "two masses and a spring, acausally connected: MuJoCo vs the analytic eigenmodes (thesis 2.4)"
    parameter_type = TwoMassesParameters
    plant_type = TwoMassesPlant
    task_type = TwoMassesTask
    plant: TwoMassesPlant
    task: TwoMassesTask
    presentation_type = TwoMassesPresentation


# -------------------------------------------------- the block-diagram way
@dataclass(frozen=True)
class DelayedCoupling:
    """What :func:`delayed_coupling` measured at step ``h``: errors against the exact solution.

    Attributes
    ----------
    position_error : float
        Largest |x - x_analytic| of both carts, m.
    momentum_error : float
        Total momentum at the end minus the impulse F dt that went in, N s (exactly 0 for the true system).
    energy_growth : float
        Energy at the end over energy when the push ends (1 for the true system, which coasts freely).
    """

    h: float
    time: np.ndarray
    positions: np.ndarray
    analytic: np.ndarray
    position_error: float
    momentum_error: float
    energy_growth: float


def delayed_coupling(lab: TwoMassesLab, h: float, duration: float = 3.0) -> DelayedCoupling:
    """The two carts simulated as two causal blocks with the loop broken by a one-step delay (thesis 2.4).

    Each cart is its own block, advanced exactly over the step ``h`` (s) for
    the force it sees, held.  As the thesis describes a block-diagram tool
    doing it, cart 1 is updated first with cart 2's position from the
    *previous* step; cart 2 is then updated with cart 1's new position.  So
    within a step the spring pushes cart 1 with one force and cart 2 with
    another: action and reaction do not cancel, the total momentum changes
    though no external force acts, and the delayed spring force feeds
    energy into the oscillation.  Both errors are first order in ``h``.
    MuJoCo has no such loop: the tendon's force acts on both carts in the
    same step, and momentum is conserved to round-off.
    """
    h = number(h, "h", low=1e-5, high=0.1, unit="s")
    p, plant = lab.params, lab.plant
    assert isinstance(plant, TwoMassesPlant)
    m1, m2, K, L, F0 = p.m1, p.m2, p.K, p.L, p.force
    n = round(duration / h) + 1
    t = np.arange(n) * h
    x1, v1, x2, v2 = 0.0, 0.0, L, 0.0
    positions, analytic = np.empty((n, 2)), np.empty((n, 2))
    z = plant.to_modes(np.array([x1, x2, v1, v2]))
    impulse, energy_at_release = 0.0, None
    for k in range(n):
        positions[k] = x1, x2
        analytic[k] = plant.from_modes(z)[:2]
        force = F0 if t[k] < PUSH_TIME - 1e-12 else 0.0
        if energy_at_release is None and force == 0.0:
            energy_at_release = float(plant.energy(np.array([x1, x2, v1, v2]))[0])
        if k == n - 1:
            break
        impulse += force * h
        f1 = force - K * (L - (x2 - x1))  # cart 2's old position
        x1, v1 = x1 + v1 * h + 0.5 * f1 / m1 * h * h, v1 + f1 / m1 * h
        f2 = K * (L - (x2 - x1))  # cart 1's new position
        x2, v2 = x2 + v2 * h + 0.5 * f2 / m2 * h * h, v2 + f2 / m2 * h
        z = plant.analytic_step(z, force, h)
    energy_end = float(plant.energy(np.array([x1, x2, v1, v2]))[0])
    return DelayedCoupling(
        h=float(h),
        time=t,
        positions=positions,
        analytic=analytic,
        position_error=float(np.max(np.abs(positions - analytic))),
        momentum_error=float(m1 * v1 + m2 * v2 - impulse),
        energy_growth=energy_end / energy_at_release if energy_at_release else math.nan,
    )
