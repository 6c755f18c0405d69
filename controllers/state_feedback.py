"""LQ state feedback on a Kalman observer's estimate, in discrete time at the control rate.

Design in discrete time, not a discretized continuous design
-------------------------------------------------------------
The controller runs every ``sample_time`` s with its input held in between
(zero-order hold) and sees each measurement once per sample, with noise that
is a discrete sequence of known variance (the thesis: "the measurement noise is
used only in discrete time").  So both halves are designed for that sampled
system directly:

* the LQ gain minimizes the *continuous* cost ``integral (z^T Q1 z + u^T Q2 u)
  dt`` over piecewise-constant inputs, exactly (:func:`reglab.analysis.sampled_lq`);
  as ``sample_time -> 0`` it tends to the thesis's continuous gain, and at a
  finite rate it is the optimal gain for what actually runs, where emulating
  the continuous gain would lose margin as the rate drops;
* the Kalman observer uses the exact ZOH model, the continuous process noise
  integrated over a sample, and the per-sample measurement covariance ``R2``
  (:func:`reglab.analysis.sampled_kalman`); a continuous filter would need a noise
  intensity that sampled noise does not have.

The continuous design of the thesis (``L`` from (3.8)-(3.9)) is reported in
``design`` beside the discrete one, for comparison; what the two give for the
labs that use this controller, and the thesis's published gains:
docs/labs/pendulum.md and docs/labs/tanks.md.

Each sample does: measurement update ``xhat = xpred + M (y - y0 - C xpred)``,
control ``u = u0 - L xhat + Lr (r - r0)`` clamped to the input limits, then
the prediction ``xpred = Ad xhat + Bd (u - u0)`` with the clamped input, so a
saturated actuator does not corrupt the estimate.  All of it is in deviation
coordinates around the operating point ``(x0, u0, y0, r0)``.
"""

from __future__ import annotations

import functools
import re
from typing import Any

import control
import numpy as np
import scipy.linalg
from reglab.analysis import LQDesign, discrete_lq, lq, sampled_cost, sampled_kalman, sampled_lq, static_prefilter, zoh
from reglab.controllers.base import MemberLaw

from reglab.errors import ReglabError
from reglab.validation import as_matrix

__all__ = ["ObserverStateFeedback"]

_DEFAULT_LABEL = re.compile(r"^[uy]\[\d+\]$")


class ObserverStateFeedback(MemberLaw):
    """Discrete LQ state feedback with a static prefilter on a discrete Kalman observer.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous linear model in deviation coordinates (for example
        ``lab.linearize("upright")``); its outputs are the measured outputs.
    sample_time : float
        Control period in s.
    Q1, Q2 : array_like
        LQ weights on ``z = M x`` and on the input (continuous-time cost).
    R1 : array_like
        Intensity of the continuous process noise ``N v1``.
    R2 : array_like
        Covariance of the noise on each sample of the measured outputs.
    N : array_like, optional
        How the process noise enters the states (identity by default).
    M : array_like, optional
        The penalized signal ``z = M x`` of the LQ cost (identity by default).
    Mr : array_like, optional
        The controlled outputs ``Mr x`` that the reference sets (the plant's C
        by default).  The prefilter gives unit static gain from r to them.
    x0, u0, y0, r0 : array_like, optional
        The operating point: state, input, measured output and reference
        there (zeros by default).  Estimates are reported as ``x0 + xhat``.
    input_limits : (low, high), optional
        Input bounds the controller clamps to (and feeds the observer).
    integral_weight : float or array_like, optional
        Integral action: the LQ design is augmented with ``q[k+1] = q[k] + Ts (r - y)``
        (the integrated error of the *measured* outputs, so a model error
        cannot bias it; the references must then be the measured outputs) with
        weight ``integral_weight`` on q in the continuous cost.  While any
        input is clamped the integrators hold (conditional integration, the
        simplest anti-windup).
    """

    sample_time: float
    member_arrays = ("_W", "_P", "_pinv_C", "x0_rows", "y0_rows", "low", "high", "_w", "_v")

    def __init__(
        self,
        plant: control.StateSpace,
        sample_time: float,
        Q1,
        Q2,
        R1,
        R2,
        *,
        N=None,
        M=None,
        Mr=None,
        x0=None,
        u0=None,
        y0=None,
        r0=None,
        input_limits=None,
        integral_weight=None,
    ):
        if not isinstance(plant, control.StateSpace) or not control.isctime(plant, strict=True):
            raise ReglabError("plant must be a continuous-time control.StateSpace")
        n, nu, ny = plant.nstates, plant.ninputs, plant.noutputs
        Mr = plant.C if Mr is None else as_matrix(Mr, "Mr", vector="row")
        self.sample_time = float(sample_time)
        self.plant = plant
        self.lq_design = sampled_lq(plant, Q1, Q2, self.sample_time, M=M)
        self.kalman_design = sampled_kalman(plant, R1, R2, self.sample_time, N=N)
        self._lq_weights = (Q1, Q2, M)
        self.Ad, self.Bd = zoh(plant, self.sample_time)
        self.C = np.asarray(plant.C)
        self.L = self.lq_design.gain
        self.Lr = static_prefilter(control.ss(self.Ad, self.Bd, self.C, 0, self.sample_time), self.L, M=Mr)
        self.Li = np.zeros((nu, 0))
        self.integral_weight: np.ndarray | None = None
        if integral_weight is not None:
            self._design_integral(plant, Q1, Q2, M, Mr, integral_weight)
        self.filter_gain = self.kalman_design.filter_gain
        self.N = np.eye(n) if N is None else as_matrix(N, "N", vector="column")
        self.M = np.eye(n) if M is None else as_matrix(M, "M", vector="row")
        self.Mr = Mr

        def vector(value, size, name):
            v = np.zeros(size) if value is None else np.asarray(value, dtype=float).ravel()
            if v.shape != (size,):
                raise ReglabError(f"{name} must have {size} entries; got {v.size}")
            return v

        self.x0 = vector(x0, n, "x0")
        self.u0 = vector(u0, nu, "u0")
        self.y0 = vector(y0, ny, "y0")
        self.r0 = vector(r0, self.Lr.shape[1], "r0")
        if input_limits is None:
            low, high = np.full(nu, -np.inf), np.full(nu, np.inf)
        else:
            low, high = (vector(b, nu, "input_limits") for b in input_limits)
        # Per member (one row each): the bounds, the operating point's output, the observer's start.
        self.low, self.high = low[None, :], high[None, :]
        self.x0_rows, self.y0_rows = self.x0[None, :], self.y0[None, :]
        self._state_names = list(plant.state_labels)
        # Named plant channels become the controller's port declarations (python-control's default
        # labels, u[0] and y[0], name nothing).
        if not any(_DEFAULT_LABEL.match(n) for n in plant.output_labels):
            self.outputs = tuple(plant.output_labels)
        if not any(_DEFAULT_LABEL.match(n) for n in plant.input_labels):
            self.inputs = tuple(plant.input_labels)
        self.signal_names = tuple(f"innovation_{name}" for name in plant.output_labels)
        self.signal_units = {}
        self._fuse(n, nu, ny, self.Lr.shape[1])
        self.reset()

    def _design_integral(self, plant, Q1, Q2, M, Mr, integral_weight) -> None:
        """LQ on the plant augmented with the integrators of r - y, in discrete time.

        The plant part's weights are the sampled continuous cost (as without
        integral action); the integrators' weight is ``Ts * integral_weight``,
        the sampled cost of ``integral q^T Wi q dt`` to first order.
        """
        n, nu, ny = plant.nstates, plant.ninputs, plant.noutputs
        if Mr.shape != plant.C.shape or not np.allclose(Mr, plant.C):
            raise ReglabError("integral action integrates the measured outputs: the references must be them (Mr = C)")
        Wi = as_matrix(integral_weight, "integral_weight", vector="diag")
        if Wi.shape == (1, 1):
            Wi = Wi[0, 0] * np.eye(ny)
        if Wi.shape != (ny, ny):
            raise ReglabError(f"integral_weight must be a number or {ny}x{ny}; got shape {Wi.shape}")
        if np.linalg.eigvalsh((Wi + Wi.T) / 2).min() < 0:
            raise ReglabError("integral_weight must be positive semidefinite")
        ts = self.sample_time
        Qd, Q2d, Nd = sampled_cost(plant, Q1, Q2, ts, M=M)
        Aa = np.block([[self.Ad, np.zeros((n, ny))], [-ts * self.C, np.eye(ny)]])
        Ba = np.vstack([self.Bd, np.zeros((ny, nu))])
        Qa = scipy.linalg.block_diag(Qd, ts * Wi)
        Na = np.vstack([Nd, np.zeros((ny, nu))])
        La = discrete_lq(Aa, Ba, Qa, Q2d, N=Na, dt=ts).gain
        self.L, self.Li = La[:, :n], La[:, n:]
        self.Lr = static_prefilter(control.ss(self.Ad, self.Bd, self.C, 0, ts), self.L, M=Mr)
        self.integral_weight = Wi
        self.integral_poles = np.linalg.eigvals(Aa - Ba @ La)

    def _fuse(self, n: int, nu: int, ny: int, nr: int) -> None:
        """One sample as two matrix products (this runs every sample; numpy's per-call cost dominates).

        With ``w = [xpred - x0; y; r; 1]`` the first product gives
        ``v = [xhat (absolute); u (unclamped); 1; innovation]``; after clamping
        u in place, the second gives the next prediction from ``v[:n + nu + 1]``.
        """
        Mf, C, L, Lr = self.filter_gain, self.C, self.L, self.Lr
        ni = self.Li.shape[1]
        G = np.eye(n) - Mf @ C
        W = np.zeros((n + nu + 1 + ny, n + ni + ny + nr + 1))
        y_cols = slice(n + ni, n + ni + ny)
        # xhat = x0 + G xpred + Mf (y - y0)
        W[:n, :n], W[:n, y_cols], W[:n, -1] = G, Mf, self.x0 - Mf @ self.y0
        # u = u0 - L (xhat - x0) - Li q + Lr (r - r0)
        W[n : n + nu, :n], W[n : n + nu, y_cols] = -L @ G, -L @ Mf
        W[n : n + nu, n : n + ni] = -self.Li
        W[n : n + nu, n + ni + ny : n + ni + ny + nr] = Lr
        W[n : n + nu, -1] = self.u0 + L @ Mf @ self.y0 - Lr @ self.r0
        W[n + nu, -1] = 1.0
        # innovation = y - y0 - C xpred
        W[n + nu + 1 :, :n], W[n + nu + 1 :, y_cols], W[n + nu + 1 :, -1] = -C, np.eye(ny), -self.y0
        # xpred' = Ad (xhat - x0) + Bd (u - u0)
        P = np.zeros((n, n + nu + 1))
        P[:, :n], P[:, n : n + nu], P[:, -1] = self.Ad, self.Bd, -self.Ad @ self.x0 - self.Bd @ self.u0
        self._W, self._P = W[None], P[None]
        self._pinv_C = np.linalg.pinv(self.C)[None]
        self._sizes = (n, nu, ny, nr)
        self._ni = ni

    def reset(self) -> None:
        """Forget the previous run; the next measurement initializes the observer."""
        n, nu, ny, nr = self._sizes
        self._w = np.zeros((self.size, n + self._ni + ny + nr + 1))
        self._w[:, -1] = 1.0
        self._v = np.zeros((self.size, n + nu + 1 + ny))
        self._started = False
        self.state_estimates = self.x0_rows.copy()

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's sample: ``Y`` (members, outputs) and ``R`` (members, references) to the inputs.

        One sample is two matrix products per member (numpy's matmul over the stack of the members' own
        matrices, one matrix-vector product each), the input clamped in between.
        """
        n, nu, ny, _ = self._sizes
        ni = self._ni
        w = self._w
        if not self._started:
            # The first prediction is the smallest deviation consistent with
            # the first measurement: an observer started at the operating point
            # would see the whole initial offset as innovation and kick the
            # unmeasured states (and the input) with it.
            w[:, :n] = np.matmul(self._pinv_C, (Y - self.y0_rows)[:, :, None])[:, :, 0]
            self._started = True
        w[:, n + ni : n + ni + ny] = Y
        w[:, n + ni + ny : -1] = R
        v = np.matmul(self._W, w[:, :, None])[:, :, 0]
        u = v[:, n : n + nu]
        if ni:
            unclamped = u.copy()
        np.maximum(u, self.low, out=u)
        np.minimum(u, self.high, out=u)
        w[:, :n] = np.matmul(self._P, v[:, : n + nu + 1, None])[:, :, 0]
        if ni:
            # Conditional integration: a member's integrators hold while any of its inputs is clamped.
            held = (u == unclamped).all(axis=1)
            w[held, n : n + ni] += self.sample_time * (R[held] - Y[held])
        self._v = v
        self.state_estimates = v[:, :n]
        return u

    def signals_batch(self) -> np.ndarray:
        """The innovation ``y - C xpred`` of the latest sample, one entry per output, (members, outputs)."""
        return self._v[:, self._sizes[0] + self._sizes[1] + 1 :]

    def stackable(self, other: Any) -> bool:
        return (
            super().stackable(other)
            and other._sizes == self._sizes
            and other._ni == self._ni
            and other.sample_time == self.sample_time
            and not (self._started or other._started)
        )

    @functools.cached_property
    def continuous_lq(self) -> LQDesign:
        """The continuous-time LQ design for the same weights, for comparison (made when first asked for:
        a sweep's members never report their design)."""
        Q1, Q2, M = self._lq_weights
        return lq(self.plant, Q1, Q2, M=M)

    def _continuous_report(self) -> dict[str, Any]:
        # Asked for after a run: a failure here must not lose the run (it cannot fail where the sampled
        # design did not: an unreachable or unweighed continuous mode stays so when sampled).
        try:
            design = self.continuous_lq
        except ReglabError as exc:
            return {"L_continuous": f"none: {exc}"}
        return {"L_continuous": design.gain, "closed_loop_poles_continuous": design.poles}

    @property
    def design(self) -> dict[str, Any]:
        k = self.kalman_design
        return {
            "method": "discrete LQ (sampled continuous cost) + discrete Kalman observer, ZOH",
            "sample_time": self.sample_time,
            "states": self._state_names,
            "L": self.L,
            "Lr": self.Lr,
            "Q1": self.lq_design.Q1,
            "Q2": self.lq_design.Q2,
            "M": self.M,
            "Mr": self.Mr,
            "closed_loop_poles_z": self.lq_design.poles,
            "closed_loop_poles_s": np.log(self.lq_design.poles.astype(complex)) / self.sample_time,
            **self._continuous_report(),
            "K_predictor": k.gain,
            "K_filter": k.filter_gain,
            "R1": k.R1,
            "R2": k.R2,
            "N": self.N,
            "observer_poles_z": k.poles,
            "observer_poles_s": np.log(k.poles.astype(complex)) / self.sample_time,
            "operating_point": {"x0": self.x0, "u0": self.u0, "y0": self.y0, "r0": self.r0},
            **(
                {
                    "Li": self.Li,
                    "integral_weight": self.integral_weight,
                    "closed_loop_poles_with_integral_z": self.integral_poles,
                }
                if self._ni
                else {}
            ),
        }
