"""The closed loop's cost per control tick beyond the physics, for tanks, pendulum and dc_motor.

For each lab, a run of its default scenario with a constant controller and no recording
(``reglab.run(lab, controller=Constant, duration=D)``) against the floor: the same physics steps in
one C call, ``mujoco.mj_step(m, d, n)``, from the run's initial state under the same control (split
where the scenario's disturbances start and stop: dc_motor's load torque makes each physics step
about 10 % dearer, so a floor without it would count physics as overhead).  The overhead per tick is
``(run - floor) / ticks``: everything reglab does per sample that is not the physics (reading the
states and the outputs, adding the noise, calling the controller, checking and storing its inputs,
stepping, the divergence checks) and its set-up and judging spread over the run.

CPU time (``time.process_time``) of this one thread, the labs interleaved round by round.  A
pendulum tick is about 75 us of physics whose CPU time varies by several us from run to run, more
than the overhead itself; so the figure is ``min(run) - min(floor)`` over ``--repeat`` rounds (the
least disturbed of each), with the spread of the run's own CPU time beside it.

With ``--baseline DIR`` the same measurement runs, interleaved, in another checkout's virtual
environment (``DIR/.venv/bin/python`` running this file against that checkout's reglab): before and
after in one run::

    python bench/bench_tick.py [--ticks 20000] [--repeat 20] [--labs tanks pendulum dc_motor]
                               [--baseline /path/to/older/checkout]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from baseline import baseline_python

import reglab

TARGET_US = 5.0


class Constant:
    """A controller that holds the lab's input at the operating point: its step costs nothing."""

    def __init__(self, lab: Any):
        self.u = np.zeros(len(lab.inputs))

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        return self.u


def control_period(lab: str) -> float:
    return float(reglab.load_lab(lab).control_period)


def run_cpu(lab: str, duration: float) -> float:
    start = time.process_time()
    reglab.run(lab, controller=Constant, duration=duration)
    return time.process_time() - start


def floor_cpu(lab: str, duration: float) -> tuple[float, int]:
    """The run's physics in ``mj_step(m, d, n)`` calls, one per stretch between disturbance events: CPU
    seconds, and the number of ticks."""
    nominal = reglab.load_lab(lab)
    scenario = nominal.scenario(None)
    model = nominal.mujoco_model()
    ts = nominal.control_period
    k = round(ts / model.opt.timestep)
    ticks = int(np.floor(duration / ts + 1e-9)) + 1
    data = mujoco.MjData(model)
    state = nominal.initial_state(scenario)
    data.qpos[:], data.qvel[:], data.act[:] = (
        state[: model.nq],
        state[model.nq : model.nq + model.nv],
        state[model.nq + model.nv :],
    )
    offsets = getattr(nominal, "plant", nominal).input_offsets  # 0.2 kept them on the lab itself
    data.ctrl[:] = 0.0 if offsets is None else offsets
    # The loop applies a disturbance before the step that starts at the first sample at or after its time.
    events: dict[int, list[tuple[int, float]]] = {}
    for dist in scenario.disturbances:
        dof = int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, dist.joint)])
        for when, value in ((dist.start, dist.value), (dist.stop, 0.0)):
            if math.isfinite(when) and math.ceil(when / ts - 1e-9) < ticks - 1:
                events.setdefault(math.ceil(when / ts - 1e-9), []).append((dof, value))
    mujoco.mj_forward(model, data)
    done = 0
    start = time.process_time()
    for sample in sorted(events):
        mujoco.mj_step(model, data, (sample - done) * k)
        for dof, value in events[sample]:
            data.qfrc_applied[dof] = value
        done = sample
    mujoco.mj_step(model, data, (ticks - 1 - done) * k)
    return time.process_time() - start, ticks


def serve() -> None:
    """One measurement per line on stdin (``{"what": "run" | "floor" | "period", "lab": ..., "duration": ...}``),
    its answer as a JSON line on stdout: how ``--baseline`` measures another checkout."""
    for line in sys.stdin:
        ask = json.loads(line)
        if ask["what"] == "period":
            answer: Any = control_period(ask["lab"])
        elif ask["what"] == "run":
            answer = run_cpu(ask["lab"], ask["duration"])
        else:
            answer = floor_cpu(ask["lab"], ask["duration"])
        print(json.dumps(answer), flush=True)


class Checkout:
    """This checkout (in process) or another one (``--baseline``, in its own interpreter)."""

    def __init__(self, baseline: Path | None):
        self.name = "this checkout" if baseline is None else str(baseline)
        self.process = None
        if baseline is not None:
            python = baseline_python(baseline, "bench_tick")
            self.process = subprocess.Popen(
                [str(python), __file__, "--serve"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
            )

    def ask(self, what: str, lab: str, duration: float = 0.0) -> Any:
        if self.process is None:
            if what == "period":
                return control_period(lab)
            return run_cpu(lab, duration) if what == "run" else floor_cpu(lab, duration)
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(json.dumps({"what": what, "lab": lab, "duration": duration}) + "\n")
        self.process.stdin.flush()
        answer = self.process.stdout.readline()
        if not answer:
            sys.exit(f"bench_tick: the baseline in {self.name} stopped (see its error above)")
        return json.loads(answer)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20_000, help="control ticks per run (default 20000)")
    parser.add_argument("--repeat", type=int, default=20, help="interleaved rounds (default 20)")
    parser.add_argument("--labs", nargs="+", default=["tanks", "pendulum", "dc_motor"])
    parser.add_argument("--baseline", type=Path, help="another checkout to measure in the same run")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        serve()
        return
    checkouts = [Checkout(None)] + ([Checkout(args.baseline)] if args.baseline else [])
    durations = {lab: (args.ticks - 1) * control_period(lab) for lab in args.labs}
    for checkout in checkouts:
        for lab in args.labs:  # warm up: plugins loaded, caches and imports done
            checkout.ask("run", lab, durations[lab] / 100)
    runs: dict[tuple[str, str], list[float]] = {}
    floors: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeat):
        for lab in args.labs:
            for checkout in checkouts:
                floor, ticks = checkout.ask("floor", lab, durations[lab])
                run = checkout.ask("run", lab, durations[lab])
                floors.setdefault((checkout.name, lab), []).append(1e6 * floor / ticks)
                runs.setdefault((checkout.name, lab), []).append(1e6 * run / ticks)
    print(
        f"per-tick cost beyond the physics: CPU us per tick, min(run) - min(floor) over {args.repeat} rounds, "
        f"{args.ticks} ticks per run"
    )
    print(f"  {'checkout':<28} {'lab':<10} {'physics':>8} {'overhead':>9}  run's spread   target")
    for lab in args.labs:
        for checkout in checkouts:
            run, floor = runs[(checkout.name, lab)], floors[(checkout.name, lab)]
            overhead = min(run) - min(floor)
            verdict = "met" if overhead <= TARGET_US else "NOT met"
            print(
                f"  {checkout.name[-28:]:<28} {lab:<10} {min(floor):8.2f} {overhead:9.2f}  "
                f"{min(run):.1f}-{max(run):.1f}    <= {TARGET_US:g} us: {verdict}"
            )


if __name__ == "__main__":
    main()
