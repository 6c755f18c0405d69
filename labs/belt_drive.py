"""Modelling illustration (thesis 2.3, eq. 2.5): the belt transmission, an index-2 DAE, in MuJoCo.

:class:`BeltDrivePlant` edits ``assets/mjcf/belt_drive.xml`` to the
parameters (:class:`BeltDriveParameters`, set ``default``): two wheels on
hinges, the belt a joint equality constraint ``theta2 = (r1/r2) theta1`` that
MuJoCo solves as a soft constraint.  The plant also gives the thesis's reduced
ODE (:attr:`BeltDrivePlant.effective_inertia`,
:meth:`BeltDrivePlant.reduced_belt_force`) and the soft constraint's
predicted behaviour (:meth:`BeltDrivePlant.soft_constraint`,
:meth:`BeltDrivePlant.steady_slip`); its derived signals put the reduced
ODE's theta1, the slip and both belt forces beside MuJoCo's run.
:class:`BeltDriveTask` defines the open-loop scenario ``spin-up`` and its
metrics; :class:`BeltDrivePresentation` and :class:`BeltDriveLab` complete
the lab.

The equations, the index reduction, the soft constraint's predictions, the
scenario's spec and the thesis's slips: docs/labs/belt_drive.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np
from reglab.controllers import OpenLoop
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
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

__all__ = ["BeltDriveLab", "BeltDriveParameters", "BeltDrivePhysics", "BeltDrivePlant", "BeltDriveTask"]


class BeltDrivePhysics(Physics):
    """Named physical quantities of the belt drive."""

    def wheel_angles(self) -> np.ndarray:
        """theta1, theta2 (rad)."""
        return self.named.data.qpos[["theta1", "theta2"]].copy()

    def slip(self, ratio: float) -> float:
        """theta2 - ratio theta1 (rad): the belt constraint's violation."""
        q = self.wheel_angles()
        return float(q[1] - ratio * q[0])


@dataclass(frozen=True)
class BeltDriveParameters(Parameters):
    """The belt drive's parameters (the thesis gives no numbers; docs/labs/belt_drive.md)."""

    J1: float = quantity(1e-3, "kg m^2", "small wheel's inertia about its axle", group="plant", low=1e-6, high=10.0)
    J2: float = quantity(5e-2, "kg m^2", "large wheel's inertia about its axle", group="plant", low=1e-6, high=10.0)
    r1: float = quantity(0.05, "m", "small wheel's radius", group="plant", low=1e-3, high=1.0)
    r2: float = quantity(0.15, "m", "large wheel's radius", group="plant", low=1e-3, high=1.0)
    constraint_timeconst: float = quantity(
        2e-3, "s", "the belt constraint's solref time constant", group="numerics", low=1e-4, high=1.0
    )
    constraint_impedance: float = quantity(
        0.999, "", "the belt constraint's solimp impedance d", group="numerics", low=0.5, high=0.9999
    )
    torque: float = quantity(
        0.1, "N m", "torque M of the spin-up (then -M to brake)", group="scenario", low=-5.0, high=5.0
    )
    control_period: float = quantity(
        0.01, "s", "sample time of the recorded signals (and the torque)", group="numerics", low=1e-4, high=0.1
    )
    timestep: float = quantity(1e-3, "s", "physics time step", group="numerics", low=1e-5, high=0.01)

    def check(self) -> None:
        if self.constraint_timeconst < 2 * self.timestep:
            raise ReglabError(
                f"constraint_timeconst = {self.constraint_timeconst:g} s is below 2 timestep = "
                f"{2 * self.timestep:g} s (MuJoCo would clamp it); use constraint_timeconst >= 2 timestep"
            )


class BeltDrivePlant(MujocoPlantModel[BeltDriveParameters]):
    """The wheels and the belt (a joint equality), and the reduced ODE they are checked against."""

    mjcf = "belt_drive.xml"
    physics_class = BeltDrivePhysics
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {"rest": "both wheels at rest, no torque"}

    # ------------------------------------------------------------------ model
    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        mjcf.option.timestep = p.timestep
        for body, J, r in (("wheel1", p.J1, p.r1), ("wheel2", p.J2, p.r2)):
            b = mjcf.body(body)
            # The axle is y; the other two moments only matter for motion the hinge forbids.
            b.inertia = [J / 2, J, J / 2]
            mjcf.geom(f"rim{body[-1]}").size = [r, 0.008, 0.0]
            mjcf.site(f"rim{body[-1]}").pos = [r, 0.0, 0.0]
        d = p.r2 + p.r1 + 0.2
        mjcf.body("wheel2").pos = [d, 0.0, 0.0]
        mjcf.geom("belt_top").fromto = [0.0, -0.012, p.r1, d, -0.012, p.r2]
        mjcf.geom("belt_bottom").fromto = [0.0, -0.012, -p.r1, d, -0.012, -p.r2]
        belt = mjcf.equality("belt")
        belt.data[:5] = [0.0, self.ratio, 0.0, 0.0, 0.0]
        belt.solref = [p.constraint_timeconst, 1.0]
        d_imp = p.constraint_impedance
        belt.solimp = [d_imp, d_imp, 0.001, 0.5, 2.0]

    # ------------------------------------------------------------- physics
    @property
    def ratio(self) -> float:
        """r1 / r2: theta2 = ratio theta1."""
        return self.params.r1 / self.params.r2

    @property
    def effective_inertia(self) -> float:
        """Jeff = J1 + J2 (r1 / r2)^2, kg m^2: the reduced ODE is Jeff theta1'' = M."""
        return self.params.J1 + self.params.J2 * self.ratio**2

    def reduced_belt_force(self, torque: float) -> float:
        """F = J2 r1 M / (r2^2 Jeff) (N) while the torque M (N m) acts."""
        p = self.params
        return p.J2 * p.r1 * torque / (p.r2**2 * self.effective_inertia)

    def soft_constraint(self) -> dict[str, float]:
        """The soft belt constraint: A, R, k, b and the fraction ``carried`` at once (docs/labs/belt_drive.md)."""
        p = self.params
        d, tc = p.constraint_impedance, p.constraint_timeconst
        A = 1 / p.J2 + self.ratio**2 / p.J1
        R = (1 - d) / d * (1 / p.J1 + 1 / p.J2)
        # MuJoCo's reference acceleration is -b v' - d k' v with k' = 1 / (d tc)^2: the stiffness is d k'.
        k, b = 1 / (d * tc**2), 2 / (d * tc)
        return {"A": A, "R": R, "k": k, "b": b, "carried": A / (A + R)}

    def steady_slip(self, torque: float) -> float:
        """The slip a constant torque leaves, rad: ``R a0 / (A k)`` with ``a0 = -(r1/r2) M / J1``."""
        c = self.soft_constraint()
        return c["R"] * (-self.ratio * torque / self.params.J1) / (c["A"] * c["k"])

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        return (
            StatePort("theta1", "rad", "small wheel's angle", -1e6, 1e6, joint="theta1"),
            StatePort("theta2", "rad", "large wheel's angle", -1e6, 1e6, joint="theta2"),
            StatePort(
                "theta1_dot", "rad/s", "small wheel's angular velocity", -1e5, 1e5, joint="theta1", quantity="velocity"
            ),
            StatePort(
                "theta2_dot", "rad/s", "large wheel's angular velocity", -1e5, 1e5, joint="theta2", quantity="velocity"
            ),
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("torque", "N m", "torque M on the small wheel"),)

    def make_outputs(self) -> Sequence[OutputPort]:
        return (
            OutputPort("theta1", "rad", "small wheel's angle", sensor="theta1"),
            OutputPort("theta2", "rad", "large wheel's angle", sensor="theta2"),
        )

    def analytic_linearization(self, at: str = "rest") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reduced ODE ``Jeff theta1'' = M`` as (A, B, C) on ``[theta1, theta1']`` (the same at every point)."""
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / self.effective_inertia]]), np.eye(2)[:1]

    def derived_signals(self) -> Sequence[Port]:
        return (
            Port("theta1_reduced", "rad", "theta1 of the reduced ODE (J1 + J2 r1^2/r2^2) theta1'' = M"),
            Port("theta1_dot_reduced", "rad/s", "theta1' of the reduced ODE"),
            Port("theta1_error", "rad", "theta1 - theta1_reduced"),
            Port("slip", "rad", "theta2 - (r1/r2) theta1: the constraint's violation"),
            Port("belt_force", "N", "MuJoCo's constraint force on the large wheel / r2"),
            Port("belt_force_reduced", "N", "F of the reduced model"),
        )

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        h, J = episode.sample_time, self.effective_inertia
        m = self.mujoco_model()
        data = mujoco.MjData(m)
        dof2 = m.jnt_dofadr[m.joint("theta2").id]
        reduced: tuple[float, float] | None = None  # the reduced ODE's (theta1, theta1'), carried between blocks

        def compute(trajectory: Trajectory, start: int, stop: int) -> np.ndarray:
            nonlocal reduced
            X = trajectory.values("state")[start:stop]
            M = trajectory.values("input")[start:stop, 0]
            if reduced is None:
                reduced = (float(X[0, 0]), float(X[0, 2]))
            theta, omega = reduced
            out = np.empty((stop - start, 6))
            for i in range(stop - start):
                out[i, 0], out[i, 1] = theta, omega
                # Exact for the torque held over the sample.
                theta += omega * h + M[i] * h * h / (2 * J)
                omega += M[i] * h / J
                data.qpos[:], data.qvel[:], data.ctrl[0] = X[i, :2], X[i, 2:], M[i]
                mujoco.mj_forward(m, data)
                out[i, 4] = data.qfrc_constraint[dof2] / self.params.r2
            reduced = (theta, omega)
            out[:, 2] = X[:, 0] - out[:, 0]
            out[:, 3] = X[:, 1] - self.ratio * X[:, 0]
            out[:, 5] = [self.reduced_belt_force(v) for v in M]
            return out

        return compute


class BeltDriveTask(Task[BeltDriveParameters]):
    """A spin-up, a brake and coasting (``spin-up``): MuJoCo's belt against the reduced ODE."""

    default_scenario = "spin-up"
    tuning = Tuning("torque", 0.08, 0.12)
    variations = Variations(parameters={"J1": 0.1, "J2": 0.1, "r1": 0.1, "r2": 0.1})

    # -------------------------------------------------------------- scenarios
    def make_scenarios(self) -> Mapping[str, Scenario]:
        M = self.params.torque
        return {
            "spin-up": OpenLoopScenario(
                name="spin-up",
                description="torque M for 2 s, -M for 1 s, then coasting: MuJoCo's belt against the reduced ODE",
                duration=4.0,
                reference=Reference(()),
                spec=Spec(
                    (
                        Requirement("theta1_error", 1e-5, "<=", "derived.theta1_error", Bound()),
                        Requirement("constraint_violation", 2e-6, "<=", "derived.slip", Bound()),
                        Requirement("force_error", 0.03, "<=", "derived.belt_force"),
                    )
                ),
                inputs=Reference((M,), ((2.0, (-M,)), (3.0, (0.0,)))),
            ),
        }

    def default_controller(self, scenario: Scenario) -> OpenLoop:
        """The scenario's input schedule (no torque for a scenario without one)."""
        schedule = scenario.inputs if isinstance(scenario, OpenLoopScenario) else Reference((0.0,))
        return OpenLoop(schedule, float(self.params.control_period))

    @metric("rad", "largest |theta1 - theta1_reduced|")
    def theta1_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(np.abs(trajectory["derived.theta1_error"])))

    @metric("rad", "largest |theta2 - (r1/r2) theta1|")
    def constraint_violation(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(np.abs(trajectory["derived.slip"])))

    @metric("", "largest |F - F_reduced| / largest |F_reduced|")
    def force_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        reduced = trajectory["derived.belt_force_reduced"]
        scale = float(np.max(np.abs(reduced)))
        return float(np.max(np.abs(trajectory["derived.belt_force"] - reduced))) / scale if scale else math.nan


class BeltDrivePresentation(Presentation):
    """MuJoCo's wheels beside the reduced ODE, the slip and the belt's force."""

    def panels(self) -> list[tuple[str, list[str]]]:
        return [
            ("theta1: MuJoCo and the reduced ODE [rad]", ["state.theta1", "derived.theta1_reduced"]),
            ("wheel speeds [rad/s]", ["state.theta1_dot", "derived.theta1_dot_reduced", "state.theta2_dot"]),
            ("theta1 - reduced, and the slip [rad]", ["derived.theta1_error", "derived.slip"]),
            ("belt force [N]", ["derived.belt_force", "derived.belt_force_reduced"]),
            ("torque [N m]", ["input.torque"]),
        ]


class BeltDriveLab(Lab[BeltDriveParameters]):
    """Two wheels and a belt: MuJoCo's joint equality constraint against the reduced ODE (thesis 2.3)."""

    name = "belt_drive"
    page = "../docs/labs/belt_drive.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "belt transmission: an index-2 DAE as a MuJoCo equality constraint vs the reduced ODE (thesis 2.3)"
    parameter_type = BeltDriveParameters
    plant_type = BeltDrivePlant
    task_type = BeltDriveTask
    plant: BeltDrivePlant
    task: BeltDriveTask
    presentation_type = BeltDrivePresentation
