"""The four-tank process over 1000 s: reglab (MuJoCo + the C plugin) against python-control.

Both do the same job the way their users would, in one process, and each is
scored against a tight-tolerance solution (scipy's DOP853 at rtol = 1e-12):

(a) open loop, constant pumps: MuJoCo's RK4 stepping the plugin, against
    ``control.nlsys`` + ``control.input_output_response`` (solve_ivp) with its
    tolerance loosened as far as it can go while staying as accurate as MuJoCo;
(b) the lab's closed loop: the sampled Kalman observer and LQ at the lab's
    control period (1 s) with measurement noise.  reglab runs ``reglab.run``;
    python-control must call ``input_output_response`` once per sample,
    because the controller is a discrete-time loop around the plant.  Both use
    the same controller object and the same noise, so their level trajectories
    are comparable sample by sample.  Twice: from empty tanks (the lab's
    scenario), where the outflow's infinite slope at an empty tank costs RK4 at
    1 s much of its accuracy for the first 30 s, and from half the operating
    point, where it does not.

Prints each speed ratio and accuracy (largest level error in m, levels ~1.3 m).

    python bench/bench_tanks.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import control
import mujoco
import numpy as np
import scipy.integrate
from reglab.labs.tanks import TanksLab, tank_dynamics

import reglab

T_END = 1000.0


def best_of(repeat, fn):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def open_loop(repeat: int) -> None:
    lab = TanksLab("thesis")
    p, u = lab.params, np.array([1.3, 0.8])
    x_start = 0.5 * lab.plant.x0
    f = tank_dynamics(p)
    t_eval = np.arange(1.0, T_END + 1.0)
    exact = scipy.integrate.solve_ivp(
        lambda t, x: f(t, x, u), (0, T_END), x_start, t_eval=t_eval, method="DOP853", rtol=1e-12, atol=1e-14
    ).y.T

    def mujoco_run(dt):
        m = lab.model
        m.opt.timestep = dt
        d = mujoco.MjData(m)
        d.act[:], d.ctrl[:] = x_start, u
        out = np.empty((t_eval.size, 4))
        per_sample = round(1.0 / dt)
        for k in range(t_eval.size):
            mujoco.mj_step(m, d, per_sample)
            out[k] = d.act
        return out

    t_mj, levels_mj = best_of(repeat, lambda: mujoco_run(1.0))
    error_mj = np.abs(levels_mj - exact).max()
    lab.model.opt.timestep = lab.params.timestep

    plant = control.nlsys(f, None, inputs=2, outputs=4, states=4, name="tanks")
    U = np.tile(u[:, None], (1, t_eval.size + 1))
    timepts = np.concatenate([[0.0], t_eval])

    def pc_run(rtol):
        response = control.input_output_response(
            plant, timepts, U, x_start, solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2}
        )
        return response.states[:, 1:].T

    # The loosest tolerance at which python-control is as accurate as MuJoCo (matched accuracy).
    chosen = None
    for rtol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        if np.abs(pc_run(rtol) - exact).max() <= error_mj:
            chosen = rtol
            break
    t_pc, levels_pc = best_of(repeat, lambda: pc_run(chosen))
    error_pc = np.abs(levels_pc - exact).max()
    print(
        f"(a) open loop, 1000 s: reglab (MuJoCo RK4, dt = 1 s) {t_mj * 1e3:7.2f} ms, error {error_mj:.1e} m | "
        f"python-control (solve_ivp RK45, rtol = {chosen:g}) {t_pc * 1e3:7.2f} ms, error {error_pc:.1e} m | "
        f"speed ratio {t_pc / t_mj:5.1f}"
    )


def closed_loop(repeat: int, start: str) -> None:
    lab = TanksLab("thesis")
    base = lab.scenario("operating-point")
    if start == "empty":
        scenario = base
    else:
        # The same loop away from the square root's infinite slope at an empty tank.
        initial = {f"x{i + 1}": 0.5 * v for i, v in enumerate(lab.plant.x0)}
        scenario = dataclasses.replace(base, name="from-half-x0", initial_state=initial)
        lab.scenarios[scenario.name] = scenario
    t_lab, result = best_of(repeat, lambda: reglab.run(lab, scenario.name, duration=T_END, seed=0))
    traj = result.trajectory
    n = len(traj)
    noise = np.column_stack([traj["output.x1"] - traj["state.x1"], traj["output.x2"] - traj["state.x2"]])
    f = tank_dynamics(lab.params)
    plant = control.nlsys(f, None, inputs=2, outputs=4, states=4, name="tanks")
    ts = result.sample_time
    references = traj.values("reference")
    x_start = traj.values("state")[0]

    def sample_by_sample(step):
        controller = lab.task.default_controller(scenario)
        controller.reset()
        x = x_start.copy()
        levels = np.empty((n, 4))
        for k in range(n):
            levels[k] = x
            u = np.clip(controller.step(k * ts, x[:2] + noise[k], references[k]), 0.0, lab.params.pump_max)
            if k < n - 1:
                x = step(x, u, k * ts)
        return levels

    def pc_step(rtol):
        def step(x, u, t0):
            response = control.input_output_response(
                plant,
                [t0, t0 + ts],
                np.tile(u[:, None], (1, 2)),
                x,
                solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2},
            )
            return response.states[:, -1]

        return step

    def tight(x, u, t0):
        return scipy.integrate.solve_ivp(
            lambda t, z: f(t, z, u), (t0, t0 + ts), x, method="DOP853", rtol=1e-12, atol=1e-14
        ).y[:, -1]

    exact = sample_by_sample(tight)
    error_lab = np.abs(traj.values("state") - exact).max()
    # python-control at the loosest tolerance that is at least as accurate as reglab (it cannot be made less
    # accurate than about 1e-5 m here: each 1 s sample is a fresh solve_ivp call with its own first steps).
    chosen = 1e-9
    for rtol in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        if np.abs(sample_by_sample(pc_step(rtol)) - exact).max() <= error_lab:
            chosen = rtol
            break
    t_pc, levels_pc = best_of(repeat, lambda: sample_by_sample(pc_step(chosen)))
    error_pc = np.abs(levels_pc - exact).max()
    print(
        f"(b) closed loop from {start}, 1000 s at Ts = {ts:g} s: reglab.run {t_lab * 1e3:6.1f} ms, error "
        f"{error_lab:.1e} m | python-control sample by sample (rtol = {chosen:g}) {t_pc * 1e3:6.1f} ms, error "
        f"{error_pc:.1e} m | speed ratio {t_pc / t_lab:5.1f}"
    )
    # Matched accuracy the other way: the largest physics step at which reglab is as accurate as python-control.
    for dt in (0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005):
        fine = TanksLab("thesis", {"timestep": dt})
        fine.scenarios[scenario.name] = scenario
        t_fine, fine_result = best_of(repeat, lambda fine=fine: reglab.run(fine, scenario.name, duration=T_END, seed=0))
        error_fine = np.abs(fine_result.trajectory.values("state") - exact).max()
        if error_fine <= error_pc:
            break
    print(
        f"    matched accuracy: reglab at physics dt = {dt:g} s {t_fine * 1e3:6.1f} ms, error {error_fine:.1e} m | "
        f"speed ratio {t_pc / t_fine:5.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="repetitions, best taken (default 3)")
    args = parser.parse_args()
    open_loop(args.repeat)
    closed_loop(args.repeat, "empty")
    closed_loop(args.repeat, "half x0")


if __name__ == "__main__":
    main()
