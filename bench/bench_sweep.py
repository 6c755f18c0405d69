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

Then the targets, each a ratio of the engine on 2 threads over sequential ``reglab.run`` calls of the
same members, measured one after the other in this process (best of ``--repeat`` each):

- seed sweeps: the pendulum at B = 64 (target 2x) and the tanks at B = 256 (target 5x);
- parameter sweeps, where each value is its own lab, design and (for a plugin's config) model: the
  pendulum's LQ weight ``q_theta`` at 16 values x 2 seeds (target 2x) and the tanks' valve split
  ``gamma1`` at 32 values x 2 seeds (target 5x).

``--baseline DIR`` measures the targets again in another checkout's virtual environment (this file run by
``DIR/.venv/bin/python``), right after this one's: before and after in one run.

    python bench/bench_sweep.py [--labs pendulum tanks] [--members 64 256] [--sequential 16 64] [--repeat 3]
                                [--targets-only] [--baseline /path/to/older/checkout]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
from baseline import baseline_python, measured_there

import reglab
from reglab.threads import one_blas_thread

try:
    from reglab.simulation.engine import Member, run_members
except ImportError:  # a 0.2 checkout, measured with --baseline: the targets only
    from reglab.engine import Member, run_members  # type: ignore[no-redef]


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
    from reglab.model.registry import load_lab
    from reglab.simulation.plants import MujocoSingle
    from reglab.simulation.run import prepare

    lab = load_lab(lab_name)
    setup = prepare(lab_name)
    ticks, nstep = setup.episode.n_samples, setup.connection.nstep
    model = lab.mujoco_model()
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    plant = MujocoSingle(model, lab.plant.output_map(), ctrl_index=lab.plant.input_order())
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
    from reglab.simulation.run import prepare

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


#: The targets: (label, lab, members, how many of them run sequentially, target ratio).
def targets() -> list[tuple[str, str, list[Any], int, float]]:
    gamma1 = np.linspace(0.2, 0.4, 32)  # about the default 0.3, the plant minimum-phase throughout
    q_theta = np.geomspace(100.0, 10_000.0, 16)  # two decades about the default 1000 1/rad^2
    return [
        ("pendulum, 64 seeds", "pendulum", [Member(seed=s) for s in range(64)], 16, 2.0),
        ("tanks, 256 seeds", "tanks", [Member(seed=s) for s in range(256)], 64, 5.0),
        (
            "pendulum, 16 q_theta x 2 seeds",
            "pendulum",
            [Member(overrides={"q_theta": float(v)}, seed=s) for v in q_theta for s in (0, 1)],
            32,
            2.0,
        ),
        (
            "tanks, 32 gamma1 x 2 seeds",
            "tanks",
            [Member(overrides={"gamma1": float(v)}, seed=s) for v in gamma1 for s in (0, 1)],
            64,
            5.0,
        ),
    ]


def measure_targets(repeat: int) -> list[dict[str, Any]]:
    """Each target's sequential and 2-thread engine rates (rollouts per second) and their ratio."""
    out = []
    with one_blas_thread():
        for label, lab, members, n_seq, target in targets():
            reglab.run(lab)  # warm: the plugins loaded, the lab's module imported
            first = members[:n_seq]

            def sequential(first: list[Any] = first, lab: str = lab) -> None:
                for m in first:
                    reglab.run(lab, overrides=dict(m.overrides) or None, seed=m.seed)

            seq = n_seq / best_of(sequential, repeat)
            engine = len(members) / best_of(lambda m=members, lab=lab: run_members(lab, m, nthread=2), repeat)
            out.append({"label": label, "sequential": seq, "engine": engine, "ratio": engine / seq, "target": target})
    return out


def print_targets(name: str, rows: list[dict[str, Any]]) -> None:
    print(f"targets, {name}: engine on 2 threads against sequential reglab.run, rollouts per second")
    for r in rows:
        verdict = "met" if r["ratio"] >= r["target"] else "NOT met"
        print(
            f"  {r['label']:<32} sequential {r['sequential']:7.1f}/s  engine {r['engine']:7.1f}/s  "
            f"{r['ratio']:5.2f}x  (>= {r['target']:g}x: {verdict})"
        )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labs", nargs="+", default=["pendulum", "tanks"])
    parser.add_argument("--members", nargs="+", type=int, default=[64, 256], help="members per lab")
    parser.add_argument("--sequential", nargs="+", type=int, default=[16, 64], help="sequential runs per lab")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--targets-only", action="store_true", help="only the target ratios")
    parser.add_argument("--baseline", type=Path, help="another checkout whose target ratios to measure too")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # how --baseline reads them
    args = parser.parse_args()
    if args.json:
        print(json.dumps(measure_targets(args.repeat)))
        return
    print(f"reglab sweep benchmark: {os.cpu_count() or 1} CPUs here; best of {args.repeat}; rollouts per second\n")
    if not args.targets_only:
        for lab, B, n_seq in zip(args.labs, args.members, args.sequential, strict=True):
            measure(lab, B, n_seq, args.repeat)
    print_targets("this checkout", measure_targets(args.repeat))
    if args.baseline is not None:
        python = baseline_python(args.baseline, "bench_sweep")
        there = measured_there(python, __file__, ["--json", "--repeat", str(args.repeat)], "bench_sweep")
        print_targets(str(args.baseline), there)


if __name__ == "__main__":
    main()
