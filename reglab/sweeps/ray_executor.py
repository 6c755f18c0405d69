"""Sweeps beyond one machine: chunks of members as Ray tasks (the ``reglab[ray]`` extra).

Each task is one chunk of members (hundreds) run on the lock-step engine in a Ray worker, returning
its rows of metrics only, never trajectories.  Ray costs about 1 ms per task (a local process pool
36 us) and 4-5 s to start a local cluster, so it pays off for sweeps of minutes on more cores than one
machine has; on one machine ``executor="local"`` with ``workers`` processes is as fast.

The workers' BLAS is pinned to one thread through the runtime environment (reglab pins its own
work in every process too, see :mod:`reglab.threads`), so that a worker's small matrices do not
fight the other workers for cores.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from reglab.errors import ReglabError

#: BLAS settings for the workers (read when a worker's numpy loads).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ReglabError(
            "executor 'ray' needs Ray, which reglab does not install by default: pip install 'reglab[ray]'"
        ) from None
    return ray


def _reachable(address: str, timeout: float = 5.0) -> None:
    """A ReglabError now when nothing listens at ``HOST:PORT`` (Ray itself would retry for minutes)."""
    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return  # "auto", "ray://...": Ray's to resolve
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ReglabError(
            f"could not start or reach the Ray cluster at {address!r}: {exc.strerror or exc}; start it with "
            "'ray start --head' there, or leave --address out for a local one"
        ) from None


def run_jobs(jobs: Sequence[Mapping[str, Any]], *, workers: int, address: str | None) -> Iterator[list[dict[str, Any]]]:
    """Run each job (a chunk, see :func:`reglab.sweeps.study.run_chunk`) as a Ray task; yield rows as chunks end.

    At most ``workers`` tasks are in flight.  Connects to the cluster at ``address``, or starts a local
    one with ``workers`` CPUs, and shuts down only what it started.
    """
    ray = _ray()
    from reglab.sweeps.study import run_chunk

    started = False
    if not ray.is_initialized():
        # Ray's own start-up lines are not reglab's output.
        os.environ.setdefault("RAY_DEDUP_LOGS", "0")
        kwargs: dict[str, Any] = {
            "runtime_env": {"env_vars": WORKER_ENV},
            "include_dashboard": False,
            "logging_level": logging.ERROR,
            "log_to_driver": False,
        }
        try:
            if address is None:
                ray.init(num_cpus=workers, **kwargs)
            else:
                _reachable(address)
                ray.init(address=address, **kwargs)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            where = f"the Ray cluster at {address!r}" if address else "a local Ray cluster"
            raise ReglabError(f"could not start or reach {where}: {exc}") from None
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_chunk)
        pending: list[Any] = []
        queue = list(jobs)
        while queue or pending:
            while queue and len(pending) < workers:
                pending.append(task.remote(queue.pop(0)))
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    cause = exc.cause if isinstance(getattr(exc, "cause", None), BaseException) else exc
                    if isinstance(cause, ReglabError):
                        raise ReglabError(str(cause)) from None
                    raise ReglabError(f"a Ray task of the sweep failed: {type(cause).__name__}: {cause}") from None
    finally:
        if started:
            ray.shutdown()
