"""The closed loop's cost per control tick beyond the physics, for tanks, pendulum and dc_motor.

For each lab, a run of its default scenario with a constant controller and no recording
(``reglab.run(lab, controller=Constant, duration=D)``) against the floor: the same physics steps in
one C call, ``mujoco.mj_step(m, d, n)``, from the run's initial state under the same control.  The
overhead per tick is ``(run - floor) / ticks``: everything reglab does per sample that is not the
physics (reading the state and the outputs, adding the noise, calling the controller, checking and
storing its inputs, stepping, the divergence checks) and its set-up and judging spread over the run.

CPU time (``time.process_time``) of this one thread, the labs interleaved, best of ``--repeat``
rounds, with the range over the rounds::

    python bench/bench_tick.py [--ticks 50000] [--repeat 5] [--labs tanks pendulum dc_motor]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import mujoco
import numpy as np

import reglab

TARGET_US = 5.0


class Constant:
    """A controller that holds the lab's input at the operating point: its step costs nothing."""

    def __init__(self, lab: Any):
        self.u = np.zeros(len(lab.inputs))

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        return self.u


def run_cpu(lab: str, duration: float) -> float:
    start = time.process_time()
    reglab.run(lab, controller=Constant, duration=duration)
    return time.process_time() - start


def floor_cpu(lab: str, duration: float) -> tuple[float, int]:
    """The run's physics in one ``mj_step(m, d, n)`` call: CPU seconds, and the number of ticks."""
    nominal = reglab.load_lab(lab)
    scenario = nominal.scenario(None)
    model = nominal.mujoco_model()
    k = round(nominal.control_period / model.opt.timestep)
    ticks = int(np.floor(duration / nominal.control_period + 1e-9)) + 1
    data = mujoco.MjData(model)
    state = nominal.initial_state(scenario)
    data.qpos[:], data.qvel[:], data.act[:] = (
        state[: model.nq],
        state[model.nq : model.nq + model.nv],
        state[model.nq + model.nv :],
    )
    offsets = nominal.input_offsets
    data.ctrl[:] = 0.0 if offsets is None else offsets
    mujoco.mj_forward(model, data)
    start = time.process_time()
    mujoco.mj_step(model, data, (ticks - 1) * k)
    return time.process_time() - start, ticks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=50_000, help="control ticks per run (default 50000)")
    parser.add_argument("--repeat", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--labs", nargs="+", default=["tanks", "pendulum", "dc_motor"])
    args = parser.parse_args()
    durations = {lab: (args.ticks - 1) * reglab.load_lab(lab).control_period for lab in args.labs}
    for lab in args.labs:  # warm up: plugins loaded, caches and imports done
        run_cpu(lab, durations[lab] / 100)
    overhead: dict[str, list[float]] = {lab: [] for lab in args.labs}
    physics: dict[str, list[float]] = {lab: [] for lab in args.labs}
    for _ in range(args.repeat):
        for lab in args.labs:
            floor, ticks = floor_cpu(lab, durations[lab])
            run = run_cpu(lab, durations[lab])
            overhead[lab].append(1e6 * (run - floor) / ticks)
            physics[lab].append(1e6 * floor / ticks)
    print(f"per-tick cost beyond the physics, CPU time, best of {args.repeat} (range), {args.ticks} ticks per run")
    print(f"  {'lab':<10} {'physics us/tick':>16} {'overhead us/tick':>17}  range        target")
    for lab in args.labs:
        best = min(overhead[lab])
        verdict = "met" if best <= TARGET_US else "NOT met"
        print(
            f"  {lab:<10} {min(physics[lab]):16.2f} {best:17.2f}  {min(overhead[lab]):.2f}-{max(overhead[lab]):.2f}"
            f"    <= {TARGET_US:g} us: {verdict}"
        )


if __name__ == "__main__":
    main()
