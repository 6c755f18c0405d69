"""Sweeps against sequential runs and against the open-loop physics ceiling, same members, one process run.

For each lab (the pendulum: physics-bound, 14 000 RK4 steps and 1 401 control ticks per rollout; the
four tanks: Python-bound, 600 steps and 601 ticks), members are the lab's default scenario with noise
seeds 0..B-1, and every number is rollouts per second, measured in this run:

- ``sequential``: ``reglab.run(lab, seed=s)`` in a loop (one core);
- ``engine, T threads``: :func:`reglab.simulation.engine.run_members` in this process, physics on T threads;
- ``sweep, W workers``: :func:`reglab.sweep` with W worker processes (each one physics thread);
- ``ceiling, T threads``: ``mujoco.batch.Batch`` stepping the same models the same number of physics
  steps per tick, with constant controls and no controller: what the physics alone costs.

From the one-thread numbers it derives the per-step cost of the physics and the per-member, per-tick
cost of the Python around it, and projects what W processes on a 16-core machine would reach if they
scaled perfectly (an upper bound: memory bandwidth and turbo clocks make real machines scale less).

    python bench/bench_sweep.py [--labs pendulum tanks] [--members 64 256] [--sequential 16 64] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import mujoco
import mujoco.batch
import numpy as np

import reglab
from reglab.model.registry import load_lab
from reglab.simulation.engine import Member, run_members
from reglab.simulation.plants import MujocoSingle
from reglab.simulation.run import prepare
from reglab.threads import one_blas_thread


def best_of(function: Callable[[], object], repeat: int) -> float:
    """The fastest of ``repeat`` runs, in seconds (the least disturbed by the machine's other load)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def ceiling(lab_name: str, members: int, nthread: int) -> Callable[[], None]:
    """The open-loop physics of ``members`` rollouts: the same models, steps per tick and ticks."""
    lab = load_lab(lab_name)
    setup = prepare(lab_name)
    ticks, nstep = setup.episode.n_samples, setup.connection.nstep
    model = lab.mujoco_model()
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    plant = MujocoSingle(model, lab.output_map(), ctrl_index=lab.input_order())
    plant.reset(0, setup.episode.initial_state(), setup.episode.initial_control())
    mujoco.mj_getState(model, plant.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)  # type: ignore[attr-defined]

    def rollouts() -> None:
        batch = mujoco.batch.Batch(model, members, nthread=nthread, persistent=True)
        batch.set_models([model] * members)
        batch.state[:] = state
        batch.forward(stage=mujoco.mjtStage.mjSTAGE_ACC)
        for _ in range(ticks - 1):
            batch.step(nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_ACC)

    return rollouts


def measure(lab: str, B: int, n_seq: int, repeat: int) -> None:
    """Print one lab's rates, ratios and costs."""
    members = [Member(seed=s) for s in range(B)]
    setup = prepare(lab)
    ticks, nstep = setup.episode.n_samples, setup.connection.nstep
    steps = (ticks - 1) * nstep
    rates: dict[str, float] = {}

    def sequential() -> None:
        for s in range(n_seq):
            reglab.run(lab, seed=s)

    with one_blas_thread():
        reglab.run(lab)
        rates["sequential"] = n_seq / best_of(sequential, repeat)
        for threads in (1, 2):
            label = f"{threads} thread{'s' if threads > 1 else ''}"
            rates[f"engine, {label}"] = B / best_of(lambda t=threads: run_members(lab, members, nthread=t), repeat)
            rates[f"ceiling, {label}"] = B / best_of(ceiling(lab, B, threads), repeat)
    rates["sweep, 2 workers"] = B / best_of(lambda: reglab.sweep(lab, seeds=B, workers=2), repeat)
    base = rates["sequential"]
    print(f"{lab}: {B} members, {steps} physics steps and {ticks} ticks per rollout")
    for name, rate in rates.items():
        print(f"  {name:<22} {rate:8.1f}/s  {rate / base:5.2f}x sequential")
    best = max(rates[k] for k in rates if k.startswith(("engine", "sweep")))
    print(f"  best sweep / 2-thread ceiling: {best / rates['ceiling, 2 threads']:.2f}")
    # Per-step physics and per-member-tick Python, from the one-thread numbers.
    physics = 1 / rates["ceiling, 1 thread"]  # s per rollout
    python = max(1 / rates["engine, 1 thread"] - physics, 0.0)
    print(f"  physics {physics / steps * 1e6:.2f} us per step; Python {python / ticks * 1e6:.2f} us per member-tick")
    projected = 16 / (physics + python)
    print(f"  projected, 16 processes on 16 cores (perfect scaling): {projected:.0f}/s, {projected / base:.1f}x")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labs", nargs="+", default=["pendulum", "tanks"])
    parser.add_argument("--members", nargs="+", type=int, default=[64, 256], help="members per lab")
    parser.add_argument("--sequential", nargs="+", type=int, default=[16, 64], help="sequential runs per lab")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"reglab sweep benchmark: {os.cpu_count() or 1} CPUs here; best of {args.repeat}; rollouts per second\n")
    for lab, B, n_seq in zip(args.labs, args.members, args.sequential, strict=True):
        measure(lab, B, n_seq, args.repeat)


if __name__ == "__main__":
    main()
