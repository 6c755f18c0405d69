"""One BLAS thread for reglab's own work.

reglab's linear algebra is on matrices of a few rows: discretizing a 4x4 plant,
a Riccati equation, a Kalman gain.  OpenBLAS spreads each call over all its
threads by default, and on small matrices the hand-off costs far more than the
arithmetic: on a 2-core machine a 4x4 ``scipy.linalg.expm`` takes 8-12 ms on
two threads and about 20 us on one (``bench/bench_blas.py``).  reglab therefore
limits BLAS to one thread while it designs and runs, and gives the process back
its own setting afterwards, so a user's large matrix products elsewhere keep
their threads.  Sweeps get their parallelism from running members side by side
(threads stepping physics, processes or Ray workers), not from BLAS.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")

_lock = threading.RLock()
_controller: Any = None
_users = 0
_limiter: Any = None


def _blas_controller() -> Any:
    """threadpoolctl's view of the BLAS libraries loaded, made once (it scans the process's libraries)."""
    global _controller
    with _lock:
        if _controller is None:
            # numpy and scipy each bring their own OpenBLAS; load both before looking, so both are limited.
            import numpy  # noqa: F401
            import scipy.linalg  # noqa: F401
            from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped]

            _controller = ThreadpoolController()
        return _controller


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with BLAS limited to one thread, then restore each library's setting.

    The limit is the process's (BLAS has no other kind): it holds while any thread is inside such a
    block, nested or concurrent, and the last one out restores what was there before.  Leave the
    outermost block in the thread that entered it (as :func:`reglab.run` and the sweeps do): OpenBLAS
    lets another thread lower its thread count but not raise it back.
    """
    global _users, _limiter
    controller = _blas_controller()
    with _lock:
        if _users == 0:
            _limiter = controller.limit(limits=1, user_api="blas")
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
            if _users == 0:
                _limiter.restore_original_limits()
                _limiter = None


def with_one_blas_thread(function: Callable[P, R]) -> Callable[P, R]:
    """Decorate ``function`` to run under :func:`one_blas_thread`."""

    @functools.wraps(function)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with one_blas_thread():
            return function(*args, **kwargs)

    return wrapper


def blas_threads() -> list[int]:
    """The thread count of each BLAS library loaded (for tests and benchmarks)."""
    return [int(info["num_threads"]) for info in _blas_controller().info() if info["user_api"] == "blas"]
