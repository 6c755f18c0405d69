"""Lab 5: the robot arm, a planar closed kinematic loop, under task-space PID control (thesis 3.6).

Four bars in one loop in the x-y plane, gravity off (``assets/mjcf/fivebar.xml``): two driven
links hinged at the base carry the torques M1, M2, and MuJoCo's ``<connect>`` holds the two
outer links' ends together at the tip.  The states are the hinge angles ``v1, e1, v2, e2`` and
their rates; the elbows and the tip are measured.

* The kinematics of (3.16) in closed form: :func:`tip_from_angles` (on a branch),
  :func:`angles_from_tip`, :func:`assemble` and :func:`elbow_rates` (a closed loop's angles and
  rates), :func:`loop_points`; :func:`tip_gain` (K1 of ``J = K1 H``), :func:`reduced_inertia`
  (from first principles) and :func:`workspace_annulus` (where the lab lets the tip go).
* :class:`FiveBarParameters`: the bars, actuators, branch, gains and targets;
  :class:`FiveBarLab` names the sets ``thesis`` and ``desk``.
* :class:`FiveBarPlant`: the MJCF edited for the parameters, its ports, the loop assembled at a
  tip (``qpos_at_tip``) and the gains that put three poles at -omega (``triple_pole_gains``);
  :class:`FiveBarPhysics` names its points.
* :class:`FiveBarTask`: the start assembled on the branch, the scenarios ``reach`` and
  ``waypoints`` (refused before the run where they leave the workspace), their metrics and spec,
  and the default controller, :class:`reglab.controllers.task_space.ThesisTaskSpacePID` (H^-1)
  or, with ``controller = "jacobian"``, :class:`~reglab.controllers.task_space.JacobianTaskSpacePID`.
* :class:`FiveBarPresentation`: the panels, and in the recording the loop, the tip's path, the
  targets and the workspace's rims.

The physics, the derivation of J = K1 H, the gains, the scenarios' specs and where the thesis
differs: docs/labs/fivebar.md.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from reglab.controllers.task_space import JacobianTaskSpacePID, TaskSpacePID, ThesisTaskSpacePID, closed_chain_jacobian
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.parameters import Parameters, choice, quantity
from reglab.model.physics import Physics
from reglab.model.plant_model import ModelSpec, MujocoPlantModel
from reglab.model.ports import InputPort, OutputPort, Port, ReferencePort, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Episode, Reference, Scenario
from reglab.model.spec import AfterEachStep, Bound, Requirement, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory

__all__ = [
    "FiveBarLab",
    "FiveBarParameters",
    "FiveBarPhysics",
    "angles_from_tip",
    "assemble",
    "elbow_rates",
    "loop_points",
    "reduced_inertia",
    "tip_from_angles",
    "tip_gain",
    "workspace_annulus",
]

#: Branch name -> sign: "left" puts driven link 1 counterclockwise of the line from the base to the tip.
BRANCHES = {"left": 1.0, "right": -1.0}
#: The spec's band around each target, m.
TARGET_BAND = 1e-3
#: The spec's bound on the loop's violation (distance between the two tip sites), m.
VIOLATION_BOUND = 1e-4


def _rot90(p: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors (last axis) by +90 degrees."""
    return np.stack([-p[..., 1], p[..., 0]], axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of a x b for 2-vectors on the last axis."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _wrap(angle: float) -> float:
    """Angle in [-pi, pi]."""
    return float(math.remainder(angle, 2 * math.pi))


# ----------------------------------------------------------------------------- kinematics
def tip_from_angles(v1: float, v2: float, L1: float, L2: float, branch: str = "left") -> np.ndarray:
    """The tip (x3, y3) in m for driven angles ``v1, v2`` (rad) on ``branch``: the forward kinematics (3.16).

    The two solutions of (3.16e, f) are the mirror images of each other in the
    line through the elbows p1, p2; ``branch = "left"`` is the one to the left
    of the directed line p1 -> p2, i.e. ``(p2 - p1) x (p3 - p1) > 0`` (and then
    ``det H < 0``).  With ``L2 >= L1`` that is the branch on which driven link 1
    lies counterclockwise of the line from the base to the tip.
    """
    sign = _branch_sign(branch)
    p1 = L1 * np.array([math.cos(v1), math.sin(v1)])
    p2 = L1 * np.array([math.cos(v2), math.sin(v2)])
    d = p2 - p1
    span = float(np.hypot(*d))
    if span >= 2 * L2:
        raise ReglabError(
            f"driven angles v1 = {v1:g}, v2 = {v2:g} rad put the elbows {span:g} m apart, more than 2 L2 = "
            f"{2 * L2:g} m: the loop cannot close; bring v1 and v2 closer"
        )
    if span < 1e-9 * L1:
        raise ReglabError(
            f"driven angles v1 = {v1:g}, v2 = {v2:g} rad put both elbows at one point: the tip is not determined "
            "(a singular configuration); use v1 != v2"
        )
    half = math.sqrt(L2 * L2 - span * span / 4)
    return (p1 + p2) / 2 + sign * half * _rot90(d) / span


def angles_from_tip(x3: float, y3: float, L1: float, L2: float, branch: str = "left") -> tuple[float, float]:
    """Driven angles ``(v1, v2)`` in (-pi, pi] rad that put the tip at ``(x3, y3)`` (m) on ``branch``.

    The elbows are the two intersections of the circle of radius L1 about the
    base and the circle of radius L2 about the tip; the branch says which
    driven link takes which (see :func:`tip_from_angles`).  Requires
    ``|L2 - L1| < |p3| < L1 + L2``.
    """
    sign = _branch_sign(branch)
    rho = math.hypot(x3, y3)
    if not (abs(L2 - L1) < rho < L1 + L2):
        raise ReglabError(
            f"tip ({x3:g}, {y3:g}) m is {rho:g} m from the base, outside the reachable annulus "
            f"({abs(L2 - L1):g}, {L1 + L2:g}) m of L1 = {L1:g} m, L2 = {L2:g} m"
        )
    along = (rho * rho + L1 * L1 - L2 * L2) / (2 * rho)
    across = math.sqrt(max(L1 * L1 - along * along, 0.0))
    ux, uy = x3 / rho, y3 / rho
    left = np.array([along * ux - across * uy, along * uy + across * ux])
    right = np.array([along * ux + across * uy, along * uy - across * ux])
    # Elbow 1 on the left of the base-to-tip line gives (p2 - p1) x (p3 - p1) of the sign of
    # rho^2 + L2^2 - L1^2 (positive whenever L2 >= L1).
    if sign * (rho * rho + L2 * L2 - L1 * L1) > 0:
        p1, p2 = left, right
    else:
        p1, p2 = right, left
    return math.atan2(p1[1], p1[0]), math.atan2(p2[1], p2[0])


def assemble(v1: float, v2: float, L1: float, L2: float, branch: str = "left") -> np.ndarray:
    """``qpos = [v1, e1, v2, e2]`` (rad) of the closed loop for driven angles v1, v2 on ``branch``.

    The elbow angles are the outer links' directions relative to their driven
    links, so that both outer links end exactly at the tip of (3.16).
    """
    p3 = tip_from_angles(v1, v2, L1, L2, branch)
    qpos = np.empty(4)
    for k, v in enumerate((v1, v2)):
        p = L1 * np.array([math.cos(v), math.sin(v)])
        qpos[2 * k] = v
        qpos[2 * k + 1] = _wrap(math.atan2(p3[1] - p[1], p3[0] - p[0]) - v)
    return qpos


def elbow_rates(qpos: np.ndarray, driven_rates: np.ndarray, L1: float, L2: float) -> np.ndarray:
    """``[e1_dot, e2_dot]`` (rad/s) that keep the loop closed for driven rates ``[v1_dot, v2_dot]`` (rad/s).

    Outer link k turns at ``(a_k x da_k/dt) / L2^2`` with ``a_k = p3 - p_k``
    and ``da_k/dt = J v_dot - R p_k v_k_dot``; its elbow angle is relative to
    its driven link.
    """
    points = loop_points(qpos, L1, L2)
    p1, p2, p3 = points["p1"], points["p2"], points["tip1"]
    y = np.concatenate([p1, p2, p3])
    tip_rate = closed_chain_jacobian(y) @ driven_rates
    rates = np.empty(2)
    for k, p in enumerate((p1, p2)):
        side = p3 - p
        side_rate = tip_rate - _rot90(p) * driven_rates[k]
        rates[k] = _cross(side, side_rate) / float(side @ side) - driven_rates[k]
    return rates


def loop_points(qpos: np.ndarray, L1: float, L2: float) -> dict[str, np.ndarray]:
    """Elbows ``p1, p2`` and the two outer links' ends ``tip1, tip2`` (m) from ``qpos = [v1, e1, v2, e2]``.

    ``qpos`` may be one state (shape (4,)) or rows of states (shape (n, 4));
    the loop's violation is ``|tip1 - tip2|``.
    """
    q = np.asarray(qpos, dtype=float)
    v1, e1, v2, e2 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    p1 = L1 * np.stack([np.cos(v1), np.sin(v1)], axis=-1)
    p2 = L1 * np.stack([np.cos(v2), np.sin(v2)], axis=-1)
    tip1 = p1 + L2 * np.stack([np.cos(v1 + e1), np.sin(v1 + e1)], axis=-1)
    tip2 = p2 + L2 * np.stack([np.cos(v2 + e2), np.sin(v2 + e2)], axis=-1)
    return {"p1": p1, "p2": p2, "tip1": tip1, "tip2": tip2}


def tip_gain(rho: float | np.ndarray, L1: float, L2: float) -> float | np.ndarray:
    """K1 of ``J = K1 H``: ``rho^2 / (rho^2 + L2^2 - L1^2)`` for the tip at distance rho (m) from the base."""
    rho2 = np.square(rho)
    return rho2 / (rho2 + L2 * L2 - L1 * L1)


def _branch_sign(branch: str) -> float:
    if branch not in BRANCHES:
        raise ReglabError(f"branch {branch!r} is not accepted; use one of {', '.join(BRANCHES)}")
    return BRANCHES[branch]


def reduced_inertia(qpos: np.ndarray, L1: float, L2: float, width: float, density: float) -> np.ndarray:
    """The loop's inertia matrix in the driven angles, ``T = v_dot^T M v_dot / 2`` (kg m^2), from first principles.

    Independent of MuJoCo: each bar is a box of length L, square cross section
    ``width`` and the given density (mass ``m = density width^2 L``, inertia
    about its centre ``m (L^2 + width^2) / 12``); a driven link turns about the
    base at ``v_k_dot``; an outer link's centre moves at ``(p_k_dot + p3_dot) / 2``
    and it turns at ``(a_k x a_k_dot) / L2^2`` (:func:`elbow_rates`), all linear
    in ``v_dot`` through the closed-chain Jacobian.
    """
    m1, m2 = density * width**2 * L1, density * width**2 * L2
    hinge = m1 * (L1**2 + width**2) / 12 + m1 * L1**2 / 4
    centre = m2 * (L2**2 + width**2) / 12
    points = loop_points(qpos, L1, L2)
    p3 = points["tip1"]
    J = closed_chain_jacobian(np.concatenate([points["p1"], points["p2"], p3]))
    M = hinge * np.eye(2)
    for k, p in enumerate((points["p1"], points["p2"])):
        P = np.zeros((2, 2))
        P[:, k] = _rot90(p)  # the elbow's velocity per driven rate
        G_centre = 0.5 * (P + J)
        g_turn = (_rot90(p3 - p) @ (J - P)) / L2**2
        M += m2 * G_centre.T @ G_centre + centre * np.outer(g_turn, g_turn)
    return M


def workspace_annulus(L1: float, L2: float) -> tuple[float, float]:
    """The radii (m) between which the lab lets the tip go: the reachable annulus less 5 % of L1 + L2 at each rim.

    Both rims are singular, and there the loop can pass from one branch to
    the other.  At the outer rim (and at the inner one when L2 > L1) the two
    driven links coincide: p1 = p2, the tip is not determined by v1 and v2,
    and det H = 0.  With L1 = L2 the inner rim is the base itself: the driven
    links point opposite ways (p1 = -p2), the tip sits at the elbows'
    midpoint, the two solutions of (3.16) meet, and H and J lose rank.  The
    margin keeps ``s_min / s_max`` of H at 0.05 or more in the thesis's arm
    (``s_min = rho / sqrt 2`` near the base).
    """
    margin = 0.05 * (L1 + L2)
    return abs(L2 - L1) + margin, L1 + L2 - margin


class FiveBarPhysics(Physics):
    """Named physical quantities of the five-bar model."""

    def driven_angles(self) -> np.ndarray:
        """``[v1, v2]`` in rad."""
        q = self.named.data.qpos
        return np.array([q["v1"][0], q["v2"][0]])

    def elbows(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (m) of elbow 1 and elbow 2 (x, y)."""
        x = self.named.data.site_xpos
        return x["elbow1"][:2].copy(), x["elbow2"][:2].copy()

    def tip(self) -> np.ndarray:
        """World position (m) of the tip, as the end of outer link 1 (x, y)."""
        return self.named.data.site_xpos["tip1"][:2].copy()

    def loop_violation(self) -> float:
        """Distance (m) between the two outer links' ends, which the connect constraint holds together."""
        x = self.named.data.site_xpos
        return float(np.linalg.norm(x["tip1"] - x["tip2"]))


def _segment_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance (m) from the base to the straight segment a -> b."""
    d = b - a
    length2 = float(d @ d)
    s = 0.0 if length2 == 0.0 else min(max(-float(a @ d) / length2, 0.0), 1.0)
    return float(np.hypot(*(a + s * d)))


@dataclass(frozen=True)
class FiveBarParameters(Parameters):
    """The arm's parameters; the defaults are the thesis's arm (see docs/labs/fivebar.md)."""

    L1: float = quantity(1.0, "m", "driven link length", group="plant", low=0.01, high=10.0)
    L2: float = quantity(1.0, "m", "outer link length (L2 >= L1)", group="plant", low=0.01, high=10.0)
    width: float = quantity(0.1, "m", "bar cross section, square side", group="plant", low=1e-3, high=1.0)
    density: float = quantity(7700.0, "kg/m^3", "bar density", group="plant", low=1.0, high=30000.0)
    torque_limit: float = quantity(
        4000.0, "N m", "actuator range +-torque_limit (spec: peak <= half)", group="plant", low=1e-6, high=1e7
    )
    branch: Literal["left", "right"] = choice(
        "left", ("left", "right"), "left: driven link 1 counterclockwise of the base-to-tip line", group="plant"
    )
    noise_width: float = quantity(
        0.0, "m", "measurement noise uniform in [-w/2, w/2] on every point", group="plant", low=0.0, high=0.1
    )
    controller: Literal["thesis", "jacobian"] = choice(
        "thesis",
        ("thesis", "jacobian"),
        "default controller: thesis (H^-1) or jacobian (exact J^-1)",
        group="controller",
    )
    K2: float = quantity(
        2400.0, "N m", "PID gain (per rad of resolved joint error)", group="controller", low=0.0, high=1e9
    )
    Ti: float = quantity(
        1.2, "s", "PID integral time (inf: no integral)", group="controller", low=1e-6, high=math.inf, finite=False
    )
    Td: float = quantity(0.4, "s", "PID derivative time", group="controller", low=0.0, high=1e3)
    Tf: float = quantity(
        0.04, "s", "time constant of the derivative's low-pass filter", group="controller", low=0.0, high=1e3
    )
    dls_threshold: float = quantity(
        0.05, "", "damped least squares below this s_min / s_max", group="controller", low=1e-6, high=0.9
    )
    control_period: float = quantity(0.01, "s", "controller sample time", group="controller", low=1e-3, high=0.1)
    start_x: float = quantity(0.0, "m", "tip at the start, x", group="scenario", low=-20.0, high=20.0)
    start_y: float = quantity(1.41421356237, "m", "tip at the start, y", group="scenario", low=-20.0, high=20.0)
    target_x: float = quantity(0.5, "m", "reach: the target, x", group="scenario", low=-20.0, high=20.0)
    target_y: float = quantity(1.0, "m", "reach: the target, y", group="scenario", low=-20.0, high=20.0)
    square_x: float = quantity(0.0, "m", "waypoints: centre of the square, x", group="scenario", low=-20.0, high=20.0)
    square_y: float = quantity(1.2, "m", "waypoints: centre of the square, y", group="scenario", low=-20.0, high=20.0)
    square_side: float = quantity(0.4, "m", "waypoints: side of the square", group="scenario", low=1e-3, high=20.0)
    dwell: float = quantity(8.0, "s", "time given to each target", group="scenario", low=0.01, high=1e4)
    time_bound: float = quantity(
        6.0, "s", "spec: within 1 mm of each target this long after it is set", group="scenario", low=0.0, high=1e4
    )
    timestep: float = quantity(0.001, "s", "physics time step", group="numerics", low=1e-5, high=0.001)

    def check(self) -> None:
        if self.L2 < self.L1:
            raise ReglabError(
                f"L2 = {self.L2:g} m is shorter than L1 = {self.L1:g} m; this lab needs L2 >= L1 "
                "(shorter outer links put a singular circle inside the workspace, where the thesis's H^-1 "
                "controller changes sign)"
            )
        if self.width > 0.5 * self.L1:
            raise ReglabError(
                f"width = {self.width:g} m is not slender next to L1 = {self.L1:g} m; use width <= L1 / 2"
            )
        if self.time_bound >= self.dwell:
            raise ReglabError(
                f"time_bound = {self.time_bound:g} s must be shorter than dwell = {self.dwell:g} s "
                "(the time each target is held)"
            )


class FiveBarPlant(MujocoPlantModel[FiveBarParameters]):
    """The five-bar linkage, its loop closed by an equality constraint, assembled analytically."""

    mjcf = "fivebar.xml"
    physics_class = FiveBarPhysics
    # The keyframes are the tip at the reach's start and target.
    also_reads = ("start_x", "start_y", "target_x", "target_y")
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {
        "start": "at rest with the tip at the reach scenario's start (start_x, start_y)",
        "target": "at rest with the tip at the reach scenario's target (target_x, target_y)",
    }

    # ------------------------------------------------------------------ model
    def edit_model(self, mjcf: ModelSpec) -> None:
        p = self.params
        L1, L2, w = p.L1, p.L2, p.width
        mjcf.option.timestep = p.timestep
        # Bars stacked one width apart in z: link1, outer1, outer2, link2 from the bottom.
        for name, length, level in (("link1", L1, -1.5), ("outer1", L2, -0.5), ("outer2", L2, 0.5), ("link2", L1, 1.5)):
            geom = mjcf.geom(name)
            geom.size = [length / 2, w / 2, w / 2]
            geom.pos = [length / 2, 0.0, level * w]
            geom.density = p.density
        for k in (1, 2):
            mjcf.body(f"outer{k}").pos = [L1, 0.0, 0.0]
            mjcf.site(f"elbow{k}").pos = [L1, 0.0, 0.0]
            mjcf.site(f"tip{k}").pos = [L2, 0.0, 0.0]
        for site in ("elbow1", "elbow2", "tip1", "tip2"):
            mjcf.site(site).size = [0.3 * w, 0.0, 0.0]
        pivot = mjcf.geom("pivot")
        pivot.size = [0.6 * w, 2.2 * w, 0.0]
        floor = mjcf.geom("floor")
        floor.size = [1.5 * (L1 + L2), 1.5 * (L1 + L2), 0.1]
        floor.pos = [0.0, 0.0, -3.0 * w]
        for motor in ("M1", "M2"):
            mjcf.actuator(motor).ctrlrange = [-p.torque_limit, p.torque_limit]
        # The operating points are the tip at the reach's start and target; a point outside the workspace
        # has none (the scenario that uses it says why).
        for name, x, y in (("start", p.start_x, p.start_y), ("target", p.target_x, p.target_y)):
            key = mjcf.key(name)
            try:
                key.qpos = list(self.qpos_at_tip(x, y))
            except ReglabError:
                mjcf.delete(key)

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        angles = (
            StatePort("v1", "rad", "driven link 1's angle from +x", -1e3, 1e3, joint="v1"),
            StatePort("e1", "rad", "outer link 1's angle relative to driven link 1", -1e3, 1e3, joint="e1"),
            StatePort("v2", "rad", "driven link 2's angle from +x", -1e3, 1e3, joint="v2"),
            StatePort("e2", "rad", "outer link 2's angle relative to driven link 2", -1e3, 1e3, joint="e2"),
        )
        rates = tuple(
            StatePort(f"{s.name}_dot", "rad/s", f"rate of {s.name}", -1e4, 1e4, joint=s.joint, quantity="velocity")
            for s in angles
        )
        return angles + rates

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("M1", "N m", "torque on driven link 1"), InputPort("M2", "N m", "torque on driven link 2"))

    def make_outputs(self) -> Sequence[OutputPort]:
        # The thesis's three position sensors, in the plane: entries 0 (x) and 1 (y) of each 3D framepos.
        w = self.params.noise_width
        points = (("1", "elbow1", "elbow 1"), ("2", "elbow2", "elbow 2"), ("3", "tip", "the tip"))
        return tuple(
            OutputPort(f"{axis}{k}", "m", f"measured {axis} of {what}", sensor=f"{sensor}[{j}]", noise_width=w)
            for k, sensor, what in points
            for j, axis in enumerate("xy")
        )

    def make_references(self) -> Sequence[ReferencePort]:
        inner, outer = workspace_annulus(self.params.L1, self.params.L2)
        return (
            ReferencePort(
                "x_ref", "m", f"tip target, x (the workspace: {inner:g} to {outer:g} m from the base)", -outer, outer
            ),
            ReferencePort("y_ref", "m", "tip target, y", -outer, outer),
        )

    # -------------------------------------------------------------- assembly
    def qpos_at_tip(self, x: float, y: float) -> np.ndarray:
        """``qpos`` with the tip at ``(x, y)`` (m) on the lab's branch (raises ReglabError outside the workspace)."""
        p = self.params
        v1, v2 = angles_from_tip(x, y, p.L1, p.L2, p.branch)
        return assemble(v1, v2, p.L1, p.L2, p.branch)

    def triple_pole_gains(self, omega: float, qpos: np.ndarray | None = None) -> dict[str, float]:
        """PID gains that put the closed loop's three poles at ``-omega`` (rad/s) for the heavier mode at ``qpos``.

        Through the exact ``J^-1`` the loop near a target is, mode by mode of the
        reduced inertia M (eigenvalue ``m``), ``m s^3 + K2 Td s^2 + K2 s + K2 / Ti``;
        ``(s + omega)^3`` gives ``K2 = 3 m omega^2``, ``Td = 1 / omega``,
        ``Ti = 3 / omega``.  The lighter mode then has faster, still well-damped
        poles.  ``qpos`` defaults to the start of the scenarios.
        """
        p = self.params
        if qpos is None:
            qpos = np.asarray(self.operating_point(None).qpos)
        heavy = float(np.linalg.eigvalsh(reduced_inertia(qpos, p.L1, p.L2, p.width, p.density))[-1])
        return {"K2": 3 * heavy * omega**2, "Td": 1 / omega, "Ti": 3 / omega}

    def derived_signals(self) -> Sequence[Port]:
        return (
            Port("tip_x", "m", "true tip x (end of outer link 1)"),
            Port("tip_y", "m", "true tip y"),
            Port("tip_error", "m", "distance from the true tip to the target"),
            Port("loop_violation", "m", "distance between the ends of the two outer links"),
            Port("branch", "", "+1 left, -1 right: sign of (p2 - p1) x (p3 - p1)"),
        )

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        return self._derived

    def _derived(self, trajectory: Trajectory, start: int, stop: int) -> np.ndarray:
        p = self.params
        points = loop_points(trajectory.values("state")[start:stop, :4], p.L1, p.L2)
        tip = points["tip1"]
        error = np.hypot(*(tip - trajectory.values("reference")[start:stop]).T)
        violation = np.hypot(*(points["tip1"] - points["tip2"]).T)
        branch = np.sign(_cross(points["p2"] - points["p1"], tip - points["p1"]))
        return np.column_stack([tip, error, violation, branch])


class FiveBarTask(Task[FiveBarParameters]):
    """One target (``reach``) and a square of them (``waypoints``), under the thesis's task-space PID."""

    default_scenario = "reach"
    tuning = Tuning("K2", 1920.0, 2880.0)
    variations = Variations(
        parameters={"L1": 0.1, "L2": 0.1, "width": 0.1, "density": 0.1},
        initial_state={"v1": 0.02, "v2": 0.02},
    )

    def initial_state(self, scenario: Scenario) -> np.ndarray:
        """The start, assembled analytically on the lab's branch so that the loop is closed at t = 0.

        ``scenario.initial_state`` gives the driven angles ``v1, v2`` (rad) and
        optionally their rates ``v1_dot, v2_dot`` (rad/s); the elbow angles and
        rates follow from the closed chain.  Elbow values given as well must
        agree with the assembly (to 1e-9 rad); an open loop would snap shut
        through a large transient.
        """
        p = self.params
        L1, L2 = p.L1, p.L2
        given = dict(scenario.initial_state)
        self.scenario_state(np.zeros(len(self.plant.states)), scenario)  # refuses a state name the arm does not have
        default = self.plant.operating_point(None).qpos
        v1 = float(given.get("v1", default[0] if default is not None else 0.0))
        v2 = float(given.get("v2", default[2] if default is not None else 0.0))
        qpos = assemble(v1, v2, L1, L2, p.branch)
        rho = float(np.hypot(*loop_points(qpos, L1, L2)["tip1"]))
        inner, outer = workspace_annulus(L1, L2)
        if not inner <= rho <= outer:
            raise ReglabError(
                f"scenario {scenario.name} starts with the tip {rho:g} m from the base on branch {p.branch}; "
                f"start it between {inner:g} and {outer:g} m"
            )
        driven_rates = np.array([float(given.get("v1_dot", 0.0)), float(given.get("v2_dot", 0.0))])
        rates = elbow_rates(qpos, driven_rates, L1, L2)
        qvel = np.array([driven_rates[0], rates[0], driven_rates[1], rates[1]])
        for j, key in ((1, "e1"), (3, "e2")):
            if key in given and abs(_wrap(float(given[key]) - qpos[j])) > 1e-9:
                raise ReglabError(
                    f"scenario {scenario.name}: {key} = {given[key]:g} rad does not close the loop (the assembly on "
                    f"branch {p.branch} gives {qpos[j]:.9g} rad); give only v1 and v2"
                )
            if f"{key}_dot" in given and abs(float(given[f"{key}_dot"]) - qvel[j]) > 1e-9 * (1 + abs(qvel[j])):
                raise ReglabError(
                    f"scenario {scenario.name}: {key}_dot = {given[f'{key}_dot']:g} rad/s does not keep the loop "
                    f"closed (the chain gives {qvel[j]:.9g} rad/s); give only v1_dot and v2_dot"
                )
        return np.concatenate([qpos, qvel])

    # -------------------------------------------------------------- scenarios
    def square_corners(self) -> np.ndarray:
        """The waypoints' square, corner by corner counterclockwise from the lower left (m), shape (4, 2)."""
        p = self.params
        c, h = np.array([p.square_x, p.square_y]), p.square_side / 2
        return c + h * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])

    def _check_path(self, scenario: str, points: list[tuple[str, np.ndarray]]) -> None:
        """Refuse, before any run, a start or target outside the workspace or a move that crosses its rim."""
        p = self.params
        inner, outer = workspace_annulus(p.L1, p.L2)
        accepted = f"keep the tip between {inner:g} and {outer:g} m from the base"
        for label, point in points:
            rho = float(np.hypot(*point))
            if not inner <= rho <= outer:
                raise ReglabError(
                    f"{scenario}: {label} ({point[0]:g}, {point[1]:g}) m is {rho:g} m from the base, outside the "
                    f"arm's workspace (L1 = {p.L1:g} m, L2 = {p.L2:g} m); {accepted}"
                )
        for (la, a), (lb, b) in itertools.pairwise(points):
            gap = _segment_distance(a, b)
            if gap < inner:
                raise ReglabError(
                    f"{scenario}: the move from {la} to {lb} passes {gap:g} m from the base, inside the singular "
                    f"inner rim where the loop can change branch; {accepted} along the straight line between targets"
                )

    def make_scenarios(self) -> Mapping[str, Scenario]:
        p = self.params
        start = np.array([p.start_x, p.start_y])
        target = np.array([p.target_x, p.target_y])
        self._check_path(
            "reach", [("the start (start_x, start_y)", start), ("the target (target_x, target_y)", target)]
        )
        corners = self.square_corners()
        labels = [f"corner {k + 1} of the square (square_x, square_y, square_side)" for k in range(4)]
        self._check_path("waypoints", [*zip(labels, corners, strict=True), (labels[0], corners[0])])
        dwell = p.dwell

        def spec() -> Spec:
            return Spec(
                (
                    Requirement("time_to_target", p.time_bound, "<=", "derived.tip_error", AfterEachStep(TARGET_BAND)),
                    Requirement(
                        "peak_loop_violation", VIOLATION_BOUND, "<=", "derived.loop_violation", Bound(symmetric=False)
                    ),
                    Requirement("peak_torque", p.torque_limit / 2, "<=", "input.M1", Bound(also=("input.M2",))),
                    Requirement("branch_changes", 0, "<=", "derived.branch"),
                )
            )

        def at(point: np.ndarray) -> dict[str, float]:
            qpos = self.plant.qpos_at_tip(*point)  # type: ignore[attr-defined]
            return {"v1": float(qpos[0]), "v2": float(qpos[2])}

        return {
            "reach": Scenario(
                name="reach",
                description="the tip swings in from the start to one target (thesis figs 3.19-3.20)",
                duration=dwell,
                initial_state=at(start),
                reference=Reference(tuple(target)),
                spec=spec(),
            ),
            "waypoints": Scenario(
                name="waypoints",
                description="the tip traces a square corner by corner, each corner held for dwell s",
                duration=4 * dwell,
                initial_state=at(corners[0]),
                reference=Reference(
                    tuple(corners[1]), tuple((k * dwell, tuple(corners[(k + 1) % 4])) for k in range(1, 4))
                ),
                spec=spec(),
            ),
        }

    # -------------------------------------------------------------- control
    def default_controller(self, scenario: Scenario) -> TaskSpacePID:
        p = self.params
        cls = ThesisTaskSpacePID if p.controller == "thesis" else JacobianTaskSpacePID
        return cls(
            p.control_period,
            p.K2,
            p.Ti,
            p.Td,
            Tf=p.Tf,
            torque_limits=self.plant.input_limits,
            dls_threshold=p.dls_threshold,
        )

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        """``|tip - target|^2 / (L1 + L2)^2 + 0.01 |u|^2 / torque_limit^2`` (dimensionless; minus the dm_env reward)."""
        p = self.params
        tip = loop_points(np.asarray(state[:4]), p.L1, p.L2)["tip1"]
        error = float(np.sum((tip - np.asarray(reference)) ** 2)) / (p.L1 + p.L2) ** 2
        return error + 0.01 * float(np.sum(np.square(inputs))) / p.torque_limit**2

    # -------------------------------------------------------------- metrics
    def target_segments(self, trajectory: Trajectory, scenario: Scenario) -> list[tuple[float, float, np.ndarray]]:
        """``(set at, held until, target)`` for each target of the scenario that the run reached (s, s, m)."""
        ref = scenario.reference
        times = [0.0, *ref.step_times()]
        targets = [np.array(ref.initial), *(np.array(v) for _, v in ref.steps)]
        t_end = float(trajectory.time[-1]) + trajectory.sample_time
        ends = [*times[1:], t_end]
        return [(a, min(b, t_end), x) for a, b, x in zip(times, ends, targets, strict=True) if a <= trajectory.time[-1]]

    def _targets(self, trajectory: Trajectory, scenario: Scenario) -> tuple[float, list[float]]:
        """The longest time to a target (inf: never held), and the distance from each target when the next one came."""
        t = trajectory.time
        error = trajectory["derived.tip_error"]
        worst, finals = 0.0, []
        for t0, t1, _ in self.target_segments(trajectory, scenario):
            inside = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
            ts, es = t[inside], error[inside]
            outside = np.flatnonzero(es > TARGET_BAND)
            if outside.size == 0:
                took = 0.0
            elif outside[-1] == es.size - 1:
                took = math.inf  # still outside when the next target came (or the run ended)
            else:
                took = float(ts[outside[-1] + 1] - t0)
            worst = max(worst, took)
            finals.append(float(es[-1]))
        return worst, finals

    @metric("s", "latest entry into 1 mm of each target, for good, after the target is set")
    def time_to_target(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return self._targets(trajectory, scenario)[0]

    @metric("m", "largest distance from a target when the next one is set (or the run ends)")
    def final_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return max(self._targets(trajectory, scenario)[1])

    @metric("m", "largest distance between the two ends of the loop at the tip")
    def peak_loop_violation(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(trajectory["derived.loop_violation"]))

    @metric("N m", "largest |M1|, |M2|")
    def peak_torque(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.max(np.abs(trajectory.values("input"))))

    @metric("", "times the loop left its branch")
    def branch_changes(self, trajectory: Trajectory, scenario: Scenario) -> float:
        branch = trajectory["derived.branch"]
        sign = BRANCHES[self.params.branch]
        return float(np.count_nonzero(np.diff(branch) != 0) + np.count_nonzero(branch[:1] != sign))

    # The task-space PIDs' singularity report (NaN for a controller that does not report it).
    @metric("", "fraction of samples with damped least squares on (NaN: not reported)")
    def damped_fraction(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.mean(trajectory["signal.damping"] > 0)) if "signal.damping" in trajectory else math.nan

    @metric("", "fraction of samples with the torques scaled down (NaN: not reported)")
    def saturated_fraction(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.mean(trajectory["signal.saturation"] > 1)) if "signal.damping" in trajectory else math.nan

    @metric("", "smallest s_min / s_max of the inverted matrix (NaN: not reported)")
    def min_rcond(self, trajectory: Trajectory, scenario: Scenario) -> float:
        return float(np.min(trajectory["signal.rcond"])) if "signal.damping" in trajectory else math.nan


class FiveBarPresentation(Presentation):
    """The tip beside its target, the loop's closure and branch, the singularity handling; the loop drawn."""

    picture_view = (90.0, -89.0, 0.9)  # a planar mechanism: seen from above

    def panels(self) -> list[tuple[str, list[str]]]:
        return [
            ("tip x [m]", ["derived.tip_x", "output.x3", "reference.x_ref"]),
            ("tip y [m]", ["derived.tip_y", "output.y3", "reference.y_ref"]),
            ("distance to the target [m]", ["derived.tip_error", "signal.ex", "signal.ey"]),
            ("torques [N m]", ["input.M1", "input.M2"]),
            ("loop violation [m]", ["derived.loop_violation"]),
            ("branch", ["derived.branch"]),
            ("det H [m^2]", ["signal.det_H"]),
            ("singularity handling", ["signal.rcond", "signal.damping", "signal.saturation"]),
            ("angles [rad]", ["state.v1", "state.v2", "state.e1", "state.e2"]),
        ]

    # -------------------------------------------------------------- recording
    def _overlay_z(self) -> float:
        # Just above the top bar (link 2 spans 1 to 2 widths above the plane of the sites).
        return 2.2 * self.params.width

    def record_block(self, rec, trajectory: Trajectory, start: int, stop: int) -> None:
        import rerun as rr

        from reglab.recording.recorder import FRAME_RATE

        stride = max(1, round(1.0 / (FRAME_RATE * trajectory.sample_time)))
        rows = np.arange(start + (-start) % stride, stop, stride)
        if rows.size == 0:
            return
        p = self.params
        z = self._overlay_z()
        points = loop_points(trajectory.values("state")[rows, :4], p.L1, p.L2)

        def lift(xy: np.ndarray) -> np.ndarray:
            return np.column_stack([xy, np.full(len(xy), z)])

        indexes = [
            rr.TimeColumn("step", sequence=rows.astype(np.int64)),
            rr.TimeColumn("sim_time", duration=np.array(trajectory.time[rows], dtype=np.float64)),
        ]
        ones = np.ones(rows.size, dtype=np.int64)
        rec.send_columns(
            "/world/tip", indexes=indexes, columns=rr.Points3D.columns(positions=lift(points["tip1"])).partition(ones)
        )
        rec.send_columns(
            "/world/target",
            indexes=indexes,
            columns=rr.Points3D.columns(positions=lift(trajectory.values("reference")[rows])).partition(ones),
        )
        origin = np.zeros((rows.size, 2))
        chain = np.stack([origin, points["p1"], points["tip1"], points["tip2"], points["p2"], origin], axis=1)
        strips = np.concatenate([chain, np.full((*chain.shape[:2], 1), z)], axis=2)
        rec.send_columns(
            "/world/loop", indexes=indexes, columns=rr.LineStrips3D.columns(strips=list(strips)).partition(ones)
        )

    def record_final(self, rec, trajectory: Trajectory, scenario: Scenario) -> None:
        import rerun as rr

        p = self.params
        z = self._overlay_z()
        path = np.column_stack([trajectory["derived.tip_x"], trajectory["derived.tip_y"], np.full(len(trajectory), z)])
        rec.log("/world/tip_path", rr.LineStrips3D([path], colors=[[40, 160, 60]]), static=True)
        segments = self.task.target_segments(trajectory, scenario)  # type: ignore[attr-defined]
        targets = np.array([[*x, z] for _, _, x in segments])
        rec.log(
            "/world/targets",
            rr.Points3D(
                targets,
                radii=0.3 * p.width,
                colors=[[200, 40, 40]],
                labels=[f"target {k + 1}" for k in range(len(targets))],
            ),
            static=True,
        )
        angle = np.linspace(0.0, 2 * math.pi, 181)
        circle = np.column_stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)])
        rims = [circle * [r, r, 0.0] + [0.0, 0.0, z] for r in workspace_annulus(p.L1, p.L2)]
        rec.log("/world/workspace", rr.LineStrips3D(rims, colors=[[120, 120, 120]]), static=True)


class FiveBarLab(Lab[FiveBarParameters]):
    """The thesis's robot arm: a closed loop of four bars driven at the base, tip under task-space PID (Lab 5)."""

    name = "fivebar"
    page = "../docs/labs/fivebar.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "robot arm, a closed kinematic loop: task-space PID through H^-1 (thesis 3.6)"
    parameter_type = FiveBarParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {
        # Hagernäs's arm: 1 m bars of 0.1 m square steel (77 kg each); gains for three poles at -2.5 rad/s.
        "thesis": {},
        # A desk-sized arm: 15 cm and 20 cm aluminium bars, 2 cm square; gains for three poles at -8 rad/s.
        "desk": {
            "L1": 0.15,
            "L2": 0.2,
            "width": 0.02,
            "density": 2700.0,
            "torque_limit": 4.0,
            "start_y": 0.275624267,
            "target_x": 0.08,
            "target_y": 0.2,
            "square_y": 0.22,
            "square_side": 0.08,
            "dwell": 3.0,
            "time_bound": 2.0,
            "K2": 2.0,
            "Ti": 0.375,
            "Td": 0.125,
            "Tf": 0.0125,
        },
    }
    default_parameter_set = "thesis"
    max_duration = 1e4
    plant_type = FiveBarPlant
    task_type = FiveBarTask
    plant: FiveBarPlant
    task: FiveBarTask
    presentation_type = FiveBarPresentation
