"""A sweep member's set-up: making its lab, its controller's design, its episode (reglab.simulation.run.prepare).

Per lab, 100 members that differ only in one gain (a gain sweep: every member's design is its own), with
BLAS on one thread as reglab runs, with and without the sweep's memo of linearizations and designs
(:mod:`reglab.simulation.memo`); and 100 members that differ only in their seed (the lab and its design shared).
Interleaved twice, best of the two; milliseconds per member.

    python bench/bench_setup.py
"""

from __future__ import annotations

import time
from contextlib import nullcontext

from reglab.simulation.memo import design_memo
from reglab.simulation.run import SetupCache, prepare
from reglab.threads import one_blas_thread

GAINS = {"dc_motor": "kp", "fivebar": "K2", "pendulum": "q_theta", "tanks": "q_level", "furuta": "q_pendulum"}
MEMBERS = 100


def per_member(lab: str, name: str, default: float, memo: bool, vary: str) -> float:
    cache = SetupCache()
    start = time.perf_counter()
    with design_memo() if memo else nullcontext():
        for k in range(MEMBERS):
            if vary == "gain":
                prepare(lab, overrides={name: default * (1 + 0.01 * k)}, cache=cache)
            else:
                prepare(lab, seed=k, cache=cache)
    return (time.perf_counter() - start) / MEMBERS * 1e3


def main() -> None:
    print(f"set-up per member, ms ({MEMBERS} members, best of 2, one BLAS thread)")
    print(f"{'lab':<10} {'gain':<11} {'gain sweep':>11} {'with memo':>10} {'seeds only':>11}")
    with one_blas_thread():
        for lab, name in GAINS.items():
            default = float(prepare(lab).nominal.params.as_dict()[name])
            times = {key: [] for key in ("gain", "memo", "seed")}
            for _ in range(2):
                times["gain"].append(per_member(lab, name, default, False, "gain"))
                times["memo"].append(per_member(lab, name, default, True, "gain"))
                times["seed"].append(per_member(lab, name, default, True, "seed"))
            gain, memo, seed = (min(times[k]) for k in ("gain", "memo", "seed"))
            print(f"{lab:<10} {name:<11} {gain:11.2f} {memo:10.2f} {seed:11.2f}")


if __name__ == "__main__":
    main()
