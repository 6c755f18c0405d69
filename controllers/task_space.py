"""Task-space PID control of a planar two-input arm: two PIDs in x and y, mapped to torques by a 2x2 matrix.

The thesis's robot arm (Hagernäs 2009, section 3.6.1) is controlled by two PID
controllers, one per tip coordinate, whose outputs are turned into the two
driven-link torques by the inverse of a matrix ``H`` that says how the tip
moves per driven-angle motion::

    v = [PID_x(x_ref, x3), PID_y(y_ref, y3)]         each PID_i = K2 (e_i + I_i + D_i)
    [u1, u2] = H^-1 v                                  torques in N m

Both controllers here take the measured points of the five-bar linkage as
their measurement, ``y = [x1, y1, x2, y2, x3, y3]`` (the elbows of driven
links 1 and 2, then the tip; m) and the tip reference ``r = [x_ref, y_ref]``
(m), and differ only in the matrix they invert:

* :class:`ThesisTaskSpacePID` inverts the thesis's
  ``H = [[y2 - y3, y1 - y3], [x3 - x2, x3 - x1]]`` (:func:`thesis_matrix`);
* :class:`JacobianTaskSpacePID` inverts the exact Jacobian ``J = d(x3, y3) /
  d(v1, v2)`` of the closed chain (:func:`closed_chain_jacobian`).

How they relate (derived in :func:`closed_chain_jacobian`): for driven links
hinged at a common base, ``J = K1 H`` exactly, with the scalar ``K1 = rho^2 /
(rho^2 + L2^2 - L1^2)`` (rho the tip's distance from the base), so ``H^-1 =
K1 J^-1`` and the thesis controller is the Jacobian controller with the
configuration-dependent gain ``K1 K2``.  What K1 is on the lab's arms, and
what that says about the thesis's argument: docs/labs/fivebar.md.

Through ``J^-1`` the controller has a plain meaning: ``J^-1 e`` is the
driven-angle change that removes the tip error e to first order, so the
Jacobian controller is a joint-space PID of gain K2 (N m per rad) on that
resolved angle error.  K2's unit is N m under both mappings (H's entries are
lengths: m per rad).

Near a singular matrix both degrade gracefully:

* **damped least squares**: the inverse is ``M^T (M M^T + lambda^2 I)^-1``
  with ``lambda^2 = lambda_max^2 (1 - (s_min / eps)^2)`` when the smallest
  singular value ``s_min`` falls below ``eps = dls_threshold * s_max``, and
  ``lambda_max = max_damping_ratio * eps`` (zero damping above the threshold,
  so the law is unchanged away from singularities and continuous at it); the
  largest gain of the damped inverse is then at most ``1 / (2 lambda)``
  instead of ``1 / s_min`` (damped least squares after Nakamura & Hanafusa
  1986 and Wampler 1986, with the damping switched on below a threshold as
  surveyed by Buss, *Introduction to inverse kinematics with Jacobian
  transpose, pseudoinverse and damped least squares methods*, 2004);
* **bounded torques**: a torque vector past the actuators' limits is scaled
  down as a whole (its direction kept, so the tip still moves towards the
  target), and the PIDs' integrators are told (back-calculation with the
  scaled task-space output), so they do not wind up.

Both report what they did: the signals ``rcond`` (``s_min / s_max``),
``damping`` (``lambda / s_max``; 1 when the matrix has no inverse at all) and
``saturation`` (the factor the torques were divided by, 1 when none), and the
counters ``damped_samples`` and ``saturated_samples`` with the first time each
happened (:attr:`TaskSpacePID.report`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Self

import numpy as np
from reglab.controllers.base import MemberLaw, one_member
from reglab.controllers.pid import PID

from reglab.errors import ReglabError
from reglab.validation import number

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Scenario

__all__ = [
    "JacobianTaskSpacePID",
    "TaskSpacePID",
    "ThesisTaskSpacePID",
    "closed_chain_jacobian",
    "damped_inverse",
    "thesis_matrix",
]


def thesis_matrix(y: np.ndarray) -> np.ndarray:
    """The thesis's H (m) from the measured points ``y = [x1, y1, x2, y2, x3, y3]`` (m).

    Column 1 is the direction the tip moves when v1 turns and v2 is held (the
    tip then circles elbow 2: perpendicular to ``(x3 - x2, y3 - y2)``),
    column 2 likewise for v2::

        H = [[y2 - y3, y1 - y3],
             [x3 - x2, x3 - x1]]

    ``det H = (p3 - p2) x (p3 - p1)`` (the z component of the cross product).  With rows of points
    ``y`` (members, 6), one matrix per row, (members, 2, 2).
    """
    Y = np.asarray(y, dtype=float)
    rows = Y.reshape(-1, 6)
    x1, y1, x2, y2, x3, y3 = (rows[:, k] for k in range(6))
    H = np.stack([np.stack([y2 - y3, y1 - y3], axis=1), np.stack([x3 - x2, x3 - x1], axis=1)], axis=1)
    return H if Y.ndim == 2 else H[0]


def closed_chain_jacobian(y: np.ndarray) -> np.ndarray:
    """The exact tip Jacobian ``d(x3, y3) / d(v1, v2)`` (m/rad) of the closed chain, from the measured points.

    With the driven links hinged at the origin, elbow i moves as
    ``dp_i = R p_i dv_i`` (R: rotation by +90 degrees), and the outer links
    keep their lengths: ``a . (dp3 - dp1) = 0`` and ``b . (dp3 - dp2) = 0``
    with ``a = p3 - p1``, ``b = p3 - p2``.  So::

        [a^T; b^T] dp3 = diag(a . R p1, b . R p2) [dv1, dv2]^T
        J = [a^T; b^T]^-1 diag(a . R p1, b . R p2)

    Solving the 2x2 system column by column gives ``J = K1 H`` with the same
    scalar in both columns, ``K1 = -(p1 x a) / (a x b) = (p2 x b) / (a x b)``,
    which for a common base equals ``rho^2 / (rho^2 + L2^2 - L1^2)``
    (``rho = |p3|``).  ``J`` is singular where H is (``a`` parallel to ``b``:
    the loop's two sides in line; there the formula above is 0 / 0 and the
    closed form of K1 is used) and also where ``K1 = 0`` (the tip at the base
    when ``L1 = L2`` folds the outer links back: the tip cannot move).  With rows of points
    ``y`` (members, 6), one Jacobian per row, (members, 2, 2).
    """
    Y = np.asarray(y, dtype=float)
    rows = Y.reshape(-1, 6)
    x1, y1, x2, y2, x3, y3 = (rows[:, k] for k in range(6))
    ax, ay, bx, by = x3 - x1, y3 - y1, x3 - x2, y3 - y2
    c1 = -ax * y1 + ay * x1  # a . R p1 = p1 x a
    c2 = -bx * y2 + by * x2  # b . R p2 = p2 x b
    det = ax * by - ay * bx  # a x b
    # a parallel to b (the driven links in line, or on top of each other): c1, c2 and det all vanish.
    # Their ratio K1 has the closed form rho^2 / (rho^2 + L2^2 - L1^2), with the lengths from the points.
    inline = np.abs(det) <= 1e-12 * (ax * ax + ay * ay + bx * bx + by * by)
    with np.errstate(divide="ignore", invalid="ignore"):
        # [a^T; b^T]^-1 = [[by, -ay], [-bx, ax]] / det
        J = np.stack([np.stack([by * c1, -ay * c2], axis=1), np.stack([-bx * c1, ax * c2], axis=1)], axis=1)
        J = J / det[:, None, None]
        if inline.any():
            rho2 = x3 * x3 + y3 * y3
            denominator = rho2 + ax * ax + ay * ay - x1 * x1 - y1 * y1
            K1 = rho2 / denominator
            # no velocity map at all where the denominator vanishes; the damped inverse copes
            singular = np.where((denominator == 0.0)[:, None, None], 0.0, K1[:, None, None] * thesis_matrix(rows))
            J = np.where(inline[:, None, None], singular, J)
    return J if Y.ndim == 2 else J[0]


def damped_inverse(matrix: np.ndarray, threshold: Any, max_damping_ratio: Any = 1.0) -> tuple[Any, Any, Any, Any]:
    """``(inverse, lambda, s_min, s_max)``: the damped least-squares inverse of a 2x2 matrix (or of a stack).

    ``lambda = 0`` (the exact inverse) while ``s_min >= eps = threshold * s_max``;
    below, ``lambda^2 = (max_damping_ratio * eps)^2 (1 - (s_min / eps)^2)``.
    A zero (or non-finite) matrix gives a zero inverse and ``lambda = inf``.  For a stack (members, 2, 2),
    ``threshold`` and ``max_damping_ratio`` are per member and each result has the member axis.
    """
    M = np.asarray(matrix, dtype=float)
    single = M.ndim == 2
    M = M.reshape(-1, 2, 2)
    B = M.shape[0]
    threshold = np.broadcast_to(np.asarray(threshold, dtype=float), (B,))
    ratios = np.broadcast_to(np.asarray(max_damping_ratio, dtype=float), (B,)).tolist()
    finite = np.isfinite(M).all(axis=(1, 2))
    u, s, vt = np.linalg.svd(np.where(finite[:, None, None], M, 0.0))
    s_max, s_min = s[:, 0].copy(), s[:, 1].copy()
    usable = finite & (s_max != 0.0)
    eps = threshold * s_max
    lam2 = np.zeros(B)
    for j in np.flatnonzero(usable & (s_min < eps)).tolist():
        # The rare damped member in Python's arithmetic: the one rounding for a row of one or of many.
        e = float(eps[j])
        lam2[j] = (ratios[j] * e) ** 2 * (1.0 - (float(s_min[j]) / e) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        gains = s / (s * s + lam2[:, None])
    inverses = (np.swapaxes(vt, 1, 2) * gains[:, None, :]) @ np.swapaxes(u, 1, 2)
    inverses[~usable] = 0.0
    lam = np.sqrt(lam2)
    lam[~usable] = math.inf
    s_min[~usable] = 0.0
    s_max[~finite] = math.inf
    if single:
        return inverses[0], float(lam[0]), float(s_min[0]), float(s_max[0])
    return inverses, lam, s_min, s_max


class TaskSpacePID(MemberLaw, ABC):
    """Two PIDs (x and y of the tip) mapped to two torques through the inverse of :meth:`task_matrix`.

    Parameters
    ----------
    sample_time : float
        Controller period in s.
    K2 : float
        Proportional gain in N m per rad of the resolved joint error ``M^-1 e``
        (M the matrix inverted, in m/rad: with ``M = J`` that is the
        driven-angle change that removes the tip error e to first order; with
        ``M = H`` it is K1 times that).
    Ti, Td : float
        Integral and derivative times in s (the thesis's ``dI/dt = e / Ti``,
        ``D = Td de/dt``); ``Ti = inf`` turns the integral off.
    Tf : float
        Time constant of the derivative's low-pass filter in s.
    torque_limits : (array, array)
        Lower and upper torque bounds in N m (the actuators' ranges).
    dls_threshold : float
        Damped least squares starts when ``s_min / s_max`` of the matrix falls
        below this (a reciprocal condition number).
    max_damping_ratio : float
        Largest damping as a fraction of ``eps = dls_threshold * s_max``.

    Notes
    -----
    The derivative acts on the measured tip only (PID setpoint weight
    ``c = 0``), not on the error as in the thesis's ``D = Td de/dt``: the
    two are the same for a constant target, and a step of the target then
    gives no derivative impulse.
    """

    sample_time: float

    signal_names = ("ex", "ey", "det_H", "rcond", "damping", "saturation")
    signal_units: Mapping[str, str] = MappingProxyType(
        {
            "ex": "m",
            "ey": "m",
            "det_H": "m^2",
            "rcond": "",
            "damping": "",
            "saturation": "",
        }
    )
    #: Name of the matrix this controller inverts (for reports).
    matrix_name = "M"
    member_arrays = (
        "torque_low",
        "torque_high",
        "thresholds",
        "damping_ratios",
        "damped_samples",
        "saturated_samples",
        "samples",
        "first_damped_time",
        "first_saturated_time",
        "largest_damping",
        "largest_saturation",
        "_signals",
    )

    def __init__(
        self,
        sample_time: float,
        K2: float,
        Ti: float,
        Td: float,
        *,
        Tf: float = 0.0,
        torque_limits: tuple[np.ndarray, np.ndarray] = (np.full(2, -np.inf), np.full(2, np.inf)),
        dls_threshold: float = 0.05,
        max_damping_ratio: float = 1.0,
    ):
        for name, value in (("K2", K2), ("Td", Td), ("Tf", Tf)):
            number(value, f"task-space PID {name}", low=0.0)
        # Ti = inf: no integral.
        number(Ti, "task-space PID Ti", low=0.0, low_open=True, unit="s", finite=False)
        number(dls_threshold, "dls_threshold", low=0.0, high=1.0, low_open=True, high_open=True)
        number(max_damping_ratio, "max_damping_ratio", low=0.0, high=10.0, low_open=True)
        low, high = (np.asarray(v, dtype=float).reshape(2) for v in torque_limits)
        if not np.all(low < 0) or not np.all(high > 0):
            raise ReglabError("torque_limits must bracket zero: (low < 0, high > 0) for both torques")
        self.sample_time = float(sample_time)
        self.K2, self.Ti, self.Td, self.Tf = float(K2), float(Ti), float(Td), float(Tf)
        self.torque_low, self.torque_high = low[None, :], high[None, :]
        self.dls_threshold, self.max_damping_ratio = float(dls_threshold), float(max_damping_ratio)
        self.thresholds, self.damping_ratios = np.array([self.dls_threshold]), np.array([self.max_damping_ratio])
        ki = 0.0 if math.isinf(self.Ti) else self.K2 / self.Ti
        self.pids = tuple(
            PID(self.K2, ki, self.K2 * self.Td, sample_time=self.sample_time, tf=self.Tf, b=1.0, c=0.0)
            for _ in range(2)
        )
        self.reset()

    @classmethod
    def for_lab(cls, lab: Lab, scenario: Scenario) -> Self:
        """This mapping with the settings of the lab's own task-space PID (its gains, limits, threshold)."""
        own = scenario.controller(lab)
        if isinstance(own, cls):
            return own
        if isinstance(own, TaskSpacePID):
            return cls(
                own.sample_time,
                own.K2,
                own.Ti,
                own.Td,
                Tf=own.Tf,
                torque_limits=(own.torque_low[0], own.torque_high[0]),
                dls_threshold=own.dls_threshold,
                max_damping_ratio=own.max_damping_ratio,
            )
        return super().for_lab(lab, scenario)

    # ------------------------------------------------------------ the matrix
    @abstractmethod
    def task_matrix(self, y: np.ndarray) -> np.ndarray:
        """The 2x2 matrix of tip motion per driven-angle motion whose inverse maps task effort to torques
        (one per row of points for rows, (members, 2, 2))."""

    # ------------------------------------------------------------ protocol
    def reset(self) -> None:
        for pid in self.pids:
            pid.reset()
        B = self.size
        self._signals = np.zeros((B, len(self.signal_names)))
        self.damped_samples = np.zeros(B, dtype=int)
        self.saturated_samples = np.zeros(B, dtype=int)
        self.samples = np.zeros(B, dtype=int)
        self.first_damped_time = np.full(B, math.nan)
        self.first_saturated_time = np.full(B, math.nan)
        self.largest_damping = np.zeros(B)
        self.largest_saturation = np.ones(B)

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's torques: ``Y`` (members, 6) the measured points, ``R`` (members, 2) the tip reference."""
        x3, y3, xr, yr = Y[:, 4:5], Y[:, 5:6], R[:, 0:1], R[:, 1:2]
        v = np.concatenate([self.pids[0].step_batch(t, x3, xr), self.pids[1].step_batch(t, y3, yr)], axis=1)
        inverse, lam, s_min, s_max = damped_inverse(self.task_matrix(Y), self.thresholds, self.damping_ratios)
        torque = np.matmul(inverse, v[:, :, None])[:, :, 0]
        # The largest factor by which a torque exceeds its limit on its own side.
        ratio = np.where(torque > 0, torque / self.torque_high, torque / self.torque_low)
        over = np.where(ratio[:, 1] > ratio[:, 0], ratio[:, 1], ratio[:, 0])  # max(), the first of equals
        scale = np.where(over > 1.0, over, 1.0)
        saturated = scale > 1.0
        if saturated.any():
            torque[saturated] = torque[saturated] / scale[saturated, None]
            # Back-calculation: the integrators see the task-space effort that was applied.
            applied = v[saturated] / scale[saturated, None]
            for column, pid in enumerate(self.pids):
                pid.integral[saturated] += (
                    pid.h[saturated] * pid.kt[saturated] * (applied[:, column] - v[saturated, column])
                )
            self.saturated_samples[saturated] += 1
            self.first_saturated_time[saturated & np.isnan(self.first_saturated_time)] = t
            self.largest_saturation = np.where(
                saturated & (scale > self.largest_saturation), scale, self.largest_saturation
            )
        # A zero or non-finite matrix (no inverse at all) reports as fully damped.
        proper = (s_max > 0) & (s_max < math.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            damping = np.where(proper, lam / s_max, 1.0)
            rcond = np.where(proper, s_min / s_max, 0.0)
        damped = lam > 0.0
        if damped.any():
            self.damped_samples[damped] += 1
            self.first_damped_time[damped & np.isnan(self.first_damped_time)] = t
            self.largest_damping = np.where(damped & (damping > self.largest_damping), damping, self.largest_damping)
        self.samples += 1
        x1, y1, x2, y2 = Y[:, 0], Y[:, 1], Y[:, 2], Y[:, 3]
        det_h = (Y[:, 4] - x2) * (Y[:, 5] - y1) - (Y[:, 5] - y2) * (Y[:, 4] - x1)  # (p3 - p2) x (p3 - p1)
        self._signals = np.stack([R[:, 0] - Y[:, 4], R[:, 1] - Y[:, 5], det_h, rcond, damping, scale], axis=1)
        return torque

    def signals_batch(self) -> np.ndarray:
        """Tip errors (m), det H (m^2), ``s_min / s_max``, damping ``lambda / s_max``, torque scale-down factor."""
        return self._signals

    def stackable(self, other: Any) -> bool:
        return (
            super().stackable(other)
            and other.sample_time == self.sample_time
            and not (self.samples.any() or other.samples.any())
            and all(a.stackable(b) for a, b in zip(self.pids, other.pids, strict=True))
        )

    @classmethod
    def stack(cls, members: Sequence[Any]) -> Any:
        out = super().stack(members)
        if out is not None and len(members) > 1:
            out.pids = tuple(PID.stack([m.pids[k] for m in members]) for k in range(2))
        return out

    @property
    def report(self) -> dict[str, Any]:
        """What the singularity handling and the torque bound did during the run."""
        return {
            "samples": one_member(self.samples),
            "damped_samples": one_member(self.damped_samples),
            "first_damped_time": one_member(self.first_damped_time),
            "largest_damping_ratio": one_member(self.largest_damping),
            "saturated_samples": one_member(self.saturated_samples),
            "first_saturated_time": one_member(self.first_saturated_time),
            "largest_saturation": one_member(self.largest_saturation),
        }

    @property
    def design(self) -> dict[str, Any]:
        return {
            "matrix": self.matrix_name,
            "K2": self.K2,
            "Ti": self.Ti,
            "Td": self.Td,
            "Tf": self.Tf,
            "kp": one_member(self.pids[0].kp),
            "ki": one_member(self.pids[0].ki),
            "kd": one_member(self.pids[0].kd),
            "kt": one_member(self.pids[0].kt),
            "torque_low": self.torque_low[0],
            "torque_high": self.torque_high[0],
            "dls_threshold": self.dls_threshold,
            "max_damping_ratio": self.max_damping_ratio,
            "sample_time": self.sample_time,
        }


class ThesisTaskSpacePID(TaskSpacePID):
    """The thesis's controller (3.6.1): ``[u1, u2] = H^-1 [K2 (e_x + I_x + D_x), K2 (e_y + I_y + D_y)]``."""

    matrix_name = "H"

    def task_matrix(self, y: np.ndarray) -> np.ndarray:
        return thesis_matrix(y)


class JacobianTaskSpacePID(TaskSpacePID):
    """The same two PIDs mapped through the exact closed-chain Jacobian: ``u = J^-1 v``."""

    matrix_name = "J"

    def task_matrix(self, y: np.ndarray) -> np.ndarray:
        return closed_chain_jacobian(y)
