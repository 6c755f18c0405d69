"""One BLAS thread for reglab's small matrices, against the library's default (reglab.threads).

Measures, in one process and interleaved so both see the same machine:

- a 4x4 ``scipy.linalg.expm`` (a plant's discretization), and
- whole runs, ``reglab.run(LAB)`` without a recording (the four tanks: an observer and LQ designed on a
  4-state model, then 601 control ticks; the pendulum),

with BLAS on its default thread count and on one thread, first on an idle machine, then beside one busy
process (as under a sweep's other worker or a parallel test run): OpenBLAS's threads then wait for a core
on every small product.  Prints medians and the ratio unpinned/pinned.
``reglab.run`` pins by itself; the unpinned side calls the same function undecorated
(``reglab.simulation.run.run.__wrapped__``) with BLAS at the count it had when the process started.

    python bench/bench_blas.py [--repeat 15] [--labs tanks pendulum] [--busy 0 1]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_limits

import reglab.simulation.run
from reglab.threads import blas_threads


def median_seconds(function: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--labs", nargs="+", default=["tanks", "pendulum"])
    parser.add_argument("--busy", nargs="+", type=int, default=[0, 1], help="busy processes beside the measurement")
    args = parser.parse_args()
    default = max(blas_threads())
    unpinned_run = reglab.simulation.run.run.__wrapped__  # type: ignore[attr-defined]
    A = np.random.default_rng(0).normal(size=(4, 4))
    cases: list[tuple[str, Callable[[], object], Callable[[], object]]] = [
        ("expm 4x4", lambda: scipy.linalg.expm(A), lambda: scipy.linalg.expm(A)),
    ]
    for lab in args.labs:
        cases.append((f"run {lab}", lambda lab=lab: unpinned_run(lab), lambda lab=lab: reglab.simulation.run.run(lab)))
    for busy in args.busy:
        spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
        try:
            measure(cases, default, args.repeat, busy)
        finally:
            for p in spinners:
                p.kill()
                p.wait()


def measure(cases: list[tuple[str, Callable[[], object], Callable[[], object]]], default: int, repeat: int, busy: int):
    print(f"BLAS threads by default: {default}; {busy} busy process(es) beside; median of {repeat}, interleaved")
    print(f"{'case':<14} {'default threads':>16} {'one thread':>12} {'ratio':>7}")
    for name, unpinned, pinned in cases:
        unpinned(), pinned()  # warm up: imports, compiled models
        t_default: list[float] = []
        t_one: list[float] = []
        for _ in range(3):  # interleave blocks, so that a busy spell hits both sides
            with threadpool_limits(limits=default, user_api="blas"):
                t_default.append(median_seconds(unpinned, max(1, repeat // 3)))
            with threadpool_limits(limits=1, user_api="blas"):
                t_one.append(median_seconds(pinned, max(1, repeat // 3)))
        a, b = statistics.median(t_default), statistics.median(t_one)
        print(f"{name:<14} {a * 1e3:>13.3f} ms {b * 1e3:>9.3f} ms {a / b:>6.1f}x")


if __name__ == "__main__":
    main()
