"""A sweep member's set-up: making its lab, its controller's design, its episode (reglab.simulation.run.prepare).

Per lab, 100 members that differ only in one gain (a gain sweep: every member's design is its own), with
BLAS on one thread as reglab runs, with and without the sweep's memo of linearizations and designs
(:mod:`reglab.simulation.memo`); and 100 members that differ only in their seed (the lab and its design shared).
CPU time of this one thread, interleaved ``--repeat`` times, best of them; milliseconds per member.

``--baseline DIR`` measures the same in another checkout's virtual environment (this file run by
``DIR/.venv/bin/python``), round by round with this one::

    python bench/bench_setup.py [--repeat 3] [--baseline /path/to/older/checkout]
"""

from __future__ import annotations

import argparse
import json
import time
from contextlib import nullcontext
from pathlib import Path

from baseline import baseline_python, measured_there

from reglab.threads import one_blas_thread

try:
    from reglab.simulation.memo import design_memo
    from reglab.simulation.run import SetupCache, prepare
except ImportError:  # a 0.2 checkout, measured with --baseline
    from reglab.memo import design_memo  # type: ignore[no-redef]
    from reglab.runner import SetupCache, prepare  # type: ignore[no-redef]

GAINS = {"dc_motor": "kp", "fivebar": "K2", "pendulum": "q_theta", "tanks": "q_level", "furuta": "q_pendulum"}
MEMBERS = 100
KINDS = ("gain", "memo", "seed")


def per_member(lab: str, name: str, default: float, memo: bool, vary: str) -> float:
    cache = SetupCache()
    start = time.process_time()
    with design_memo() if memo else nullcontext():
        for k in range(MEMBERS):
            if vary == "gain":
                prepare(lab, overrides={name: default * (1 + 0.01 * k)}, cache=cache)
            else:
                prepare(lab, seed=k, cache=cache)
    return (time.process_time() - start) / MEMBERS * 1e3


def one_round() -> dict[str, dict[str, float]]:
    """Each lab's three figures, once."""
    out = {}
    with one_blas_thread():
        for lab, name in GAINS.items():
            default = float(prepare(lab).nominal.params.as_dict()[name])
            out[lab] = {
                "gain": per_member(lab, name, default, False, "gain"),
                "memo": per_member(lab, name, default, True, "gain"),
                "seed": per_member(lab, name, default, True, "seed"),
            }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--baseline", type=Path, help="another checkout to measure in the same run")
    parser.add_argument("--round", action="store_true", help=argparse.SUPPRESS)  # how --baseline measures
    args = parser.parse_args()
    if args.round:
        print(json.dumps(one_round()))
        return
    python = None if args.baseline is None else baseline_python(args.baseline, "bench_setup")
    rounds: dict[str, list[dict[str, dict[str, float]]]] = {"this checkout": [], str(args.baseline): []}
    for _ in range(args.repeat):
        rounds["this checkout"].append(one_round())
        if python is not None:
            rounds[str(args.baseline)].append(measured_there(python, __file__, ["--round"], "bench_setup"))
    print(f"set-up per member, CPU ms ({MEMBERS} members, best of {args.repeat} interleaved rounds, one BLAS thread)")
    print(f"{'checkout':<28} {'lab':<10} {'gain':<11} {'gain sweep':>11} {'with memo':>10} {'seeds only':>11}")
    for lab, name in GAINS.items():
        for checkout, measured in rounds.items():
            if not measured:
                continue
            best = [min(r[lab][kind] for r in measured) for kind in KINDS]
            print(f"{checkout[-28:]:<28} {lab:<10} {name:<11} {best[0]:11.2f} {best[1]:10.2f} {best[2]:11.2f}")


if __name__ == "__main__":
    main()
