"""Linearization of MuJoCo models at an operating point.

The state is MuJoCo's tangent-space state ``x = [dq, qvel, act]`` (``2 nv + na``
entries): positions are perturbed through ``mj_integratePos`` and compared
through ``mj_differentiatePos``, so ball and free joints (whose qpos are
quaternions) linearize correctly.  The input is ``ctrl``; the output is the
chosen sensors' ``sensordata``.

* :func:`linearize` gives the continuous model ``dx/dt = A x + B u``,
  ``y = C x + D u`` by central differences of the continuous dynamics
  ``f(x, u) = [qvel, qacc, act_dot]`` evaluated by ``mj_forward``.  Truncation
  error is O(h^2) and round-off O(eps_machine / h); the default relative step
  h = 1e-6 balances them near 1e-10 relative.
* :func:`linearize_discrete` gives MuJoCo's own one-step map through
  ``mjd_transitionFD``, composed over several physics steps when ``dt`` is a
  multiple of the time step (the input held constant: zero-order hold).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import mujoco
import numpy as np

from reglab.errors import ReglabError
from reglab.validation import number, sample_time

__all__ = ["OperatingPoint", "continuous_dynamics", "linearize", "linearize_discrete", "sensor_indices"]


@dataclass(frozen=True)
class OperatingPoint:
    """A point ``(qpos, qvel, act, ctrl)`` to linearize at; ``None`` fields take the model's defaults.

    ``qpos`` defaults to ``qpos0``, ``qvel`` and ``act`` to zero, ``ctrl`` to zero.
    """

    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None
    act: np.ndarray | None = None
    ctrl: np.ndarray | None = None
    name: str = ""
    description: str = field(default="", compare=False)

    @classmethod
    def from_keyframe(cls, model: mujoco.MjModel, name: str, description: str = "") -> OperatingPoint:
        """The model's keyframe ``name`` (its ``qpos``, ``qvel``, ``act`` and ``ctrl``) as an operating point."""
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
        if key < 0:
            known = [model.key(k).name for k in range(model.nkey)]
            raise ReglabError(f"the model has no keyframe {name!r}; it has {', '.join(known) or 'none'}")
        return cls(
            qpos=model.key_qpos[key].copy(),
            qvel=model.key_qvel[key].copy(),
            act=model.key_act[key].copy(),
            ctrl=model.key_ctrl[key].copy(),
            name=name,
            description=description,
        )

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write this point into ``data`` (which is reset first)."""
        mujoco.mj_resetData(model, data)
        for attr, size in (("qpos", model.nq), ("qvel", model.nv), ("act", model.na), ("ctrl", model.nu)):
            value = getattr(self, attr)
            if value is None:
                continue
            value = np.asarray(value, dtype=float).ravel()
            if value.shape != (size,):
                raise ReglabError(f"operating point {attr} must have {size} entries for this model; got {value.size}")
            if not np.all(np.isfinite(value)):
                raise ReglabError(f"operating point {attr} must be finite")
            getattr(data, attr)[:] = value

    def to_dict(self, model: mujoco.MjModel) -> dict:
        """The point with defaults filled in, as plain lists (for JSON)."""
        data = mujoco.MjData(model)
        self.apply(model, data)
        return {
            "name": self.name,
            "qpos": data.qpos.tolist(),
            "qvel": data.qvel.tolist(),
            "act": data.act.tolist(),
            "ctrl": data.ctrl.tolist(),
        }


def sensor_indices(model: mujoco.MjModel, sensors: Sequence[str] | None) -> tuple[np.ndarray, list[str]]:
    """Indices into ``sensordata`` and a name per entry for the named sensors (all when None).

    ``"name[j]"`` selects entry j of a multi-dimensional sensor.
    """
    if sensors is None:
        sensors = [model.sensor(i).name or f"sensor{i}" for i in range(model.nsensor)]
        ids = list(range(model.nsensor))
        entries: list[int | None] = [None] * len(ids)
    else:
        ids, entries = [], []
        for name in sensors:
            base, bracket, rest = name.partition("[")
            entry = None
            if bracket:
                try:
                    entry = int(rest.rstrip("]"))
                except ValueError:
                    raise ReglabError(f"sensor {name!r}: the entry in brackets must be an integer") from None
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, base)
            if sid < 0:
                known = [model.sensor(i).name for i in range(model.nsensor)]
                raise ReglabError(f"unknown sensor {name!r}; the model has {known}")
            if entry is not None and not 0 <= entry < model.sensor_dim[sid]:
                raise ReglabError(f"sensor {base!r} has {model.sensor_dim[sid]} entries; {name!r} is out of range")
            ids.append(sid)
            entries.append(entry)
    index: list[int] = []
    names: list[str] = []
    for name, sid, entry in zip(sensors, ids, entries, strict=True):
        adr, dim = model.sensor_adr[sid], model.sensor_dim[sid]
        if entry is not None:
            index.append(adr + entry)
            names.append(name)
            continue
        index.extend(range(adr, adr + dim))
        names.extend([name] if dim == 1 else [f"{name}[{j}]" for j in range(dim)])
    return np.asarray(index, dtype=int), names


def _state_names(model: mujoco.MjModel, state_names: Sequence[str] | None) -> list[str]:
    nx = 2 * model.nv + model.na
    if state_names is not None:
        state_names = list(state_names)
        if len(state_names) != nx:
            raise ReglabError(f"state_names must have 2 nv + na = {nx} entries; got {len(state_names)}")
        return state_names
    names = []
    for i in range(model.nv):
        joint = model.joint(model.dof_jntid[i]).name or f"dof{i}"
        names.append(joint if model.jnt_dofadr[model.dof_jntid[i]] == i else f"{joint}_{i}")
    return names + [f"{n}_dot" for n in names] + [f"act{i}" for i in range(model.na)]


def _input_names(model: mujoco.MjModel, input_names: Sequence[str] | None) -> list[str]:
    if input_names is not None:
        input_names = list(input_names)
        if len(input_names) != model.nu:
            raise ReglabError(f"input_names must have nu = {model.nu} entries; got {len(input_names)}")
        return input_names
    return [model.actuator(i).name or f"u{i}" for i in range(model.nu)]


def _prepared(model: mujoco.MjModel, point: OperatingPoint | None):
    # A private copy: warm starts make the constraint solver's answer depend on
    # the previous call, which would put noise into the differences.
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    d = mujoco.MjData(m)
    (point or OperatingPoint()).apply(m, d)
    return m, d


def _position_rows(m: mujoco.MjModel, qvel0: np.ndarray) -> np.ndarray:
    """d(dq)/dt as a function of x = [dq, qvel, act], to first order.

    Hinge and slide joints: d(dq)/dt = d(qvel).  A rotation stored as a
    quaternion (ball joints, the rotational part of free joints) is perturbed
    on the right, q = q0 exp(dq) with angular velocity in the local frame, as
    ``mj_integratePos`` and ``mj_differentiatePos`` do; then
    d(dq)/dt = d(omega) - omega0 x dq, so a spinning joint adds -[omega0 x].
    """
    nv, na = m.nv, m.na
    rows = np.zeros((nv, 2 * nv + na))
    rows[:, nv : 2 * nv] = np.eye(nv)
    for joint in range(m.njnt):
        kind, adr = m.jnt_type[joint], m.jnt_dofadr[joint]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            adr += 3
        elif kind != mujoco.mjtJoint.mjJNT_BALL:
            continue
        wx, wy, wz = qvel0[adr : adr + 3]
        rows[adr : adr + 3, adr : adr + 3] = -np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])
    return rows


def continuous_dynamics(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``[qvel, qacc, act_dot]`` at the state and control in ``data`` (runs ``mj_forward``)."""
    mujoco.mj_forward(model, data)
    return np.concatenate([data.qvel, data.qacc, data.act_dot])


def linearize(
    model: mujoco.MjModel,
    point: OperatingPoint | None = None,
    *,
    sensors: Sequence[str] | None = None,
    state_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
    eps: float = 1e-6,
) -> control.StateSpace:
    """Continuous-time linearization of a MuJoCo model at ``point`` by central differences.

    Parameters
    ----------
    model : mujoco.MjModel
        The model; it is not modified.
    point : OperatingPoint, optional
        Where to linearize; the model's defaults when omitted.  It need not be
        an equilibrium (the affine term is dropped).
    sensors : sequence of str, optional
        Sensors forming the output y (all sensors when omitted).
    state_names, input_names, output_names : sequence of str, optional
        Names for the StateSpace; by default joint names (``q``, ``q_dot``),
        actuator names and sensor names.
    eps : float
        Relative perturbation: each variable moves by ``eps * max(1, |value|)``.

    Returns
    -------
    control.StateSpace
        Continuous (dt = 0), with states ``[dq, qvel, act]`` (2 nv + na).
    """
    number(eps, "eps", low=0.0, high=1e-2, low_open=True, high_open=True)
    m, d = _prepared(model, point)
    nv, na, nu = m.nv, m.na, m.nu
    nx = 2 * nv + na
    index, default_outputs = sensor_indices(m, sensors)
    qpos0, qvel0, act0, ctrl0 = d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy()
    x0 = np.concatenate([np.zeros(nv), qvel0, act0])

    def evaluate(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d.qpos[:] = qpos0
        mujoco.mj_integratePos(m, d.qpos, x[:nv], 1.0)
        d.qvel[:] = x[nv : 2 * nv]
        d.act[:] = x[2 * nv :]
        d.ctrl[:] = u
        f = continuous_dynamics(m, d)
        return f, d.sensordata[index].copy()

    A = np.zeros((nx, nx))
    C = np.zeros((index.size, nx))
    for j in range(nx):
        h = eps * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        (fp, yp), (fm, ym) = evaluate(xp, ctrl0), evaluate(xm, ctrl0)
        A[:, j], C[:, j] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    B = np.zeros((nx, nu))
    D = np.zeros((index.size, nu))
    for j in range(nu):
        h = eps * max(1.0, abs(ctrl0[j]))
        up, um = ctrl0.copy(), ctrl0.copy()
        up[j] += h
        um[j] -= h
        (fp, yp), (fm, ym) = evaluate(x0, up), evaluate(x0, um)
        B[:, j], D[:, j] = (fp - fm) / (2 * h), (yp - ym) / (2 * h)
    # The position rows are known exactly; differences would only add round-off.
    A[:nv] = _position_rows(m, qvel0)
    B[:nv] = 0.0
    return _named(A, B, C, D, 0, m, state_names, input_names, output_names or default_outputs)


def linearize_discrete(
    model: mujoco.MjModel,
    point: OperatingPoint | None = None,
    *,
    dt: float | None = None,
    sensors: Sequence[str] | None = None,
    state_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
    eps: float = 1e-6,
) -> control.StateSpace:
    """Discrete-time linearization ``x[k+1] = A x[k] + B u[k]`` of MuJoCo's step, via ``mjd_transitionFD``.

    Parameters
    ----------
    dt : float, optional
        Sample time in s; the model's time step when omitted.  A ``dt`` that is
        not a whole number of time steps is reached with ``k = ceil(dt /
        timestep)`` steps of ``dt / k`` each; the map of one step is composed k
        times with the input held (``A^k``, ``sum A^i B``).

    Notes
    -----
    ``mjd_transitionFD`` does not support RK4.  For an RK4 model the step is
    linearized under MuJoCo's semi-implicit Euler instead, which differs from
    RK4's map by O(dt^2) per step; the StateSpace is still a faithful model of
    the sampled system to that order.  Other arguments are as in :func:`linearize`.
    """
    number(eps, "eps", low=0.0, high=1e-2, low_open=True, high_open=True)
    m, d = _prepared(model, point)
    if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    if dt is None:
        dt = float(m.opt.timestep)
        steps = 1
    else:
        dt = sample_time(dt, high=1e4)
        ratio = dt / m.opt.timestep
        steps = max(1, round(ratio))
        if abs(steps - ratio) > 1e-9 * ratio:
            steps = int(np.ceil(ratio))
        m.opt.timestep = dt / steps
    nx, nu, ns = 2 * m.nv + m.na, m.nu, m.nsensordata
    A1, B1 = np.zeros((nx, nx)), np.zeros((nx, nu))
    C, D = np.zeros((ns, nx)), np.zeros((ns, nu))
    mujoco.mjd_transitionFD(m, d, eps, True, A1, B1, C, D)
    A, B = _compose(A1, B1, steps)
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise ReglabError(
            f"dt = {dt:g} s: the sampled model overflows (a mode grows beyond 1e308 over one sample of "
            f"{steps} physics steps); use a smaller dt"
        )
    index, default_outputs = sensor_indices(m, sensors)
    return _named(A, B, C[index], D[index], dt, m, state_names, input_names, output_names or default_outputs)


def _compose(A1: np.ndarray, B1: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The map of ``steps`` steps ``x -> A1 x + B1 u`` with u held: ``(A1^steps, sum A1^i B1)``.

    One step after another up to a thousand (as before, to the last bit); beyond, by squaring, so that a
    long sample of a finely stepped model costs log(steps) products, not millions.
    """
    A, B = np.eye(A1.shape[0]), np.zeros_like(B1)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported by the caller, once
        if steps <= 1000:
            for _ in range(steps):
                B = A1 @ B + B1
                A = A1 @ A
            return A, B
        power_A, power_B = A1, B1  # the map of 2^j steps
        while steps:
            if steps & 1:
                A, B = power_A @ A, power_A @ B + power_B
            power_A, power_B = power_A @ power_A, power_A @ power_B + power_B
            steps >>= 1
    return A, B


def _named(A, B, C, D, dt, m, state_names, input_names, output_names) -> control.StateSpace:
    output_names = list(output_names)
    if len(output_names) != C.shape[0]:
        raise ReglabError(f"output_names must have {C.shape[0]} entries; got {len(output_names)}")
    return control.ss(
        A,
        B,
        C,
        D,
        dt,
        states=_state_names(m, state_names),
        inputs=_input_names(m, input_names),
        outputs=output_names,
    )
