"""Lab 6: the rotary (Furuta) pendulum, energy swing-up and LQ balance (thesis 3.7).

:class:`FurutaPlant` edits ``assets/mjcf/furuta.xml`` to the parameters
(:class:`FurutaParameters`; sets ``thesis`` and ``qube-servo-2``): rod 1 turns
about the vertical on hinge ``arm`` with rod 2, the arm, on its top, and rod 3,
the pendulum, swings on hinge ``pendulum`` at the arm's end.  The states
x1..x4 are those hinges' qpos and qvel, plus the motor's current where
:meth:`FurutaPlant.drive_with_dc_motor` makes the input a DC motor's voltage
(the QUBE); the output x2 is wrapped into [-pi, pi).  The plant also gives
the design models, :meth:`FurutaPlant.balance_model` (MuJoCo's linearization
at the upright) and :meth:`FurutaPlant.thesis_linear_model` (the thesis's 2D
model, finished), and the energies (3.18) of the true state as derived
signals (:meth:`FurutaPlant.energy_rows`, from the closed-form model of
:mod:`reglab.controllers.swingup`).  :class:`FurutaTask` defines the scenarios
``swingup``, ``balance`` and ``linear-vs-nonlinear``, their metrics, and the
default controller: the supervisor of :mod:`reglab.controllers.swingup`,
energy swing-up handing over to discrete LQ designed on ``balance_model``.
:class:`FurutaPresentation` plots the angles, the energies against the
swing-up's levels, the mode and the input; :class:`FurutaLab` ties them
together.

The physics, the parameter sets and their sources, the controller's design,
the scenarios' specs and where the thesis differs: docs/labs/furuta.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import control
import mujoco
import numpy as np
from reglab.analysis import lq, sampled_lq
from reglab.controllers.swingup import (
    BALANCE,
    EnergySwingUp,
    LinearStateFeedback,
    RotaryPendulumEnergy,
    SwingUpSupervisor,
    rotary_pendulum_energies,
    wrap_angle,
)
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.linearity import comparison_scenario
from reglab.model.parameters import Parameters, choice, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.plugins import make_dc_motor
from reglab.model.ports import InputPort, OutputPort, Port, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Disturbance, Episode, Reference, Scenario
from reglab.model.spec import Bound, FinalStretch, Line, Requirement, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory

__all__ = ["FurutaLab", "FurutaParameters", "FurutaPhysics"]

#: The thesis's rods (3.19): steel density (kg/m^3), square section (m), lengths (m).
RHO, WIDTH, LENGTH = 7700.0, 0.002, 1.0
ROD_MASS = RHO * WIDTH**2 * LENGTH  # kg, 0.0308 (the thesis omits RHO)
#: Solid-box inertias (kg m^2): across a rod about its centre, and about its own axis.
ROD_ACROSS = ROD_MASS * (LENGTH**2 + WIDTH**2) / 12.0
ROD_AXIAL = ROD_MASS * 2.0 * WIDTH**2 / 12.0

#: QUBE-Servo 2 (Quanser's parameter files): motor, hub, rotary arm, pendulum.
QUBE_RM, QUBE_KM, QUBE_LM, QUBE_JM = 8.4, 0.042, 1.16e-3, 4.0e-6
QUBE_HUB_MASS, QUBE_JH = 0.0106, 0.6e-6
QUBE_MR, QUBE_LR, QUBE_MP, QUBE_LP = 0.095, 0.085, 0.024, 0.129
QUBE_DR, QUBE_DP = 5e-4, 2e-5
#: Radius of a solid aluminium (2700 kg/m^3) rod of the pendulum's mass and length, m (about 4.7 mm).
QUBE_PENDULUM_RADIUS = math.sqrt(QUBE_MP / (2700.0 * math.pi * QUBE_LP))

UPRIGHT_BAND = math.radians(3.0)  # rad: the spec's |x2| bound
HOLD = 5.0  # s: how long the spec wants |x2| under the band


class FurutaPhysics(Physics):
    """Named physical quantities of the Furuta pendulum model."""

    def arm_angle(self) -> float:
        """x1, rad."""
        return float(self.named.data.qpos["arm"][0])

    def pendulum_angle(self) -> float:
        """x2, from the upward vertical, rad (not wrapped)."""
        return float(self.named.data.qpos["pendulum"][0])

    def pivot_position(self) -> np.ndarray:
        """World position of B, rod 3's hinge, m."""
        return self.named.data.site_xpos["B"].copy()

    def pendulum_centre(self) -> np.ndarray:
        """World position of G3, rod 3's centre of mass, m."""
        return self.named.data.site_xpos["G3"].copy()

    def tip_position(self) -> np.ndarray:
        """World position of C, rod 3's free end, m."""
        return self.named.data.site_xpos["C"].copy()


@dataclass(frozen=True)
class FurutaParameters(Parameters):
    """The Furuta pendulum's parameters; the defaults are the thesis's set (3.19; docs/labs/furuta.md)."""

    arm_mass: float = quantity(ROD_MASS, "kg", "rod 2 (the arm), m2", group="plant", low=1e-6, high=1e3)
    arm_length: float = quantity(LENGTH, "m", "rod 2, A to B, L2", group="plant", low=1e-3, high=10.0)
    arm_inertia: float = quantity(
        ROD_ACROSS + ROD_MASS * LENGTH**2 / 4,
        "kg m^2",
        "rod 2 about A, vertical axis, J2",
        group="plant",
        low=1e-12,
        high=1e3,
    )
    pendulum_mass: float = quantity(ROD_MASS, "kg", "rod 3 (the pendulum), m3", group="plant", low=1e-6, high=1e3)
    pendulum_length: float = quantity(
        LENGTH, "m", "rod 3, B to its tip, L3 (centre of mass at L3/2)", group="plant", low=1e-3, high=10.0
    )
    pendulum_inertia: float = quantity(
        ROD_ACROSS, "kg m^2", "rod 3 about its centre, across the rod, J3", group="plant", low=1e-12, high=1e3
    )
    pendulum_axial_inertia: float = quantity(
        ROD_AXIAL, "kg m^2", "rod 3 about its own axis", group="plant", low=0.0, high=1e3
    )
    column_inertia: float = quantity(
        ROD_AXIAL,
        "kg m^2",
        "what turns with the arm about the vertical: rod 1 / motor rotor and hub",
        group="plant",
        low=0.0,
        high=1e3,
    )
    column_mass: float = quantity(
        ROD_MASS,
        "kg",
        "rod 1 (no effect on the motion: it turns about its own axis)",
        group="plant",
        low=1e-6,
        high=1e3,
    )
    column_height: float = quantity(
        LENGTH, "m", "height of A above the base (no effect on the motion)", group="plant", low=1e-3, high=10.0
    )
    arm_damping: float = quantity(
        0.0, "N m s/rad", "viscous friction of the arm's bearing", group="plant", low=0.0, high=1e3
    )
    pendulum_damping: float = quantity(
        0.0, "N m s/rad", "viscous friction of the pendulum's hinge", group="plant", low=0.0, high=1e3
    )
    g: float = quantity(9.81, "m/s^2", "gravitational acceleration", group="plant", low=0.1, high=100.0)
    drive: Literal["torque", "dcmotor"] = choice(
        "torque", ("torque", "dcmotor"), "the input: a torque on rod 1, or a DC motor's voltage", group="plant"
    )
    input_limit: float = quantity(
        0.5, "N m or V", "the input's range +-input_limit (torque or voltage)", group="plant", low=1e-6, high=1e4
    )
    motor: Literal["plugin", "native"] = choice(
        "plugin",
        ("plugin", "native"),
        "with drive = dcmotor: reglab's C plugin reglab.dcmotor or MuJoCo's native <dcmotor>",
        group="plant",
    )
    motor_resistance: float = quantity(
        QUBE_RM, "ohm", "DC motor terminal resistance Rm", group="plant", low=1e-6, high=1e6
    )
    motor_constant: float = quantity(
        QUBE_KM, "N m/A", "DC motor torque and back-emf constant kt = km", group="plant", low=1e-6, high=1e3
    )
    motor_inductance: float = quantity(
        QUBE_LM, "H", "DC motor winding inductance Lm", group="plant", low=1e-9, high=1e3
    )
    timestep: float = quantity(0.001, "s", "physics time step", group="numerics", low=1e-6, high=0.01)
    control_period: float = quantity(0.005, "s", "controller sample time", group="controller", low=1e-4, high=0.1)
    switchvalue: float = quantity(
        0.1, "Er", "first energy level of the swing-up, a fraction of Er", group="controller", low=1e-4, high=10.0
    )
    energymultiplier: float = quantity(
        2.0, "1", "growth of the level at each reversal", group="controller", low=1.0, high=100.0
    )
    upperElevel: float = quantity(  # noqa: N815 (the thesis's name)
        1.02, "Er", "energy guard: input off at this energy (fraction of Er)", group="controller", low=1e-3, high=100.0
    )
    lowerElevel: float = quantity(  # noqa: N815 (the thesis's name)
        1.0,
        "Er",
        "energy guard: input back on below this energy (fraction of Er)",
        group="controller",
        low=0.0,
        high=100.0,
    )
    swingup_energy: Literal["available", "pendulum"] = choice(
        "available",
        ("available", "pendulum"),
        "the swing-up's energy: 'available' (free arm) or 'pendulum' (its own, for an arm friction stops)",
        group="controller",
    )
    controllerswitchvalue: float = quantity(
        0.2, "rad", "|x2| below which the supervisor switches to balance", group="controller", low=1e-3, high=1.5
    )
    fall_angle: float = quantity(
        0.6, "rad", "|x2| above which the supervisor falls back to swing-up", group="controller", low=1e-3, high=math.pi
    )
    q_arm: float = quantity(0.1, "1/rad^2", "LQ weight on x1", group="controller", low=0.0, high=1e9)
    q_pendulum: float = quantity(100.0, "1/rad^2", "LQ weight on x2", group="controller", low=1e-9, high=1e9)
    q_arm_rate: float = quantity(0.01, "s^2/rad^2", "LQ weight on x3", group="controller", low=0.0, high=1e9)
    q_pendulum_rate: float = quantity(1.0, "s^2/rad^2", "LQ weight on x4", group="controller", low=0.0, high=1e9)
    q_input: float = quantity(
        100.0, "1/(input unit)^2", "LQ weight on the input", group="controller", low=1e-12, high=1e12
    )
    push: float = quantity(
        0.12,
        "N m",
        "balance scenario: torque pulse on the pendulum's hinge (0.1 s)",
        group="scenario",
        low=-1e3,
        high=1e3,
    )

    def check(self) -> None:
        if not self.lowerElevel < self.upperElevel:
            raise ReglabError(
                f"lowerElevel = {self.lowerElevel:g} must be below upperElevel = {self.upperElevel:g} "
                "(the guard waits for the energy to fall from upper to lower)"
            )
        if not self.controllerswitchvalue < self.fall_angle:
            raise ReglabError(
                f"controllerswitchvalue = {self.controllerswitchvalue:g} rad must be below "
                f"fall_angle = {self.fall_angle:g} rad (the supervisor's hysteresis)"
            )
        if self.pendulum_axial_inertia > 2 * self.pendulum_inertia:
            raise ReglabError(
                f"pendulum_axial_inertia = {self.pendulum_axial_inertia:g} kg m^2 exceeds twice "
                f"pendulum_inertia = {self.pendulum_inertia:g} kg m^2, which no rigid body has; "
                "use at most 2 * pendulum_inertia"
            )
        ratio = self.control_period / self.timestep
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ReglabError(
                f"control_period = {self.control_period:g} s must be a whole multiple of timestep = {self.timestep:g} s"
            )


class FurutaPlant(MujocoPlantModel[FurutaParameters]):
    """The column, the arm and the pendulum, driven by a torque or the QUBE's DC motor."""

    mjcf = "furuta.xml"
    physics_class = FurutaPhysics
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {
        "upright": "pendulum balanced upright, everything at rest (unstable equilibrium)",
        "hanging": "pendulum hanging down at rest (stable equilibrium)",
    }

    # ------------------------------------------------------------------ model
    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        H, L2, L3 = p.column_height, p.arm_length, p.pendulum_length
        mjcf.option.gravity = [0.0, 0.0, -p.g]
        mjcf.option.timestep = p.timestep

        # Rod 1 turns about its own axis: only its inertia about z acts.
        rod1 = mjcf.body("rod1")
        rod1.mass = p.column_mass
        rod1.ipos = [0.0, 0.0, H / 2]
        across = max(p.column_mass * H**2 / 12, p.column_inertia, 1e-12)
        rod1.inertia = [across, across, max(p.column_inertia, 1e-15)]

        # Rod 2 turns about the vertical through the fixed point A: its inertia about A is all that acts.
        rod2 = mjcf.body("rod2")
        rod2.pos = [0.0, 0.0, H]
        rod2.mass = p.arm_mass
        rod2.ipos = [0.0, 0.0, 0.0]
        # (About its own axis it never turns: any small value will do.)
        rod2.inertia = [1e-6 * p.arm_inertia, p.arm_inertia, p.arm_inertia]

        rod3 = mjcf.body("rod3")
        rod3.pos = [L2, 0.0, 0.0]
        rod3.mass = p.pendulum_mass
        rod3.ipos = [0.0, 0.0, L3 / 2]
        rod3.inertia = [p.pendulum_inertia, p.pendulum_inertia, max(p.pendulum_axial_inertia, 1e-15)]
        for name, z in (("B", 0.0), ("G3", L3 / 2), ("C", L3)):
            mjcf.site(name).pos = [0.0, 0.0, z]

        mjcf.joint("arm").damping = [p.arm_damping, 0.0, 0.0]
        mjcf.joint("pendulum").damping = [p.pendulum_damping, 0.0, 0.0]

        # Geoms are drawn to scale with the apparatus (visual only).
        scale = max(H, L2, L3)
        mjcf.geom("rod1").size = [0.015 * scale, 0.015 * scale, H / 2]
        mjcf.geom("rod1").pos = [0.0, 0.0, H / 2]
        mjcf.geom("rod2").size = [L2 / 2, 0.012 * scale, 0.012 * scale]
        mjcf.geom("rod2").pos = [L2 / 2, 0.0, 0.0]
        mjcf.geom("rod3").size = [0.01 * scale, 0.01 * scale, L3 / 2]
        mjcf.geom("rod3").pos = [0.0, 0.0, L3 / 2]
        mjcf.geom("base").size = [0.12 * scale, 0.02 * scale, 0.0]
        mjcf.geom("floor").size = [2.5 * scale, 2.5 * scale, 0.1]
        mjcf.geom("floor").pos = [0.0, 0.0, -0.02 * scale]

        drive = mjcf.actuator("drive")
        if p.drive == "dcmotor":
            self.drive_with_dc_motor(mjcf.spec)
        drive.ctrlrange = [-p.input_limit, p.input_limit]

    def drive_with_dc_motor(self, spec: mujoco.MjSpec) -> None:
        """Make ``drive`` a DC motor on the arm's hinge, input its terminal voltage (V).

        ``motor = plugin``: reglab's engine plugin ``reglab.dcmotor`` (an
        explicit instance; its armature current is ``act[0]``).  ``motor =
        native``: MuJoCo 4's ``<dcmotor>`` with the same R, K and L (current in
        ``act[0]`` too).  Both are the ODE ``L di/dt = V - R i - K w``, torque
        ``K i``; they differ in how a step integrates it (see
        :meth:`balance_model`).
        """
        p = self.params
        make_dc_motor(
            spec,
            "drive",
            resistance=p.motor_resistance,
            inductance=p.motor_inductance,
            motorconst=p.motor_constant,
            kind=p.motor,
        )

    @property
    def plugins(self) -> bool:
        """Whether the model needs reglab's C plugins (the QUBE's motor as ``reglab.dcmotor``)."""
        return self.params.drive == "dcmotor" and self.params.motor == "plugin"

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        states = [
            StatePort("x1", "rad", "arm angle (rod 2)", -1e4, 1e4, joint="arm"),
            StatePort(
                "x2", "rad", "pendulum angle from the upward vertical (rod 3), not wrapped", -1e4, 1e4, joint="pendulum"
            ),
            StatePort("x3", "rad/s", "arm rate", -1e3, 1e3, joint="arm", quantity="velocity"),
            StatePort("x4", "rad/s", "pendulum rate", -1e3, 1e3, joint="pendulum", quantity="velocity"),
        ]
        if self.mujoco_model().na:
            states.append(StatePort("current", "A", "DC motor armature current", -1e3, 1e3, actuator="drive"))
        return states

    def make_inputs(self) -> Sequence[InputPort]:
        if self.params.drive == "dcmotor":
            return (InputPort("drive", "V", "DC motor terminal voltage"),)
        return (InputPort("drive", "N m", "torque on rod 1 about the vertical"),)

    def make_outputs(self) -> Sequence[OutputPort]:
        # x2 is wrapped, as the spec's angle is: upright after a full turn is upright (0), hanging is -pi.
        return (
            OutputPort("x1", "rad", "measured arm angle", sensor="x1"),
            OutputPort("x2", "rad", "measured pendulum angle from upright, wrapped", sensor="x2", wrap=True),
            OutputPort("x3", "rad/s", "measured arm rate", sensor="x3"),
            OutputPort("x4", "rad/s", "measured pendulum rate", sensor="x4"),
        )

    # ------------------------------------------------------------- the physics
    @property
    def pendulum_mgl(self) -> float:
        """m3 g l3, N m: the pendulum's largest gravity torque about B."""
        p = self.params
        return p.pendulum_mass * p.g * p.pendulum_length / 2

    @property
    def pendulum_pivot_inertia(self) -> float:
        """J_B = J3 + m3 l3^2, kg m^2: the pendulum's inertia about its hinge."""
        p = self.params
        return p.pendulum_inertia + p.pendulum_mass * (p.pendulum_length / 2) ** 2

    @property
    def reference_energy(self) -> float:
        """Er = 2 m3 g l3, J: the pendulum upright at rest, measured from hanging at rest."""
        return 2.0 * self.pendulum_mgl

    def thesis_linear_model(self) -> control.StateSpace:
        """The thesis's 2D model (3.20)-(3.21) linearized at the upright (docs/labs/furuta.md, "The plant").

        States x1..x4, input the torque on rod 2 (N m), outputs the four states.
        Uses the thesis's slender-rod inertias J2 = m2 L2^2 / 3, J3 = m3 L3^2 / 12
        and no friction, whatever the parameter set.
        """
        p = self.params
        m2, L2, m3, L3, g = p.arm_mass, p.arm_length, p.pendulum_mass, p.pendulum_length, p.g
        J2, J3, l3 = m2 * L2**2 / 3, m3 * L3**2 / 12, L3 / 2
        M = np.array([[J2 + m3 * L2**2, m3 * L2 * l3], [m3 * L2 * l3, J3 + m3 * l3**2]])
        K = np.array([[0.0, 0.0], [0.0, m3 * g * l3]])
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [Minv @ K, np.zeros((2, 2))]])
        B = np.concatenate([np.zeros(2), Minv[:, 0]]).reshape(4, 1)
        names = [s.name for s in self.states[:4]]
        return control.ss(A, B, np.eye(4), 0, states=names, inputs=["torque"], outputs=names)

    def balance_model(self) -> control.StateSpace:
        """MuJoCo's linearization at the upright in x1..x4 (for a DC motor, its current residualized).

        With ``reglab.dcmotor`` the 5-state linearization is the motor's ODE
        exactly.  MuJoCo's native ``<dcmotor>`` forces ``actearly``: its torque
        uses the current at the end of the step, integrated exactly over it,
        so its continuous linearization depends on the time step (the
        current's column scaled by ``exp(-Rm dt / Lm)``, 0.48 at 0.1 ms, and a
        direct path from the voltage to the accelerations,
        ``kt (1 - exp(-Rm dt / Lm)) / Rm``).  With ``di/dt = 0`` both motors
        leave the torque ``kt (V - km x3) / Rm`` exactly (``tests/test_furuta.py``).
        """
        plant = self.linearize("upright")
        if plant.nstates > 4:
            # The current settles in Lm / Rm (0.14 ms), far inside one control period: di/dt = 0.
            plant = control.modred(
                plant, elim_states=list(range(4, plant.nstates)), method="matchdc", warn_unstable=False
            )
        return plant

    # ------------------------------------------------------------ derived signals
    def derived_signals(self) -> Sequence[Port]:
        return (
            Port("x2_wrapped", "rad", "pendulum angle from upright, wrapped into [-pi, pi)"),
            Port("T1", "J", "rod 1's kinetic energy (3.18a)"),
            Port("T2", "J", "rod 2's kinetic energy J_A w2^2 / 2 (3.18b)"),
            Port("T3", "J", "rod 3's kinetic energy (3.18d)"),
            Port("V3", "J", "rod 3's potential energy from hanging (3.18e)"),
            Port("E", "J", "total energy T1 + T2 + T3 + V3"),
            Port("H", "kg m^2/s", "angular momentum about the vertical"),
            Port("E_available", "J", "E - H^2 / (2 J0): the energy the pendulum can use on a free arm"),
            Port("E_pendulum", "J", "J_B x4^2 / 2 + V3: the pendulum's own energy in the arm's frame"),
        )

    def energy_parameters(self) -> dict[str, float]:
        """The closed-form energy model's parameters, from the parameters (independent of the MJCF)."""
        p = self.params
        m3, L2, l3 = p.pendulum_mass, p.arm_length, p.pendulum_length / 2
        return {
            "upright_inertia": p.column_inertia + p.arm_inertia + m3 * L2**2 + p.pendulum_axial_inertia,
            "pivot_inertia": self.pendulum_pivot_inertia,
            "axial_inertia": p.pendulum_axial_inertia,
            "coupling": m3 * L2 * l3,
            "mgl": self.pendulum_mgl,
        }

    def energies(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """``[T1, T2, T3, V3, E, H, E_available, E_pendulum]`` at one state (see :meth:`energy_rows`)."""
        return self.energy_rows(np.concatenate([qpos, qvel])[None, :])[0]

    def energy_rows(self, X: np.ndarray) -> np.ndarray:
        """``[T1, T2, T3, V3, E, H, E_available, E_pendulum]`` of every row ``[x1, x2, x3, x4, ...]`` of ``X``.

        Energies in J, H in kg m^2/s, from the closed-form model the swing-up's energy model uses too
        (:func:`reglab.controllers.swingup.rotary_pendulum_energies`, with this lab's parameters): rod 1
        and the arm turn rigidly about the vertical (``T1 = J1 x3^2 / 2``, ``T2 = J_A x3^2 / 2``), the
        pendulum holds the rest of the kinetic energy.  ``tests/test_furuta.py`` checks them against
        MuJoCo's own energy and mass matrix.
        """
        p = self.params
        w1 = X[:, 2]
        energies = rotary_pendulum_energies(X[:, 1], w1, X[:, 3], **self.energy_parameters())
        T1 = 0.5 * p.column_inertia * w1 * w1
        T2 = 0.5 * p.arm_inertia * w1 * w1
        T3 = energies["kinetic"] - T1 - T2
        columns = ("potential", "total", "momentum", "available", "pendulum")
        return np.column_stack([T1, T2, T3, *(energies[c] for c in columns)])

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        def compute(trajectory: Trajectory, start: int, stop: int) -> np.ndarray:
            X = trajectory.values("state")[start:stop]
            out = np.empty((stop - start, 9))
            out[:, 0] = wrap_angle(X[:, 1])
            out[:, 1:] = self.energy_rows(X)
            return out

        return compute


class FurutaTask(Task[FurutaParameters]):
    """Swing up (``swingup``), stay up after a push (``balance``), and the linear model against MuJoCo."""

    default_scenario = "swingup"
    tuning = Tuning("q_pendulum", 80.0, 120.0)
    variations = Variations(
        parameters={
            "arm_mass": 0.1,
            "arm_length": 0.1,
            "arm_inertia": 0.1,
            "pendulum_mass": 0.1,
            "pendulum_length": 0.1,
            "pendulum_inertia": 0.1,
            "arm_damping": 0.1,
            "pendulum_damping": 0.1,
            "motor_resistance": 0.1,
            "motor_constant": 0.1,
        },
        initial_state={"x2": 0.02},
    )

    def energy_model(self) -> RotaryPendulumEnergy:
        """The swing-up's energy model: the plant's closed-form energies, pumping ``swingup_energy``."""
        return RotaryPendulumEnergy(
            **self.plant.energy_parameters(),  # type: ignore[attr-defined]
            measure=self.params.swingup_energy,
        )

    # -------------------------------------------------------------- scenarios
    def make_scenarios(self) -> Mapping[str, Scenario]:
        p, plant = self.params, self.plant
        assert isinstance(plant, FurutaPlant)
        limit = p.input_limit
        # Five periods of the hanging pendulum's small swings (about B, the arm held).
        capture_bound = round(5 * 2 * math.pi * math.sqrt(plant.pendulum_pivot_inertia / plant.pendulum_mgl), 1)
        hold = Requirement("upright_hold", HOLD, ">=", "derived.x2_wrapped", FinalStretch(UPRIGHT_BAND))
        command = Requirement("peak_command", limit, "<=", "signal.u_command", Bound())
        swingup = Spec(
            (
                Requirement("capture_time", capture_bound, "<=", "signal.mode"),
                hold,
                command,
            )
        )
        balance = Spec(
            (
                Requirement("capture_time", 0.1, "<=", "signal.mode"),
                Requirement("falls", 0.0, "<=", "signal.mode"),
                hold,
                command,
            )
        )
        return {
            "swingup": Scenario(
                name="swingup",
                description="hanging at rest: swing up, catch, balance",
                duration=capture_bound + 2.5 + HOLD,
                initial_state={"x2": math.pi},
                reference=Reference((), ()),
                spec=swingup,
            ),
            "balance": Scenario(
                name="balance",
                description="start 0.05 rad from upright, push the pendulum at t = 1 s for 0.1 s, keep it up",
                duration=1.1 + 3.0 + HOLD + 1.0,
                initial_state={"x2": 0.05},
                reference=Reference((), ()),
                spec=balance,
                disturbances=(Disturbance("push", "pendulum", p.push, 1.0, 1.1),),
            ),
            # Thesis chapter 4: released 0.05 rad from hanging, input held at zero, beside the linearization
            # (how far it holds: docs/labs/furuta.md).
            "linear-vs-nonlinear": comparison_scenario(
                plant,
                operating_point="hanging",
                direction={"x2": 1.0},
                amplitude=0.05,
                horizon=round(2 * 2 * math.pi * math.sqrt(plant.pendulum_pivot_inertia / plant.pendulum_mgl), 2),
                compared=("x2",),
                amplitudes=(0.01, 0.03, 0.1, 0.3, 1.0),
                unit="rad",
                description="released 0.05 rad from hanging, input held at zero, beside its linearization; "
                "linearization error against amplitude",
            ),
        }

    # -------------------------------------------------------------- control
    def default_controller(self, scenario: Scenario) -> SwingUpSupervisor:
        p = self.params
        Er = self.plant.reference_energy  # type: ignore[attr-defined]
        plant = self.plant.balance_model()  # type: ignore[attr-defined]
        Q1 = np.diag([p.q_arm, p.q_pendulum, p.q_arm_rate, p.q_pendulum_rate])
        Ts = p.control_period
        design = sampled_lq(plant, Q1, [[p.q_input]], Ts)
        info = {
            "method": "discrete LQ (sampled continuous cost) on MuJoCo's linearization at the upright",
            "Q1": design.Q1,
            "Q2": design.Q2,
            "closed_loop_poles_s": np.log(design.poles.astype(complex)) / Ts,
            "L_continuous": lambda: lq(plant, Q1, [[p.q_input]]).gain,
        }
        balance = LinearStateFeedback(design.gain, wrap=(0, 1), sample_time=Ts, info=info)
        swing_up = EnergySwingUp(
            self.energy_model(),
            p.input_limit,
            p.switchvalue * Er,
            p.energymultiplier,
            p.upperElevel * Er,
            p.lowerElevel * Er,
            sample_time=p.control_period,
        )
        return SwingUpSupervisor(
            swing_up,
            balance,
            p.controllerswitchvalue,
            p.fall_angle,
            angle_index=1,
            input_limit=p.input_limit,
            hold=(0,),
            sample_time=p.control_period,
            input_unit=self.plant.inputs[0].unit,
        )

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        """The LQ design's running cost, angles wrapped (so a pendulum upright after a turn costs nothing)."""
        p = self.params
        x1, x2 = wrap_angle(float(state[0])), wrap_angle(float(state[1]))
        return float(
            p.q_arm * x1 * x1
            + p.q_pendulum * x2 * x2
            + p.q_arm_rate * state[2] ** 2
            + p.q_pendulum_rate * state[3] ** 2
            + p.q_input * inputs[0] ** 2
        )

    def _captured(self, trajectory: Trajectory) -> np.ndarray:
        """Per sample, whether the pendulum is caught: the supervisor's mode, or (for a controller of one's own)
        |x2| below controllerswitchvalue."""
        if "signal.mode" in trajectory:
            return trajectory["signal.mode"] == BALANCE
        return np.abs(trajectory["derived.x2_wrapped"]) < self.params.controllerswitchvalue

    @metric("s", "the last switch to balance (the balance law holds from then to the end)")
    def capture_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        caught, t = self._captured(trajectory), trajectory.time
        if not caught[-1]:
            return math.inf
        left = np.flatnonzero(~caught)
        return float(t[left[-1] + 1]) if left.size else float(t[0])

    @metric("s", "the final stretch with |x2| < 3 degrees")
    def upright_hold(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t = trajectory.time
        outside = np.flatnonzero(~(np.abs(trajectory["derived.x2_wrapped"]) < UPRIGHT_BAND))
        return float(t[-1] - t[outside[-1]]) if outside.size else float(t[-1] - t[0])

    # Without the supervisor's u_command (a controller of one's own), the applied (clamped) input.
    @metric(lambda task: task.plant.inputs[0].unit, "largest |commanded input|, before the actuator's clamp")
    def peak_command(self, trajectory: Trajectory, scenario: Scenario) -> float:
        if "signal.u_command" in trajectory:
            return float(np.max(np.abs(trajectory["signal.u_command"])))
        return float(np.max(np.abs(trajectory["input.drive"])))

    @metric("", "falls back to swing-up")
    def falls(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.count_nonzero(np.diff(self._captured(trajectory).astype(int)) < 0))

    @metric("rad/s", "largest |x3|")
    def peak_arm_rate(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(np.abs(trajectory["state.x3"])))

    @metric("rad", "largest |x1 - x1(0)|")
    def arm_travel(self, trajectory: Trajectory, scenario: Scenario) -> float:
        x1 = trajectory["state.x1"]
        return float(np.max(np.abs(x1 - x1[0])))


class FurutaPresentation(Presentation):
    """The angles, the energies against the swing-up's levels, the mode and the input."""

    picture_view = (125.0, -20.0, 0.9)

    def lines(self, scenario: Scenario) -> Sequence[Line]:
        """The swing-up's energy levels and the supervisor's capture angle."""
        p = self.params
        Er = self.plant.reference_energy  # type: ignore[attr-defined]
        return (
            Line("upperElevel", "signal.swingup_energy", p.upperElevel * Er),
            Line("lowerElevel", "signal.swingup_energy", p.lowerElevel * Er),
            Line("Er", "signal.swingup_energy", Er),
            Line("controllerswitchvalue_upper", "derived.x2_wrapped", p.controllerswitchvalue),
            Line("controllerswitchvalue_lower", "derived.x2_wrapped", -p.controllerswitchvalue),
        )

    def panels(self) -> list[tuple[str, list[str]]]:
        unit = self.plant.inputs[0].unit
        panels = [
            ("pendulum angle x2, wrapped [rad]", ["derived.x2_wrapped"]),
            ("arm angle x1 [rad]", ["state.x1"]),
            ("rates [rad/s]", ["state.x3", "state.x4"]),
            (
                "energies and switching levels [J]",
                [
                    "signal.swingup_energy",
                    "signal.switchvalue",
                    "derived.E_available",
                    "derived.E_pendulum",
                    "derived.E",
                    "derived.V3",
                    "derived.T1",
                    "derived.T2",
                    "derived.T3",
                ],
            ),
            ("mode (0 swing-up, 1 balance)", ["signal.mode", "signal.guard"]),
            (f"input [{unit}]", ["signal.u_command", "input.drive"]),
        ]
        if self.plant.mujoco_model().na:
            panels.append(("armature current [A]", ["state.current"]))
        return panels


class FurutaLab(Lab[FurutaParameters]):
    """Rotary (Furuta) pendulum: energy swing-up, supervisor, LQ balance (thesis Lab 6)."""

    name = "furuta"
    page = "../docs/labs/furuta.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "rotary (Furuta) pendulum: energy swing-up and LQ balance (thesis 3.7)"
    parameter_type = FurutaParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {
        "thesis": {},
        "qube-servo-2": {
            "arm_mass": QUBE_MR,
            "arm_length": QUBE_LR,
            "arm_inertia": QUBE_MR * QUBE_LR**2 / 3,
            "pendulum_mass": QUBE_MP,
            "pendulum_length": QUBE_LP,
            "pendulum_inertia": QUBE_MP * QUBE_LP**2 / 12,
            "pendulum_axial_inertia": QUBE_MP * QUBE_PENDULUM_RADIUS**2 / 2,
            "column_inertia": QUBE_JM + QUBE_JH,
            "column_mass": QUBE_HUB_MASS,
            "column_height": 0.12,
            "arm_damping": QUBE_DR,
            "pendulum_damping": QUBE_DP,
            "drive": "dcmotor",
            "swingup_energy": "pendulum",
            "upperElevel": 1.1,
            "input_limit": 10.0,
            "timestep": 1e-4,
            "control_period": 0.002,
            "q_input": 4.0,
            "push": 0.006,
        },
    }
    default_parameter_set = "thesis"
    plant_type = FurutaPlant
    task_type = FurutaTask
    plant: FurutaPlant
    task: FurutaTask
    presentation_type = FurutaPresentation
